#include "sdfray/eval/spatial.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <chrono>
#include <atomic>
#include <deque>
#include <memory>
#include <thread>

#if defined(__AVX512F__)
#include <immintrin.h>
#endif
#include <stdexcept>
#include <string>
#include <unordered_map>

#include "sdfray/eval/interval.hpp"
#include "sdfray/eval/trim.hpp"
#include "sdfray/ir/simplify.hpp"

namespace sdfray {

namespace {

bool has_choice(const Tape& t) {
  for (const Instr& in : t.code)
    if (in.op == Op::Min || in.op == Op::Max || in.op == Op::SmoothMin || in.op == Op::Select) return true;
  return false;
}

// Equal tapes are stored once: a hash of the instructions finds the candidates, which are
// then compared (Tape::same_as). Four instructions at a time, each into a running value of
// its own (one running value stood on a chain of multiplies, three per instruction: 7 % of
// molecule.json's index).
uint64_t hash_of(const Tape& t) {
  constexpr uint64_t kOdd = 0x9e3779b97f4a7c15ull, kMul = 0xff51afd7ed558ccdull;
  auto word = [](const Instr& in) {
    const uint64_t w0 = static_cast<uint64_t>(static_cast<uint8_t>(in.op)) | (static_cast<uint64_t>(in.a) << 8);
    const uint64_t w1 = static_cast<uint64_t>(in.b) | (static_cast<uint64_t>(in.c) << 32);  // (all 32 bits: dist3's offsets)
    const uint64_t w2 = static_cast<uint64_t>(std::bit_cast<uint32_t>(in.imm));
    return (w0 * kMul) ^ (w1 * kOdd) ^ (w2 << 17 | w2 >> 47) ^ w2;
  };
  auto mix = [](uint64_t h, uint64_t v) { return (h ^ v ^ (h >> 31)) * kMul; };
  uint64_t h[4] = {kOdd ^ t.code.size(), kMul, kOdd * 3, kMul * 5};
  const size_t n = t.code.size();
  size_t i = 0;
  for (; i + 4 <= n; i += 4)
    for (int j = 0; j < 4; ++j) h[j] = mix(h[j], word(t.code[i + j]));
  for (; i < n; ++i) h[0] = mix(h[0], word(t.code[i]));
  const uint64_t r = mix(mix(mix(h[0], h[1]), h[2]), h[3]);
  return r ^ (r >> 29);
}
using TapeIndex = std::unordered_multimap<uint64_t, uint32_t>;

// Subtrees from this depth are built on the threads (8 in 3D, 4 in 2D). From depth 2 (64
// subtrees) the top cell's eight children were run on intervals first, alone, over the whole
// tape: on 10,000 random spheres 28 ms of a 90 ms build on 2 threads, for children whose tapes
// kept most of it (the index built in 71 ms from depth 1). More than eight threads would wait.
constexpr int kTaskDepth = 1;
// In a subtree's leaves: a tape id of the field's own tapes (not the subtree's).
constexpr uint32_t kGlobalId = 1u << 31;
// A subtree's first part of the stored instructions left: this many equal shares (most
// subtrees need far less than theirs, the ones at the surface more). Then one more round for
// the subtrees that ran out, with what the others left. On 10,000 random spheres one round
// gave 521 instructions per evaluation (3.5 s), two 78 (3.5 s), three 76 (4.6 s).
constexpr size_t kOvercommit = 4;
constexpr int kRounds = 2;

struct Cell {
  uint32_t child = 0;  // first of the 4 or 8 children; 0: a leaf
  uint32_t value = 0;  // leaf index | sign bits
};

}  // namespace

struct SpatialField::Builder {
  const Tape& full;
  TapeIndex index;
  size_t stored = 0;  // instructions in the interned tapes
  size_t leaf_total = 0, tape_leaves = 0;
  size_t cells = 0;
  Simplifier simplifier;
  IntervalEvaluator interval{full};  // one workspace: a cell's evaluation is done before its children's
};

SpatialField::SpatialField(const Tape& full, const Bounds& region, int dim, const SpatialOptions& options,
                           const Bounds* outer)
    : dim_(dim), skip_nudge_(options.skip_nudge) {
  const auto t0 = std::chrono::steady_clock::now();
  // The grid entries hold a leaf's index in 24 bits and an empty cell's depth in 4.
  if (options.top + std::max(options.block, options.outer_block) > static_cast<int>(kDepthBits) ||
      std::max(options.block, options.outer_block) > 7 || options.top < 0 || options.block < 0 || options.outer_block < 0)
    throw std::invalid_argument("SpatialField: top + block must be at most 15 levels, blocks at most 7");
  SpatialOptions bounded = options;
  bounded.max_cells = std::min<size_t>(options.max_cells, kLeafMask - 1);
  Builder b{full, {}, 0, 0, 0, 0, {}, IntervalEvaluator(full)};
  tapes_.push_back(full);
  b.index.emplace(hash_of(full), 0u);
  leaves_.assign(1, Leaf{});  // index 0: outside the region, the whole tape
  // The outer grid first, with a quarter of the budgets, not refined where the inner grid
  // serves the points; then the inner grid with what is left (built first, the inner grid
  // could leave the outer one nothing, and every ray's first steps the whole tape).
  if (outer) {
    has_outer_ = true;
    build_grid(b, outer_, *outer, options.top, options.outer_block, bounded, 0.25, &region);
  }
  build_grid(b, inner_, region, options.top, options.block, bounded, 1.0, nullptr);
  inner_box_ = region;
  if (dim_ == 3 && stats_.empty > 0) build_free_map(options.outside_free);
  stats_.cells = b.cells;
  stats_.tapes = tapes_.size();
  stats_.full_size = full.code.size();
  stats_.mean_leaf_size = b.tape_leaves ? static_cast<double>(b.leaf_total) / static_cast<double>(b.tape_leaves) : 0.0;
  stats_.cap_per_side = options.cap_per_side > 0.f ? options.cap_per_side : 0.f;
  // Each tape's cap: the constant of the min(..., cap) a capped tape ends in.
  caps_.assign(tapes_.size(), std::numeric_limits<float>::infinity());
  if (stats_.cap_per_side > 0.f)
    for (size_t t = 1; t < tapes_.size(); ++t) {
      const auto& code = tapes_[t].code;
      if (code.size() < 2) continue;
      const Instr& last = code.back();
      if (last.op == Op::Min && code[last.b].op == Op::Const) caps_[t] = code[last.b].imm;
    }
  // Marching reads values alone: the tapes without their material tags, when they have any
  // (on the threads: one after the other, molecule.json's 16,222 took 11 ms).
  if (full.count(Op::Material) > 0) {
    value_tapes_.resize(tapes_.size());
    const size_t count = tapes_.size();
    const int nthreads = std::max(1, std::min<int>(options.threads, static_cast<int>(count / 256) + 1));
    auto strip = [&](int part) {
      for (size_t t = count * part / nthreads; t < count * (part + 1) / nthreads; ++t)
        value_tapes_[t] = values_only(tapes_[t]);
    };
    std::vector<std::thread> pool;
    for (int k = 1; k < nthreads; ++k) pool.emplace_back(strip, k);
    strip(0);
    for (std::thread& th : pool) th.join();
  }
  // The cells' tapes that are chains of unions of spheres (eval/batch.hpp; the whole tape,
  // id 0, has an evaluator of its own), on the threads, each its part of the tapes into a
  // list of dist3s of its own, joined after (molecule.json's 11,932 tapes took 2.7 ms on one).
  {
    const size_t count = tapes_.size();
    chains_.assign(count, SphereChain{});
    const int parts = std::max(1, std::min<int>(options.threads, static_cast<int>(count / 1024) + 1));
    std::vector<std::vector<uint32_t>> lists(static_cast<size_t>(parts));
    auto find = [&](int part) {
      for (size_t t = std::max<size_t>(1, count * part / parts); t < count * (part + 1) / parts; ++t)
        chains_[t] = sphere_chain(value_tape(static_cast<uint32_t>(t)), &lists[part]);
    };
    std::vector<std::thread> pool;
    for (int k = 1; k < parts; ++k) pool.emplace_back(find, k);
    find(0);
    for (std::thread& th : pool) th.join();
    chain_dist3_ = std::move(lists[0]);
    for (int part = 1; part < parts; ++part) {
      const uint32_t base = static_cast<uint32_t>(chain_dist3_.size());
      for (size_t t = count * part / parts; t < count * (part + 1) / parts; ++t)
        if (chains_[t].join != SphereChain::kNone) chains_[t].first += base;
      chain_dist3_.insert(chain_dist3_.end(), lists[part].begin(), lists[part].end());
    }
    for (const SphereChain& c : chains_) stats_.chains += c.join != SphereChain::kNone;
  }
  stats_.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void SpatialField::build_grid(Builder& b, Grid& g, const Bounds& region, int top, int block,
                              const SpatialOptions& options, double share, const Bounds* served) {
  const int depth_max = top + block;
  g.depth_max = depth_max;
  g.fine_f = static_cast<float>(1u << depth_max);
  g.top_n = 1u << top;
  g.block = block;
  g.lo = region.lo;
  const vec3 size = region.hi - region.lo;
  const vec3 cell = size / g.fine_f;
  g.scale = vec3{g.fine_f / size.x, g.fine_f / size.y, dim_ == 3 ? g.fine_f / size.z : 0.f};
  if (dim_ == 2) g.lo.z = 0.f;
  g.cell_min = cell.x;
  for (int a = 1; a < dim_; ++a) g.cell_min = std::min(g.cell_min, cell[a]);

  // The octree, depth first, so that only the leaves' tapes are kept. A cell covers finest
  // cells [i, i + 2^(depth_max - depth)) per axis; its box for the interval is widened by a
  // little more than the rounding of the lookup (which maps a point to a cell in float
  // arithmetic), so a point always lies in the box of the cell it is looked up in.
  //
  // The top levels are built here, down to depth kTaskDepth; the subtrees below are built on
  // the threads, each into cells, leaves and tapes of its own, and merged in order. What a
  // subtree builds depends on its budgets alone, which are fixed before any runs, so the
  // index is the same for any number of threads.
  const int fan = dim_ == 3 ? 8 : 4;
  const int task_depth = std::min(kTaskDepth, depth_max);
  // One builder: the top of the tree (writing the grid's cells, the field's leaves and tapes)
  // or a subtree (its own; tape ids are local, 0 still the whole tape).
  struct Ctx {
    explicit Ctx(const Tape& full) : iv(full) {}
    IntervalEvaluator iv;
    // Per depth, the tapes of a cell's children (the first also a cell's own, evaluated on
    // its own); a deque, so that growing it moves no tape in use.
    std::deque<std::array<Tape, 8>> scratch;
    std::deque<IntervalBatch> batches;  // per depth: the children of the cell being split
    std::deque<Tape> trimmed;            // per depth: a cell's trimmed chain (trim_chain)
    TrimWork trim;
    std::vector<Cell>* cells = nullptr;
    std::vector<Leaf>* leaves = nullptr;
    std::vector<Tape>* tapes = nullptr;
    TapeIndex* index = nullptr;
    std::vector<Cell> own_cells;
    std::vector<Leaf> own_leaves;
    std::vector<Tape> own_tapes;
    TapeIndex own_index;
    size_t stored = 0, stored_limit = 0, leaf_total = 0, tape_leaves = 0, empty = 0;
    bool starved = false;  // a split was refused for the budget of stored instructions
    int depth = 0;
    std::vector<uint64_t> own_hashes;  // a subtree's: own_tapes[i]'s hash (for the merge)
    uint32_t intern(const Tape& t) {
      const uint64_t k = hash_of(t);
      const uint32_t found = equal_to(t, k);
      if (found != UINT32_MAX) return found;
      tapes->push_back(t);
      return added(k);
    }
    // t, whose hash is k: the id of an equal stored tape, or t moved in under a new id.
    uint32_t adopt(Tape&& t, uint64_t k) {
      const uint32_t found = equal_to(t, k);
      if (found != UINT32_MAX) return found;
      tapes->push_back(std::move(t));
      return added(k);
    }
    uint32_t equal_to(const Tape& t, uint64_t k) const {
      for (auto [it, end] = index->equal_range(k); it != end; ++it)
        if ((*tapes)[it->second].same_as(t)) return it->second;
      return UINT32_MAX;
    }
    // The last stored tape, whose hash is k, indexed.
    uint32_t added(uint64_t k) {
      stored += tapes->back().code.size();
      if (tapes == &own_tapes) own_hashes.resize(own_tapes.size(), 0), own_hashes.back() = k;
      const uint32_t id = static_cast<uint32_t>(tapes->size() - 1);
      index->emplace(k, id);
      return id;
    }
  };
  // A subtree left for the threads: its root cell (in the head's cells: the head is the top
  // of the tree, built here) and what its build starts from.
  struct Task {
    uint32_t cell_index;
    uint32_t i[3];
    int depth, stale;
    const Tape* parent;  // in task_parents (kept until the tasks are done)
    uint32_t parent_id;  // the parent's id in the field's tapes, or UINT32_MAX
    size_t cells;        // budget of cells
  };
  std::vector<Cell> cells(1);
  std::vector<Task> tasks;
  std::deque<Tape> task_parents;  // the tapes the tasks start from
  Ctx head(b.full);
  head.cells = &cells;
  head.leaves = &leaves_;
  head.tapes = &tapes_;
  head.index = &b.index;
  // `parent_id`: the parent's tape id, interned on first need (UINT32_MAX until then).
  // `stale`: how many levels above this cell the tape last shrank.
  const size_t stored_left = options.max_instructions > b.stored ? options.max_instructions - b.stored : 0;
  head.stored = b.stored;
  head.stored_limit = b.stored + static_cast<size_t>(static_cast<double>(stored_left) * share);
  // `cell_limit`: this subtree's budget of cells, as a limit on its cells' count. A cell's
  // children share what is left of it in turn (each takes its fair part of the rest, and
  // what it does not use goes to its siblings), so that running out leaves the space refined
  // evenly rather than the first cells visited deeply; the subtrees left for the threads get
  // equal parts. The budget of stored instructions is first come first served within the
  // head and within each subtree (see below for the subtrees' parts).
  // The box of the cell at finest cells i of this depth (padded, see above).
  auto cell_box = [&](const uint32_t* i, int depth, Interval* box) {
    const uint32_t span = 1u << (depth_max - depth);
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
  };
  // Cells empty or wholly inside (3D) by their interval become leaves that keep a tape
  // already stored: their own tape is never needed.
  auto needs_no_tape = [&](const Interval& r) {
    return !r.maybe_nan && (r.lo > options.skip_above || (dim_ == 3 && r.hi < 0.f));
  };
  // The cap of a cell's tape at this depth (SpatialOptions::cap_per_side): infinite without.
  auto cap_at = [&](int depth) {
    if (!(options.cap_per_side > 0.f)) return IntervalEvaluator::kNoCap;
    float side = cell[0];
    for (int a = 1; a < dim_; ++a) side = std::min(side, cell[a]);
    side *= static_cast<float>(1u << (depth_max - depth));
    return std::max(options.cap_per_side * side, options.cap_floor);
  };
  // `given_r`: the cell's interval, evaluated with its siblings' from their parent's tape (a
  // cell's children are evaluated together), and `given` its tape, specialised with theirs
  // (null where needs_no_tape); or null: the cell is evaluated here on its own.
  auto build = [&](auto& self, Ctx& c, uint32_t cell_index, const uint32_t* i, int depth, int stale,
                   const Tape& parent, uint32_t* parent_id, size_t cell_limit, Tape* given,
                   const Interval* given_r) -> void {
    std::vector<Cell>& cs = *c.cells;
    const uint32_t span = 1u << (depth_max - depth);
    Interval box[3];
    cell_box(i, depth, box);
    // A cell wholly inside the region another grid serves is never looked up here.
    if (served && box[0].lo >= served->lo.x && box[0].hi <= served->hi.x && box[1].lo >= served->lo.y &&
        box[1].hi <= served->hi.y && (dim_ == 2 || (box[2].lo >= served->lo.z && box[2].hi <= served->hi.z))) {
      cs[cell_index].value = static_cast<uint32_t>(c.leaves->size());
      c.leaves->push_back(Leaf{});
      return;
    }
    IntervalEvaluator& iv = c.iv;
    Interval r;
    if (given_r) {
      r = *given_r;
    } else {
      iv.retarget(parent);
      r = iv.eval(box[0], box[1], box[2]);
    }
    uint32_t sign = 0;
    if (!r.maybe_nan && r.hi < 0.f) sign = kNegative;
    if (!r.maybe_nan && r.lo > 0.f) sign = kPositive;
    // The cell's tape: specialised with its siblings', or here into this level's first
    // scratch tape (capacities are reused from cell to cell; the children use the next level's).
    if (c.scratch.size() <= static_cast<size_t>(depth)) c.scratch.resize(depth + 1);
    Tape* own = given ? given : &c.scratch[depth][0];
    if (!given_r) iv.specialise(own, cap_at(depth));  // the choices, the ceilings, the simplified tape
    // A cell evaluated with its siblings but given no tape (needs_no_tape) becomes a leaf
    // with a tape already stored; it stands for its parent's here.
    const Tape* chosen = given_r && !given ? &parent : own;
    if (options.trim && chosen == own) {
      // (A chain of smooth unions: its spheres that cannot matter here, by affine bounds.)
      if (c.trimmed.size() <= static_cast<size_t>(depth)) c.trimmed.resize(depth + 1);
      if (trim_chain(*own, box, c.trim, &c.trimmed[depth])) chosen = &c.trimmed[depth];
    }
    const Tape& mine = *chosen;
    const bool shrank = mine.code.size() < parent.code.size();
    const Tape& t = shrank ? mine : parent;
    const size_t n = t.code.size();
    c.depth = std::max(c.depth, depth);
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
    const bool wanted = worth && depth < depth_max && n > options.leaf_size && has_choice(t) &&
                        cs.size() + fan <= cell_limit;
    const bool split = wanted && c.stored < c.stored_limit;
    c.starved = c.starved || (wanted && !split);
    if (!split) {
      uint32_t id;
      if (empty || inside) {
        // Crossed without evaluating (or hardly ever evaluated): any exact tape will do, and
        // storing this one would spend the budget where it buys nothing.
        id = *parent_id != UINT32_MAX ? *parent_id : 0u;
      } else if (shrank) {
        id = c.intern(mine);
      } else {
        if (*parent_id == UINT32_MAX) *parent_id = c.intern(parent);
        id = *parent_id;
      }
      Leaf leaf;
      leaf.tape = id;
      if (!r.maybe_nan) leaf.lower = r.lo;
      c.empty += empty;
      // An empty cell's entry also holds its depth: crossing it needs its box, not its leaf.
      const uint32_t crossed = empty ? kEmpty | (static_cast<uint32_t>(depth) << kDepthShift) : 0u;
      cs[cell_index].value = static_cast<uint32_t>(c.leaves->size()) | sign | crossed;
      c.leaves->push_back(leaf);
      if (!(empty || inside)) c.leaf_total += n, ++c.tape_leaves;
      return;
    }
    const uint32_t first = static_cast<uint32_t>(cs.size());
    cs[cell_index].child = first;
    cs.resize(cs.size() + fan);
    // The children specialise this cell's tape (the parent's when it did not shrink).
    uint32_t unknown = UINT32_MAX;
    uint32_t* my_id = shrank ? &unknown : parent_id;
    const uint32_t half = span / 2;
    const Tape* child_parent = &t;
    if (&c == &head && depth + 1 == task_depth) {
      // The children are subtrees for the threads: they start from a copy of this tape.
      task_parents.push_back(t);
      child_parent = &task_parents.back();
    }
    const bool to_tasks = &c == &head && depth + 1 == task_depth;
    uint32_t ci[8][3];
    for (int k = 0; k < fan; ++k)
      for (int a = 0; a < 3; ++a)
        ci[k][a] = i[a] + (a < dim_ ? ((static_cast<uint32_t>(k) >> a) & 1u) * half : 0u);
    // The children on intervals together, in one pass over this cell's tape, and specialised
    // together (into the next depth's scratch tapes).
    Interval rs[8];
    Tape* kids[8] = {};
    if (!to_tasks) {
      while (c.batches.size() <= static_cast<size_t>(depth + 1)) c.batches.emplace_back(*child_parent);
      if (c.scratch.size() <= static_cast<size_t>(depth + 1)) c.scratch.resize(depth + 2);
      IntervalBatch* batch = &c.batches[depth + 1];
      batch->retarget(*child_parent);
      Interval bx[8], by[8], bz[8];
      for (int k = 0; k < fan; ++k) {
        Interval b3[3];
        cell_box(ci[k], depth + 1, b3);
        bx[k] = b3[0], by[k] = b3[1], bz[k] = b3[2];
      }
      batch->eval(bx, by, bz, fan, rs);
      for (int k = 0; k < fan; ++k) kids[k] = needs_no_tape(rs[k]) ? nullptr : &c.scratch[depth + 1][k];
      float caps[8];
      std::fill(caps, caps + 8, cap_at(depth + 1));
      batch->specialise_all(kids, caps);
    }
    for (int k = 0; k < fan; ++k) {
      const int child_stale = shrank_much || depth < options.min_depth ? 0 : stale + 1;
      if (to_tasks) {
        const size_t cells_left = cell_limit > cs.size() ? cell_limit - cs.size() : 0;
        tasks.push_back(Task{first + static_cast<uint32_t>(k), {ci[k][0], ci[k][1], ci[k][2]}, depth + 1, child_stale,
                             child_parent, *my_id, cells_left / static_cast<size_t>(fan) + 1});
        continue;
      }
      const size_t left = static_cast<size_t>(fan - k);
      const size_t cells_left = cell_limit > cs.size() ? cell_limit - cs.size() : 0;
      self(self, c, first + static_cast<uint32_t>(k), ci[k], depth + 1, child_stale, *child_parent, my_id,
           cs.size() + cells_left / left, kids[k], to_tasks ? nullptr : &rs[k]);
    }
  };
  const uint32_t origin[3] = {0, 0, 0};
  uint32_t full_id = 0;
  const size_t cells_left = options.max_cells > b.cells ? options.max_cells - b.cells : 0;
  build(build, head, 0, origin, 0, 0, b.full, &full_id,
        static_cast<size_t>(static_cast<double>(cells_left) * share) + 1, nullptr, nullptr);

  // The subtrees, on the threads. Each first gets kOvercommit equal parts of the stored
  // instructions the head left; then what the subtrees that did not run out left is shared
  // among those that did, and these are built again (kRounds rounds in all): a fixed rule,
  // so the same index for any number of threads.
  std::vector<std::unique_ptr<Ctx>> done(tasks.size());
  const size_t remaining = head.stored_limit > head.stored ? head.stored_limit - head.stored : 0;
  std::vector<size_t> budget(tasks.size(), tasks.empty() ? 0 : std::min(remaining, kOvercommit * remaining / tasks.size()));
  std::vector<size_t> todo(tasks.size());
  for (size_t k = 0; k < tasks.size(); ++k) todo[k] = k;
  const int nthreads = std::max(1, std::min<int>(options.threads, static_cast<int>(tasks.size())));
  for (int round = 0; round < kRounds && !todo.empty(); ++round) {
    std::atomic<size_t> next{0};
    auto run = [&] {
      // This thread's workspaces, lent to each of its subtrees in turn: sized for the longest
      // tape once, instead of allocated (and faulted in page by page) for every subtree.
      Ctx work(b.full);
      auto lend = [&](Ctx& c) {
        std::swap(c.iv, work.iv);
        std::swap(c.scratch, work.scratch);
        std::swap(c.batches, work.batches);
        std::swap(c.trimmed, work.trimmed);
        std::swap(c.trim, work.trim);
      };
      for (size_t q; (q = next.fetch_add(1)) < todo.size();) {
        const size_t k = todo[q];
        const Task& tk = tasks[k];
        auto c = std::make_unique<Ctx>(b.full);
        c->cells = &c->own_cells;
        c->leaves = &c->own_leaves;
        c->tapes = &c->own_tapes;
        c->index = &c->own_index;
        c->own_tapes.emplace_back();  // local id 0: the whole tape
        c->stored_limit = budget[k];
        c->own_cells.resize(1);
        // A parent tape the head already stored keeps its id, marked as the field's.
        uint32_t pid = tk.parent_id == UINT32_MAX ? UINT32_MAX : tk.parent_id | kGlobalId;
        lend(*c);
        build(build, *c, 0, tk.i, tk.depth, tk.stale, *tk.parent, &pid, tk.cells, nullptr, nullptr);
        lend(*c);  // back: only the cells, leaves and tapes are merged
        done[k] = std::move(c);
      }
    };
    std::vector<std::thread> pool;
    for (int k = 1; k < std::min<int>(nthreads, static_cast<int>(todo.size())); ++k) pool.emplace_back(run);
    run();
    for (std::thread& th : pool) th.join();
    size_t used = 0;
    std::vector<size_t> starved;
    for (size_t k = 0; k < tasks.size(); ++k) {
      if (done[k]->starved) starved.push_back(k);
      else used += done[k]->stored;
    }
    const size_t spare = remaining > used ? remaining - used : 0;
    todo.clear();
    for (size_t k : starved) {
      const size_t more = spare / starved.size();
      if (more <= budget[k]) continue;  // no more to give than it had
      budget[k] = more;
      todo.push_back(k);
    }
  }
  // Merged in order: local tapes interned again (equal ones across subtrees stored once),
  // local leaves and cells renumbered.
  stats_.depth = std::max(stats_.depth, head.depth);
  stats_.empty += head.empty;
  b.leaf_total += head.leaf_total;
  b.tape_leaves += head.tape_leaves;
  b.stored = head.stored;
  for (size_t k = 0; k < tasks.size(); ++k) {
    Ctx& c = *done[k];
    std::vector<uint32_t> tape_id(c.own_tapes.size(), 0u);
    // (the hashes the subtree computed, on its thread; the tapes moved, not copied)
    for (size_t t = 1; t < c.own_tapes.size(); ++t)
      tape_id[t] = head.adopt(std::move(c.own_tapes[t]), c.own_hashes[t]);
    const uint32_t leaf_base = static_cast<uint32_t>(leaves_.size());
    for (Leaf l : c.own_leaves) {
      l.tape = (l.tape & kGlobalId) ? l.tape & ~kGlobalId : tape_id[l.tape];
      leaves_.push_back(l);
    }
    // Local cell 0 is the task's root, cells[tasks[k].cell_index]; local j >= 1 goes to base + j.
    const uint32_t base = static_cast<uint32_t>(cells.size()) - 1;
    auto renumber = [&](Cell cl) {
      if (cl.child != 0) cl.child += base;
      else cl.value = ((cl.value & kLeafMask) + leaf_base) | (cl.value & ~kLeafMask);
      return cl;
    };
    cells[tasks[k].cell_index] = renumber(c.own_cells[0]);
    for (size_t j = 1; j < c.own_cells.size(); ++j) cells.push_back(renumber(c.own_cells[j]));
    stats_.depth = std::max(stats_.depth, c.depth);
    stats_.empty += c.empty;
    b.leaf_total += c.leaf_total;
    b.tape_leaves += c.tape_leaves;
  }
  b.stored = head.stored;
  stats_.leaves = leaves_.size() - 1;
  // (The cell budget keeps them far below; a grid entry has 24 bits for a leaf.)
  if (leaves_.size() > kLeafMask) throw std::length_error("SpatialField: more leaves than a grid entry can name");

  // Flatten into the two grids.
  const uint32_t tz_n = dim_ == 3 ? g.top_n : 1;
  // The levels below depth d that cell c's subtree reaches (0 for a leaf).
  auto levels_below = [&](auto& self, uint32_t c, int d) -> int {
    if (cells[c].child == 0 || d == depth_max) return 0;
    int most = 0;
    for (int k = 0; k < fan; ++k) most = std::max(most, self(self, cells[c].child + static_cast<uint32_t>(k), d + 1));
    return most + 1;
  };
  // A refined top cell's block of 2^levels entries per axis: each cell below it, from depth
  // `d`, writes its leaf's value over the block's entries it covers (from x, y, z), once
  // (finding every entry from the top cell down had cost molecule.json's index 19 ms).
  auto fill = [&](auto& self, uint32_t c, int d, int levels, uint32_t x, uint32_t y, uint32_t z,
                  uint32_t* out) -> void {
    const uint32_t span = 1u << (top + levels - d), bn = 1u << levels;
    if (cells[c].child == 0 || d == top + levels) {
      const uint32_t v = cells[c].value, zs = dim_ == 3 ? span : 1;
      for (uint32_t k = z; k < z + zs; ++k)
        for (uint32_t j = y; j < y + span; ++j) std::fill_n(out + (size_t(k) * bn + j) * bn + x, span, v);
      return;
    }
    const uint32_t half = span / 2;
    for (int k = 0; k < fan; ++k)
      self(self, cells[c].child + static_cast<uint32_t>(k), d + 1, levels, x + (k & 1) * half,
           y + ((k >> 1) & 1) * half, z + (dim_ == 3 ? ((k >> 2) & 1) * half : 0u), out);
  };
  g.top.assign(size_t(g.top_n) * g.top_n * tz_n, 0);
  // The top grid the same way: a leaf above the top level writes its value over the top
  // cells it covers, a refined cell at the top level gets a block (in the order of a depth
  // first walk). The blocks are sized here and filled after, on the threads.
  struct Refined {
    uint32_t cell;
    int levels;
    size_t at;
  };
  std::vector<Refined> refined;
  size_t block_entries = 0;
  auto fill_top = [&](auto& self, uint32_t c, int d, uint32_t x, uint32_t y, uint32_t z) -> void {
    const uint32_t span = 1u << (top - d);
    if (cells[c].child == 0) {
      const uint32_t v = cells[c].value, zs = dim_ == 3 ? span : 1;
      for (uint32_t k = z; k < z + zs; ++k)
        for (uint32_t j = y; j < y + span; ++j)
          std::fill_n(g.top.data() + (size_t(k) * g.top_n + j) * g.top_n + x, span, v);
      return;
    }
    if (d == top) {
      const int levels = levels_below(levels_below, c, d);
      const size_t at = block_entries;
      const size_t n = size_t(1) << (levels * (dim_ == 3 ? 3 : 2));
      if (at + n > kBlockOffset) throw std::length_error("SpatialField: the index's blocks outgrew their entries");
      g.top[(size_t(z) * g.top_n + y) * g.top_n + x] =
          kBlockFlag | (static_cast<uint32_t>(levels) << kBlockLevelShift) | static_cast<uint32_t>(at);
      refined.push_back(Refined{c, levels, at});
      block_entries += n;
      ++stats_.blocks;
      return;
    }
    const uint32_t half = span / 2;
    for (int k = 0; k < fan; ++k)
      self(self, cells[c].child + static_cast<uint32_t>(k), d + 1, x + (k & 1) * half, y + ((k >> 1) & 1) * half,
           z + (dim_ == 3 ? ((k >> 2) & 1) * half : 0u));
  };
  fill_top(fill_top, 0, 0, 0, 0, 0);
  g.blocks.resize(block_entries);
  {
    // (Every entry of every block is written: each block's cells cover it.)
    const int parts = std::max(1, std::min<int>(options.threads, static_cast<int>(refined.size() / 64) + 1));
    auto fill_part = [&](int part) {
      for (size_t r = refined.size() * part / parts; r < refined.size() * (part + 1) / parts; ++r)
        fill(fill, refined[r].cell, top, refined[r].levels, 0, 0, 0, g.blocks.data() + refined[r].at);
    };
    std::vector<std::thread> pool;
    for (int k = 1; k < parts; ++k) pool.emplace_back(fill_part, k);
    fill_part(0);
    for (std::thread& th : pool) th.join();
  }
  b.cells += cells.size();
}

void SpatialField::probe_inner_many(int n, const float* x, const float* y, const float* z, const float* ix,
                                    const float* iy, const float* iz, float* exit, uint32_t* cell) const {
  if (dim_ != 3) {
    for (int k = 0; k < n; ++k) {
      float f[3];
      cell[k] = lookup(inner_, x[k], y[k], z[k], f);
      uint32_t tape;
      exit[k] = cell[k] == kOutside ? kNotServed : at_entry(inner_, cell[k], f, vec3{ix[k], iy[k], iz[k]}, &tape);
    }
    return;
  }
  const Grid& g = inner_;
  const float lox = g.lo.x, loy = g.lo.y, loz = g.lo.z, sx = g.scale.x, sy = g.scale.y, sz = g.scale.z;
  const float fine = g.fine_f, nudge = skip_nudge_, cell_side = g.cell_min;
  const int32_t top_n = static_cast<int32_t>(g.top_n), block = g.block, depth_max = g.depth_max;
  const uint32_t* top = g.top.data();
  const uint32_t* blocks = g.blocks.data();
  constexpr int C = 64;
  alignas(64) float fx[C], fy[C], fz[C];
  alignas(64) int32_t at[C];
  for (int k0 = 0; k0 < n; k0 += C) {
    const int m = std::min(C, n - k0);
    // p in the finest cells, and its top cell (-1 outside the grid): lookup()'s arithmetic.
    for (int k = 0; k < m; ++k) {
      const float ax = (x[k0 + k] - lox) * sx, ay = (y[k0 + k] - loy) * sy, az = (z[k0 + k] - loz) * sz;
      const bool in = (ax >= 0.f) & (ay >= 0.f) & (az >= 0.f) & (ax < fine) & (ay < fine) & (az < fine);
      const float cx = in ? ax : 0.f, cy = in ? ay : 0.f, cz = in ? az : 0.f;
      fx[k] = cx, fy[k] = cy, fz[k] = cz;
      const int32_t tx = static_cast<int32_t>(cx) >> block, ty = static_cast<int32_t>(cy) >> block,
                    tz = static_cast<int32_t>(cz) >> block;
      at[k] = in ? (tz * top_n + ty) * top_n + tx : -1;
    }
    // The entries: one load, two for a refined top cell.
    uint32_t* ent = cell + k0;
#if defined(__AVX512F__)
    // (Sixteen lanes at a time by gathers: the same loads. The shifts in their maskz forms
    // with every lane: GCC 12 warns of the plain ones' undefined pass-through operand.)
    const __m512i one = _mm512_set1_epi32(1);
    constexpr __mmask16 kAll = 0xffff;
    for (int k = 0; k < m; k += 16) {
      const __mmask16 lanes = m - k >= 16 ? static_cast<__mmask16>(0xffff) : static_cast<__mmask16>((1u << (m - k)) - 1u);
      const __m512i a = _mm512_maskz_loadu_epi32(lanes, at + k);
      const __mmask16 in = _mm512_mask_cmpge_epi32_mask(lanes, a, _mm512_setzero_si512());
      __m512i e = _mm512_mask_i32gather_epi32(_mm512_set1_epi32(static_cast<int>(kOutside)), in, a, top, 4);
      const __mmask16 refined = _mm512_mask_test_epi32_mask(in, e, _mm512_set1_epi32(static_cast<int>(kBlockFlag)));
      if (refined) {
        const __m512i levels = _mm512_and_si512(_mm512_maskz_srli_epi32(kAll, e, kBlockLevelShift), _mm512_set1_epi32(7));
        const __m512i drop = _mm512_sub_epi32(_mm512_set1_epi32(block), levels);
        const __m512i mask = _mm512_sub_epi32(_mm512_maskz_sllv_epi32(kAll, one, levels), one);
        auto part = [&](const float* f) {
          return _mm512_and_si512(_mm512_maskz_srlv_epi32(kAll, _mm512_maskz_cvttps_epi32(kAll, _mm512_load_ps(f + k)), drop), mask);
        };
        const __m512i bx = part(fx), by = part(fy), bz = part(fz);
        const __m512i inner =
            _mm512_add_epi32(_mm512_maskz_sllv_epi32(kAll, _mm512_add_epi32(_mm512_maskz_sllv_epi32(kAll, bz, levels), by), levels), bx);
        const __m512i at_block = _mm512_add_epi32(_mm512_and_si512(e, _mm512_set1_epi32(static_cast<int>(kBlockOffset))), inner);
        e = _mm512_mask_i32gather_epi32(e, refined, at_block, blocks, 4);
      }
      _mm512_mask_storeu_epi32(ent + k, lanes, e);
    }
#else
    for (int k = 0; k < m; ++k) {
      uint32_t e = kOutside;
      if (at[k] >= 0) {
        e = top[at[k]];
        if (e & kBlockFlag) {
          const uint32_t levels = (e >> kBlockLevelShift) & 7u, drop = static_cast<uint32_t>(block) - levels;
          const uint32_t mask = (1u << levels) - 1;
          const uint32_t bx = (static_cast<uint32_t>(fx[k]) >> drop) & mask,
                         by = (static_cast<uint32_t>(fy[k]) >> drop) & mask,
                         bz = (static_cast<uint32_t>(fz[k]) >> drop) & mask;
          e = blocks[size_t(e & kBlockOffset) + (((size_t(bz) << levels) + by) << levels) + bx];
        }
      }
      ent[k] = e;
    }
#endif
    // at_entry()'s exits, for every lane (kept for the empty cells).
    for (int k = 0; k < m; ++k) {
      const uint32_t e = ent[k];
      const bool outside = e == kOutside, empty = (e & kEmpty) != 0;
      const int32_t shift = outside ? 0 : depth_max - static_cast<int32_t>((e >> kDepthShift) & kDepthBits);
      const float span = static_cast<float>(1 << shift);
      float t = std::numeric_limits<float>::infinity();
      const float f3[3] = {fx[k], fy[k], fz[k]}, v3[3] = {ix[k0 + k], iy[k0 + k], iz[k0 + k]};
      for (int a = 0; a < 3; ++a) {
        const float lo = static_cast<float>((static_cast<int32_t>(f3[a]) >> shift) << shift);
        const float v = ((v3[a] < 0.f ? lo : lo + span) - f3[a]) * v3[a];
        t = v < t ? v : t;  // (std::min(t, v): a NaN v leaves t)
      }
      const float pad = 1e-3f * span * cell_side;
      const float out = (t < 0.f ? 0.f : t) + (pad < nudge ? pad : nudge);
      exit[k0 + k] = outside ? kNotServed : empty ? out : -1.f;
    }
  }
}

void SpatialField::build_free_map(bool outside_free) {
  const Grid& g = inner_;
  int top = 0;
  while ((1u << top) < g.top_n) ++top;
  // At most 32 blocks per axis: the map costs well under a millisecond to build.
  map_shift_ = std::max(0, top - 5);
  map_n_ = g.top_n >> map_shift_;
  outside_free_ = outside_free;
  const uint32_t n = map_n_, m = n + 2;  // padded by a block on every side: the outside
  auto at = [m](uint32_t x, uint32_t y, uint32_t z) { return (size_t(z) * m + y) * m + x; };
  std::vector<uint8_t> d(size_t(m) * m * m, outside_free ? 255 : 0);
  for (uint32_t z = 1; z <= n; ++z)
    for (uint32_t y = 1; y <= n; ++y) std::fill_n(d.data() + at(1, y, z), n, uint8_t{255});
  // A block that holds a cell which is not empty (refined top cells: any of their entries).
  for (uint32_t tz = 0; tz < g.top_n; ++tz)
    for (uint32_t ty = 0; ty < g.top_n; ++ty)
      for (uint32_t tx = 0; tx < g.top_n; ++tx) {
        const uint32_t e = g.top[(size_t(tz) * g.top_n + ty) * g.top_n + tx];
        bool held = !(e & kEmpty);
        if (e & kBlockFlag) {
          const uint32_t levels = (e >> kBlockLevelShift) & 7u;
          const uint32_t* first = g.blocks.data() + (e & kBlockOffset);
          held = std::any_of(first, first + (size_t(1) << (3 * levels)), [](uint32_t v) { return !(v & kEmpty); });
        }
        if (held) d[at((tx >> map_shift_) + 1, (ty >> map_shift_) + 1, (tz >> map_shift_) + 1)] = 0;
      }
  // The chessboard distance: two passes over the 26 neighbours, the 13 before each block and
  // the 13 after it (exact for this metric).
  int before[13], count = 0;
  for (int dz = -1; dz <= 1; ++dz)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx)
        if (dz < 0 || (dz == 0 && (dy < 0 || (dy == 0 && dx < 0))))
          before[count++] = (dz * static_cast<int>(m) + dy) * static_cast<int>(m) + dx;
  for (uint32_t z = 1; z <= n; ++z)
    for (uint32_t y = 1; y <= n; ++y)
      for (uint32_t x = 1; x <= n; ++x) {
        const size_t i = at(x, y, z);
        int v = d[i];
        for (int o : before) v = std::min(v, d[i + o] + 1);
        d[i] = static_cast<uint8_t>(std::min(v, 255));
      }
  for (uint32_t z = n; z >= 1; --z)
    for (uint32_t y = n; y >= 1; --y)
      for (uint32_t x = n; x >= 1; --x) {
        const size_t i = at(x, y, z);
        int v = d[i];
        for (int o : before) v = std::min(v, d[i - o] + 1);
        d[i] = static_cast<uint8_t>(std::min(v, 255));
      }
  free_map_.assign(size_t(n) * n * n, 0);
  for (uint32_t z = 0; z < n; ++z)
    for (uint32_t y = 0; y < n; ++y)
      for (uint32_t x = 0; x < n; ++x) free_map_[(size_t(z) * n + y) * n + x] = d[at(x + 1, y + 1, z + 1)];
}

float SpatialField::clearance(vec3 p, uint32_t* tape) const {
  const Grid& g = inner_;
  float f[3] = {(p.x - g.lo.x) * g.scale.x, (p.y - g.lo.y) * g.scale.y, (p.z - g.lo.z) * g.scale.z};
  bool in = true;
  for (int a = 0; a < 3; ++a) in = in && f[a] >= 0.f && f[a] < g.fine_f;
  // Outside: from q, the region's nearest point to p. Every point s of the region lies at
  // least as far from p as from q, and at least |p - q| from p: |p - s|^2 >= |p - q|^2 +
  // |q - s|^2 (the angle at q is obtuse).
  float out2 = 0.f;
  if (!in) {
    if (!outside_free_ || !(f[0] == f[0] && f[1] == f[1] && f[2] == f[2])) return 0.f;
    for (int a = 0; a < 3; ++a) {
      const float q = std::clamp(f[a], 0.f, std::nextafter(g.fine_f, 0.f));
      const float d = (f[a] - q) / g.scale[a];
      out2 += d * d;
      f[a] = q;
    }
  }
  // The map: a block dm blocks from the nearest held one is that far from it, less one block,
  // plus p's distance to its own block's faces (along the axis it is nearest, at least).
  const int per_block = g.block + map_shift_;
  const uint32_t b3[3] = {static_cast<uint32_t>(f[0]) >> per_block, static_cast<uint32_t>(f[1]) >> per_block,
                          static_cast<uint32_t>(f[2]) >> per_block};
  const int dm = free_map_[(size_t(b3[2]) * map_n_ + b3[1]) * map_n_ + b3[0]];
  float r = 0.f;
  if (dm > 0) {
    const float side = static_cast<float>(1u << per_block);  // a block, in finest cells
    r = std::numeric_limits<float>::infinity();
    for (int a = 0; a < 3; ++a) {
      const float lo = static_cast<float>(b3[a]) * side;
      const float inner = std::min(f[a] - lo, lo + side - f[a]);
      r = std::min(r, (static_cast<float>(dm - 1) * side + inner) / g.scale[a]);
    }
  }
  if (!in) return std::sqrt(out2 + r * r);
  float ignored[3];
  const uint32_t e = lookup(g, p.x, p.y, p.z, ignored);
  if (e == kOutside) return std::max(r, 0.f);
  if (!(e & kEmpty)) {
    if (dm > 0) return std::max(r, 0.f);  // (not reached: such a cell's block is held)
    *tape = leaves_[e & kLeafMask].tape;
    return -1.f;
  }
  // p's empty cell: the ball within it.
  const int shift = g.depth_max - static_cast<int>((e >> kDepthShift) & kDepthBits);
  const float span = static_cast<float>(1u << shift);
  float own = std::numeric_limits<float>::infinity();
  for (int a = 0; a < 3; ++a) {
    const float lo = static_cast<float>((static_cast<uint32_t>(f[a]) >> shift) << shift);
    own = std::min(own, std::min(f[a] - lo, lo + span - f[a]) / g.scale[a]);
  }
  return std::max({r, own, 0.f});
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

float FreeBoxes::entry(vec3 o, vec3 d, float tmax) const {
  float t;
  entries(1, &o.x, &o.y, &o.z, &d.x, &d.y, &d.z, &tmax, &t);
  return t;
}

void FreeBoxes::entries(int n, const float* ox, const float* oy, const float* oz, const float* dx, const float* dy,
                        const float* dz, const float* tmax, float* out) const {
  constexpr float inf = std::numeric_limits<float>::infinity();
  for (int k = 0; k < n; ++k) out[k] = inf;
  // Branch-free, so that the loop vectorises: every lane computes every box.
  for (int h = 0; h < count; ++h) {
    const vec3 l = lo[h], u = hi[h];
    for (int k = 0; k < n; ++k) {
      const float o3[3] = {ox[k], oy[k], oz[k]}, d3[3] = {dx[k], dy[k], dz[k]};
      const float l3[3] = {l.x, l.y, l.z}, u3[3] = {u.x, u.y, u.z};
      bool in = tmax[k] < inf;  // (an infinite end is in no box)
      float t = 0.f;
      for (int a = 0; a < 3; ++a) {
        const float e = std::fma(d3[a], tmax[k], o3[a]);
        in = in & (e >= l3[a]) & (e <= u3[a]);
        // Where the ray enters the box along this axis (parallel to it: o = e, inside).
        const bool moves = d3[a] != 0.f;
        const float face = d3[a] > 0.f ? l3[a] : u3[a];
        const float v = (face - o3[a]) / (moves ? d3[a] : 1.f);
        t = moves && v > t ? v : t;
      }
      // A little on, so that the point computed at t is past the face however it rounds.
      t = t + 1e-6f * t;
      out[k] = in && t < out[k] ? t : out[k];
    }
  }
}

FreeBoxes free_boxes(const Tape& tape, const Bounds& region, float level) {
  FreeBoxes fb;
  if (tape.code.empty() || !region.finite()) return fb;
  for (int a = 0; a < 3; ++a)
    if (!(region.lo[a] < region.hi[a])) return fb;
  IntervalEvaluator iv(tape);
  auto above = [&](const Bounds& b) {
    const Interval r = iv.eval({b.lo.x, b.hi.x, false}, {b.lo.y, b.hi.y, false}, {b.lo.z, b.hi.z, false});
    return !r.maybe_nan && r.lo > level;
  };
  // `base` with its low face (side 1: the box [T, hi] along axis a) or its high face (side 0:
  // [lo, T]) moved in as little as keeps the box above the level, by bisection from a slab of
  // a hundredth of the region; false when even that slab is not.
  auto move_face = [&](const Bounds& base, int a, int side, Bounds* out) {
    const float extent = base.hi[a] - base.lo[a];
    auto box = [&](float T) {
      Bounds b = base;
      if (side == 1) b.lo[a] = T;
      else b.hi[a] = T;
      return b;
    };
    float free_t = side == 1 ? base.hi[a] - 0.01f * extent : base.lo[a] + 0.01f * extent;
    if (!above(box(free_t))) return false;
    float other = side == 1 ? base.lo[a] : base.hi[a];
    if (above(box(other))) {
      free_t = other;
    } else {
      for (int step = 0; step < 20; ++step) {
        const float mid = 0.5f * (free_t + other);
        if (mid == free_t || mid == other) break;
        if (above(box(mid))) free_t = mid;
        else other = mid;
      }
    }
    *out = box(free_t);
    return true;
  };
  std::vector<Bounds> found;
  // One face moved in: above the tallest shape on a ground plane, say.
  for (int a = 0; a < 3; ++a)
    for (int side = 0; side < 2; ++side) {
      Bounds b;
      if (move_face(region, a, side, &b)) found.push_back(b);
    }
  // Two faces: the first as little as a slab at the second's side needs (just off a ground
  // plane), then the second (beside the shapes standing on it), so that shadow rays from the
  // plane away from the shapes towards a light end at once.
  for (int a1 = 0; a1 < 3; ++a1)
    for (int s1 = 0; s1 < 2; ++s1)
      for (int a2 = 0; a2 < 3; ++a2)
        for (int s2 = 0; s2 < 2; ++s2) {
          if (a2 == a1) continue;
          Bounds slab = region;
          const float extent = region.hi[a2] - region.lo[a2];
          if (s2 == 1) slab.lo[a2] = region.hi[a2] - 0.01f * extent;
          else slab.hi[a2] = region.lo[a2] + 0.01f * extent;
          Bounds first, both;
          if (!move_face(slab, a1, s1, &first)) continue;
          Bounds base = region;
          base.lo[a1] = first.lo[a1], base.hi[a1] = first.hi[a1];
          if (move_face(base, a2, s2, &both)) found.push_back(both);
        }
  // The largest first; a box kept only where it adds a hundredth of the region to what each
  // box kept covers (every box costs every ray a test: the thesis scene's twist spreads its
  // interval over every direction below its top, so that its boxes beside the shapes add a
  // sliver over the one above them, and cost more than they saved).
  auto volume = [](const Bounds& b) {
    const double x = b.hi.x - b.lo.x, y = b.hi.y - b.lo.y, z = b.hi.z - b.lo.z;
    return x > 0 && y > 0 && z > 0 ? x * y * z : 0.0;
  };
  std::stable_sort(found.begin(), found.end(), [&](const Bounds& x, const Bounds& y) { return volume(x) > volume(y); });
  std::vector<Bounds> kept;
  const double enough = 0.01 * volume(region);
  for (const Bounds& b : found) {
    double overlap = 0.0;
    for (const Bounds& k : kept) overlap = std::max(overlap, volume(b.intersect(k)));
    if (volume(b) - overlap > enough && kept.size() < static_cast<size_t>(FreeBoxes::kMax)) kept.push_back(b);
  }
  // Beyond the rounding of fma(d, t, o) (half an ulp of the largest coordinate) many times.
  float reach = 0.f;
  for (int a = 0; a < 3; ++a) reach = std::max({reach, std::fabs(region.lo[a]), std::fabs(region.hi[a])});
  const float margin = 1e-5f * reach + 1e-6f;
  for (const Bounds& b : kept) {
    fb.lo[fb.count] = b.lo + vec3(margin);
    fb.hi[fb.count] = b.hi - vec3(margin);
    ++fb.count;
  }
  return fb;
}

}  // namespace sdfray
