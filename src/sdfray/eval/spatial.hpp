// A pruned field: the region split into cells, each holding the tape specialised to its box.
// A cell's tape comes from its parent's by interval evaluation over the cell (eval/interval.hpp)
// and simplification (ir/simplify.hpp), so at any point of a cell the cell's tape computes the
// same float as the whole tape, bit for bit, and the same material. Far from the surface a cell
// keeps the few instructions of the one or two shapes that can be nearest; the cost of an
// evaluation then grows with what is near the point, not with the size of the scene.
//
// The cells come from an octree (a quadtree for 2D fields) refined where the tapes still
// shrink, flattened for lookup into two levels of uniform grids: a top grid of 2^top cells per
// axis, and, for top cells refined further, blocks of 2^block cells per axis. A lookup is one
// or two loads. Identical tapes are stored once.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "sdfray/ir/tape.hpp"
#include "sdfray/math/bounds.hpp"
#include "sdfray/math/vec.hpp"

namespace sdfray {

struct SpatialOptions {
  int top = 6;                 // the top grid: 2^top cells per axis
  int block = 3;               // refined top cells: blocks of 2^block cells per axis
  size_t leaf_size = 24;       // a cell whose tape is this short is not split further
  int min_depth = 2;           // above this depth cells split even when their tape did not shrink
  size_t max_cells = 1 << 21;  // a budget of octree cells: past it, cells stop splitting
  size_t max_instructions = size_t(1) << 23;  // a budget of stored tape instructions
  // Cells whose sign is decided by their interval stop splitting (2D sign pictures need
  // nothing more there); 3D marching splits them too, as rays step through them.
  bool stop_at_sign = false;
  static SpatialOptions for_dim(int dim) {
    SpatialOptions o;
    if (dim == 2) {
      o.block = 4;  // 1024 x 1024 finest cells: a pixel of a 1024 x 1024 picture
      o.stop_at_sign = true;
    }
    return o;
  }
};

struct SpatialStats {
  size_t cells = 0, leaves = 0, tapes = 0;  // octree cells, leaves, distinct tapes
  size_t blocks = 0;                        // refined top cells
  size_t full_size = 0;                     // instructions of the whole tape
  double mean_leaf_size = 0;                // over leaves, unweighted
  int depth = 0;
  double seconds = 0;  // to build
};

class SpatialField {
 public:
  // `region` must be finite. dim 2: a quadtree over x and y (z is 0 for the tapes' intervals).
  SpatialField(const Tape& full, const Bounds& region, int dim, const SpatialOptions& options);

  // The tape to evaluate at p: index 0 is the whole tape (for points outside the region).
  uint32_t tape_at(float x, float y, float z) const { return entry(x, y, z) & kTapeMask; }
  const Tape& tape(uint32_t id) const { return tapes_[id]; }
  size_t tape_count() const { return tapes_.size(); }
  const SpatialStats& stats() const { return stats_; }

  // For 2D pictures of the sign: -1 when p's whole cell is known to be inside, +1 outside,
  // 0 when it is undecided (or p is outside the region).
  int decided_sign(float x, float y) const {
    const uint32_t e = entry(x, y, 0.f);
    return (e & kNegative) ? -1 : (e & kPositive) ? 1 : 0;
  }

 private:
  static constexpr uint32_t kBlockFlag = 1u << 31, kNegative = 1u << 30, kPositive = 1u << 29;
  static constexpr uint32_t kTapeMask = kPositive - 1;

  uint32_t entry(float x, float y, float z) const {
    const float fx = (x - lo_.x) * scale_.x, fy = (y - lo_.y) * scale_.y;
    if (!(fx >= 0.f && fy >= 0.f && fx < fine_f_ && fy < fine_f_)) return 0;
    uint32_t ix = static_cast<uint32_t>(fx), iy = static_cast<uint32_t>(fy), iz = 0;
    if (dim_ == 3) {
      const float fz = (z - lo_.z) * scale_.z;
      if (!(fz >= 0.f && fz < fine_f_)) return 0;
      iz = static_cast<uint32_t>(fz);
    }
    const uint32_t tx = ix >> block_, ty = iy >> block_, tz = iz >> block_;
    const uint32_t e = top_[(size_t(tz) * top_n_ + ty) * top_n_ + tx];
    if (!(e & kBlockFlag)) return e;
    const uint32_t m = (1u << block_) - 1, bn = 1u << block_;
    const size_t base = size_t(e & ~kBlockFlag) * block_cells_;
    return blocks_[base + (size_t(iz & m) * bn + (iy & m)) * bn + (ix & m)];
  }

  int dim_;
  int block_;
  uint32_t top_n_;
  size_t block_cells_;
  float fine_f_;  // finest cells per axis, as a float
  vec3 lo_, scale_;
  std::vector<uint32_t> top_, blocks_;
  std::vector<Tape> tapes_;
  SpatialStats stats_;
};

// The region worth indexing: the box around `points` (for a camera: the eye, the corners of
// the view at max_distance and the lights, so that every primary ray stays inside until it
// ends), widened by a twentieth. Empty (lo > hi on an axis) without a finite point.
Bounds marching_region(const std::vector<vec3>& points);

}  // namespace sdfray
