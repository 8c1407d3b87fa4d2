// A 5x7 pixel font for labels drawn into images (legends of the AOV pictures). Upper-case
// letters, digits and a little punctuation; lower-case letters are drawn as upper-case.
#pragma once

#include <string_view>

#include "sdfray/io/image.hpp"

namespace sdfray {

constexpr int kGlyphWidth = 5, kGlyphHeight = 7, kGlyphAdvance = 6;

// Draws `text` with its top-left corner at (x, y), each font pixel a `scale` x `scale` block of
// `rgb`; pixels outside the image are skipped. Returns the x after the last glyph.
int draw_text(Image8& img, int x, int y, std::string_view text, const uint8_t rgb[3], int scale = 1);
// The width in pixels of `text` at `scale`.
inline int text_width(std::string_view text, int scale = 1) {
  return text.empty() ? 0 : (static_cast<int>(text.size()) * kGlyphAdvance - 1) * scale;
}

}  // namespace sdfray
