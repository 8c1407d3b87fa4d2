// Images in and out: 8-bit RGB buffers written as PNG (libspng, with a gAMA chunk) or PPM, and
// PNG textures read with size limits. Writes go to a temporary file renamed into place, so a
// failed write never leaves a partial output.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace sdfray {

struct Image8 {
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;  // row-major, top row first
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

}  // namespace sdfray
