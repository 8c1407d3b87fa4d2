// A pruned field: the region split into cells, each holding the tape specialised to its box.
// A cell's tape comes from its parent's by interval evaluation over the cell (eval/interval.hpp)
// and simplification (ir/simplify.hpp), and a chain of smooth unions of spheres is trimmed
// further by affine bounds (eval/trim.hpp), so at any point of a cell the cell's tape computes
// the same float as the whole tape, bit for bit, and the same material. Far from the surface a cell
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
#include <limits>
#include <vector>

#include "sdfray/eval/batch.hpp"
#include "sdfray/ir/tape.hpp"
#include "sdfray/math/bounds.hpp"
#include "sdfray/math/vec.hpp"

namespace sdfray {

struct SpatialOptions {
  int top = 6;                 // the top grid: 2^top cells per axis
  int block = 3;               // refined top cells: blocks of 2^block cells per axis
  int outer_block = 2;         // the same for the outer grid (see SpatialField)
  size_t leaf_size = 24;       // a cell whose tape is this short is not split further (2D; 3D: 128)
  int min_depth = 4;           // above this depth cells split even when their tape did not shrink
  int patience = 2;            // 3D: cells split while their tape shrank within this many levels
  size_t max_cells = 1 << 21;  // a budget of octree cells: past it, cells stop splitting
  size_t max_instructions = size_t(1) << 23;  // a budget of stored tape instructions
  int threads = 1;  // threads building the subtrees (the index is the same for any number)
  // Cells whose sign is decided by their interval stop splitting (2D sign pictures need
  // nothing more there); 3D marching splits them too, as rays step through them.
  bool stop_at_sign = false;
  // Cells where the field is above this everywhere (by their interval) hold no surface and
  // no point a marcher would call a hit: they are not split, and marching may cross them
  // without evaluating (SpatialField::empty_exit). Infinity: none are marked.
  float skip_above = std::numeric_limits<float>::infinity();
  // How far past an empty cell's exit a crossing lands (at most this, and a thousandth of the
  // cell): small enough that no surface can be stepped over (the field is above skip_above on
  // the exit face; keep this under skip_above / L).
  float skip_nudge = 0.f;
  // Capped cells (3D marching): when positive, a cell's tape computes min(f, cap) instead of
  // f, with cap = max(cap_per_side * the cell's smallest side, cap_floor): exact wherever
  // f < cap, and a lower bound of f elsewhere (a shorter safe step). The tape then keeps only
  // what can matter below the cap: the shapes near the cell, not every shape that could be
  // nearest somewhere in it. Only for consumers that need f exactly near the surface alone
  // (hits, normals, hard shadows), not for soft shadows, occlusion or pictures of f; keep
  // cap_floor above the hit threshold plus the normals' offset.
  float cap_per_side = 0.f;
  float cap_floor = 0.f;
  // 3D: no point outside the region lies where the field may be at or below skip_above (the
  // region holds the shape's bounds): clearance() then counts the space around it as free.
  bool outside_free = false;
  // Cells' chains of smooth unions of spheres trimmed by affine bounds (eval/trim.hpp): the
  // spheres that interval arithmetic keeps but that cannot change the cell's floats go.
  bool trim = true;
  static SpatialOptions for_dim(int dim) {
    SpatialOptions o;
    if (dim == 2) {
      o.block = 4;  // 1024 x 1024 finest cells: a pixel of a 1024 x 1024 picture
      o.stop_at_sign = true;
    } else {
      // Marching evaluates a few million points a frame, so a few more instructions per
      // evaluation cost less than the deepest levels' cells: on 1,000 random spheres, leaves
      // of 128 instructions built 18,154 cells in 198 ms where leaves of 24 built 250,834 in 366.
      o.leaf_size = 128;
    }
    return o;
  }
};

struct SpatialStats {
  size_t cells = 0, leaves = 0, tapes = 0;  // octree cells, leaves, distinct tapes
  size_t empty = 0;                          // leaves marked empty (skip_above)
  size_t blocks = 0;                        // refined top cells
  size_t chains = 0;                        // distinct tapes that are chains of unions of spheres (run_chain)
  size_t full_size = 0;                     // instructions of the whole tape
  double mean_leaf_size = 0;  // instructions, over the leaves with tapes of their own (not empty or inside)
  int depth = 0;
  double seconds = 0;  // to build
  float cap_per_side = 0;  // the cells' caps (SpatialOptions::cap_per_side); 0: exact cells
  // Pruned per screen tile (render/sign_picture.hpp) rather than by this index: cells are the
  // tiles run on intervals, empty the tiles their interval decided, depth the levels.
  bool screen_tiles = false;
};

class SpatialField {
 public:
  // `region` must be finite. dim 2: a quadtree over x and y (z is 0 for the tapes' intervals).
  // `outer`, when given (finite, containing `region`): a coarser grid (blocks of
  // 2^outer_block) around it, for points outside `region`, so that a small region can be indexed finely and
  // the space around it still pruned and skipped.
  SpatialField(const Tape& full, const Bounds& region, int dim, const SpatialOptions& options,
               const Bounds* outer = nullptr);

  // The tape to evaluate at p: index 0 is the whole tape (for points outside the region).
  uint32_t tape_at(float x, float y, float z) const { return leaves_[entry(x, y, z) & kLeafMask].tape; }
  // For marching through empty cells: the ray direction d as probe() takes it (its inverse
  // in the inner grid's cell units; computed once per ray).
  vec3 inverse(vec3 d) const { return inverse_in(inner_, d); }
  // When p's cell is empty (the field exceeds skip_above in all of it): the distance along the
  // unit direction d from p to where the ray leaves the cell, and a little past it. Otherwise
  // -1. The cell's box comes from the grid entry alone (an empty cell's entry holds its
  // depth), so crossing one loads no leaf.
  float empty_exit(vec3 p, vec3 d) const {
    uint32_t tape;
    const vec3 inv = inverse(d);
    return probe(p, d, inv, &tape);
  }
  // empty_exit and tape_at from one lookup: the exit as empty_exit gives it, and in *tape the
  // tape to evaluate at p (`inv`: inverse(d)).
  float probe(vec3 p, vec3 d, vec3 inv, uint32_t* tape) const {
    float f[3];
    const Grid* g = &inner_;
    uint32_t e = lookup(inner_, p.x, p.y, p.z, f);
    if (e == kOutside && has_outer_) e = lookup(outer_, p.x, p.y, p.z, f), g = &outer_, inv = inverse_in(outer_, d);
    if (e == kOutside) e = 0u;
    return at_entry(*g, e, f, inv, tape);
  }
  // probe() for a point in the inner grid's region: true, with the exit (or -1) in *exit and
  // the tape in *tape; false (nothing set) for a point outside it.
  bool probe_inner(vec3 p, vec3 inv, uint32_t* tape, float* exit) const {
    float f[3];
    const uint32_t e = lookup(inner_, p.x, p.y, p.z, f);
    if (e == kOutside) return false;
    *exit = at_entry(inner_, e, f, inv, tape);
    return true;
  }
  // 3D, with empty cells (skip_above): a distance r >= 0 from p such that the open ball of
  // radius r around p holds no point of a cell where the field may be at or below
  // skip_above (nor, without SpatialOptions::outside_free, any point outside the region):
  // from how far p's block of top cells lies from the nearest such cell (a map of the free
  // space, in blocks of top cells), and p's own empty cell. -1 when p's cell is not empty:
  // *tape is then the tape to evaluate at p, whose value bounds the distance instead.
  float clearance(vec3 p, uint32_t* tape) const;
  bool has_clearance() const { return !free_map_.empty(); }
  // probe_inner for n points at once, in arrays (the packet marcher's rays): exit[k] as
  // probe_inner gives it, or kNotServed for a point outside the inner grid's region, and in
  // cell[k] the point's grid entry (cell_tape gives the tape to evaluate, for the points
  // that are not crossed). (ix, iy, iz): the rays' inverse() parts. The arithmetic is
  // probe_inner's, in loops the compiler vectorises: the same floats.
  static constexpr float kNotServed = -2.f;
  void probe_inner_many(int n, const float* x, const float* y, const float* z, const float* ix, const float* iy,
                        const float* iz, float* exit, uint32_t* cell) const;
  uint32_t cell_tape(uint32_t cell) const { return leaves_[(cell & kEmpty) ? 0u : (cell & kLeafMask)].tape; }
  // The inner grid's region (the box its finest cells cover).
  Bounds inner_region() const { return inner_box_; }
  bool has_empty_cells() const { return stats_.empty > 0; }
  // A lower bound of the field at p: its cell's interval (-inf outside the region, or where
  // the field may be NaN).
  float lower_bound(float x, float y, float z) const { return leaves_[entry(x, y, z) & kLeafMask].lower; }
  const Tape& tape(uint32_t id) const { return tapes_[id]; }
  // The same tape without its material tags (values_only), for evaluating values alone.
  const Tape& value_tape(uint32_t id) const { return value_tapes_.empty() ? tapes_[id] : value_tapes_[id]; }
  // value_tape(id) as a chain of unions of spheres (eval/batch.hpp: run_chain), or null.
  const SphereChain* chain(uint32_t id) const {
    return chains_[id].join != SphereChain::kNone ? &chains_[id] : nullptr;
  }
  const uint32_t* chain_dist3() const { return chain_dist3_.data(); }
  // The cap a tape ends in (SpatialOptions::cap_per_side), or infinity: a value equal to it
  // is a lower bound, not the field.
  float tape_cap(uint32_t id) const { return caps_[id]; }
  const float* tape_caps() const { return caps_.data(); }  // tape_cap(id) is tape_caps()[id]
  size_t tape_count() const { return tapes_.size(); }
  const SpatialStats& stats() const { return stats_; }

  // For 2D pictures of the sign: -1 when p's whole cell is known to be inside, +1 outside,
  // 0 when it is undecided (or p is outside the region).
  int decided_sign(float x, float y) const {
    const uint32_t e = entry(x, y, 0.f);
    return (e & kNegative) ? -1 : (e & kPositive) ? 1 : 0;
  }

 private:
  // A grid entry: a block (kBlockFlag, the block's levels below the top cell in 3 bits from
  // kBlockLevelShift, its first entry in the rest), or a leaf: its index, the sign bits, and
  // for an empty cell kEmpty and the cell's depth.
  static constexpr uint32_t kBlockFlag = 1u << 31, kNegative = 1u << 30, kPositive = 1u << 29, kEmpty = 1u << 28;
  static constexpr int kDepthShift = 24, kBlockLevelShift = 28;
  static constexpr uint32_t kBlockOffset = (1u << kBlockLevelShift) - 1;
  static constexpr uint32_t kDepthBits = 15;  // depths up to 15 (SpatialOptions top + block)
  static constexpr uint32_t kLeafMask = (1u << kDepthShift) - 1;
  struct Leaf {
    uint32_t tape = 0;
    float lower = -std::numeric_limits<float>::infinity();  // the field's lower bound in the cell
  };

  // One two-level grid: 2^top cells per axis, a refined top cell as a block of 2^levels cells
  // per axis, levels (at most `block`) as deep as its cells go: a top cell split once has a
  // block of 8 entries, not one of the finest cells (most blocks of molecule.json's index
  // are; at 2^9 finest cells per axis its blocks took 7 MB, and the rays' lookups missed
  // the caches).
  struct Grid {
    vec3 lo{0, 0, 0}, scale{0, 0, 0};
    float fine_f = 0.f;  // finest cells per axis, as a float
    float cell_min = 0.f;  // the finest cells' smallest side
    int depth_max = 0;     // the finest cells' depth (top + block)
    uint32_t top_n = 0;
    int block = 0;
    std::vector<uint32_t> top, blocks;  // leaf entries, or (in top) block entries
  };
  // probe()'s answer from p's entry e in grid g (f: p in g's finest cells).
  float at_entry(const Grid& g, uint32_t e, const float* f, vec3 inv, uint32_t* tape) const {
    if (!(e & kEmpty)) {
      *tape = leaves_[e & kLeafMask].tape;
      return -1.f;
    }
    *tape = 0;  // (not evaluated)
    // The cell's box in the grid's finest cells: its depth gives its size, p's cell its corner.
    const int shift = g.depth_max - static_cast<int>((e >> kDepthShift) & kDepthBits);
    const float span = static_cast<float>(1u << shift);
    float t = std::numeric_limits<float>::infinity();
    for (int a = 0; a < dim_; ++a) {
      const float lo = static_cast<float>((static_cast<uint32_t>(f[a]) >> shift) << shift);
      t = std::min(t, ((inv[a] < 0.f ? lo : lo + span) - f[a]) * inv[a]);
    }
    return std::max(t, 0.f) + std::min(skip_nudge_, 1e-3f * span * g.cell_min);
  }

  static constexpr uint32_t kOutside = 0xffffffffu;

  // The entry of p's cell, or kOutside; f: p in the grid's finest cells (when not outside).
  uint32_t lookup(const Grid& g, float x, float y, float z, float* f) const {
    const float fx = (x - g.lo.x) * g.scale.x, fy = (y - g.lo.y) * g.scale.y;
    if (!(fx >= 0.f && fy >= 0.f && fx < g.fine_f && fy < g.fine_f)) return kOutside;
    uint32_t ix = static_cast<uint32_t>(fx), iy = static_cast<uint32_t>(fy), iz = 0;
    f[0] = fx, f[1] = fy, f[2] = 0.f;
    if (dim_ == 3) {
      const float fz = (z - g.lo.z) * g.scale.z;
      if (!(fz >= 0.f && fz < g.fine_f)) return kOutside;
      iz = static_cast<uint32_t>(fz);
      f[2] = fz;
    }
    const uint32_t tx = ix >> g.block, ty = iy >> g.block, tz = iz >> g.block;
    const uint32_t e = g.top[(size_t(tz) * g.top_n + ty) * g.top_n + tx];
    if (!(e & kBlockFlag)) return e;
    const uint32_t levels = (e >> kBlockLevelShift) & 7u, drop = static_cast<uint32_t>(g.block) - levels;
    const uint32_t m = (1u << levels) - 1;
    const uint32_t bx = (ix >> drop) & m, by = (iy >> drop) & m, bz = (iz >> drop) & m;
    return g.blocks[size_t(e & kBlockOffset) + (((size_t(bz) << levels) + by) << levels) + bx];
  }
  // Per axis: how far along d one finest cell of g is (1 / (d * scale)); +inf along an
  // axis d does not move on (either zero).
  vec3 inverse_in(const Grid& g, vec3 d) const {
    vec3 inv{0, 0, 0};
    for (int a = 0; a < 3; ++a)
      inv[a] = d[a] == 0.f || a >= dim_ ? std::numeric_limits<float>::infinity() : 1.f / (d[a] * g.scale[a]);
    return inv;
  }
  uint32_t entry(float x, float y, float z) const {
    float f[3];
    uint32_t e = lookup(inner_, x, y, z, f);
    if (e == kOutside && has_outer_) e = lookup(outer_, x, y, z, f);
    return e == kOutside ? 0u : e;
  }
  struct Builder;
  // `share`: the part of what is left of the budgets this grid may spend. `served`: a region
  // another grid serves (its cells here are not built), or null.
  void build_grid(Builder& b, Grid& g, const Bounds& region, int top, int block, const SpatialOptions& options,
                  double share, const Bounds* served);

  // The map of free space (clearance()): per block of 2^map_shift_ top cells per axis, the
  // chessboard distance in blocks to the nearest block with a cell that is not empty (0 for
  // such a block; 255 at most), over map_n_^3 blocks.
  void build_free_map(bool outside_free);
  std::vector<uint8_t> free_map_;
  int map_shift_ = 0;
  uint32_t map_n_ = 0;
  bool outside_free_ = false;

  int dim_;
  float skip_nudge_;
  Grid inner_, outer_;
  Bounds inner_box_;
  bool has_outer_ = false;
  std::vector<Leaf> leaves_;  // leaves_[0]: outside the region
  std::vector<Tape> tapes_;
  std::vector<Tape> value_tapes_;  // tapes_ without material tags (empty when the whole tape has none)
  std::vector<float> caps_;  // per tape: its cap, or infinity
  std::vector<SphereChain> chains_;  // per tape: its chain (kNone: not one)
  std::vector<uint32_t> chain_dist3_;
  SpatialStats stats_;
};

// The region worth indexing: the box around `points` (for a camera: the eye, the corners of
// the view at max_distance and the lights, so that every primary ray stays inside until it
// ends), widened by a twentieth. Empty (lo > hi on an axis) without a finite point.
Bounds marching_region(const std::vector<vec3>& points);

// Boxes of a region where the field lies above a level: a ray whose point and end both lie in
// one box stays in it (a box is convex) and cannot hit anything on the rest of its way. Each
// box is the region with one face moved in as far as the field's interval over it stays
// above the level (by bisection): above the tallest shape on a ground plane, say; or with two
// faces moved, the first as little as the second needs: just off the plane, beside the
// shapes. About a thousand interval runs of the tape; at most kMax boxes, the largest, each
// adding a hundredth of the region to any other. The boxes kept are shrunk by a margin far beyond the rounding of the
// marcher's points fma(d, t, o) and of entry()'s arithmetic, so that a point they place
// inside lies in the box the intervals covered.
struct FreeBoxes {
  static constexpr int kMax = 8;
  int count = 0;
  vec3 lo[kMax], hi[kMax];  // the shrunk boxes
  bool inside(int h, vec3 p) const {
    return p.x >= lo[h].x && p.x <= hi[h].x && p.y >= lo[h].y && p.y <= hi[h].y && p.z >= lo[h].z && p.z <= hi[h].z;
  }
  // For the ray o + d t, t <= tmax: the least t from which its points lie in a box its end
  // fma(d, tmax, o) lies in too, so that it meets nothing from there on; infinity if none.
  float entry(vec3 o, vec3 d, float tmax) const;
  // entry() for n rays in arrays (by component), into out[k].
  void entries(int n, const float* ox, const float* oy, const float* oz, const float* dx, const float* dy,
               const float* dz, const float* tmax, float* out) const;
};
// The boxes of `region` (finite, 3D) where the tape's interval lies above `level` and is
// never NaN.
FreeBoxes free_boxes(const Tape& tape, const Bounds& region, float level);

}  // namespace sdfray
