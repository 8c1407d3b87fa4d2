#include "sdfray/render/sign_picture.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <barrier>
#include <chrono>
#include <cstring>
#include <deque>
#include <thread>

#include "sdfray/eval/batch.hpp"
#include "sdfray/eval/interval.hpp"
#include "sdfray/ir/simplify.hpp"

namespace sdfray {

namespace {

struct Tile {
  int x0, y0;       // top-left pixel
  uint32_t parent;  // the parent's index in the previous level (its tape)
};

// Tiles of this side or smaller are refined depth first by the thread that takes them: each
// child is then specialised from a parent tape still in the cache (level by level, the
// parents' tapes of a whole level come back from memory: prospero.vm's intervals took 17.5
// ms per thread level by level, 12.4 so).
constexpr int kDepthFirst = 128;

// One thread's workspace and counts.
struct TileWorker {
  explicit TileWorker(const Tape& full) : top(full) {}
  TapeRunner runner;
  // Per depth below kDepthFirst: the four children's tapes, and their intervals evaluated
  // together (deques: growing them moves nothing in use).
  std::deque<std::array<Tape, 4>> scratch;
  std::deque<IntervalBatch> batches;
  IntervalBatch top;  // for the levels above kDepthFirst
  SignPictureStats stats;
  double seconds = 0;
};

void fill(Image8* image, int x0, int y0, int x1, int y1, uint8_t v) {
  for (int y = y0; y < y1; ++y)
    std::memset(&image->rgb[(static_cast<size_t>(y) * image->width + x0) * 3], v, static_cast<size_t>(x1 - x0) * 3);
}

struct Picture {
  const std::vector<float>& xs;
  const std::vector<float>& ys;
  Image8* image;
  int leaf;
};

// The box of the tile of side `size` at (x0, y0): its pixel centres span [xs[x0], xs[x1 - 1]]
// x [ys[y1 - 1], ys[y0]], so the box holds every point the tile samples, and nothing needs
// padding.
void tile_box(const Picture& pic, int x0, int y0, int size, Interval* bx, Interval* by) {
  const int x1 = std::min(x0 + size, pic.image->width), y1 = std::min(y0 + size, pic.image->height);
  const float xa = pic.xs[x0], xb = pic.xs[x1 - 1], ya = pic.ys[y1 - 1], yb = pic.ys[y0];
  *bx = {std::min(xa, xb), std::max(xa, xb), false};
  *by = {std::min(ya, yb), std::max(ya, yb), false};
}

// Fills the tile if its interval decides the sign (black where f < 0; white where f >= 0 or
// NaN). Returns whether it must go on (its children, or its pixels at leaf size).
bool undecided(TileWorker& w, const Picture& pic, const Interval& r, int x0, int y0, int size) {
  ++w.stats.tiles;
  const bool black = !r.maybe_nan && r.hi < 0.f, white = r.lo >= 0.f;
  if (!(black || white)) return true;
  const int x1 = std::min(x0 + size, pic.image->width), y1 = std::min(y0 + size, pic.image->height);
  fill(pic.image, x0, y0, x1, y1, black ? 0 : 255);
  ++w.stats.decided;
  return false;
}

// A leaf's pixels, kLanes at a time, with the tile's tape.
void evaluate_pixels(TileWorker& w, const Picture& pic, const Tape& t, int x0, int y0, int size) {
  const int width = pic.image->width;
  const int x1 = std::min(x0 + size, width), y1 = std::min(y0 + size, pic.image->height);
  constexpr int L = BatchEvaluator::kLanes;
  alignas(64) float px[L], py[L], pz[L] = {}, f[L];
  int at[L];
  int n = 0;
  ++w.stats.leaves;
  w.stats.leaf_tape_total += t.code.size();
  auto flush = [&] {
    w.runner.eval(t, px, py, pz, n, f);
    w.stats.pixels += static_cast<uint64_t>(n);
    const uint64_t groups = static_cast<uint64_t>((n + 15) / 16);
    w.stats.groups += groups;
    w.stats.instructions += groups * t.code.size();
    for (int k = 0; k < n; ++k) {
      const uint8_t v = f[k] < 0.f ? 0 : 255;
      uint8_t* p = &pic.image->rgb[static_cast<size_t>(at[k]) * 3];
      p[0] = p[1] = p[2] = v;
    }
    n = 0;
  };
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) {
      px[n] = pic.xs[x], py[n] = pic.ys[y];
      at[n] = y * width + x;
      if (++n == L) flush();
    }
  if (n) flush();
}

// Everything below a tile whose tape is `t`, depth first: its four children on intervals
// together, those left undecided specialised together, then each of them.
void descend(TileWorker& w, const Picture& pic, const Tape& t, int x0, int y0, int size, size_t depth) {
  if (size <= pic.leaf) return evaluate_pixels(w, pic, t, x0, y0, size);
  const auto t0 = std::chrono::steady_clock::now();
  const int half = size / 2;
  if (w.scratch.size() <= depth) w.scratch.resize(depth + 1);
  while (w.batches.size() <= depth) w.batches.emplace_back(t);
  IntervalBatch& batch = w.batches[depth];
  batch.retarget(t);
  int cx[4], cy[4], m = 0;
  Interval bx[4], by[4], bz[4], r[4];
  for (int q = 0; q < 4; ++q) {
    cx[m] = x0 + (q & 1) * half, cy[m] = y0 + (q >> 1) * half;
    if (cx[m] >= pic.image->width || cy[m] >= pic.image->height) continue;
    tile_box(pic, cx[m], cy[m], half, &bx[m], &by[m]);
    bz[m] = {0.f, 0.f, false};
    ++m;
  }
  batch.eval(bx, by, bz, m, r);
  Tape* kids[IntervalBatch::kLanes] = {};
  bool any = false;
  for (int j = 0; j < m; ++j)
    if (undecided(w, pic, r[j], cx[j], cy[j], half)) kids[j] = &w.scratch[depth][j], any = true;
  if (any) batch.specialise_all(kids);
  w.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  for (int j = 0; j < m; ++j)
    if (kids[j]) descend(w, pic, *kids[j], cx[j], cy[j], half, depth + 1);
}

}  // namespace

void render_sign_picture(const Tape& tape, const std::vector<float>& xs, const std::vector<float>& ys, int threads,
                         Image8* image, SignPictureStats* stats, int leaf) {
  const int width = image->width, height = image->height;
  *stats = SignPictureStats{};
  if (width <= 0 || height <= 0) return;
  leaf = std::max(leaf, 1);
  int size = leaf;
  while (size < width || size < height) size *= 2;
  threads = std::max(1, threads);
  const Picture pic{xs, ys, image, leaf};

  // Coarse tiles level by level (each level's tiles shared among the threads, their tapes
  // kept for their children), then each tile of kDepthFirst or less depth first.
  std::vector<Tile> level{{0, 0, 0}}, next;
  std::vector<Tape> tapes[2];  // this level's tile tapes, and the previous level's
  std::vector<uint8_t> split;
  int cur = 0;
  bool first = true, finished = false;
  std::atomic<size_t> next_tile{0};
  std::vector<std::unique_ptr<TileWorker>> workers;
  for (int i = 0; i < threads; ++i) workers.push_back(std::make_unique<TileWorker>(tape));

  // The tiles of a level come in groups of siblings (one, the whole picture, at first): a
  // group's tiles on intervals together, from their parent's tape, and specialised together.
  std::vector<uint32_t> group_start{0, 1};
  auto process = [&](TileWorker& w, size_t g) {
    const auto t0 = std::chrono::steady_clock::now();
    const uint32_t b = group_start[g], e = group_start[g + 1];
    const Tape& parent = first ? tape : tapes[cur ^ 1][level[b].parent];
    Interval bx[4], by[4], bz[4], r[4];
    const int m = static_cast<int>(e - b);
    for (int j = 0; j < m; ++j) {
      tile_box(pic, level[b + j].x0, level[b + j].y0, size, &bx[j], &by[j]);
      bz[j] = {0.f, 0.f, false};
    }
    w.top.retarget(parent);
    w.top.eval(bx, by, bz, m, r);
    Tape* kids[IntervalBatch::kLanes] = {};
    bool any = false;
    for (int j = 0; j < m; ++j)
      if (undecided(w, pic, r[j], level[b + j].x0, level[b + j].y0, size)) kids[j] = &tapes[cur][b + j], any = true;
    if (any) w.top.specialise_all(kids);
    w.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    for (int j = 0; j < m; ++j) {
      if (!kids[j]) continue;
      const Tile& tile = level[b + j];
      if (size <= leaf) evaluate_pixels(w, pic, *kids[j], tile.x0, tile.y0, size);
      else if (size <= kDepthFirst) descend(w, pic, *kids[j], tile.x0, tile.y0, size, 0);
      else split[b + j] = 1;
    }
  };

  // Between levels (one thread, the others waiting): the split tiles' quarters become the
  // next level, in order.
  auto advance = [&]() noexcept {
    ++stats->levels;
    next.clear();
    const int half = size / 2;
    for (size_t i = 0; i < level.size(); ++i) {
      if (!split[i]) continue;
      for (int q = 0; q < 4; ++q) {
        const int x0 = level[i].x0 + (q & 1) * half, y0 = level[i].y0 + (q >> 1) * half;
        if (x0 < width && y0 < height) next.push_back({x0, y0, static_cast<uint32_t>(i)});
      }
    }
    level.swap(next);
    group_start.clear();
    for (uint32_t i = 0; i < level.size(); ++i)
      if (i == 0 || level[i].parent != level[i - 1].parent) group_start.push_back(i);
    group_start.push_back(static_cast<uint32_t>(level.size()));
    size = half;
    first = false;
    cur ^= 1;
    finished = level.empty();
    if (!finished) {
      if (tapes[cur].size() < level.size()) tapes[cur].resize(level.size());
      split.assign(level.size(), 0);
    }
    next_tile.store(0, std::memory_order_relaxed);
  };
  tapes[cur].resize(1);
  split.assign(1, 0);
  std::barrier sync(threads, advance);
  auto run = [&](int id) {
    TileWorker& w = *workers[id];
    while (true) {
      for (size_t g; (g = next_tile.fetch_add(1, std::memory_order_relaxed)) + 1 < group_start.size();) process(w, g);
      sync.arrive_and_wait();
      if (finished) return;
    }
  };
  std::vector<std::thread> pool;
  for (int i = 1; i < threads; ++i) pool.emplace_back(run, i);
  run(0);
  for (std::thread& t : pool) t.join();
  int depth = 0;
  for (int s = leaf; s < std::max(width, height); s *= 2) ++depth;
  stats->levels = depth + 1;
  for (const auto& w : workers) {
    stats->tiles += w->stats.tiles;
    stats->decided += w->stats.decided;
    stats->leaves += w->stats.leaves;
    stats->pixels += w->stats.pixels;
    stats->instructions += w->stats.instructions;
    stats->groups += w->stats.groups;
    stats->leaf_tape_total += w->stats.leaf_tape_total;
    stats->interval_seconds += w->seconds;
  }
}

}  // namespace sdfray
