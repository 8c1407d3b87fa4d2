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
  uint32_t value = 0;  // tape id | sign bits
};

}  // namespace

SpatialField::SpatialField(const Tape& full, const Bounds& region, int dim, const SpatialOptions& options)
    : dim_(dim), block_(options.block), lo_(region.lo) {
  const auto t0 = std::chrono::steady_clock::now();
  const int depth_max = options.top + options.block;
  const uint32_t fine = 1u << depth_max;
  fine_f_ = static_cast<float>(fine);
  top_n_ = 1u << options.top;
  const vec3 size = region.hi - region.lo;
  const vec3 cell = size / fine_f_;
  scale_ = vec3{fine_f_ / size.x, fine_f_ / size.y, dim == 3 ? fine_f_ / size.z : 0.f};
  if (dim_ == 2) lo_.z = 0.f;

  std::unordered_map<std::string, uint32_t> index;
  size_t stored = 0;  // instructions in the interned tapes
  tapes_.push_back(full);
  index.emplace(key_of(full), 0u);
  auto intern = [&](Tape&& t) -> uint32_t {
    std::string k = key_of(t);
    auto it = index.find(k);
    if (it != index.end()) return it->second;
    stored += t.code.size();
    tapes_.push_back(std::move(t));
    uint32_t id = static_cast<uint32_t>(tapes_.size() - 1);
    index.emplace(std::move(k), id);
    return id;
  };

  // The octree, depth first, so that only the leaves' tapes are kept. A cell covers finest
  // cells [i, i + 2^(depth_max - depth)) per axis; its box for the interval is widened by a
  // little more than the rounding of the lookup (which maps a point to a cell in float
  // arithmetic), so a point always lies in the box of the cell it is looked up in.
  std::vector<Cell> cells(1);
  const int fan = dim_ == 3 ? 8 : 4;
  Simplifier simplifier;
  size_t leaf_total = 0;
  // `parent_id`: the parent's tape id, interned on first need (UINT32_MAX until then).
  auto build = [&](auto& self, uint32_t cell_index, const uint32_t* i, int depth, const Tape& parent,
                   uint32_t* parent_id) -> void {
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
    IntervalEvaluator iv(parent);
    const Interval r = iv.eval(box[0], box[1], box[2]);
    uint32_t sign = 0;
    if (!r.maybe_nan && r.hi < 0.f) sign = kNegative;
    if (!r.maybe_nan && r.lo > 0.f) sign = kPositive;
    Tape mine;
    simplifier.run(parent, iv.choices().data(), &mine);
    const bool shrank = mine.code.size() < parent.code.size();
    const Tape& t = shrank ? mine : parent;
    const size_t n = t.code.size();
    stats_.depth = std::max(stats_.depth, depth);
    // Split while it pays: the tape is still long and has choices left, and the cell may hold
    // the surface (its sign is undecided), or its tape got shorter here, or the cell is still
    // coarse. Cells whose sign is decided stop at once for 2D sign pictures.
    const bool worth = sign == 0 || (!options.stop_at_sign && (shrank || depth < options.min_depth));
    const bool split = worth && depth < depth_max && stored < options.max_instructions && n > options.leaf_size &&
                       has_choice(t) && cells.size() + fan <= options.max_cells;
    if (!split) {
      uint32_t id;
      if (shrank) {
        id = intern(std::move(mine));
      } else {
        if (*parent_id == UINT32_MAX) {
          Tape copy = parent;
          *parent_id = intern(std::move(copy));
        }
        id = *parent_id;
      }
      cells[cell_index].value = id | sign;
      ++stats_.leaves;
      leaf_total += n;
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
      uint32_t ci[3] = {i[0], i[1], i[2]};
      for (int a = 0; a < dim_; ++a)
        if (c & (1 << a)) ci[a] += half;
      self(self, first + static_cast<uint32_t>(c), ci, depth + 1, t, my_id);
    }
  };
  const uint32_t origin[3] = {0, 0, 0};
  uint32_t full_id = 0;
  build(build, 0, origin, 0, full, &full_id);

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
  const uint32_t tz_n = dim_ == 3 ? top_n_ : 1, bz_n = dim_ == 3 ? (1u << block_) : 1;
  const uint32_t bn = 1u << block_;
  block_cells_ = size_t(bn) * bn * bz_n;
  top_.assign(size_t(top_n_) * top_n_ * tz_n, 0);
  for (uint32_t tz = 0; tz < tz_n; ++tz)
    for (uint32_t ty = 0; ty < top_n_; ++ty)
      for (uint32_t tx = 0; tx < top_n_; ++tx) {
        const uint32_t c = find(0, 0, tx << block_, ty << block_, tz << block_, options.top);
        uint32_t& e = top_[(size_t(tz) * top_n_ + ty) * top_n_ + tx];
        if (cells[c].child == 0) {
          e = cells[c].value;
          continue;
        }
        const size_t b = blocks_.size() / block_cells_;
        e = kBlockFlag | static_cast<uint32_t>(b);
        blocks_.resize(blocks_.size() + block_cells_);
        for (uint32_t bz = 0; bz < bz_n; ++bz)
          for (uint32_t by = 0; by < bn; ++by)
            for (uint32_t bx = 0; bx < bn; ++bx) {
              const uint32_t f = find(c, options.top, (tx << block_) + bx, (ty << block_) + by, (tz << block_) + bz,
                                      depth_max);
              blocks_[b * block_cells_ + (size_t(bz) * bn + by) * bn + bx] = cells[f].value;
            }
      }
  stats_.cells = cells.size();
  stats_.blocks = blocks_.size() / block_cells_;
  stats_.tapes = tapes_.size();
  stats_.full_size = full.code.size();
  stats_.mean_leaf_size = stats_.leaves ? static_cast<double>(leaf_total) / stats_.leaves : 0.0;
  stats_.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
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
