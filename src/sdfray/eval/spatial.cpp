#include "sdfray/eval/spatial.hpp"

#include <chrono>
#include <deque>
#include <string>
#include <unordered_map>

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

}  // namespace

SpatialField::SpatialField(const Tape& full, const Bounds& region, int dim, const SpatialOptions& options)
    : dim_(dim), lo_(region.lo), hi_(region.hi) {
  const auto t0 = std::chrono::steady_clock::now();
  if (dim_ == 2) lo_.z = hi_.z = 0.f;
  std::unordered_map<std::string, uint32_t> index;
  tapes_.push_back(full);
  index.emplace(key_of(full), 0u);
  auto intern = [&](Tape&& t) -> uint32_t {
    std::string k = key_of(t);
    auto it = index.find(k);
    if (it != index.end()) return it->second;
    tapes_.push_back(std::move(t));
    uint32_t id = static_cast<uint32_t>(tapes_.size() - 1);
    index.emplace(std::move(k), id);
    return id;
  };

  struct Work {
    uint32_t node;
    vec3 lo, hi;
    int depth;
  };
  std::deque<Work> queue;
  nodes_.push_back(Node{});
  nodes_[0].tape = 0;
  queue.push_back({0, lo_, hi_, 0});
  const int fan = dim_ == 3 ? 8 : 4;
  Simplifier simplifier;
  Tape scratch;
  size_t leaf_total = 0;
  while (!queue.empty()) {
    Work w = queue.front();
    queue.pop_front();
    const Tape& parent = tapes_[nodes_[w.node].tape];
    // Interval over this cell: its tape and whether its sign is decided.
    IntervalEvaluator iv(parent);
    Interval r = iv.eval({w.lo.x, w.hi.x, false}, {w.lo.y, w.hi.y, false}, {w.lo.z, w.hi.z, false});
    int8_t sign = 0;
    if (!r.maybe_nan && r.hi < 0.f) sign = -1;
    if (!r.maybe_nan && r.lo > 0.f) sign = 1;
    simplifier.run(parent, iv.choices().data(), &scratch);
    uint32_t tape = scratch.code.size() < parent.code.size() ? intern(std::move(scratch)) : nodes_[w.node].tape;
    scratch = Tape{};
    Node& node = nodes_[w.node];
    node.tape = tape;
    node.sign = sign;
    stats_.depth = std::max(stats_.depth, w.depth);
    const Tape& mine = tapes_[tape];
    const bool split = sign == 0 && w.depth < options.max_depth && mine.code.size() > options.leaf_size &&
                       has_choice(mine) && nodes_.size() + fan <= options.max_cells;
    if (!split) {
      ++stats_.leaves;
      leaf_total += mine.code.size();
      continue;
    }
    const vec3 mid = (w.lo + w.hi) * 0.5f;
    node.split = mid;
    node.child = static_cast<uint32_t>(nodes_.size());
    for (int c = 0; c < fan; ++c) {
      Node child;
      child.tape = tape;
      nodes_.push_back(child);
      vec3 lo = w.lo, hi = w.hi;
      for (int a = 0; a < dim_; ++a) {
        if (c & (1 << a)) lo[a] = mid[a];
        else hi[a] = mid[a];
      }
      queue.push_back({static_cast<uint32_t>(nodes_.size() - 1), lo, hi, w.depth + 1});
    }
  }
  stats_.cells = nodes_.size();
  stats_.tapes = tapes_.size();
  stats_.full_size = full.code.size();
  stats_.mean_leaf_size = stats_.leaves ? static_cast<double>(leaf_total) / stats_.leaves : 0.0;
  stats_.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

int SpatialField::decided_sign(float x, float y) const {
  if (!(x >= lo_.x && x <= hi_.x && y >= lo_.y && y <= hi_.y)) return 0;
  uint32_t n = 0;
  for (;;) {
    const Node& node = nodes_[n];
    if (node.sign != 0) return node.sign;
    if (node.child == 0) return 0;
    n = node.child + ((x >= node.split.x ? 1u : 0u) | (y >= node.split.y ? 2u : 0u));
  }
}

Bounds marching_region(const Bounds& field_bounds, vec3 eye, float max_distance, const std::vector<vec3>& lights) {
  Bounds reach = Bounds::box(eye - vec3(max_distance), eye + vec3(max_distance));
  Bounds b = field_bounds.intersect(reach);
  for (int a = 0; a < 3; ++a)
    if (!(b.lo[a] <= b.hi[a])) return b;
  b = b.hull(Bounds::box(eye, eye));
  for (vec3 l : lights)
    if (std::isfinite(l.x) && std::isfinite(l.y) && std::isfinite(l.z)) b = b.hull(Bounds::box(l, l)).intersect(reach);
  vec3 pad = (b.hi - b.lo) * 0.05f + vec3(1e-3f);
  return Bounds::box(b.lo - pad, b.hi + pad);
}

}  // namespace sdfray
