#include "sdfray/render/sign_picture.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <barrier>
#include <chrono>
#include <cstring>
#include <deque>
#include <mutex>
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

// A tile splits into kSplit x kSplit children: sixteen, two full passes of IntervalBatch's
// eight lanes over the parent's tape. Against quarters (four lanes used, and a level of tapes
// between) this halves the interval passes and specialisations per pixel: prospero.vm at
// 1024 x 1024 took 15.1 ms a frame on one thread with quarters, 11.6 with sixteenths (and
// 13.7 with sixty-fourths, eight by eight).
constexpr int kSplit = 4;
constexpr int kChildren = kSplit * kSplit;
// Tiles of this side or smaller are refined depth first by the thread that takes them: each
// child is then specialised from a parent tape still in the cache (level by level, the
// parents' tapes of a whole level come back from memory: prospero.vm's intervals took 17.5
// ms per thread level by level, 12.4 so).
constexpr int kDepthFirst = 64;

// One thread's workspace and counts.
struct TileWorker {
  explicit TileWorker(const Tape& full) : top(full) {}
  TapeRunner runner;
  // Per depth below kDepthFirst: the children's tapes, and their intervals evaluated
  // together (deques: growing them moves nothing in use).
  std::deque<std::array<Tape, kChildren>> scratch;
  std::deque<IntervalBatch> batches;
  IntervalBatch top;  // for the levels above kDepthFirst
  SignPictureStats stats;
  double seconds = 0;
};

// What a picture's render allocates (the workers' tapes and interval workspaces, the levels'
// tapes), kept between renders: a picture rendered again (an animation, --frames) starts with
// every buffer grown, instead of growing them again through page faults (prospero.vm's second
// and third frames took 8 to 10 ms, the later ones 5.5). Renders running at once each take
// their own from the pool.
struct Workspace {
  std::vector<std::unique_ptr<TileWorker>> workers;
  std::vector<Tape> tapes[2];
};
std::mutex pool_mutex;
std::vector<std::unique_ptr<Workspace>>& pool() {
  static std::vector<std::unique_ptr<Workspace>> p;
  return p;
}
std::unique_ptr<Workspace> take_workspace() {
  std::lock_guard<std::mutex> lock(pool_mutex);
  if (pool().empty()) return std::make_unique<Workspace>();
  std::unique_ptr<Workspace> w = std::move(pool().back());
  pool().pop_back();
  return w;
}
void give_back(std::unique_ptr<Workspace> w) {
  std::lock_guard<std::mutex> lock(pool_mutex);
  if (pool().size() < 4) pool().push_back(std::move(w));
}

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

// Up to kChildren sibling tiles (x0s[j], y0s[j]) of side `size`, all from the parent's tape
// `t`: on intervals eight at a time, each pass's undecided tiles specialised together into
// outs[j] (set to null for the tiles their interval decided).
void refine_group(TileWorker& w, const Picture& pic, IntervalBatch& batch, const Tape& t, const int* x0s,
                  const int* y0s, int m, int size, Tape** outs) {
  batch.retarget(t);
  constexpr int L = IntervalBatch::kLanes;
  for (int b = 0; b < m; b += L) {
    const int n = std::min(L, m - b);
    Interval bx[L], by[L], bz[L], r[L];
    for (int j = 0; j < n; ++j) {
      tile_box(pic, x0s[b + j], y0s[b + j], size, &bx[j], &by[j]);
      bz[j] = {0.f, 0.f, false};
    }
    batch.eval(bx, by, bz, n, r);
    Tape* kids[L] = {};
    bool any = false;
    for (int j = 0; j < n; ++j) {
      if (undecided(w, pic, r[j], x0s[b + j], y0s[b + j], size)) kids[j] = outs[b + j], any = true;
      else outs[b + j] = nullptr;
    }
    if (any) batch.specialise_signs(kids);
  }
}

// A leaf's pixels, with the tile's tape: whole rows of the tile per run of the tape (a leaf of
// 16 x 16 in one).
void evaluate_pixels(TileWorker& w, const Picture& pic, const Tape& t, int x0, int y0, int size) {
  const int width = pic.image->width;
  const int x1 = std::min(x0 + size, width), y1 = std::min(y0 + size, pic.image->height);
  const int row = x1 - x0;
  constexpr int L = TapeRunner::kWide;
  alignas(64) float px[L], py[L], pz[L] = {}, f[L];
  ++w.stats.leaves;
  w.stats.leaf_tape_total += t.code.size();
  const int rows_per = std::max(1, L / row);
  for (int y = y0; y < y1; y += rows_per) {
    const int ye = std::min(y1, y + rows_per);
    // (A row wider than L is cut into pieces.)
    for (int xs = x0; xs < x1; xs += L) {
      const int xe = std::min(x1, xs + L), cols = xe - xs;
      int n = 0;
      for (int yy = y; yy < ye; ++yy) {
        const float vy = pic.ys[yy];
        for (int x = xs; x < xe; ++x, ++n) px[n] = pic.xs[x], py[n] = vy;
      }
      w.runner.eval_wide(t, px, py, pz, n, f);
      w.stats.pixels += static_cast<uint64_t>(n);
      const uint64_t groups = static_cast<uint64_t>((n + 15) / 16);
      w.stats.groups += groups;
      w.stats.instructions += groups * t.code.size();
      const float* fr = f;
      for (int yy = y; yy < ye; ++yy, fr += cols) {
        uint8_t* p = &pic.image->rgb[(static_cast<size_t>(yy) * width + xs) * 3];
        for (int k = 0; k < cols; ++k) {
          const uint8_t v = fr[k] < 0.f ? 0 : 255;
          p[3 * k] = p[3 * k + 1] = p[3 * k + 2] = v;
        }
      }
    }
  }
}

// Everything below a tile whose tape is `t`, depth first: its children on intervals
// together, those left undecided specialised together, then each of them.
void descend(TileWorker& w, const Picture& pic, const Tape& t, int x0, int y0, int size, size_t depth) {
  if (size <= pic.leaf) return evaluate_pixels(w, pic, t, x0, y0, size);
  const auto t0 = std::chrono::steady_clock::now();
  const int part = size / kSplit;
  if (w.scratch.size() <= depth) w.scratch.resize(depth + 1);
  while (w.batches.size() <= depth) w.batches.emplace_back(t);
  int cx[kChildren], cy[kChildren], m = 0;
  Tape* kids[kChildren];
  for (int q = 0; q < kChildren; ++q) {
    cx[m] = x0 + (q % kSplit) * part, cy[m] = y0 + (q / kSplit) * part;
    if (cx[m] >= pic.image->width || cy[m] >= pic.image->height) continue;
    kids[m] = &w.scratch[depth][m];
    ++m;
  }
  refine_group(w, pic, w.batches[depth], t, cx, cy, m, part, kids);
  w.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  for (int j = 0; j < m; ++j)
    if (kids[j]) descend(w, pic, *kids[j], cx[j], cy[j], part, depth + 1);
}

}  // namespace

void render_sign_picture(const Tape& tape, const std::vector<float>& xs, const std::vector<float>& ys, int threads,
                         Image8* image, SignPictureStats* stats, int leaf) {
  const int width = image->width, height = image->height;
  *stats = SignPictureStats{};
  if (width <= 0 || height <= 0) return;
  leaf = std::max(leaf, 1);
  int size = leaf;
  while (size < width || size < height) size *= kSplit;
  threads = std::max(1, threads);
  const Picture pic{xs, ys, image, leaf};

  // Coarse tiles level by level (each level's tiles shared among the threads, their tapes
  // kept for their children), then each tile of kDepthFirst or less depth first. The first
  // level is the picture's square's children, from the whole tape (the square itself would
  // be one thread's pass over the whole tape while the others wait).
  std::vector<Tile> level, next;
  if (size > leaf) {
    size /= kSplit;
    for (int q = 0; q < kChildren; ++q)
      if ((q % kSplit) * size < width && (q / kSplit) * size < height)
        level.push_back({(q % kSplit) * size, (q / kSplit) * size, 0});
  } else {
    level.push_back({0, 0, 0});
  }
  std::unique_ptr<Workspace> space = take_workspace();
  std::vector<Tape>* tapes = space->tapes;  // this level's tile tapes, and the previous level's
  std::vector<uint8_t> split;
  int cur = 0;
  bool first = true, finished = false;
  std::atomic<size_t> next_tile{0};
  std::vector<std::unique_ptr<TileWorker>>& workers = space->workers;
  while (static_cast<int>(workers.size()) < threads) workers.push_back(std::make_unique<TileWorker>(tape));
  for (int i = 0; i < threads; ++i) {
    workers[i]->stats = SignPictureStats{};
    workers[i]->seconds = 0;
  }

  // The tiles of a level come in groups of siblings: a group's tiles on intervals together,
  // from their parent's tape, and specialised together. At most a pass of IntervalBatch's
  // lanes per group, so that the sixteen children of one tile are two groups the threads
  // can share.
  std::vector<uint32_t> group_start;
  auto regroup = [&] {
    group_start.clear();
    for (uint32_t i = 0; i < level.size(); ++i)
      if (i == 0 || level[i].parent != level[i - 1].parent || i - group_start.back() == IntervalBatch::kLanes)
        group_start.push_back(i);
    group_start.push_back(static_cast<uint32_t>(level.size()));
  };
  regroup();
  auto process = [&](TileWorker& w, size_t g) {
    const auto t0 = std::chrono::steady_clock::now();
    const uint32_t b = group_start[g], e = group_start[g + 1];
    const Tape& parent = first ? tape : tapes[cur ^ 1][level[b].parent];
    const int m = static_cast<int>(e - b);
    int x0s[kChildren], y0s[kChildren];
    Tape* kids[kChildren];
    for (int j = 0; j < m; ++j) x0s[j] = level[b + j].x0, y0s[j] = level[b + j].y0, kids[j] = &tapes[cur][b + j];
    refine_group(w, pic, w.top, parent, x0s, y0s, m, size, kids);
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
    const int part = size / kSplit;
    for (size_t i = 0; i < level.size(); ++i) {
      if (!split[i]) continue;
      for (int q = 0; q < kChildren; ++q) {
        const int x0 = level[i].x0 + (q % kSplit) * part, y0 = level[i].y0 + (q / kSplit) * part;
        if (x0 < width && y0 < height) next.push_back({x0, y0, static_cast<uint32_t>(i)});
      }
    }
    level.swap(next);
    regroup();
    size = part;
    first = false;
    cur ^= 1;
    finished = level.empty();
    if (!finished) {
      if (tapes[cur].size() < level.size()) tapes[cur].resize(level.size());
      split.assign(level.size(), 0);
    }
    next_tile.store(0, std::memory_order_relaxed);
  };
  if (tapes[cur].size() < level.size()) tapes[cur].resize(level.size());  // (grown only: the pool keeps them)
  split.assign(level.size(), 0);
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
  for (int s = leaf; s < std::max(width, height); s *= kSplit) ++depth;
  stats->levels = depth + 1;
  for (int i = 0; i < threads; ++i) {
    const auto& w = workers[i];
    stats->tiles += w->stats.tiles;
    stats->decided += w->stats.decided;
    stats->leaves += w->stats.leaves;
    stats->pixels += w->stats.pixels;
    stats->instructions += w->stats.instructions;
    stats->groups += w->stats.groups;
    stats->leaf_tape_total += w->stats.leaf_tape_total;
    stats->interval_seconds += w->seconds;
  }
  give_back(std::move(space));
}

}  // namespace sdfray
