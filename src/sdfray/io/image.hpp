// Images in and out: 8-bit RGB buffers written as PNG (libspng, with a gAMA chunk) or PPM, and
// PNG textures read with size limits. Writes go to a temporary file renamed into place, so a
// failed write never leaves a partial output.
#pragma once

#include <cstdint>
#include <memory>
#include <new>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace sdfray {

// An allocator whose value-less construct leaves the bytes as they are: resize() on a vector
// of bytes then allocates without writing them, for a buffer a renderer fills completely
// (a sign picture writes every pixel: zeroing 3 MB first was 0.2 ms of a 5 ms frame).
// assign(n, v) and resize(n, v) still write v.
// Buffers of a megabyte or more are asked for in huge pages where the system has them (one
// fault per 2 MiB instead of 512: a fresh 1024 x 1024 picture's faults were 2 to 3 ms of a
// 5 ms frame on a virtual machine).
void* allocate_large(size_t bytes);
void free_large(void* p, size_t bytes) noexcept;
constexpr size_t kLargeBuffer = size_t(1) << 20;

template <class T>
struct UninitAllocator : std::allocator<T> {
  template <class U>
  struct rebind {
    using other = UninitAllocator<U>;
  };
  UninitAllocator() = default;
  template <class U>
  UninitAllocator(const UninitAllocator<U>&) noexcept {}
  T* allocate(size_t n) {
    if (n * sizeof(T) < kLargeBuffer) return std::allocator<T>::allocate(n);
    return static_cast<T*>(allocate_large(n * sizeof(T)));
  }
  void deallocate(T* p, size_t n) noexcept {
    if (n * sizeof(T) < kLargeBuffer) return std::allocator<T>::deallocate(p, n);
    free_large(p, n * sizeof(T));
  }
  template <class U>
  void construct(U* p) noexcept {
    ::new (static_cast<void*>(p)) U;
  }
  template <class U, class... A>
  void construct(U* p, A&&... a) {
    ::new (static_cast<void*>(p)) U(std::forward<A>(a)...);
  }
};
using Bytes = std::vector<uint8_t, UninitAllocator<uint8_t>>;

struct Image8 {
  int width = 0, height = 0;
  Bytes rgb;  // row-major, top row first (resize() leaves new bytes unwritten)
};

struct ImageF {
  int width = 0, height = 0, channels = 3;
  std::vector<float> data;  // linear values
};

// Writes `img` to `path` (.png or .ppm by extension). `gamma` is the encoding gamma recorded in
// the PNG's gAMA chunk. Returns an error message, or nothing on success.
std::optional<std::string> write_image(const std::string& path, const Image8& img, float gamma);
// The PNG/PPM encoded in memory (for tests and hashing).
std::vector<uint8_t> encode_png(const Image8& img, float gamma);

// Reads a PNG as linear RGB floats (sRGB/gamma-encoded values are decoded with gamma 2.2
// unless the file says otherwise). Limits: 8192 x 8192 pixels.
std::optional<ImageF> read_png(const std::string& path, std::string* error);
// Reads a PNG's 8-bit RGB values as stored (no decoding), for golden-image comparisons.
std::optional<Image8> read_png8(const std::string& path, std::string* error);
// Reads a binary PPM (P6, 8-bit), for tests against the baselines.
std::optional<Image8> read_ppm(const std::string& path, std::string* error);

// Writes bytes to a temporary file next to `path` and renames it into place.
std::optional<std::string> write_file_atomically(const std::string& path, const void* data, size_t size);

// Files written all or none: each goes to a temporary file beside its path, and commit()
// renames them all into place once every one is written (a path where a folder stands is an
// error before any is renamed). Temporary files not committed are removed, so a failure
// leaves the files that were there as they were.
class OutputFiles {
 public:
  OutputFiles() = default;
  OutputFiles(const OutputFiles&) = delete;
  OutputFiles& operator=(const OutputFiles&) = delete;
  ~OutputFiles();
  std::optional<std::string> add(const std::string& path, const void* data, size_t size);
  // `img` encoded as write_image encodes it.
  std::optional<std::string> add_image(const std::string& path, const Image8& img, float gamma);
  std::optional<std::string> commit();

 private:
  struct Staged {
    std::string temporary, path;
  };
  std::vector<Staged> staged_;
};

}  // namespace sdfray
