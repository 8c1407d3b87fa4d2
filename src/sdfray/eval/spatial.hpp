// A pruned field: the region split into an octree (a quadtree for 2D fields) whose every leaf
// holds the tape specialised to its box. Each cell's tape comes from its parent's by interval
// evaluation over the cell (eval/interval.hpp) and simplification (ir/simplify.hpp), so at any
// point of a cell the cell's tape computes the same float as the whole tape, bit for bit, and
// the same material. Far from the surface a cell keeps the few instructions of the one or two
// shapes that can be nearest; the cost of an evaluation then grows with what is near the
// point, not with the size of the scene. Identical tapes are stored once.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "sdfray/eval/interval.hpp"
#include "sdfray/ir/tape.hpp"
#include "sdfray/math/bounds.hpp"
#include "sdfray/math/vec.hpp"

namespace sdfray {

struct SpatialOptions {
  int max_depth = 10;          // levels of subdivision below the root
  size_t leaf_size = 24;       // a cell whose tape is this short is not split further
  size_t max_cells = 1 << 18;  // a budget of cells: past it, cells stop splitting
};

struct SpatialStats {
  size_t cells = 0, leaves = 0, tapes = 0;  // tapes: distinct leaf tapes
  size_t full_size = 0;                     // instructions of the whole tape
  double mean_leaf_size = 0;                // over leaves, unweighted
  int depth = 0;
  double seconds = 0;  // to build
};

class SpatialField {
 public:
  // `region` must be finite. dim 2: a quadtree over x and y (z is 0 for the tapes' intervals).
  SpatialField(const Tape& full, const Bounds& region, int dim, const SpatialOptions& options = {});

  // The tape to evaluate at p: index 0 is the whole tape (for points outside the region).
  uint32_t tape_at(float x, float y, float z) const {
    if (!(x >= lo_.x && x <= hi_.x && y >= lo_.y && y <= hi_.y)) return 0;
    if (dim_ == 3 && !(z >= lo_.z && z <= hi_.z)) return 0;
    uint32_t n = 0;
    for (;;) {
      const Node& node = nodes_[n];
      if (node.child == 0) return node.tape;
      uint32_t oct = (x >= node.split.x ? 1u : 0u) | (y >= node.split.y ? 2u : 0u);
      if (dim_ == 3) oct |= z >= node.split.z ? 4u : 0u;
      n = node.child + oct;
    }
  }
  const Tape& tape(uint32_t id) const { return tapes_[id]; }
  size_t tape_count() const { return tapes_.size(); }
  const SpatialStats& stats() const { return stats_; }

  // For 2D pictures of the sign: the cell of p when the whole cell is known to be inside
  // (-1) or outside (+1) from its interval; 0 when p's cell is undecided (or p is outside).
  int decided_sign(float x, float y) const;

 private:
  struct Node {
    vec3 split;          // the centre: children are ordered by x >= split.x, y >= ..., z >= ...
    uint32_t child = 0;  // first of the 4 or 8 children; 0 for a leaf
    uint32_t tape = 0;
    int8_t sign = 0;     // -1: the field is negative in the whole cell, +1 positive, 0 unknown
  };
  int dim_;
  vec3 lo_, hi_;
  std::vector<Node> nodes_;
  std::vector<Tape> tapes_;
  SpatialStats stats_;
};

// The region worth indexing for a 3D camera: the field's bounds, clipped to the camera's reach
// (max_distance around the eye), hulled with the eye and the lights so that rays start inside,
// then widened by a tenth. Empty (lo > hi) when nothing is left.
Bounds marching_region(const Bounds& field_bounds, vec3 eye, float max_distance, const std::vector<vec3>& lights);

}  // namespace sdfray
