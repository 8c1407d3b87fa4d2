// The AOVs of a render as files: layers of one OpenEXR image (32-bit float channels), or
// false-colour PNG pictures with a legend band below the image.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "sdfray/io/image.hpp"
#include "sdfray/render/render.hpp"

namespace sdfray {

// What the pictures need to know besides the values.
struct AovLegend {
  float epsilon = 1e-3f;  // the hit threshold: the scale of the `f` picture
  int max_steps = 256;    // the top of the `steps` heat map
  std::vector<std::string> material_names;  // by id, as Scene::materials (1: the default)
};

// The false-colour picture of one layer: the image, then a legend band (colour key and labels).
//   depth    near light, far dark (grey, log scale over the hits' range); rays that missed dark blue
//   normal   n / 2 + 1/2 as RGB; no hit black
//   steps    heat map from 0 to max_steps
//   reason   hit green, max distance blue, max steps red (with each one's share of pixels)
//   material one colour per id, named in the legend
//   f        |f| < epsilon green (converged), f <= -epsilon red (overshoot: ended inside),
//            f >= epsilon blue (not converged); brighter for larger |f| / epsilon (log scale)
//   color    the linear beauty image, encoded with gamma 2.2
Image8 aov_picture(const AovImages& aov, Aov layer, const AovLegend& legend);

// The colours of the reason picture, in Termination order (for tests and docs).
extern const uint8_t kReasonColors[3][3];

// `base` with ".png" replaced by "-<layer>.png" (out.png: out-depth.png): the file beside a PNG
// output.
std::string aov_picture_path(const std::string& base, Aov layer);

// Writes every layer present as channels of one scanline EXR (ZIP compression, float):
// color as R, G, B; depth as Z; normal as normal.X, normal.Y, normal.Z; the others as
// <name>.Y (steps.Y, reason.Y, material.Y, f.Y). Atomic like write_image.
std::optional<std::string> write_exr(const std::string& path, const AovImages& aov);

// Reads the float channels of an EXR by name (for tests and tools).
struct ExrChannels {
  int width = 0, height = 0;
  std::vector<std::string> names;
  std::vector<std::vector<float>> data;  // per channel, row-major
  const std::vector<float>* find(const std::string& name) const;
};
std::optional<ExrChannels> read_exr(const std::string& path, std::string* error);

}  // namespace sdfray
