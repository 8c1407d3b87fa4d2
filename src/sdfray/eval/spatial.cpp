#include "sdfray/eval/spatial.hpp"

#include <chrono>
#include <deque>
#include <string>
#include <unordered_map>

#include "sdfray/eval/interval.hpp"
#include "sdfray/ir/simplify.hpp"

namespace sdfray {

namespace {

bool has_choice(const Tape& t) {
  for (const Instr& in : t.code)
    if (in.op == Op::Min || in.op == Op::Max || in.op == Op::SmoothMin || in.op == Op::Select) return true;
  return false;
}

// A tape's instructions as bytes (field by field: Instr has padding), to find equal tapes.
std::string key_of(const Tape& t) {
  std::string k;
  k.reserve(t.code.size() * 17);
  for (const Instr& in : t.code) {
    k.push_back(static_cast<char>(in.op));
    k.append(reinterpret_cast<const char*>(&in.a), 4);
    k.append(reinterpret_cast<const char*>(&in.b), 4);
    k.append(reinterpret_cast<const char*>(&in.c), 4);
    k.append(reinterpret_cast<const char*>(&in.imm), 4);
  }
  return k;
}

struct Cell {
  uint32_t child = 0;  // first of the 4 or 8 children; 0: a leaf
  uint32_t value = 0;  // leaf index | sign bits
};

}  // namespace

struct SpatialField::Builder {
  const Tape& full;
  std::unordered_map<std::string, uint32_t> index;
  size_t stored = 0;  // instructions in the interned tapes
  size_t leaf_total = 0;
  size_t cells = 0;
  Simplifier simplifier;
  IntervalEvaluator interval{full};  // one workspace: a cell's evaluation is done before its children's
};

SpatialField::SpatialField(const Tape& full, const Bounds& region, int dim, const SpatialOptions& options,
                           const Bounds* outer)
    : dim_(dim), skip_nudge_(options.skip_nudge) {
  const auto t0 = std::chrono::steady_clock::now();
  Builder b{full, {}, 0, 0, 0, {}, IntervalEvaluator(full)};
  tapes_.push_back(full);
  b.index.emplace(key_of(full), 0u);
  leaves_.assign(1, Leaf{});  // index 0: outside the region, the whole tape
  // The outer grid first, with a quarter of the budgets, not refined where the inner grid
  // serves the points; then the inner grid with what is left (built first, the inner grid
  // could leave the outer one nothing, and every ray's first steps the whole tape).
  if (outer) {
    has_outer_ = true;
    build_grid(b, outer_, *outer, options.top, options.outer_block, options, 0.25, &region);
  }
  build_grid(b, inner_, region, options.top, options.block, options, 1.0, nullptr);
  stats_.cells = b.cells;
  stats_.tapes = tapes_.size();
  stats_.full_size = full.code.size();
  stats_.mean_leaf_size = stats_.leaves ? static_cast<double>(b.leaf_total) / stats_.leaves : 0.0;
  stats_.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void SpatialField::build_grid(Builder& b, Grid& g, const Bounds& region, int top, int block,
                              const SpatialOptions& options, double share, const Bounds* served) {
  const int depth_max = top + block;
  g.fine_f = static_cast<float>(1u << depth_max);
  g.top_n = 1u << top;
  g.block = block;
  g.lo = region.lo;
  const vec3 size = region.hi - region.lo;
  const vec3 cell = size / g.fine_f;
  g.scale = vec3{g.fine_f / size.x, g.fine_f / size.y, dim_ == 3 ? g.fine_f / size.z : 0.f};
  if (dim_ == 2) g.lo.z = 0.f;

  auto intern = [&](const Tape& t) -> uint32_t {
    std::string k = key_of(t);
    auto it = b.index.find(k);
    if (it != b.index.end()) return it->second;
    b.stored += t.code.size();
    tapes_.push_back(t);
    uint32_t id = static_cast<uint32_t>(tapes_.size() - 1);
    b.index.emplace(std::move(k), id);
    return id;
  };

  // The octree, depth first, so that only the leaves' tapes are kept. A cell covers finest
  // cells [i, i + 2^(depth_max - depth)) per axis; its box for the interval is widened by a
  // little more than the rounding of the lookup (which maps a point to a cell in float
  // arithmetic), so a point always lies in the box of the cell it is looked up in.
  std::vector<Cell> cells(1);
  std::deque<Tape> scratch;  // per depth; a deque, so that growing it moves no tape in use
  const int fan = dim_ == 3 ? 8 : 4;
  // `parent_id`: the parent's tape id, interned on first need (UINT32_MAX until then).
  // `stale`: how many levels above this cell the tape last shrank.
  const size_t stored_left = options.max_instructions > b.stored ? options.max_instructions - b.stored : 0;
  const size_t stored_limit = b.stored + static_cast<size_t>(static_cast<double>(stored_left) * share);
  // `cell_limit`: this subtree's budget of cells, as a limit on cells.size(). A cell's
  // children share what is left of it in turn (each takes its fair part of the rest, and
  // what it does not use goes to its siblings), so that running out leaves the space refined
  // evenly rather than the first cells visited deeply. The budget of stored instructions is
  // the grid's, first come first served (a subtree's own share would not hold its tapes).
  auto build = [&](auto& self, uint32_t cell_index, const uint32_t* i, int depth, int stale, const Tape& parent,
                   uint32_t* parent_id, size_t cell_limit) -> void {
    const uint32_t span = 1u << (depth_max - depth);
    Interval box[3];
    for (int a = 0; a < 3; ++a) {
      if (a == 2 && dim_ == 2) {
        box[a] = {0.f, 0.f, false};
        continue;
      }
      const float lo = region.lo[a] + static_cast<float>(i[a]) * cell[a];
      const float hi = region.lo[a] + static_cast<float>(i[a] + span) * cell[a];
      const float pad = 1e-3f * cell[a] + 4e-6f * std::max(std::fabs(lo), std::fabs(hi));
      box[a] = {lo - pad, hi + pad, false};
    }
    // A cell wholly inside the region another grid serves is never looked up here.
    if (served && box[0].lo >= served->lo.x && box[0].hi <= served->hi.x && box[1].lo >= served->lo.y &&
        box[1].hi <= served->hi.y && (dim_ == 2 || (box[2].lo >= served->lo.z && box[2].hi <= served->hi.z))) {
      cells[cell_index].value = static_cast<uint32_t>(leaves_.size());
      leaves_.push_back(Leaf{});
      ++stats_.leaves;
      return;
    }
    IntervalEvaluator& iv = b.interval;
    iv.retarget(parent);
    const Interval r = iv.eval(box[0], box[1], box[2]);
    uint32_t sign = 0;
    if (!r.maybe_nan && r.hi < 0.f) sign = kNegative;
    if (!r.maybe_nan && r.lo > 0.f) sign = kPositive;
    // This level's scratch tape (its capacity reused from cell to cell; the children use the
    // next level's).
    if (scratch.size() <= static_cast<size_t>(depth)) scratch.resize(depth + 1);
    Tape& mine = scratch[depth];
    iv.specialise(&mine);  // the choices, the ceilings, and the simplified tape
    const bool shrank = mine.code.size() < parent.code.size();
    const Tape& t = shrank ? mine : parent;
    const size_t n = t.code.size();
    stats_.depth = std::max(stats_.depth, depth);
    // Split while it pays: the tape is still long and has choices left, and the cell may hold
    // the surface (its sign is undecided), or its tape got shorter here, or the cell is still
    // coarse. Cells whose sign is decided stop at once for 2D sign pictures.
    const bool empty = !r.maybe_nan && r.lo > options.skip_above;
    // In 3D a cell is split while its tape still shrinks (or did within `patience` levels
    // above): a cell on the surface whose tape stopped shrinking gains nothing from smaller
    // cells, and storing them all would spend the budgets long before the cells far from
    // the first ones are refined.
    // Shrinking enough to matter: by an eighth of the tape (3D; 2D splits on the sign).
    const bool shrank_much = mine.code.size() * 8 <= parent.code.size() * 7;
    const bool shrinking = shrank_much || stale < options.patience;
    // 3D cells wholly inside the solid: rays stop before they get there (they are only
    // evaluated after an overshoot), so they are not refined and keep a tape already stored.
    const bool inside = dim_ == 3 && sign == kNegative;
    const bool worth =
        !empty && !inside && (options.stop_at_sign ? sign == 0 : (shrinking || depth < options.min_depth));
    const bool split = worth && depth < depth_max && b.stored < stored_limit && n > options.leaf_size &&
                       has_choice(t) && cells.size() + fan <= cell_limit;
    if (!split) {
      uint32_t id;
      if (empty || inside) {
        // Crossed without evaluating (or hardly ever evaluated): any exact tape will do, and
        // storing this one would spend the budget where it buys nothing.
        id = *parent_id != UINT32_MAX ? *parent_id : 0u;
      } else if (shrank) {
        id = intern(mine);
      } else {
        if (*parent_id == UINT32_MAX) *parent_id = intern(parent);
        id = *parent_id;
      }
      Leaf leaf;
      leaf.tape = id;
      leaf.empty = empty;
      if (!r.maybe_nan) leaf.lower = r.lo;
      for (int a = 0; a < dim_; ++a) {
        leaf.lo[a] = region.lo[a] + static_cast<float>(i[a]) * cell[a];
        leaf.hi[a] = region.lo[a] + static_cast<float>(i[a] + span) * cell[a];
      }
      leaf.extent = std::min(leaf.hi.x - leaf.lo.x, leaf.hi.y - leaf.lo.y);
      if (dim_ == 3) leaf.extent = std::min(leaf.extent, leaf.hi.z - leaf.lo.z);
      stats_.empty += empty;
      cells[cell_index].value = static_cast<uint32_t>(leaves_.size()) | sign;
      leaves_.push_back(leaf);
      ++stats_.leaves;
      b.leaf_total += n;
      return;
    }
    const uint32_t first = static_cast<uint32_t>(cells.size());
    cells[cell_index].child = first;
    cells.resize(cells.size() + fan);
    // The children specialise this cell's tape (the parent's when it did not shrink).
    uint32_t unknown = UINT32_MAX;
    uint32_t* my_id = shrank ? &unknown : parent_id;
    const uint32_t half = span / 2;
    for (int c = 0; c < fan; ++c) {
      uint32_t ci[3];
      for (int a = 0; a < 3; ++a) ci[a] = i[a] + (a < dim_ ? ((static_cast<uint32_t>(c) >> a) & 1u) * half : 0u);
      const size_t left = static_cast<size_t>(fan - c);
      const size_t cells_left = cell_limit > cells.size() ? cell_limit - cells.size() : 0;
      self(self, first + static_cast<uint32_t>(c), ci, depth + 1,
           shrank_much || depth < options.min_depth ? 0 : stale + 1, t, my_id, cells.size() + cells_left / left);
    }
  };
  const uint32_t origin[3] = {0, 0, 0};
  uint32_t full_id = 0;
  const size_t cells_left = options.max_cells > b.cells ? options.max_cells - b.cells : 0;
  build(build, 0, origin, 0, 0, b.full, &full_id, static_cast<size_t>(static_cast<double>(cells_left) * share) + 1);

  // Flatten: the cell holding finest cell (ix, iy, iz), no deeper than `depth`, from `start`
  // (a cell at depth `from`).
  auto find = [&](uint32_t start, int from, uint32_t ix, uint32_t iy, uint32_t iz, int depth) {
    uint32_t c = start;
    for (int d = from; d < depth && cells[c].child != 0; ++d) {
      const int shift = depth_max - d - 1;
      uint32_t oct = ((ix >> shift) & 1u) | (((iy >> shift) & 1u) << 1);
      if (dim_ == 3) oct |= ((iz >> shift) & 1u) << 2;
      c = cells[c].child + oct;
    }
    return c;
  };
  const uint32_t tz_n = dim_ == 3 ? g.top_n : 1, bz_n = dim_ == 3 ? (1u << block) : 1;
  const uint32_t bn = 1u << block;
  g.block_cells = size_t(bn) * bn * bz_n;
  g.top.assign(size_t(g.top_n) * g.top_n * tz_n, 0);
  for (uint32_t tz = 0; tz < tz_n; ++tz)
    for (uint32_t ty = 0; ty < g.top_n; ++ty)
      for (uint32_t tx = 0; tx < g.top_n; ++tx) {
        const uint32_t c = find(0, 0, tx << block, ty << block, tz << block, top);
        uint32_t& e = g.top[(size_t(tz) * g.top_n + ty) * g.top_n + tx];
        if (cells[c].child == 0) {
          e = cells[c].value;
          continue;
        }
        const size_t bi = g.blocks.size() / g.block_cells;
        e = kBlockFlag | static_cast<uint32_t>(bi);
        g.blocks.resize(g.blocks.size() + g.block_cells);
        for (uint32_t bz = 0; bz < bz_n; ++bz)
          for (uint32_t by = 0; by < bn; ++by)
            for (uint32_t bx = 0; bx < bn; ++bx) {
              const uint32_t f = find(c, top, (tx << block) + bx, (ty << block) + by, (tz << block) + bz,
                                      depth_max);
              g.blocks[bi * g.block_cells + (size_t(bz) * bn + by) * bn + bx] = cells[f].value;
            }
      }
  b.cells += cells.size();
  stats_.blocks += g.blocks.size() / g.block_cells;
}

Bounds marching_region(const std::vector<vec3>& points) {
  Bounds b = Bounds::box(vec3(Bounds::kInf), vec3(-Bounds::kInf));
  for (vec3 p : points)
    if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) b = b.hull(Bounds::box(p, p));
  for (int a = 0; a < 3; ++a)
    if (!(b.lo[a] <= b.hi[a])) return b;
  const vec3 pad = (b.hi - b.lo) * 0.05f + vec3(1e-3f);
  return Bounds::box(b.lo - pad, b.hi + pad);
}

}  // namespace sdfray
