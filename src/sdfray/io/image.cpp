#include "sdfray/io/image.hpp"

#include <fmt/format.h>
#include <spng.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cctype>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <utility>
#include <vector>

namespace sdfray {

namespace {

// (The extension in any case: a .PNG is a PNG.)
bool ends_with(const std::string& s, const char* suffix) {
  size_t n = std::strlen(suffix);
  if (s.size() < n) return false;
  for (size_t i = 0; i < n; ++i)
    if (std::tolower(static_cast<unsigned char>(s[s.size() - n + i])) != suffix[i]) return false;
  return true;
}

struct SpngCtx {
  spng_ctx* ctx;
  explicit SpngCtx(int flags) : ctx(spng_ctx_new(flags)) {}
  ~SpngCtx() { spng_ctx_free(ctx); }
};

}  // namespace

// Freed large buffers are kept (up to kKeptBytes in all) for the next picture of their size:
// the C library gives aligned blocks this large back to the system at once, and a picture
// rendered again (an animation, --frames) would fault and zero its pages every time.
namespace {
constexpr size_t kHuge = size_t(2) << 20;
constexpr size_t kKeptBytes = size_t(64) << 20;
struct KeptBuffers {
  KeptBuffers() { free.reserve(kKeptBytes / kHuge); }
  std::mutex mutex;
  std::vector<std::pair<void*, size_t>> free;  // (block, rounded size)
  size_t bytes = 0;
};
// Never destroyed: an image freed during the program's exit still finds it (and the kept
// blocks stay reachable from it, not leaked).
KeptBuffers& kept() {
  static KeptBuffers* k = new KeptBuffers;
  return *k;
}
size_t rounded(size_t bytes) { return (bytes + kHuge - 1) / kHuge * kHuge; }
}  // namespace

void* allocate_large(size_t bytes) {
  const size_t size = rounded(bytes);
  {
    KeptBuffers& k = kept();
    std::lock_guard<std::mutex> lock(k.mutex);
    for (size_t i = 0; i < k.free.size(); ++i)
      if (k.free[i].second == size) {
        void* p = k.free[i].first;
        k.free.erase(k.free.begin() + static_cast<std::ptrdiff_t>(i));
        k.bytes -= size;
        return p;
      }
  }
  void* p = std::aligned_alloc(kHuge, size);
  if (!p) {
    // The kept blocks of other sizes go back to the system, then once more.
    KeptBuffers& k = kept();
    {
      std::lock_guard<std::mutex> lock(k.mutex);
      for (auto& [block, n] : k.free) std::free(block);
      k.free.clear();
      k.bytes = 0;
    }
    p = std::aligned_alloc(kHuge, size);
    if (!p) throw std::bad_alloc();
  }
#if defined(MADV_HUGEPAGE)
  madvise(p, size, MADV_HUGEPAGE);  // advice only: without huge pages, ordinary ones
#endif
  return p;
}

void free_large(void* p, size_t bytes) noexcept {
  const size_t size = rounded(bytes);
  KeptBuffers& k = kept();
  std::lock_guard<std::mutex> lock(k.mutex);
  // (The list's room is reserved: keeping a block never allocates, so this cannot throw.)
  if (k.bytes + size <= kKeptBytes && k.free.size() < k.free.capacity()) {
    k.free.emplace_back(p, size);
    k.bytes += size;
    return;
  }
  std::free(p);
}

std::optional<std::string> write_file_atomically(const std::string& path, const void* data, size_t size) {
  OutputFiles files;
  if (auto err = files.add(path, data, size)) return err;
  return files.commit();
}

OutputFiles::~OutputFiles() {
  for (const Staged& f : staged_) std::remove(f.temporary.c_str());
}

std::optional<std::string> OutputFiles::add(const std::string& path, const void* data, size_t size) {
  std::string tmp = fmt::format("{}.tmp-{}", path, static_cast<long>(getpid()));
  FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) return fmt::format("cannot write \"{}\": {}", path, std::strerror(errno));
  bool ok = std::fwrite(data, 1, size, f) == size;
  ok = (std::fclose(f) == 0) && ok;
  if (!ok) {
    const std::string err = std::strerror(errno);
    std::remove(tmp.c_str());
    return fmt::format("cannot write \"{}\": {}", path, err);
  }
  staged_.push_back(Staged{std::move(tmp), path});
  return std::nullopt;
}

std::optional<std::string> OutputFiles::commit() {
  std::error_code ec;
  for (const Staged& f : staged_)
    if (std::filesystem::is_directory(f.path, ec))
      return fmt::format("cannot write \"{}\": {}", f.path, std::strerror(EISDIR));
  for (size_t i = 0; i < staged_.size(); ++i) {
    if (std::rename(staged_[i].temporary.c_str(), staged_[i].path.c_str()) != 0) {
      const std::string err = std::strerror(errno);
      staged_.erase(staged_.begin(), staged_.begin() + static_cast<std::ptrdiff_t>(i));  // (renamed: not removed)
      return fmt::format("cannot write \"{}\": {}", staged_.front().path, err);
    }
  }
  staged_.clear();
  return std::nullopt;
}

std::vector<uint8_t> encode_png(const Image8& img, float gamma) {
  SpngCtx c(SPNG_CTX_ENCODER);
  spng_set_option(c.ctx, SPNG_ENCODE_TO_BUFFER, 1);
  spng_ihdr ihdr{};
  ihdr.width = static_cast<uint32_t>(img.width);
  ihdr.height = static_cast<uint32_t>(img.height);
  ihdr.bit_depth = 8;
  ihdr.color_type = SPNG_COLOR_TYPE_TRUECOLOR;
  spng_set_ihdr(c.ctx, &ihdr);
  // gAMA stores the encoding exponent 1/gamma times 100000.
  spng_set_gama(c.ctx, 1.0 / gamma);
  int err = spng_encode_image(c.ctx, img.rgb.data(), img.rgb.size(), SPNG_FMT_PNG, SPNG_ENCODE_FINALIZE);
  if (err) return {};
  size_t len = 0;
  void* buf = spng_get_png_buffer(c.ctx, &len, &err);
  if (!buf || err) return {};
  std::vector<uint8_t> out(static_cast<uint8_t*>(buf), static_cast<uint8_t*>(buf) + len);
  std::free(buf);
  return out;
}

namespace {

// `img` in the format `path` names (.png or .ppm), into *bytes; or an error message.
std::optional<std::string> encode_image(const std::string& path, const Image8& img, float gamma,
                                        std::vector<uint8_t>* bytes) {
  if (ends_with(path, ".ppm")) {
    const std::string header = fmt::format("P6\n{} {}\n255\n", img.width, img.height);
    bytes->assign(header.begin(), header.end());
    bytes->insert(bytes->end(), img.rgb.begin(), img.rgb.end());
    return std::nullopt;
  }
  if (ends_with(path, ".png")) {
    *bytes = encode_png(img, gamma);
    if (bytes->empty()) return std::string("the PNG encoder failed");
    return std::nullopt;
  }
  return fmt::format("cannot tell the format of \"{}\": use .png or .ppm", path);
}

}  // namespace

std::optional<std::string> write_image(const std::string& path, const Image8& img, float gamma) {
  std::vector<uint8_t> bytes;
  if (auto err = encode_image(path, img, gamma, &bytes)) return err;
  return write_file_atomically(path, bytes.data(), bytes.size());
}

std::optional<std::string> OutputFiles::add_image(const std::string& path, const Image8& img, float gamma) {
  std::vector<uint8_t> bytes;
  if (auto err = encode_image(path, img, gamma, &bytes)) return err;
  return add(path, bytes.data(), bytes.size());
}

namespace {

// Decodes a PNG to 8-bit RGB; `file_gamma` gets the gAMA value (encoding exponent) if any.
std::optional<Image8> decode_png(const std::string& path, std::string* error, double* file_gamma) {
  FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) {
    *error = fmt::format("cannot open \"{}\": {}", path, std::strerror(errno));
    return std::nullopt;
  }
  std::unique_ptr<FILE, int (*)(FILE*)> guard(f, &std::fclose);
  SpngCtx c(0);
  spng_set_image_limits(c.ctx, 8192, 8192);
  spng_set_chunk_limits(c.ctx, 1 << 24, 1 << 26);
  spng_set_png_file(c.ctx, f);
  size_t size = 0;
  int err = spng_decoded_image_size(c.ctx, SPNG_FMT_RGB8, &size);
  spng_ihdr ihdr{};
  if (!err) err = spng_get_ihdr(c.ctx, &ihdr);
  Image8 img;
  if (!err) img.rgb.resize(size);
  if (!err) err = spng_decode_image(c.ctx, img.rgb.data(), img.rgb.size(), SPNG_FMT_RGB8, 0);
  if (err) {
    *error = fmt::format("cannot read the PNG \"{}\": {}", path, spng_strerror(err));
    return std::nullopt;
  }
  img.width = static_cast<int>(ihdr.width);
  img.height = static_cast<int>(ihdr.height);
  double g = 0;
  *file_gamma = (spng_get_gama(c.ctx, &g) == 0 && g > 0) ? g : 1.0 / 2.2;
  return img;
}

}  // namespace

std::optional<Image8> read_png8(const std::string& path, std::string* error) {
  double g;
  return decode_png(path, error, &g);
}

std::optional<ImageF> read_png(const std::string& path, std::string* error) {
  double file_gamma = 1.0 / 2.2;
  auto img8 = decode_png(path, error, &file_gamma);
  if (!img8) return std::nullopt;
  ImageF img;
  img.width = img8->width;
  img.height = img8->height;
  img.data.resize(img8->rgb.size());
  float lut[256];
  for (int i = 0; i < 256; ++i) lut[i] = static_cast<float>(std::pow(i / 255.0, 1.0 / file_gamma));
  for (size_t i = 0; i < img8->rgb.size(); ++i) img.data[i] = lut[img8->rgb[i]];
  return img;
}

std::optional<Image8> read_ppm(const std::string& path, std::string* error) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    *error = fmt::format("cannot open \"{}\"", path);
    return std::nullopt;
  }
  std::string magic;
  int w = 0, h = 0, maxv = 0;
  in >> magic >> w >> h >> maxv;
  in.get();
  if (magic != "P6" || w <= 0 || h <= 0 || maxv != 255 || w > 65536 || h > 65536) {
    *error = fmt::format("\"{}\" is not an 8-bit binary PPM", path);
    return std::nullopt;
  }
  Image8 img;
  img.width = w;
  img.height = h;
  img.rgb.resize(static_cast<size_t>(w) * h * 3);
  in.read(reinterpret_cast<char*>(img.rgb.data()), static_cast<std::streamsize>(img.rgb.size()));
  if (!in) {
    *error = fmt::format("\"{}\" is truncated", path);
    return std::nullopt;
  }
  return img;
}

}  // namespace sdfray
