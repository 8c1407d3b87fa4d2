// Sign pictures of 2D fields by subdividing the screen: the picture's square is split into
// sixteen tiles (four by four), and each of those again, level by level; over each tile the tape is run on intervals (eval/interval.hpp),
// and a tile whose sign is decided is filled without evaluating a pixel; the others get their
// tape simplified to the tile (ir/simplify.hpp) and are split again, down to tiles of a few
// pixels, evaluated point by point with the short tape. Each level's tiles are shared among the
// threads; every pixel's colour depends on its tile alone, so the bytes do not depend on the
// thread count, and they are the bytes of evaluating the whole tape at every pixel centre.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "sdfray/io/image.hpp"
#include "sdfray/ir/tape.hpp"

namespace sdfray {

struct SignPictureStats {
  size_t tiles = 0;           // tiles run on intervals
  size_t decided = 0;         // of them, filled by their interval
  size_t leaves = 0;          // tiles evaluated pixel by pixel
  uint64_t pixels = 0;        // pixels evaluated
  uint64_t instructions = 0;  // tape instructions run, summed over groups of 16 pixels
  uint64_t groups = 0;
  size_t leaf_tape_total = 0;  // instructions of the leaves' tapes
  int levels = 0;
  double interval_seconds = 0;  // thread-seconds of interval runs and simplifying
};

// Pixel (px, py) of a width x height picture samples the plane at (xs[px], ys[py]); pixels
// are black where the field is negative, white elsewhere (NaN included). xs and ys are the
// pixel centres' coordinates, xs increasing and ys decreasing. `leaf`: the side of the tiles
// evaluated pixel by pixel (a power of two).
void render_sign_picture(const Tape& tape, const std::vector<float>& xs, const std::vector<float>& ys, int threads,
                         Image8* image, SignPictureStats* stats, int leaf = 16);

}  // namespace sdfray
