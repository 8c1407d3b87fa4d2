#include "sdfray/render/render.hpp"

#include <algorithm>
#include <atomic>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>
#include <type_traits>

#if defined(__AVX512F__)
#include <immintrin.h>
#endif

#include "sdfray/check/lipschitz.hpp"
#include "sdfray/eval/gradient.hpp"
#include "sdfray/eval/jit.hpp"
#include "sdfray/eval/spatial.hpp"
#include "sdfray/render/sign_picture.hpp"

namespace sdfray {

uint8_t encode_channel(float v, float gamma) {
  v = v != v ? 0.f : std::clamp(v, 0.f, 1.f);
  if (gamma != 1.f && v > 0.f && v < 1.f) v = std::pow(v, 1.f / gamma);  // 0 and 1 stay
  return static_cast<uint8_t>(v * 255.f + 0.5f);
}

// ---- AOV names ----------------------------------------------------------------------------

namespace {
constexpr const char* kAovNames[kAovCount] = {"depth", "normal", "steps", "reason", "material", "f", "color"};
}

const char* aov_name(Aov a) { return kAovNames[static_cast<int>(a)]; }

std::optional<Aov> aov_from_name(std::string_view name) {
  for (int i = 0; i < kAovCount; ++i)
    if (name == kAovNames[i]) return static_cast<Aov>(i);
  return std::nullopt;
}

// ---- camera --------------------------------------------------------------------------------

CameraRays::CameraRays(const Camera& c, int w, int h) : eye(c.eye), width(w), height(h) {
  forward = normalize(c.target - c.eye);
  right = normalize(cross(c.up, forward));
  up = cross(forward, right);
  tan_half_fov = std::tan(0.5f * c.fov);
  aspect = static_cast<float>(w) / static_cast<float>(h);
}

// ---- marching ------------------------------------------------------------------------------

namespace {

inline bool is_hit(float f, const RenderSettings& s) {
  return s.hit == HitTest::Abs ? std::fabs(f) < s.epsilon : f < s.epsilon;
}

}  // namespace

MarchResult march_traced(PointEvaluator& field, vec3 o, vec3 d, float tmax, const RenderSettings& s,
                         std::vector<MarchStep>* trace) {
  // Thesis ch. 3: p_n = o + d t_n, t_n = t_{n-1} + k f(p_{n-1}); stop on a hit (|f| < epsilon),
  // on t >= max distance, or after max_steps evaluations. Misses report t = tmax.
  // march "overrelaxed" (Keinert et al. 2014, sec. 3.1): steps of omega * k * f; when the
  // spheres of two successive points do not overlap, the step overshot: go back to the last
  // point and continue with omega = 1.
  MarchResult r;
  float t = 0.f;
  float omega = s.march == MarchMethod::Overrelaxed ? s.omega : 1.f;
  float prev_f = 0.f, prev_step = 0.f;
  for (int i = 0; i < s.max_steps; ++i) {
    vec3 p = o + d * t;
    float f = field.eval(p);
    r.steps = i + 1;
    r.f = f;
    if (trace) trace->push_back({p, t, f});
    if (omega > 1.f && std::fabs(f) + std::fabs(prev_f) < prev_step) {
      t -= prev_step;
      prev_step = prev_f * s.relaxation;
      t += prev_step;
      omega = 1.f;
      continue;
    }
    if (is_hit(f, s)) {
      r.t = t;
      r.reason = Termination::Hit;
      return r;
    }
    prev_f = f;
    prev_step = f * s.relaxation * omega;
    t += prev_step;
    if (t >= tmax) {
      r.t = tmax;
      r.reason = Termination::MaxDistance;
      return r;
    }
  }
  r.t = tmax;
  r.reason = Termination::MaxSteps;
  return r;
}

MarchResult march(PointEvaluator& field, vec3 o, vec3 d, float tmax, const RenderSettings& s) {
  return march_traced(field, o, d, tmax, s, nullptr);
}

namespace {

// The plane point a 2D picture samples at picture coordinates (px, py) (pixels from the
// top-left corner, y down). One compiled body for every caller, so that every path (the packets,
// the sign pictures' tiles) samples the same floats whatever the compiler contracts inline.
[[gnu::noinline]] float plane_x(const Scene& scene, float px) {
  const float aspect = static_cast<float>(scene.render.width) / scene.render.height;
  return scene.view.center.x + (px / scene.render.width - 0.5f) * scene.view.size * aspect;
}
[[gnu::noinline]] float plane_y(const Scene& scene, float py) {
  return scene.view.center.y + (0.5f - py / scene.render.height) * scene.view.size;
}

// The field as the packets see it: the whole tape through one batch evaluator, or, with a
// spatial index, each lane's cell tape (lanes that share a tape are evaluated together).
class PacketField {
 public:
  // `kernel`: the whole tape's compiled code, or null.
  PacketField(const Tape& tape, const SpatialField* spatial, const JitKernel* kernel)
      : full_(tape), whole_(&tape), spatial_(spatial) {
    full_.use_kernel(kernel);
  }
  void use_kernel(const JitKernel* kernel) { full_.use_kernel(kernel); }
  // A box around the shape (its bounds, padded) or null: rays outside it that do not meet it
  // meet nothing.
  void set_cull(const Bounds* box) { cull_ = box; }
  const Bounds* cull() const { return cull_; }
  // Boxes where the field lies above epsilon (free_boxes), or null: the dense marcher ends a
  // ray there when its end lies in the same box.
  void set_free(const FreeBoxes* boxes) { free_ = boxes; }
  const FreeBoxes* free_boxes() const { return free_; }

  void eval(const float* x, const float* y, const float* z, int n, float* out) { run(x, y, z, n, out, nullptr); }
  // eval() for arrays whose lanes past n, up to the next multiple of 16, hold copies of lane 0
  // (and out room for them): without an index, the whole tape reads them in place.
  void eval_padded(const float* x, const float* y, const float* z, int n, float* out) {
    if (spatial_ || n <= 0) return run(x, y, z, n, out, nullptr);
    count_whole(n);
    full_.eval_blocks(x, y, z, (n + 15) / 16, out);
  }
  // The same with each lane's tape id already looked up (SpatialField::probe).
  void eval_ids(const float* x, const float* y, const float* z, const uint32_t* ids, int n, float* out) {
    if (n > 0) grouped(x, y, z, ids, n, out, nullptr);
  }
  void eval_material(const float* x, const float* y, const float* z, int n, float* out, MaterialSample* m) {
    run(x, y, z, n, out, m);
  }
  const SpatialField* spatial() const { return spatial_; }
  uint64_t tape_instructions = 0;  // instructions run, summed over lane groups (for --stats)
  uint64_t groups = 0, lanes = 0;
  bool portable_marching = false;  // RenderOptions::portable_marching

 private:
  static constexpr int L = BatchEvaluator::kLanes;
  void one(uint32_t id, const float* x, const float* y, const float* z, int n, float* out, MaterialSample* m) {
    ++groups;
    lanes += static_cast<uint64_t>(n);
    if (id == 0) {
      // (Counted as run: values alone without the tags, as for the cells' tapes below.)
      tape_instructions += m ? spatial_->tape(0).code.size() : spatial_->value_tape(0).code.size();
      if (m) full_.eval_material(x, y, z, n, out, m);
      else full_.eval(x, y, z, n, out);
      return;
    }
    const Tape& t = m ? spatial_->tape(id) : spatial_->value_tape(id);
    tape_instructions += t.code.size();
    if (m) runner_.eval_material(t, x, y, z, n, out, m);
    else if (const SphereChain* c = spatial_->chain(id)) run_chain(t, *c, spatial_->chain_dist3(), x, y, z, n, out);
    else runner_.eval(t, x, y, z, n, out);
  }

  void run(const float* x, const float* y, const float* z, int n, float* out, MaterialSample* m) {
    if (n <= 0) return;
    if (!spatial_) {
      count_whole(n);
      if (m) full_.eval_material(x, y, z, n, out, m);
      else full_.eval(x, y, z, n, out);
      return;
    }
    uint32_t ids[L];
    for (int i = 0; i < n; ++i) ids[i] = spatial_->tape_at(x[i], y[i], z[i]);
    grouped(x, y, z, ids, n, out, m);
  }
  // Counted as one() counts a group (without an index, every call is one of the whole tape).
  void count_whole(int n) {
    ++groups;
    lanes += static_cast<uint64_t>(n);
    tape_instructions += whole_->code.size();
  }
  // Lanes grouped by tape, the groups in order of first appearance, each group's lanes in
  // order: a small open-addressed table numbers the distinct ids, and a counting sort
  // gathers the lanes (scanning the lanes once per group had cost 7 % of a render).
  void grouped(const float* x, const float* y, const float* z, const uint32_t* ids, int n, float* out,
               MaterialSample* m) {
    uint32_t differ = 0;  // (bits or'ed, not a test per lane: the loop vectorises)
    for (int i = 1; i < n; ++i) differ |= ids[i] ^ ids[0];
    if (differ == 0) return one(ids[0], x, y, z, n, out, m);
    // The table's entries are valid in the call that stamped them (no clearing per call), and
    // a lane with its neighbour's id (as lanes in one cell are) takes its group unhashed.
    if (++epoch_ == 0) {
      std::fill(std::begin(stamp_), std::end(stamp_), 0u);
      epoch_ = 1;
    }
#if defined(__AVX512F__)
    if (!m && !portable_marching) return grouped_by_masks(x, y, z, ids, n, out);
#endif
    uint32_t gid[L];
    uint16_t group[L];
    int count[L + 1], ng = 0;
    count[0] = 0;
    for (int i = 0; i < n; ++i) {
      const uint32_t id = ids[i];
      if (i > 0 && id == ids[i - 1]) {
        group[i] = group[i - 1];
      } else {
        uint32_t h = (id * 2654435761u) >> (32 - std::countr_zero(static_cast<unsigned>(kTable)));
        while (stamp_[h] == epoch_ && gid[slot_of_[h]] != id) h = (h + 1) & (kTable - 1);
        if (stamp_[h] != epoch_) {
          stamp_[h] = epoch_;
          slot_of_[h] = static_cast<uint16_t>(ng);
          count[ng + 1] = 0;
          gid[ng++] = id;
        }
        group[i] = slot_of_[h];
      }
      ++count[group[i] + 1];
    }
    for (int g = 0; g < ng; ++g) count[g + 1] += count[g];  // count[g]: group g's first place
    int lane[L], place[L];
    for (int g = 0; g < ng; ++g) place[g] = count[g];
    for (int i = 0; i < n; ++i) lane[place[group[i]]++] = i;
    // The lanes gathered in their groups' order, each group's at count[g]; the values and
    // materials come back in the same places.
    alignas(64) float gx[L], gy[L], gz[L], gf[L];
    MaterialSample* gm = group_materials_;
    for (int k = 0; k < n; ++k) {
      const int j = lane[k];
      gx[k] = x[j], gy[k] = y[j], gz[k] = z[j];
    }
    run_groups(ng, gid, count, gx, gy, gz, gf, m ? gm : nullptr);
    for (int k = 0; k < n; ++k) {
      out[lane[k]] = gf[k];
      if (m) m[lane[k]] = gm[k];
    }
  }
#if defined(__AVX512F__)
  // grouped() for values alone, sixteen lanes at a time: the distinct ids from where the
  // lanes' id changes (hashed as grouped() hashes them), each group's lanes as masks of
  // blocks of sixteen, gathered by compress and their values put back by expand (grouped()'s
  // loops lane by lane, each waiting on the store before it, had cost a tenth of a render).
  // The same groups in the same order, each group's lanes in order.
  void grouped_by_masks(const float* x, const float* y, const float* z, const uint32_t* ids, int n, float* out) {
    constexpr int B = L / 16;
    const int nb = (n + 15) / 16;
    auto valid = [&](int b) {
      const int left = n - 16 * b;
      return left >= 16 ? static_cast<__mmask16>(0xffff) : static_cast<__mmask16>((1u << left) - 1u);
    };
    uint32_t gid[L];
    int ng = 0;
    __m512i before = _mm512_setzero_si512();  // the block before's ids
    for (int b = 0; b < nb; ++b) {
      const __mmask16 v = valid(b);
      const __m512i cur = _mm512_maskz_loadu_epi32(v, ids + 16 * b);
      // Each lane's neighbour: the lane before, lane 0's the block before's last lane (none
      // for the first block).
      const __mmask16 has_prev = b == 0 ? static_cast<__mmask16>(v & ~1u) : v;
      const __m512i prev = _mm512_maskz_alignr_epi32(static_cast<__mmask16>(0xffff), cur, before, 15);
      before = cur;
      unsigned starts = _mm512_mask_cmpneq_epi32_mask(has_prev, cur, prev) | (v & ~has_prev);
      for (; starts; starts &= starts - 1) {
        const uint32_t id = ids[16 * b + std::countr_zero(starts)];
        uint32_t h = (id * 2654435761u) >> (32 - std::countr_zero(static_cast<unsigned>(kTable)));
        while (stamp_[h] == epoch_ && gid[slot_of_[h]] != id) h = (h + 1) & (kTable - 1);
        if (stamp_[h] != epoch_) {
          stamp_[h] = epoch_;
          slot_of_[h] = static_cast<uint16_t>(ng);
          gid[ng++] = id;
        }
      }
    }
    __mmask16 mask[L][B];
    int count[L + 1];
    count[0] = 0;
    alignas(64) float gx[L], gy[L], gz[L], gf[L];
    __m512 bx[B], by[B], bz[B];
    for (int b = 0; b < nb; ++b) {
      const __mmask16 v = valid(b);
      bx[b] = _mm512_maskz_loadu_ps(v, x + 16 * b);
      by[b] = _mm512_maskz_loadu_ps(v, y + 16 * b);
      bz[b] = _mm512_maskz_loadu_ps(v, z + 16 * b);
    }
    for (int g = 0; g < ng; ++g) {
      const __m512i want = _mm512_set1_epi32(static_cast<int>(gid[g]));
      int at = count[g];
      for (int b = 0; b < nb; ++b) {
        const __mmask16 k = _mm512_mask_cmpeq_epi32_mask(valid(b), _mm512_maskz_loadu_epi32(valid(b), ids + 16 * b), want);
        mask[g][b] = k;
        _mm512_mask_compressstoreu_ps(gx + at, k, bx[b]);
        _mm512_mask_compressstoreu_ps(gy + at, k, by[b]);
        _mm512_mask_compressstoreu_ps(gz + at, k, bz[b]);
        at += std::popcount(static_cast<unsigned>(k));
      }
      count[g + 1] = at;
    }
    run_groups(ng, gid, count, gx, gy, gz, gf, nullptr);
    for (int g = 0; g < ng; ++g) {
      int at = count[g];
      for (int b = 0; b < nb; ++b) {
        const __mmask16 k = mask[g][b];
        if (k == 0) continue;
        _mm512_mask_storeu_ps(out + 16 * b, k, _mm512_mask_expandloadu_ps(_mm512_setzero_ps(), k, gf + at));
        at += std::popcount(static_cast<unsigned>(k));
      }
    }
  }
#endif
  // The ng groups of grouped(), group g's `count[g + 1] - count[g]` lanes from count[g] of
  // (x, y, z), tape gid[g], its values into out (and materials into mats, when given) at
  // the same places. Small groups whose tapes are chains of smooth unions run two by two
  // (run_chain_pair): one waits for the next (each group's values have their own places, so
  // the order of the groups does not matter).
  void run_groups(int ng, const uint32_t* gid, const int* count, const float* x, const float* y, const float* z,
                  float* out, MaterialSample* mats) {
    int waiting = -1;
    for (int g = 0; g < ng; ++g) {
      const int first = count[g], size = count[g + 1] - first;
      if (!mats && pairs(gid[g], size)) {
        if (waiting < 0) {
          waiting = g;
          continue;
        }
        pair(gid[waiting], gid[g], count[waiting], count[waiting + 1] - count[waiting], first, size, x, y, z, out);
        waiting = -1;
        continue;
      }
      one(gid[g], x + first, y + first, z + first, size, out + first, mats ? mats + first : nullptr);
    }
    if (waiting >= 0) {
      const int first = count[waiting];
      one(gid[waiting], x + first, y + first, z + first, count[waiting + 1] - first, out + first, nullptr);
    }
  }
  // Whether group `id` of `size` lanes runs in pairs (chain_pairs).
  bool pairs(uint32_t id, int size) const {
    if (id == 0) return false;
    const SphereChain* c = spatial_->chain(id);
    return c && chain_pairs(*c, size);
  }
  // run_chain_pair for groups a (`na` lanes from `fa`) and b (`nb` from `fb`) of grouped(),
  // both of which pairs() takes.
  void pair(uint32_t a, uint32_t b, int fa, int na, int fb, int nb, const float* x, const float* y, const float* z,
            float* out) {
    const Tape& ta = spatial_->value_tape(a);
    const Tape& tb = spatial_->value_tape(b);
    run_chain_pair(ta, *spatial_->chain(a), x + fa, y + fa, z + fa, na, out + fa, tb, *spatial_->chain(b), x + fb,
                   y + fb, z + fb, nb, out + fb, spatial_->chain_dist3());
    groups += 2;
    lanes += static_cast<uint64_t>(na + nb);
    tape_instructions += ta.code.size() + tb.code.size();
  }

  static constexpr int kTable = 2 * L;  // at least twice the lanes: probes stay short
  static_assert(L < 65535);              // group numbers fit 16 bits
  BatchEvaluator full_;
  const Tape* whole_;
  const SpatialField* spatial_;
  const Bounds* cull_ = nullptr;
  const FreeBoxes* free_ = nullptr;
  // grouped()'s workspace: an open-addressed table from tape id to group, valid where its
  // stamp is the call's epoch, and a group's materials.
  uint32_t stamp_[kTable] = {}, epoch_ = 0;
  uint16_t slot_of_[kTable];
  MaterialSample group_materials_[L];
  TapeRunner runner_;
};

// Where the ray from p along d enters the box: -1 when p is inside it, infinity when the ray
// does not meet it ahead, else the distance to the entry (slabs, faces counted in).
[[gnu::always_inline]] inline float box_entry(const Bounds& b, vec3 p, vec3 d) {
  if (p.x >= b.lo.x && p.x <= b.hi.x && p.y >= b.lo.y && p.y <= b.hi.y && p.z >= b.lo.z && p.z <= b.hi.z)
    return -1.f;
  constexpr float kMiss = std::numeric_limits<float>::infinity();
  float t0 = 0.f, t1 = kMiss;
  for (int a = 0; a < 3; ++a) {
    if (d[a] == 0.f) {
      if (p[a] < b.lo[a] || p[a] > b.hi[a]) return kMiss;
      continue;
    }
    float ta = (b.lo[a] - p[a]) / d[a], tb = (b.hi[a] - p[a]) / d[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (!(t0 <= t1)) return kMiss;
  }
  return t0;
}

// The packet marchers: the same steps as march(), for up to kLanes rays at once.
//
// With `penumbra`, the rays are shadow rays: penumbra[i] receives the light's visibility in
// [0, 1] by Quilez's improved soft-shadow estimate (2018): at each step the closest approach to
// the occluder is estimated from two consecutive distances, and the visibility is the smallest
// k * (that distance) / (distance along the ray) seen; a hit gives 0.
//
// The packing of a marcher's rays after some ended: the ended rays' slots among the first
// `alive` take the live rays from the end (move(from, to)), so that only as many rays move
// as ended since the last packing, not every ray behind the first that ended. The order of
// the slots does not matter: each lane's arithmetic is its own. Returns the new count.
template <class Move>
int fill_holes(const uint8_t* done, int count, int alive, Move move) {
  int j = count;
  for (int k = 0; k < alive; ++k) {
    if (!done[k]) continue;
    do --j;
    while (done[j]);
    move(j, k);
  }
  return alive;
}

// march_dense: every live ray is evaluated in every round (no cells to cross), with the rays'
// state in arrays packed in the order the rays are evaluated, updated by one branch-free loop
// the compiler vectorises. Rays that end stay in place (their lanes still evaluated, their
// results kept) until leaving drops a whole block of 16 lanes; then the packet is packed again.
void march_dense(PacketField& be, int n, const vec3* o, const vec3* d, const float* tmax,
                 const RenderSettings& s, MarchResult* out, float* penumbra) {
  constexpr int L = BatchEvaluator::kLanes;
  alignas(64) float ox[L], oy[L], oz[L], dx[L], dy[L], dz[L], tm[L], t[L], omega[L], lf[L], ls[L], prev[L], pen[L];
  alignas(64) float x[L], y[L], z[L], f[L];
  alignas(64) int32_t state[L];  // 0: live, else 1 + Termination
  int id[L];
  alignas(64) uint8_t done[L], ended[L + 8] = {};
  // free_t[k]: from this distance on, ray k's point lies in a free box (FreeBoxes) that its
  // end lies in too (infinity: never).
  alignas(64) float free_t[L];
  const float omega0 = s.march == MarchMethod::Overrelaxed ? s.omega : 1.f;
  // A ray whose point and end lie in one free box meets nothing on the rest of its way: it
  // ends there as at max distance. Over-relaxed, the point it would step back to must lie
  // in the box too. Not for soft shadows, whose penumbra reads the field all the way.
  const FreeBoxes* free = penumbra ? nullptr : be.free_boxes();
  for (int k = 0; k < n; ++k) {
    id[k] = k;
    done[k] = 0;
    ox[k] = o[k].x, oy[k] = o[k].y, oz[k] = o[k].z;
    dx[k] = d[k].x, dy[k] = d[k].y, dz[k] = d[k].z;
    tm[k] = tmax[k], t[k] = 0.f, omega[k] = omega0, lf[k] = 0.f, ls[k] = 0.f, prev[k] = 1e20f, pen[k] = 1.f;
    out[k] = MarchResult{};
  }
  if (free) free->entries(n, ox, oy, oz, dx, dy, dz, tm, free_t);
  else std::fill(free_t, free_t + n, std::numeric_limits<float>::infinity());
  const float relax = s.relaxation, eps = s.epsilon, softness = s.shadow_softness;
  const bool abs_hit = s.hit == HitTest::Abs, soft = penumbra != nullptr, over_relaxed = omega0 > 1.f;
  constexpr int32_t kLive = 0, kHit = 1 + static_cast<int32_t>(Termination::Hit),
                    kFar = 1 + static_cast<int32_t>(Termination::MaxDistance),
                    kSpent = 1 + static_cast<int32_t>(Termination::MaxSteps);
  int count = n, alive = n;
  // Whether every ray's first point, fma(d, 0, o), is bit for bit the first ray's: the same
  // origin, each coordinate of it non-zero or +0 (-0 + d * 0 rounds to +0 or -0 with d's sign).
  bool same_start = n > 1;
  for (int a = 0; a < 3 && same_start; ++a) {
    const float* oa = a == 0 ? ox : a == 1 ? oy : oz;
    const uint32_t bits = std::bit_cast<uint32_t>(oa[0]);
    if (bits == 0x80000000u) same_start = false;
    for (int k = 1; k < n && same_start; ++k) same_start = std::bit_cast<uint32_t>(oa[k]) == bits;
  }
  for (int round = 0; round < s.max_steps && alive > 0; ++round) {
    for (int k = 0; k < count; ++k) {
      x[k] = std::fma(dx[k], t[k], ox[k]);
      y[k] = std::fma(dy[k], t[k], oy[k]);
      z[k] = std::fma(dz[k], t[k], oz[k]);
    }
    for (int k = count; k < ((count + 15) & ~15); ++k) x[k] = x[0], y[k] = y[0], z[k] = z[0];
    if (round == 0 && same_start) {
      // Every ray's first point is the same (a camera's rays from the eye): one block.
      be.eval_padded(x, y, z, 1, f);
      std::fill(f + 1, f + count, f[0]);
    } else {
      be.eval_padded(x, y, z, count, f);
    }
    const int32_t out_of_steps = round + 1 >= s.max_steps ? kSpent : kLive;
    // Every load unconditional and the tests combined bitwise, so that the loop has no
    // control flow and vectorises without masked loads (AVX2 as well as AVX-512).
    // `kOver`: over-relaxed steps (omega > 1) that may overshoot; without them every lane's
    // omega stays omega0 and the last step and value are not needed, so the loop is shorter.
    auto update = [&](auto soft_c, auto over_c) {
      constexpr bool kSoft = decltype(soft_c)::value, kOver = decltype(over_c)::value;
      for (int k = 0; k < count; ++k) {
        const float fk = f[k], tk = t[k];
        const float om = kOver ? omega[k] : omega0;
        const float lfk = kOver ? lf[k] : 0.f, lsk = kOver ? ls[k] : 0.f;
        // An over-relaxed step that overshot: back to the last point, a plain step from there.
        const bool over = kOver && ((om > 1.f) & (std::fabs(fk) + std::fabs(lfk) < lsk));
        const bool near = (abs_hit & (std::fabs(fk) < eps)) | (!abs_hit & (fk < eps));
        const bool hit = !over & near;
        if constexpr (kSoft) {
          const float h = fk, pv = prev[k], pk = pen[k];
          const float yy = h * h / (2.f * pv);
          const float dd = std::sqrt(std::max(h * h - yy * yy, 0.f));
          const float p = std::min(pk, softness * dd / std::max(1e-6f, tk - yy));
          pen[k] = hit ? 0.f : over ? pk : p;
          prev[k] = (hit | over) ? pv : h;
        }
        // Both sides of each choice computed first (a float operation under a condition
        // would be a branch: it might trap).
        const float back_step = lfk * relax, next_step = fk * relax * om, back = tk - lsk;
        const float step = over ? back_step : next_step;
        const float tn = (over ? back : tk) + step;
        // Past max distance, or in a free box (from where it meets nothing).
        const bool beyond = (tn >= tm[k]) | ((kOver ? back : tk) >= free_t[k]);
        const bool forward = !over;
        const int32_t far_or = (forward & beyond) ? kFar : out_of_steps;
        state[k] = hit ? kHit : far_or;
        t[k] = hit ? tk : tn;
        if constexpr (kOver) {
          ls[k] = step;
          lf[k] = over ? lfk : fk;
          omega[k] = over ? 1.f : om;
        }
      }
    };
    if (soft) {
      if (over_relaxed) update(std::true_type{}, std::true_type{});
      else update(std::true_type{}, std::false_type{});
    } else {
      if (over_relaxed) update(std::false_type{}, std::true_type{});
      else update(std::false_type{}, std::false_type{});
    }
    // The rays that ended in this round, found eight lanes at a time.
    int left = 0;
    for (int k = 0; k < count; ++k) {
      const uint8_t e = static_cast<uint8_t>(state[k] != kLive) & static_cast<uint8_t>(done[k] ^ 1u);
      ended[k] = e;
      left += e;
    }
    for (int k = count; k < ((count + 7) & ~7); ++k) ended[k] = 0;
    for (int k0 = 0; left > 0 && k0 < count; k0 += 8) {
      uint64_t w;
      std::memcpy(&w, ended + k0, 8);
      while (w) {
        const int k = k0 + (std::countr_zero(w) >> 3);
        w &= w - 1;  // each byte is 0 or 1: this clears the lowest one
        done[k] = 1;
        MarchResult& r = out[id[k]];
        r.steps = round + 1;
        r.f = f[k];
        r.reason = static_cast<Termination>(state[k] - 1);
        r.t = state[k] == kHit ? t[k] : tm[k];
        if (soft) penumbra[id[k]] = pen[k];
        // Its lane is still evaluated until the packet is packed again: at its origin from
        // now on (a ray past max distance would otherwise run off towards infinity, where
        // sin and cos take the C library's slow path for its whole block).
        dx[k] = dy[k] = dz[k] = 0.f;
      }
    }
    alive -= left;
    if (left == 0 || (alive + 15) / 16 == (count + 15) / 16) continue;
    count = fill_holes(done, count, alive, [&](int j, int k) {
      id[k] = id[j], done[k] = 0;
      ox[k] = ox[j], oy[k] = oy[j], oz[k] = oz[j], dx[k] = dx[j], dy[k] = dy[j], dz[k] = dz[j];
      tm[k] = tm[j], t[k] = t[j], omega[k] = omega[j], lf[k] = lf[j], ls[k] = ls[j];
      prev[k] = prev[j], pen[k] = pen[j], free_t[k] = free_t[j];
    });
  }
  for (int k = 0; k < count; ++k)  // only with max_steps 0: no evaluation at all
    if (!done[k] && s.max_steps <= 0) out[id[k]].t = tm[k], out[id[k]].reason = Termination::MaxSteps;
}

// march_packet: march_dense, or, where a spatial index has empty cells, rays that cross
// them in one step each.
//
// The rays' state is in arrays by slot, as in march_dense. Each round, one pass the compiler
// vectorises finds every ray's point, the index's batch probe (SpatialField::probe_inner_many)
// gives its cell, and a second pass moves the rays in empty cells to the cells' exits. Only
// the rays left over go one by one: those to evaluate (packed for the evaluator), those that
// ended, and those the inner grid does not serve (outside it, or before the shape's box).
// Rays that end keep their slots, no longer counted, until leaving frees a whole block of 16
// slots; then the packet is packed again.
//
// `start` (with an index that has empty cells, without a penumbra): where each ray starts,
// a distance along it before which it meets nothing (Worker::cone_starts); at its max
// distance, the ray ends there unevaluated.
void march_packet(PacketField& be, int n, const vec3* o, const vec3* d, const float* tmax,
                  const RenderSettings& s, MarchResult* out, float* penumbra = nullptr,
                  const float* start = nullptr) {
  // With a spatial index, cells known to hold no surface (nor any point within epsilon of
  // one) are crossed without evaluating: the ray moves to the cell's exit in one step. Soft
  // shadows need the field along the way, so they do not skip.
  const SpatialField* sp = be.spatial();
  const Bounds* cull = be.cull();
  if (!sp || penumbra || (!sp->has_empty_cells() && !cull)) return march_dense(be, n, o, d, tmax, s, out, penumbra);
  // Outside the shape's box (padded well beyond its bounds) there is no surface: a ray out
  // there jumps to where it enters the box, a little inside, or ends if it never does.
  // (A ten-thousandth of the box, and more than the rounding of points far from the origin.)
  const float box_nudge =
      cull ? std::max(1e-4f * std::min({cull->hi.x - cull->lo.x, cull->hi.y - cull->lo.y, cull->hi.z - cull->lo.z}),
                      1e-6f * std::max({std::fabs(cull->lo.x), std::fabs(cull->lo.y), std::fabs(cull->lo.z),
                                        std::fabs(cull->hi.x), std::fabs(cull->hi.y), std::fabs(cull->hi.z)}))
           : 0.f;
  constexpr int L = BatchEvaluator::kLanes;
  // By slot: the ray (id), its origin, direction, the direction's inverse as the index takes
  // it, max distance, distance so far, and the over-relaxation's state.
  alignas(64) float ox[L], oy[L], oz[L], dx[L], dy[L], dz[L], vx[L], vy[L], vz[L], tm[L], t[L], omega[L], lf[L], ls[L];
  alignas(64) float x[L], y[L], z[L], exit[L];
  alignas(64) uint32_t cell[L];
  alignas(64) uint8_t done[L], todo[L + 8] = {};
  alignas(64) int id[L], evals[L], counted[L];  // evaluations, and those against max_steps
  alignas(64) float lastf[L];                     // the field at the last point evaluated
  const float omega0 = s.march == MarchMethod::Overrelaxed ? s.omega : 1.f;
  // Only the rays that start before their max distance take slots (the others end there,
  // unevaluated: on molecule.json three packets in four hold no other).
  int count = 0;
  for (int r = 0; r < n; ++r) {
    out[r] = MarchResult{};
    if (start && start[r] >= tmax[r]) {
      out[r].t = tmax[r];
      out[r].reason = Termination::MaxDistance;
      out[r].f = std::numeric_limits<float>::infinity();  // never evaluated
      continue;
    }
    const int k = count++;
    id[k] = r;
    ox[k] = o[r].x, oy[k] = o[r].y, oz[k] = o[r].z;
    dx[k] = d[r].x, dy[k] = d[r].y, dz[k] = d[r].z;
    const vec3 inv = sp->inverse(d[r]);
    vx[k] = inv.x, vy[k] = inv.y, vz[k] = inv.z;
    tm[k] = tmax[r], t[k] = start ? start[r] : 0.f, omega[k] = omega0, lf[k] = 0.f, ls[k] = 0.f;
    evals[k] = counted[k] = 0;
    done[k] = 0;
  }
  // A point the inner grid serves is in the box when the grid lies in it (as it does when
  // the grid was cut to the box): the batch probe first, the box test only for the points it
  // does not serve. Otherwise (a grid wider than the box) the box test comes first, for every
  // point.
  const Bounds grid = sp->inner_region();
  const bool grid_in_box = cull && cull->lo.x <= grid.lo.x && cull->lo.y <= grid.lo.y && cull->lo.z <= grid.lo.z &&
                           grid.hi.x <= cull->hi.x && grid.hi.y <= cull->hi.y && grid.hi.z <= cull->hi.z;
  const bool batch_probe = grid_in_box || !cull;
  // Each ray has max_steps evaluations; crossings are not counted (a ray crosses at most a few
  // thousand cells, the bound on the rounds).
  alignas(64) float px[L], py[L], pz[L], f[L];
  alignas(64) int eval_slot[L];
  alignas(64) uint32_t eval_id[L];
  // (The vector rounds': per block of sixteen slots, those evaluated in their cells, the
  // blocks, and how many of the lanes evaluated come first in the slots' order.)
  [[maybe_unused]] uint16_t in_cells[L / 16];
  [[maybe_unused]] int nb_cell = 0, ne_cells = 0;
  // A ray's result is written when it ends: at t, for the reason, with its evaluations and
  // the last value (infinity: never evaluated).
  auto finish = [&](int k, float at, Termination why) {
    MarchResult& r = out[id[k]];
    r.t = at;
    r.reason = why;
    r.steps = evals[k];
    r.f = evals[k] == 0 ? std::numeric_limits<float>::infinity() : lastf[k];
    done[k] = 1;
  };
  auto end = [&](int k, Termination why) { finish(k, tm[k], why); };
#if defined(__AVX512F__)
  // Plain steps (no over-relaxation): the rounds' bookkeeping lane by lane in 512-bit
  // registers, the lanes to evaluate gathered by compress, their results applied by masks
  // (the same arithmetic as the loops below, so the same floats and the same ends).
  const bool vector_rounds = omega0 == 1.f && !be.portable_marching;
#endif
  int alive = count;
  const int rounds = s.max_steps + 4096;
  for (int round = 0; round < rounds && alive > 0; ++round) {
    for (int k = 0; k < count; ++k) {
      x[k] = ox[k] + dx[k] * t[k];
      y[k] = oy[k] + dy[k] * t[k];
      z[k] = oz[k] + dz[k] * t[k];
    }
    if (batch_probe) {
      sp->probe_inner_many(count, x, y, z, vx, vy, vz, exit, cell);
    } else {
      for (int k = 0; k < count; ++k) exit[k] = SpatialField::kNotServed;
    }
    // The rays in empty cells cross them; what is left to do one by one is marked in todo.
    for (int k = 0; k < count; ++k) {
      const bool cross = exit[k] >= 0.f;
      const float tn = t[k] + exit[k];
      t[k] = cross ? tn : t[k];
      lf[k] = cross ? 0.f : lf[k];
      ls[k] = cross ? 0.f : ls[k];
      omega[k] = cross ? omega0 : omega[k];
      todo[k] = static_cast<uint8_t>(done[k] ^ 1u) & static_cast<uint8_t>(!cross | (tn >= tm[k]));
    }
    int ne = 0;
    // Lane k to do one by one: evaluated in its cell (its point and tape appended to the
    // lanes to evaluate), or crossed or ended by the shape's box, or ended past its max
    // distance.
    auto serve = [&](int k) {
      float ek = exit[k];
      uint32_t tk = 0;
      if (ek == SpatialField::kNotServed) {
        const vec3 p{x[k], y[k], z[k]}, dir{dx[k], dy[k], dz[k]}, inv{vx[k], vy[k], vz[k]};
        if (cull) {
          const float enter = box_entry(*cull, p, dir);
          if (enter == std::numeric_limits<float>::infinity()) {
            // Out of the shape's box and leaving it: nothing ahead (the whole tape would be
            // evaluated out here, where no cell serves the point).
            end(k, Termination::MaxDistance);
            return;
          }
          if (enter >= 0.f) ek = enter + box_nudge;  // crossed like an empty cell
          else ek = sp->probe(p, dir, inv, &tk);
        } else {
          ek = sp->probe(p, dir, inv, &tk);
        }
        if (ek >= 0.f) {
          t[k] += ek;
          lf[k] = ls[k] = 0.f;
          omega[k] = omega0;
          if (t[k] >= tm[k]) end(k, Termination::MaxDistance);
          return;
        }
      } else if (ek >= 0.f) {  // crossed past max distance
        end(k, Termination::MaxDistance);
        return;
      } else {
        tk = sp->cell_tape(cell[k]);
      }
      eval_slot[ne] = k;
      eval_id[ne] = tk;
      px[ne] = x[k], py[ne] = y[k], pz[ne] = z[k];
      ++ne;
    };
#if defined(__AVX512F__)
    if (vector_rounds) {
      // The lanes in cells to evaluate (exit -1) gathered sixteen at a time; the others to do
      // (outside the inner grid, or crossed past their max distance) served one by one after.
      alignas(64) uint32_t ecell[L];
      alignas(64) int others[L];
      int no = 0;
      nb_cell = (count + 15) / 16;
      const __m512i iota = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
      for (int k0 = 0; k0 < count; k0 += 16) {
        const int left = count - k0;
        const __mmask16 valid = left >= 16 ? static_cast<__mmask16>(0xffff) : static_cast<__mmask16>((1u << left) - 1u);
        // (The sixteen bytes widened to words: a test of bytes would need AVX-512 BW.)
        const __m512i td =
            _mm512_maskz_cvtepu8_epi32(static_cast<__mmask16>(0xffff), _mm_loadu_si128(reinterpret_cast<const __m128i*>(todo + k0)));
        const __mmask16 want = _mm512_mask_test_epi32_mask(valid, td, td);
        in_cells[k0 / 16] = 0;
        if (want == 0) continue;
        const __m512 ex = _mm512_load_ps(exit + k0);
        const __mmask16 in_cell = _mm512_mask_cmp_ps_mask(want, ex, _mm512_set1_ps(-1.f), _CMP_EQ_OQ);
        in_cells[k0 / 16] = in_cell;
        const __m512i slot = _mm512_add_epi32(iota, _mm512_set1_epi32(k0));
        _mm512_mask_compressstoreu_epi32(eval_slot + ne, in_cell, slot);
        _mm512_mask_compressstoreu_ps(px + ne, in_cell, _mm512_load_ps(x + k0));
        _mm512_mask_compressstoreu_ps(py + ne, in_cell, _mm512_load_ps(y + k0));
        _mm512_mask_compressstoreu_ps(pz + ne, in_cell, _mm512_load_ps(z + k0));
        _mm512_mask_compressstoreu_epi32(ecell + ne, in_cell, _mm512_load_si512(cell + k0));
        _mm512_mask_compressstoreu_epi32(others + no, static_cast<__mmask16>(want & ~in_cell), slot);
        ne += std::popcount(static_cast<unsigned>(in_cell));
        no += std::popcount(static_cast<unsigned>(want & ~in_cell));
      }
      for (int j = 0; j < ne; ++j) eval_id[j] = sp->cell_tape(ecell[j]);
      ne_cells = ne;
      for (int j = 0; j < no; ++j) serve(others[j]);
    } else
#endif
    {
      for (unsigned k = static_cast<unsigned>(count); k < ((static_cast<unsigned>(count) + 7u) & ~7u); ++k) todo[k] = 0;
      for (int k0 = 0; k0 < count; k0 += 8) {
        uint64_t w;
        std::memcpy(&w, todo + k0, 8);
        while (w) {
          const int k = k0 + (std::countr_zero(w) >> 3);
          w &= w - 1;  // each byte is 0 or 1: this clears the lowest one
          serve(k);
        }
      }
    }
    // The evaluated lane j's result, lane by lane.
    auto result = [&](int j) {
      const int k = eval_slot[j];
      ++evals[k];
      lastf[k] = f[j];
      // A value at its cell's cap is a lower bound, a step shorter than the field's: it does
      // not spend the ray's budget of evaluations (the rounds still bound the loop).
      if (!(f[j] == sp->tape_cap(eval_id[j]))) ++counted[k];
      if (omega[k] > 1.f && std::fabs(f[j]) + std::fabs(lf[k]) < ls[k]) {
        // The over-relaxed step overshot: back to the last point, plain steps from there.
        t[k] -= ls[k];
        ls[k] = lf[k] * s.relaxation;
        t[k] += ls[k];
        omega[k] = 1.f;
      } else if (is_hit(f[j], s)) {
        finish(k, t[k], Termination::Hit);
        return;
      } else {
        lf[k] = f[j];
        ls[k] = f[j] * s.relaxation * omega[k];
        t[k] += ls[k];
        if (t[k] >= tm[k]) {
          end(k, Termination::MaxDistance);
          return;
        }
      }
      if (counted[k] >= s.max_steps) end(k, Termination::MaxSteps);
    };
    be.eval_ids(px, py, pz, eval_id, ne, f);
#if defined(__AVX512F__)
    if (vector_rounds) {
      // The loop below for plain steps (omega 1: a step is f * relaxation), for the lanes
      // evaluated in their cells sixteen slots at a time: their values (the first ne_cells of
      // the list, in the slots' order) put back in their slots by expand, each slot's state
      // updated in place, and the rays that ended finished one by one; then the others (served
      // one by one) by the loop itself.
      const float* caps = sp->tape_caps();
      const __m512 eps = _mm512_set1_ps(s.epsilon), relax = _mm512_set1_ps(s.relaxation);
      const __m512i one = _mm512_set1_epi32(1), most = _mm512_set1_epi32(s.max_steps);
      const bool abs_hit = s.hit == HitTest::Abs;
      alignas(64) float capf[L];
      for (int j0 = 0; j0 < ne_cells; j0 += 16) {
        const int left = ne_cells - j0;
        const __mmask16 m = left >= 16 ? static_cast<__mmask16>(0xffff) : static_cast<__mmask16>((1u << left) - 1u);
        const __m512i tape = _mm512_maskz_loadu_epi32(m, eval_id + j0);
        _mm512_store_ps(capf + j0, _mm512_mask_i32gather_ps(_mm512_setzero_ps(), m, tape, caps, 4));
      }
      int at = 0;
      for (int b = 0; b < nb_cell; ++b) {
        const __mmask16 m = in_cells[b];
        if (m == 0) continue;
        float* const tb = t + 16 * b;
        int* const eb = evals + 16 * b;
        int* const cb = counted + 16 * b;
        const __m512 fv = _mm512_maskz_expandloadu_ps(m, f + at);
        const __m512 cap = _mm512_maskz_expandloadu_ps(m, capf + at);
        at += std::popcount(static_cast<unsigned>(m));
        const __m512 tt = _mm512_load_ps(tb), tmv = _mm512_load_ps(tm + 16 * b);
        const __m512i ev = _mm512_mask_add_epi32(_mm512_load_si512(eb), m, _mm512_load_si512(eb), one);
        __m512i cn = _mm512_load_si512(cb);
        // (A value at its cell's cap does not spend the budget; NaN compares unequal.)
        cn = _mm512_mask_add_epi32(cn, _mm512_mask_cmp_ps_mask(m, fv, cap, _CMP_NEQ_UQ), cn, one);
        const __m512 hv = abs_hit ? _mm512_abs_ps(fv) : fv;
        const __mmask16 hit = _mm512_mask_cmp_ps_mask(m, hv, eps, _CMP_LT_OQ);
        const __mmask16 step = static_cast<__mmask16>(m & ~hit);
        const __m512 tn = _mm512_mask_add_ps(tt, step, tt, _mm512_mul_ps(fv, relax));
        const __mmask16 far = _mm512_mask_cmp_ps_mask(step, tn, tmv, _CMP_GE_OQ);
        const __mmask16 spent = _mm512_mask_cmpge_epi32_mask(static_cast<__mmask16>(step & ~far), cn, most);
        _mm512_store_si512(eb, ev);
        _mm512_store_si512(cb, cn);
        _mm512_store_ps(lastf + 16 * b, _mm512_mask_mov_ps(_mm512_load_ps(lastf + 16 * b), m, fv));
        _mm512_store_ps(tb, tn);
        for (unsigned w = hit; w; w &= w - 1) {
          const int k = 16 * b + std::countr_zero(w);
          finish(k, t[k], Termination::Hit);
        }
        for (unsigned w = far; w; w &= w - 1) end(16 * b + std::countr_zero(w), Termination::MaxDistance);
        for (unsigned w = spent; w; w &= w - 1) end(16 * b + std::countr_zero(w), Termination::MaxSteps);
      }
      for (int j = ne_cells; j < ne; ++j) result(j);
    } else
#endif
      for (int j = 0; j < ne; ++j) result(j);
    alive = 0;
    for (int k = 0; k < count; ++k) alive += done[k] ^ 1;
    if (alive == 0 || (alive + 15) / 16 == (count + 15) / 16) continue;
    count = fill_holes(done, count, alive, [&](int j, int k) {
      id[k] = id[j], done[k] = 0;
      ox[k] = ox[j], oy[k] = oy[j], oz[k] = oz[j], dx[k] = dx[j], dy[k] = dy[j], dz[k] = dz[j];
      vx[k] = vx[j], vy[k] = vy[j], vz[k] = vz[j];
      tm[k] = tm[j], t[k] = t[j], omega[k] = omega[j], lf[k] = lf[j], ls[k] = ls[j];
      evals[k] = evals[j], counted[k] = counted[j], lastf[k] = lastf[j];
    });
  }
  for (int k = 0; k < count; ++k)
    if (!done[k]) end(k, Termination::MaxSteps);
}

}  // namespace

// ---- normals -------------------------------------------------------------------------------

vec3 surface_normal(PointEvaluator& field, const Tape& tape, vec3 p, float f0, const RenderSettings& s) {
  const float h = s.normal_h;
  switch (s.normals) {
    case NormalMethod::Forward:
      // Thesis ch. 4: ((f(p + h e_i) - f(p)) / h), normalised (the 1/h cancels).
      return normalize(vec3{field.eval(p + vec3{h, 0, 0}) - f0, field.eval(p + vec3{0, h, 0}) - f0,
                            field.eval(p + vec3{0, 0, h}) - f0});
    case NormalMethod::Central:
      return normalize(vec3{field.eval(p + vec3{h, 0, 0}) - field.eval(p - vec3{h, 0, 0}),
                            field.eval(p + vec3{0, h, 0}) - field.eval(p - vec3{0, h, 0}),
                            field.eval(p + vec3{0, 0, h}) - field.eval(p - vec3{0, 0, h})});
    case NormalMethod::Tetrahedron: {
      // Four evaluations at the vertices of a tetrahedron (Quilez, "normals for an SDF").
      const vec3 k0{1, -1, -1}, k1{-1, -1, 1}, k2{-1, 1, -1}, k3{1, 1, 1};
      return normalize(k0 * field.eval(p + k0 * h) + k1 * field.eval(p + k1 * h) +
                       k2 * field.eval(p + k2 * h) + k3 * field.eval(p + k3 * h));
    }
    case NormalMethod::Exact: {
      GradientEvaluator g(tape);
      Dual d = g.eval(p);
      return normalize(d.d);
    }
  }
  return {0, 1, 0};
}

// ---- textures ------------------------------------------------------------------------------

vec2 project_uv(Projection proj, vec3 p) {
  switch (proj) {
    case Projection::Planar:
    case Projection::Triplanar:
      return {p.x, p.z};
    case Projection::Cylindrical:
      // Thesis ch. 7, with atan2 so that u covers the whole circle: 0.5 (atan(x, z)/pi + 1, y + 1).
      return {0.5f * (std::atan2(p.x, p.z) / kPi + 1.f), 0.5f * (p.y + 1.f)};
    case Projection::Spherical: {
      float r = length(p);
      float v = r > 0.f ? 1.f - std::acos(std::clamp(p.y / r, -1.f, 1.f)) / kPi : 0.5f;
      return {0.5f * (std::atan2(p.x, p.z) / kPi + 1.f), v};
    }
  }
  return {0, 0};
}

namespace {

// The integral of the 0/1 square wave of period 2 (1 on [0, 1)), for box filtering.
float square_wave_integral(float x) {
  float h = std::floor(0.5f * x);
  return h + std::max(x - 2.f * h - 1.f, 0.f);
}
// The square wave averaged over [x - w/2, x + w/2] (w = 0: point sampled).
float filtered_wave(float x, float w) {
  if (!(w > 1e-4f)) return mod(std::floor(x), 2.f) < 0.5f ? 0.f : 1.f;
  w = std::min(w, 64.f);
  return (square_wave_integral(x + 0.5f * w) - square_wave_integral(x - 0.5f * w)) / w;
}

}  // namespace

vec3 texture_lookup(const Texture& tex, const ImageF* image, vec2 uv, float footprint) {
  constexpr float kDark = 0.3f;  // the darker cells of checker and stripes
  switch (tex.kind) {
    case TextureKind::None:
      return {1, 1, 1};
    case TextureKind::Checker: {
      // Box-filtered over the pixel's footprint (in uv units), so that distant cells blend to
      // grey instead of aliasing: the checker is the XOR of two square waves, and the average of
      // an XOR of independent waves is a*(1-b) + b*(1-a).
      float w = footprint * tex.scale;
      float a = filtered_wave(uv.x * tex.scale, w), b = filtered_wave(uv.y * tex.scale, w);
      float dark = a * (1.f - b) + b * (1.f - a);
      float k = 1.f + (kDark - 1.f) * dark;
      return {k, k, k};
    }
    case TextureKind::Stripes: {
      float k = 1.f + (kDark - 1.f) * filtered_wave(uv.x * tex.scale, footprint * tex.scale);
      return {k, k, k};
    }
    case TextureKind::Image: {
      if (!image || image->width == 0) return {1, 1, 1};
      // Bilinear, wrapping; v = 0 is the bottom row.
      float fx = fract(uv.x) * image->width - 0.5f, fy = (1.f - fract(uv.y)) * image->height - 0.5f;
      int x0 = static_cast<int>(std::floor(fx)), y0 = static_cast<int>(std::floor(fy));
      float ax = fx - x0, ay = fy - y0;
      auto at = [&](int xi, int yi) {
        xi = ((xi % image->width) + image->width) % image->width;
        yi = ((yi % image->height) + image->height) % image->height;
        const float* px = &image->data[(static_cast<size_t>(yi) * image->width + xi) * 3];
        return vec3{px[0], px[1], px[2]};
      };
      vec3 top = at(x0, y0) * (1.f - ax) + at(x0 + 1, y0) * ax;
      vec3 bot = at(x0, y0 + 1) * (1.f - ax) + at(x0 + 1, y0 + 1) * ax;
      return top * (1.f - ay) + bot * ay;
    }
  }
  return {1, 1, 1};
}

namespace {

vec3 material_texture(const Material& m, const ImageF* image, vec3 p, vec3 n, float footprint) {
  if (m.texture.kind == TextureKind::None) return {1, 1, 1};
  if (m.projection != Projection::Triplanar)
    return texture_lookup(m.texture, image, project_uv(m.projection, p), footprint);
  // Triplanar: the three planar projections weighted by the normal's components.
  vec3 w = abs(n);
  w = w / (w.x + w.y + w.z);
  return texture_lookup(m.texture, image, {p.y, p.z}, footprint) * w.x +
         texture_lookup(m.texture, image, {p.x, p.z}, footprint) * w.y +
         texture_lookup(m.texture, image, {p.x, p.y}, footprint) * w.z;
}

// The distances along the unit d from o where the ray enters and leaves the box (enter may be
// negative: o inside). false when it misses the box.
bool clip_ray(const Bounds& box, vec3 o, vec3 d, float* enter, float* leave) {
  float a = -std::numeric_limits<float>::infinity(), b = std::numeric_limits<float>::infinity();
  for (int k = 0; k < 3; ++k) {
    if (d[k] == 0.f) {
      if (o[k] < box.lo[k] || o[k] > box.hi[k]) return false;
      continue;
    }
    float t1 = (box.lo[k] - o[k]) / d[k], t2 = (box.hi[k] - o[k]) / d[k];
    if (t1 > t2) std::swap(t1, t2);
    a = std::max(a, t1);
    b = std::min(b, t2);
  }
  *enter = std::max(a, 0.f);
  *leave = b;
  return a <= b && b > 0.f;
}

// ---- one tile -------------------------------------------------------------------------------

constexpr int kTile = 16;
// Tapes shorter than this run whole: their cells' tapes would save less than the lookups and
// the grouping of lanes cost.
constexpr size_t kPruneFrom = 256;
// 3D fields are indexed by default from this size: on unions of random spheres at 640 x 360
// (a sphere two instructions, dist3 and min) the index paid 1.7 times at 200 instructions
// (100 spheres), broke even at 100 (50) and lost at 60 (30).
constexpr size_t kPruneFrom3D = 128;
// Renders of fewer pixels x samples are interpreted (RenderOptions::Jit). Compiling costs
// about 0.1 ms an instruction; running compiled saves about as much per instruction for every
// 250,000 pixels (measured on the thesis scene and on unions of spheres).
constexpr double kJitFrom = 262144.0;
// The compiled code's second entry (materials at hits) from this many pixels x samples:
// below, the interpreter follows the hits' materials for less than compiling it costs (the
// thesis scene at 1280 x 720: 197 ms without it, 213 with it, on 2 threads).
constexpr double kJitSlotsFrom = 4194304.0;

// The last tape compiled, kept for the process: rendering the same tape again (frame after
// frame, `render --frames`) takes its code up at once. Never destroyed, so that no kernel
// outlives the JIT at exit.
struct KernelCache {
  std::mutex m;
  Tape tape;
  std::shared_ptr<JitKernel> kernel;
};
KernelCache& kernel_cache() {
  static KernelCache* c = new KernelCache;
  return *c;
}
struct Worker {
  const Scene& scene;
  const Tape& tape;
  const std::vector<Light>& lights;
  const std::vector<const ImageF*>& images;  // per material
  CameraRays cam;
  PointEvaluator point;
  PacketField batch;
  const bool tagged = tape.count(Op::Material) > 0;  // the tape has material tags
  // The material of every point, when one (uniform_material): hits take it unevaluated.
  const int uniform = tagged ? uniform_material(tape) : 0;
  RenderStats stats;
  // Per-ray values of the last packet, for the AOVs (filled only when `record_aov`).
  struct AovSample {
    float t = 0.f, f = 0.f;
    int steps = 0;
    Termination reason = Termination::MaxDistance;
    vec3 n{0, 0, 0};
    int material = 0;
  };
  bool record_aov = false, record_material = false;
  AovSample aov[BatchEvaluator::kLanes];
  bool cones = false;  // camera rays start where cone_starts finds them

  Worker(const Scene& sc, const Tape& tp, const std::vector<Light>& ls, const std::vector<const ImageF*>& im,
         const SpatialField* spatial, const JitKernel* kernel)
      : scene(sc), tape(tp), lights(ls), images(im), cam(sc.camera, sc.render.width, sc.render.height),
        point(tp), batch(tp, spatial, kernel) {}

  // Where camera rays may start (march_packet's `start`), with an index whose map of free
  // space covers the shape's box (SpatialField::clearance). The cone from the eye around the
  // rays' mean direction that holds them all (of slope c: each ray lies within c t of the
  // axis at distance t) is marched as a sphere is traced (Amanatides' cones): where a ball
  // of radius D around the axis point at t holds no surface (the clearance, or the field's
  // value there, less epsilon, times the step's Lipschitz factor), every ray meets nothing up
  // to (t + D) / (1 + c), where the ball no longer holds the cone. A cone stops where D is no
  // more than its radius c t. The whole packet's cone first, then from where it stopped
  // those of the rays of nearby pixels (4 x 4 of a row of `row`), narrower; a ray starts
  // where its group's stopped. On molecule.json the camera rays' crossings of empty cells
  // went from 6.0 M to 2.5 M, and their packets' rounds from 9.4 M to 4.5 M.
  static constexpr int kConeGroups = 64, kConeSteps = 32;
  // Marches the cones live[0 .. nl) (cone g: around the unit axis[g] from the eye, of slope
  // c[g], from t[g]) in lockstep, each until it stops or reaches t_end (see cone_starts).
  void march_cones(int nl, int* live, const vec3* axis, float* t, const float* c, float t_end) {
    const RenderSettings& s = scene.render;
    const SpatialField& sp = *batch.spatial();
    const vec3 eye = cam.eye;
    const float lipschitz_step = std::min(s.relaxation, 1.f);
    alignas(64) float px[kConeGroups + 1], py[kConeGroups + 1], pz[kConeGroups + 1], f[kConeGroups + 1],
        reach[kConeGroups + 1];
    uint32_t ids[kConeGroups + 1];
    int slot[kConeGroups + 1];
    for (int step = 0; step < kConeSteps && nl > 0; ++step) {
      int ne = 0;
      for (int j = 0; j < nl; ++j) {
        const int g = live[j];
        const vec3 q = eye + axis[g] * t[g];
        uint32_t tape = 0;
        reach[g] = sp.clearance(q, &tape);
        if (reach[g] < 0.f) px[ne] = q.x, py[ne] = q.y, pz[ne] = q.z, ids[ne] = tape, slot[ne++] = g;
      }
      batch.eval_ids(px, py, pz, ids, ne, f);
      for (int k = 0; k < ne; ++k) reach[slot[k]] = f[k] > s.epsilon ? (f[k] - s.epsilon) * lipschitz_step : 0.f;
      int left = 0;
      for (int j = 0; j < nl; ++j) {
        const int g = live[j];
        // (Shortened for the rounding of the clearances, and of the axis point: a few ulps
        // of its largest coordinate.)
        const vec3 q = eye + axis[g] * t[g];
        const float r = reach[g] * 0.999f - 4e-7f * (std::max({std::fabs(q.x), std::fabs(q.y), std::fabs(q.z)}) + t[g]);
        if (!(r > c[g] * t[g])) continue;
        const float next = (t[g] + r) / (1.f + c[g]);
        if (!(next > t[g] * (1.f + 1e-5f))) continue;
        t[g] = next;
        if (t[g] >= t_end) continue;
        live[left++] = g;
      }
      nl = left;
    }
  }

  // Whether no camera ray of the tile's pixels [x0, x1) x [y0, y1) (`side` x `side` samples
  // each) can meet the surface before the max distance, by the cone that holds them all
  // marched as cone_starts marches a packet's: then the tile is the background, and its
  // rays need no directions, cones or shading (on molecule.json three tiles in four). The
  // cone is the one around the four corner samples' directions: a circular cone narrower
  // than a right angle is convex, so the one through the corner rays holds every ray
  // between them; it is widened for the rounding of the rays' directions.
  bool tile_misses(int x0, int y0, int x1, int y1, int side) {
    const float first = 0.5f / static_cast<float>(side), last = (static_cast<float>(side) - 0.5f) / static_cast<float>(side);
    const vec3 corner[4] = {cam.direction(x0 + first, y0 + first), cam.direction(static_cast<float>(x1 - 1) + last, y0 + first),
                            cam.direction(x0 + first, static_cast<float>(y1 - 1) + last),
                            cam.direction(static_cast<float>(x1 - 1) + last, static_cast<float>(y1 - 1) + last)};
    vec3 axis[1] = {normalize(corner[0] + corner[1] + corner[2] + corner[3])};
    float chord = 0.f;
    for (const vec3& d : corner) chord = std::max(chord, length(d - axis[0]));
    if (!(chord < 1.f)) return false;  // (a cone this wide is not narrower than a right angle)
    float c[1] = {chord * 1.01f + 1e-5f}, t[1] = {0.f};
    int live[1] = {0};
    const float t_end = scene.render.max_distance;
    march_cones(1, live, axis, t, c, t_end);
    return t[0] >= t_end;
  }

  // Where camera rays may start (march_packet's `start`), with an index whose map of free
  // space covers the shape's box (SpatialField::clearance). The cone from the eye around the
  // rays' mean direction that holds them all (of slope c: each ray lies within c t of the
  // axis at distance t) is marched as a sphere is traced (Amanatides' cones): where a ball
  // of radius D around the axis point at t holds no surface (the clearance, or the field's
  // value there, less epsilon, times the step's Lipschitz factor), every ray meets nothing up
  // to (t + D) / (1 + c), where the ball no longer holds the cone. A cone stops where D is no
  // more than its radius c t. The whole packet's cone first, then from where it stopped
  // those of the rays of nearby pixels (4 x 4 of a row of `row`), narrower; a ray starts
  // where its group's stopped. On molecule.json the camera rays' crossings of empty cells
  // went from 6.0 M to 2.5 M, and their packets' rounds from 9.4 M to 4.5 M.
  void cone_starts(int n, const vec3* dir, int row, const float* tmax, float* start) {
    constexpr int kGroups = kConeGroups;
    vec3 sum[kGroups];
    float t[kGroups + 1], c[kGroups + 1];
    int group[BatchEvaluator::kLanes];
    row = std::max(row, 1);
    const int across = (row + 3) / 4;
    for (int g = 0; g < kGroups; ++g) sum[g] = vec3{0, 0, 0}, t[g] = std::numeric_limits<float>::infinity(), c[g] = 0.f;
    for (int i = 0, x = 0, y = 0; i < n; ++i) {
      const int g = std::min(kGroups - 1, (y >> 2) * across + (x >> 2));
      if (++x == row) x = 0, ++y;
      group[i] = g;
      sum[g] = sum[g] + dir[i];
      t[g] = 0.f;
    }
    float t_end = 0.f;
    for (int i = 0; i < n; ++i) t_end = std::max(t_end, tmax[i]);
    vec3 axis[kGroups + 1];
    int live[kGroups + 1];
    auto march = [&](int nl) { march_cones(nl, live, axis, t, c, t_end); };
    // First the whole packet's cone (group kGroups), then each group's from where it ended.
    constexpr int kAll = kGroups;
    vec3 total{0, 0, 0};
    for (int g = 0; g < kGroups; ++g) total = total + sum[g];
    t[kAll] = 0.f;
    axis[kAll] = normalize(total);
    c[kAll] = 0.f;
    for (int g = 0; g < kGroups; ++g)
      if (t[g] < std::numeric_limits<float>::infinity()) axis[g] = normalize(sum[g]);
    // (Squared, then widened for the rounding of the directions.) The packet's cone first:
    // where it reaches the end (three packets in four on molecule.json), the groups' are not
    // needed.
    for (int i = 0; i < n; ++i) {
      const vec3 b = dir[i] - axis[kAll];
      c[kAll] = std::max(c[kAll], dot(b, b));
    }
    c[kAll] = std::sqrt(c[kAll]) * 1.001f + 1e-6f;
    live[0] = kAll;
    march(1);
    if (t[kAll] >= t_end) {
      for (int i = 0; i < n; ++i) start[i] = t[kAll];
      stats.cone_rays += static_cast<uint64_t>(n) * (t[kAll] > 0.f);
      return;
    }
    for (int i = 0; i < n; ++i) {
      const vec3 a = dir[i] - axis[group[i]];
      c[group[i]] = std::max(c[group[i]], dot(a, a));
    }
    for (int g = 0; g < kGroups; ++g) c[g] = std::sqrt(c[g]) * 1.001f + 1e-6f;
    int nl = 0;
    for (int g = 0; g < kGroups; ++g)
      if (t[g] < std::numeric_limits<float>::infinity()) {
        t[g] = std::max(t[g], t[kAll]);
        if (t[g] < t_end) live[nl++] = g;
      }
    march(nl);
    for (int i = 0; i < n; ++i) start[i] = t[group[i]], stats.cone_rays += start[i] > 0.f;
  }

  // Linear colours of up to kLanes camera rays (`row`: rays of a pixel row, for cone_starts).
  void shade_packet(int n, const vec3* dir, vec3* colour, int row) {
    const RenderSettings& s = scene.render;
    constexpr int L = BatchEvaluator::kLanes;
    vec3 o[L];
    float tmax[L] = {};
    MarchResult hit[L];
    // With a clip box, rays start where they enter it and end where they leave it.
    float t0[L];
    bool outside[L];
    for (int i = 0; i < n; ++i) {
      o[i] = cam.eye, tmax[i] = s.max_distance, t0[i] = 0.f, outside[i] = false;
      if (!scene.clip) continue;
      float enter, leave;
      if (!clip_ray(*scene.clip, cam.eye, dir[i], &enter, &leave) || enter >= s.max_distance) {
        outside[i] = true;
        tmax[i] = 0.f;
        continue;
      }
      t0[i] = enter;
      o[i] = cam.eye + dir[i] * enter;
      tmax[i] = std::min(leave, s.max_distance) - enter;
    }
    float start[L];
    if (cones) cone_starts(n, dir, row, tmax, start);
    march_packet(batch, n, o, dir, tmax, s, hit, nullptr, cones ? start : nullptr);
    for (int i = 0; i < n; ++i) {
      if (outside[i]) {
        hit[i] = MarchResult{s.max_distance, 0, Termination::MaxDistance, hit[i].f};
        continue;
      }
      hit[i].t = hit[i].reason == Termination::Hit ? hit[i].t + t0[i] : s.max_distance;
    }
    stats.primary_rays += n;
    for (int i = 0; i < n; ++i) {
      stats.primary_steps += hit[i].steps;
      stats.max_steps_seen = std::max(stats.max_steps_seen, hit[i].steps);
      stats.reasons[static_cast<int>(hit[i].reason)]++;
      stats.ended_inside += hit[i].f < -s.epsilon;
    }
    if (record_aov)
      for (int i = 0; i < n; ++i) aov[i] = {hit[i].t, hit[i].f, hit[i].steps, hit[i].reason, {0, 0, 0}, 0};
    // Hit points, their normals and materials.
    vec3 p[L], nrm[L];
    int hits[L], nh = 0;
    for (int i = 0; i < n; ++i) {
      if (hit[i].reason != Termination::Hit) {
        colour[i] = s.background;
        continue;
      }
      hits[nh++] = i;
      p[i] = cam.eye + dir[i] * hit[i].t;
    }
    if (nh == 0) return;
    normals(nh, hits, p, hit, nrm);
    MaterialSample mat[L];
    // A tape without material tags gives every point no material (the default one): no
    // evaluation for it.
    if (uniform >= 0) {
      for (int k = 0; k < nh; ++k) mat[hits[k]] = MaterialSample{uniform, 0, 0.f};
    } else {
      alignas(64) float hx[L], hy[L], hz[L], hf[L];
      MaterialSample hm[L];
      for (int k = 0; k < nh; ++k) hx[k] = p[hits[k]].x, hy[k] = p[hits[k]].y, hz[k] = p[hits[k]].z;
      batch.eval_material(hx, hy, hz, nh, hf, hm);
      for (int k = 0; k < nh; ++k) mat[hits[k]] = hm[k];
    }
    if (record_aov)
      for (int k = 0; k < nh; ++k) aov[hits[k]].n = nrm[hits[k]], aov[hits[k]].material = index(mat[hits[k]].id);
    // Light by light: the diffuse term, then a shadow packet for the points it reaches.
    vec3 intensity[L];
    float occlusion[L];
    ambient_occlusion(nh, hits, p, nrm, occlusion);
    for (int k = 0; k < nh; ++k) {
      int i = hits[k];
      const Material& m = material(mat[i].id);
      intensity[i] = vec3(scene.ambient * m.ambient * occlusion[i]);
    }
    // The hits' points and normals by component, for the lights' loops (which vectorise:
    // the arithmetic of length, dot and the scaling by 1 / dist, in the same order).
    alignas(64) float hpx[L], hpy[L], hpz[L], hnx[L], hny[L], hnz[L];
    for (int k = 0; k < nh; ++k) {
      const int i = hits[k];
      hpx[k] = p[i].x, hpy[k] = p[i].y, hpz[k] = p[i].z;
      hnx[k] = nrm[i].x, hny[k] = nrm[i].y, hnz[k] = nrm[i].z;
    }
    for (const Light& light : lights) {
      vec3 so[L], sd[L];
      float stmax[L], ndotl[L];
      int lit[L], nl = 0;
      alignas(64) float lx[L], ly[L], lz[L], ldist[L], ldiff[L];
      if (light.directional) {
        const vec3 l = -light.position;
        for (int k = 0; k < nh; ++k) lx[k] = l.x, ly[k] = l.y, lz[k] = l.z, ldist[k] = s.max_distance;
      } else {
        const float qx = light.position.x, qy = light.position.y, qz = light.position.z;
        for (int k = 0; k < nh; ++k) {
          const float dx = qx - hpx[k], dy = qy - hpy[k], dz = qz - hpz[k];
          const float dist = std::sqrt(std::fma(dx, dx, std::fma(dy, dy, dz * dz)));  // length(ld)
          const float inv = 1.f / dist;
          lx[k] = dx * inv, ly[k] = dy * inv, lz[k] = dz * inv, ldist[k] = dist;
        }
      }
      for (int k = 0; k < nh; ++k) {
        const float d = std::fma(hnx[k], lx[k], std::fma(hny[k], ly[k], hnz[k] * lz[k]));  // dot(nrm, l)
        ldiff[k] = d < 0.f ? 0.f : (1.f < d ? 1.f : d);  // std::clamp(d, 0, 1)
      }
      for (int k = 0; k < nh; ++k) {
        int i = hits[k];
        const vec3 l{lx[k], ly[k], lz[k]};
        const float dist = ldist[k], diff = ldiff[k];
        if (!(diff > 0.f)) continue;
        ndotl[nl] = diff;
        so[nl] = p[i] + nrm[i] * s.shadow_push;
        sd[nl] = l;
        stmax[nl] = dist;
        if (scene.clip) {
          float enter, leave;
          if (clip_ray(*scene.clip, so[nl], l, &enter, &leave)) stmax[nl] = std::min(dist, std::max(leave, 0.f));
        }
        lit[nl++] = i;
      }
      float visible[L];
      for (int k = 0; k < nl; ++k) visible[k] = 1.f;
      if (s.shadows != ShadowMode::None && nl > 0) {
        MarchResult sh[L];
        const bool soft = s.shadows == ShadowMode::Soft;
        march_packet(batch, nl, so, sd, stmax, s, sh, soft ? visible : nullptr);
        stats.shadow_rays += nl;
        for (int k = 0; k < nl; ++k) {
          stats.shadow_steps += sh[k].steps;
          if (!soft) visible[k] = sh[k].reason == Termination::Hit ? 0.f : 1.f;
          else visible[k] = std::clamp(visible[k], 0.f, 1.f);
        }
      }
      for (int k = 0; k < nl; ++k) {
        if (!(visible[k] > 0.f)) continue;
        int i = lit[k];
        const Material& m = material(mat[i].id);
        vec3 l = sd[k];
        float nl_dot = ndotl[k];
        vec3 r = nrm[i] * (2.f * nl_dot) - l;
        float rv = std::clamp(dot(r, -dir[i]), 0.f, 1.f);
        float spec = m.specular > 0.f ? std::pow(rv, std::exp2(m.shininess)) : 0.f;
        intensity[i] = intensity[i] +
                       light.color * (visible[k] * light.intensity * (m.diffuse * nl_dot + m.specular * spec));
      }
    }
    // The pixel's footprint on the surface, for filtering: its angular size times the distance,
    // stretched by the grazing angle (the texture's projections are about 1:1 in world units).
    const float pixel_angle = 2.f * cam.tan_half_fov / static_cast<float>(s.height);
    for (int k = 0; k < nh; ++k) {
      int i = hits[k];
      const Material& m = material(mat[i].id);
      // (Only textures read the footprint.)
      const bool textured = m.texture.kind != TextureKind::None ||
                            (mat[i].weight > 0.f && material(mat[i].other).texture.kind != TextureKind::None);
      const float footprint =
          textured ? hit[i].t * pixel_angle / std::max(std::fabs(dot(nrm[i], dir[i])), 0.05f) : 0.f;
      vec3 base = m.color * material_texture(m, images[index(mat[i].id)], p[i], nrm[i], footprint);
      if (mat[i].weight > 0.f) {
        const Material& o2 = material(mat[i].other);
        vec3 other = o2.color * material_texture(o2, images[index(mat[i].other)], p[i], nrm[i], footprint);
        base = base * (1.f - mat[i].weight) + other * mat[i].weight;
      }
      vec3 c = base * intensity[i];
      if (s.fog > 0.f) {
        // Distance fog: towards the background as exp(-density * t).
        float keep = std::exp(-s.fog * hit[i].t);
        c = c * keep + s.background * (1.f - keep);
      }
      colour[i] = c;
    }
  }

  // Ambient occlusion: five samples along the normal, each comparing the field with the
  // distance travelled (Quilez); 1 = open, 0 = fully occluded.
  void ambient_occlusion(int nh, const int* hits, const vec3* p, const vec3* nrm, float* occ) {
    const RenderSettings& s = scene.render;
    for (int k = 0; k < nh; ++k) occ[hits[k]] = 1.f;
    if (!(s.ao > 0.f) || nh == 0) return;
    constexpr int L = BatchEvaluator::kLanes;
    alignas(64) float x[L], y[L], z[L], f[L];
    float sum[L] = {};
    float weight = 1.f;
    // With a spatial index, a sample whose cell bounds the field at or above h adds exactly
    // nothing (h - f <= 0) and is not evaluated: the samples far from the surface often land
    // in large empty cells, whose tape can be the whole tape.
    const SpatialField* sp = batch.spatial();
    int lane[L];
    for (int j = 1; j <= 5; ++j) {
      const float h = 0.03f * static_cast<float>(j * j);
      int m = 0;
      for (int k = 0; k < nh; ++k) {
        vec3 q = p[hits[k]] + nrm[hits[k]] * h;
        if (sp && sp->lower_bound(q.x, q.y, q.z) >= h) continue;
        x[m] = q.x, y[m] = q.y, z[m] = q.z;
        lane[m++] = k;
      }
      batch.eval(x, y, z, m, f);
      for (int e = 0; e < m; ++e) sum[lane[e]] += weight * std::max(h - f[e], 0.f);
      weight *= 0.6f;
    }
    for (int k = 0; k < nh; ++k) occ[hits[k]] = std::clamp(1.f - s.ao * sum[k], 0.f, 1.f);
  }

  static void store_aov(AovImages& out, int x, int y, const AovSample& a) {
    const size_t i = static_cast<size_t>(y) * out.width + x;
    if (out.has(Aov::Depth)) out.depth[i] = a.t;
    if (out.has(Aov::Normal)) out.normal[3 * i] = a.n.x, out.normal[3 * i + 1] = a.n.y, out.normal[3 * i + 2] = a.n.z;
    if (out.has(Aov::Steps)) out.steps[i] = static_cast<float>(a.steps);
    if (out.has(Aov::Reason)) out.reason[i] = static_cast<float>(a.reason);
    if (out.has(Aov::Material)) out.material[i] = static_cast<float>(a.material);
    if (out.has(Aov::F)) out.f[i] = a.f;
  }

  int index(int id) const { return (id <= 0 || id >= static_cast<int>(scene.materials.size())) ? 1 : id; }
  const Material& material(int id) const { return scene.materials[index(id)]; }

  void normals(int nh, const int* hits, const vec3* p, const MarchResult* hit, vec3* nrm) {
    const RenderSettings& s = scene.render;
    if (s.normals != NormalMethod::Forward) {
      for (int k = 0; k < nh; ++k) nrm[hits[k]] = surface_normal(point, tape, p[hits[k]], hit[hits[k]].f, s);
      return;
    }
    // Forward differences in three batch evaluations.
    constexpr int L = BatchEvaluator::kLanes;
    alignas(64) float x[L], y[L], z[L], fx[L], fy[L], fz[L];
    const float h = s.normal_h;
    for (int axis = 0; axis < 3; ++axis) {
      for (int k = 0; k < nh; ++k) {
        vec3 q = p[hits[k]];
        q[axis] = q[axis] + h;
        x[k] = q.x, y[k] = q.y, z[k] = q.z;
      }
      batch.eval(x, y, z, nh, axis == 0 ? fx : axis == 1 ? fy : fz);
    }
    for (int k = 0; k < nh; ++k) {
      float f0 = hit[hits[k]].f;
      nrm[hits[k]] = normalize(vec3{fx[k] - f0, fy[k] - f0, fz[k] - f0});
    }
  }

  // 2D: the field over the view, as a picture of the plane.
  void shade_plane(int n, const vec2* q, vec3* colour) {
    constexpr int L = BatchEvaluator::kLanes;
    alignas(64) float x[L] = {}, y[L] = {}, z[L] = {}, f[L];
    // Sign pictures: cells whose interval decides the sign need no evaluation.
    const SpatialField* sp = batch.spatial();
    const bool shortcut = sp && scene.render.style == Style2D::Sign && !record_aov;
    int m = 0, lane[L];
    for (int i = 0; i < n; ++i) {
      const int decided = shortcut ? sp->decided_sign(q[i].x, q[i].y) : 0;
      if (decided != 0) {
        f[i] = static_cast<float>(decided);
        continue;
      }
      lane[m] = i;
      x[m] = q[i].x, y[m] = q[i].y, z[m] = 0.f;
      ++m;
    }
    alignas(64) float fm[L];
    batch.eval(x, y, z, m, fm);
    for (int k = 0; k < m; ++k) f[lane[k]] = fm[k];
    for (int i = 0; i < n; ++i) x[i] = q[i].x, y[i] = q[i].y, z[i] = 0.f;
    const float size = scene.view.size;
    const float pixel = size / scene.render.height;
    for (int i = 0; i < n; ++i) {
      float d = f[i];
      if (record_aov) {
        aov[i] = {0.f, d, 1, d < 0.f ? Termination::Hit : Termination::MaxDistance, {0, 0, 0}, 0};
        if (record_material) {
          MaterialSample ms;
          point.eval_material(vec3{x[i], y[i], z[i]}, &ms);
          aov[i].material = index(ms.id);
        }
      }
      if (scene.render.style == Style2D::Sign) {
        colour[i] = d < 0.f ? vec3{0, 0, 0} : vec3{1, 1, 1};
        continue;
      }
      // Inside blue, outside orange, darker towards the contour; iso-lines every size / 20;
      // the zero contour in white.
      vec3 c = d < 0.f ? vec3{0.40f, 0.62f, 0.90f} : vec3{0.90f, 0.60f, 0.30f};
      c = c * (1.f - 0.5f * std::exp(-4.f * std::fabs(d) / size * 2.f));
      float spacing = size / 20.f;
      float iso = std::fabs(d - spacing * std::floor(d / spacing + 0.5f));
      float line = std::clamp(iso / pixel, 0.f, 1.f);
      c = c * (0.75f + 0.25f * line);
      float zero = std::clamp(std::fabs(d) / (1.5f * pixel) , 0.f, 1.f);
      c = c * zero + vec3{1, 1, 1} * (1.f - zero);
      colour[i] = c;
    }
    stats.primary_rays += n;
    stats.primary_steps += m;  // evaluations: cells of decided sign need none
  }

  void tile(int tx, int ty, Image8& img, AovImages* out) {
    const RenderSettings& s = scene.render;
    const int side = static_cast<int>(std::lround(std::sqrt(s.samples)));
    const int x0 = tx * kTile, y0 = ty * kTile;
    const int x1 = std::min(x0 + kTile, s.width), y1 = std::min(y0 + kTile, s.height);
    constexpr int L = BatchEvaluator::kLanes;
    std::vector<vec3> sum(static_cast<size_t>(kTile) * kTile, vec3{0, 0, 0});
    // Rays in packets: pixel-major within the tile, one sub-sample position at a time.
    vec3 dir[L], col[L];
    vec2 q[L];
    int owner[L];
    bool centre[L];
    int n = 0;
    record_aov = out != nullptr;
    record_material = out != nullptr && out->has(Aov::Material);
    auto flush = [&] {
      if (n == 0) return;
      if (scene.dim == 2) shade_plane(n, q, col);
      else shade_packet(n, dir, col, x1 - x0);
      for (int i = 0; i < n; ++i) sum[owner[i]] = sum[owner[i]] + col[i];
      if (out)
        for (int i = 0; i < n; ++i)
          if (centre[i]) store_aov(*out, x0 + owner[i] % kTile, y0 + owner[i] / kTile, aov[i]);
      n = 0;
    };
    if (cones && !out && scene.dim == 3 && tile_misses(x0, y0, x1, y1, side)) {
      // Every sample the background, summed as the packets' colours are; every ray a miss
      // at its max distance, taken there by the cone, as a packet's cone would take it.
      const uint64_t rays = static_cast<uint64_t>(side) * side * (x1 - x0) * (y1 - y0);
      for (int k = 0; k < side * side; ++k)
        for (int y = y0; y < y1; ++y)
          for (int x = x0; x < x1; ++x) sum[(y - y0) * kTile + (x - x0)] = sum[(y - y0) * kTile + (x - x0)] + s.background;
      stats.primary_rays += rays;
      stats.reasons[static_cast<int>(Termination::MaxDistance)] += rays;
      stats.cone_rays += rays;
      stats.tiles_missed++;
    } else
    for (int sy = 0; sy < side; ++sy)
      for (int sx = 0; sx < side; ++sx)
        for (int y = y0; y < y1; ++y)
          for (int x = x0; x < x1; ++x) {
            float px = x + (sx + 0.5f) / side, py = y + (sy + 0.5f) / side;
            if (scene.dim == 2) {
              q[n] = {plane_x(scene, px), plane_y(scene, py)};
            } else {
              dir[n] = cam.direction(px, py);
            }
            owner[n] = (y - y0) * kTile + (x - x0);
            centre[n] = sx == side / 2 && sy == side / 2;
            if (++n == L) flush();
          }
    flush();
    const float inv = 1.f / static_cast<float>(side * side);
    // Runs of one colour (the background) are encoded once: the gamma's pow is a tenth of a
    // frame where most pixels miss.
    vec3 last{-1.f, -1.f, -1.f};
    uint8_t last_px[3] = {};
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x) {
        vec3 c = sum[(y - y0) * kTile + (x - x0)] * inv;
        if (out && out->has(Aov::Color)) {
          float* dst = &out->color[(static_cast<size_t>(y) * s.width + x) * 3];
          dst[0] = c.x, dst[1] = c.y, dst[2] = c.z;
        }
        if (!(c.x == last.x && c.y == last.y && c.z == last.z)) {
          last = c;
          last_px[0] = encode_channel(c.x, s.gamma);
          last_px[1] = encode_channel(c.y, s.gamma);
          last_px[2] = encode_channel(c.z, s.gamma);
        }
        uint8_t* px = &img.rgb[(static_cast<size_t>(y) * s.width + x) * 3];
        px[0] = last_px[0], px[1] = last_px[1], px[2] = last_px[2];
      }
  }
};

}  // namespace

RenderResult render(const Scene& scene, const RenderOptions& opts) {
  MarchingField m;
  try {
    m = prepare_marching(scene);
  } catch (const FieldTooSteep& e) {
    RenderResult r;
    r.error = e.what();
    return r;
  }
  Scene budgeted = scene;
  budgeted.render.max_steps = m.max_steps;
  return render_tape(budgeted, m.tape, m.relaxation, opts);
}

bool render_would_compile(const Scene& scene, const Tape& tape, const RenderOptions& opts) {
  // render_tape's choices: pruning asked for (or a tape long enough), a sign picture pruned
  // per tile (never compiled), a spatial index (for a tape long enough to index).
  const RenderSettings& s = scene.render;
  const size_t n = tape.code.size();
  const bool prune = opts.prune == RenderOptions::Prune::On ||
                     (opts.prune == RenderOptions::Prune::Auto && n >= (scene.dim == 2 ? kPruneFrom : kPruneFrom3D));
  if (prune && scene.dim == 2 && s.style == Style2D::Sign && s.samples == 1 && opts.aovs == 0) return false;
  if (opts.jit != RenderOptions::Jit::Auto) return opts.jit == RenderOptions::Jit::On;
  const bool indexed = prune && n >= (scene.dim == 2 ? kPruneFrom : std::min(kPruneFrom, kPruneFrom3D));
  return !indexed && static_cast<double>(s.width) * s.height * s.samples >= kJitFrom;
}

RenderResult render_tape(const Scene& original, const Tape& tape, float relaxation, const RenderOptions& opts) {
  RenderResult result;
  Scene scene = original;
  scene.render.relaxation = relaxation;
  scene.render.relaxation_auto = false;
  const RenderSettings& s = scene.render;
  if (scene.dim == 3)
    if (auto why = camera_problem(scene.camera)) {
      result.error = *why;
      return result;
    }
  auto t0 = std::chrono::steady_clock::now();
  // Textures: read once.
  std::vector<std::unique_ptr<ImageF>> owned;
  std::vector<const ImageF*> images(scene.materials.size(), nullptr);
  std::map<std::string, const ImageF*> by_path;
  for (size_t i = 0; i < scene.materials.size(); ++i) {
    const Texture& tex = scene.materials[i].texture;
    if (tex.kind != TextureKind::Image) continue;
    auto it = by_path.find(tex.image_path);
    if (it == by_path.end()) {
      std::string err;
      auto img = read_png(tex.image_path, &err);
      if (!img) {
        result.error = err;
        return result;
      }
      owned.push_back(std::make_unique<ImageF>(std::move(*img)));
      it = by_path.emplace(tex.image_path, owned.back().get()).first;
    }
    images[i] = it->second;
  }
  const std::vector<Light> lights = scene.effective_lights();
  result.image.width = s.width;
  result.image.height = s.height;
  // Sized, not written: sign pictures write every pixel; the other paths zero it first.
  result.image.rgb.resize(static_cast<size_t>(s.width) * s.height * 3);
  AovImages* aov = nullptr;
  if (opts.aovs != 0) {
    aov = &result.aov;
    aov->width = s.width;
    aov->height = s.height;
    aov->layers = opts.aovs & ((1u << kAovCount) - 1);
    const size_t px = static_cast<size_t>(s.width) * s.height;
    if (aov->has(Aov::Depth)) aov->depth.assign(px, 0.f);
    if (aov->has(Aov::Normal)) aov->normal.assign(3 * px, 0.f);
    if (aov->has(Aov::Steps)) aov->steps.assign(px, 0.f);
    if (aov->has(Aov::Reason)) aov->reason.assign(px, 0.f);
    if (aov->has(Aov::Material)) aov->material.assign(px, 0.f);
    if (aov->has(Aov::F)) aov->f.assign(px, 0.f);
    if (aov->has(Aov::Color)) aov->color.assign(3 * px, 0.f);
  }
  const int tiles_x = (s.width + kTile - 1) / kTile, tiles_y = (s.height + kTile - 1) / kTile;
  const int tiles = tiles_x * tiles_y;
  int threads = opts.threads > 0 ? opts.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  threads = std::min(threads, tiles);
  std::atomic<int> next{0}, done{0};
  std::vector<std::unique_ptr<Worker>> workers;
  // The spatial index of pruned tapes.
  std::unique_ptr<SpatialField> spatial;
  std::optional<Bounds> cull;  // with a spatial index: the shape's padded box (march_packet)
  const bool prune = opts.prune == RenderOptions::Prune::On ||
                     (opts.prune == RenderOptions::Prune::Auto &&
                      tape.code.size() >= (scene.dim == 2 ? kPruneFrom : kPruneFrom3D));
  // Sign pictures (one sample, no AOVs) prune per screen tile instead (render/sign_picture.hpp).
  if (prune && scene.dim == 2 && s.style == Style2D::Sign && s.samples == 1 && !aov) {
    std::vector<float> xs(static_cast<size_t>(s.width)), ys(static_cast<size_t>(s.height));
    for (int x = 0; x < s.width; ++x) xs[x] = plane_x(scene, static_cast<float>(x) + 0.5f);
    for (int y = 0; y < s.height; ++y) ys[y] = plane_y(scene, static_cast<float>(y) + 0.5f);
    const int sign_threads =
        opts.threads > 0 ? opts.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    SignPictureStats ss;
    render_sign_picture(tape, xs, ys, sign_threads, &result.image, &ss);
    if (opts.progress) opts.progress(1.0);
    RenderStats& st = result.stats;
    st.primary_rays = static_cast<uint64_t>(s.width) * s.height;
    st.primary_steps = ss.pixels;
    st.tape_instructions = ss.instructions;
    st.tape_groups = ss.groups;
    st.tape_lanes = ss.pixels;
    st.pruned = true;
    st.prune.screen_tiles = true;
    st.prune.cells = ss.tiles;
    st.prune.leaves = ss.decided + ss.leaves;
    st.prune.empty = ss.decided;
    st.prune.tapes = ss.tiles - ss.decided;
    st.prune.full_size = tape.code.size();
    st.prune.mean_leaf_size = ss.leaves ? static_cast<double>(ss.leaf_tape_total) / ss.leaves : 0.0;
    st.prune.depth = ss.levels;
    st.prune.seconds = ss.interval_seconds / sign_threads;
    st.jit_missing = "the tiles' tapes are interpreted";
    st.threads = sign_threads;
    st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return result;
  }
  std::fill(result.image.rgb.begin(), result.image.rgb.end(), uint8_t{0});
  // Every point a primary ray reaches, and the point lights (3D): the view's corners at max
  // distance, or (`edges`) also the middles of its edges and its centre, where the sphere of
  // max distance bulges past the corners.
  auto view_region = [&](bool edges) {
    const CameraRays cam(scene.camera, s.width, s.height);
    std::vector<vec3> points{cam.eye};
    const float w = static_cast<float>(s.width), h = static_cast<float>(s.height);
    for (float py : {0.f, 0.5f * h, h})
      for (float px : {0.f, 0.5f * w, w})
        if (edges || (py != 0.5f * h && px != 0.5f * w)) points.push_back(cam.eye + cam.direction(px, py) * s.max_distance);
    // Shadow rays towards directional lights run max_distance from any visible point.
    const size_t view_points = points.size();
    for (const Light& l : lights) {
      if (!l.directional) {
        points.push_back(l.position);
        continue;
      }
      if (s.shadows == ShadowMode::None) continue;
      const vec3 towards = normalize(-l.position) * s.max_distance;
      for (size_t k = 0; k < view_points; ++k) points.push_back(points[k] + towards);
    }
    return marching_region(points);
  };
  if (prune && tape.code.size() >= (scene.dim == 2 ? kPruneFrom : std::min<size_t>(kPruneFrom, kPruneFrom3D))) {
    Bounds region;
    if (scene.dim == 2) {
      const float aspect = static_cast<float>(s.width) / s.height;
      const vec2 half{0.5f * scene.view.size * aspect, 0.5f * scene.view.size};
      region = Bounds::box(vec3{scene.view.center.x - half.x, scene.view.center.y - half.y, 0.f},
                           vec3{scene.view.center.x + half.x, scene.view.center.y + half.y, 0.f});
    } else {
      region = view_region(false);
    }
    if (region.finite() && region.lo.x <= region.hi.x && region.lo.y <= region.hi.y && region.lo.z <= region.hi.z)
    {
      SpatialOptions so = SpatialOptions::for_dim(scene.dim);
      so.threads = threads;
      if (scene.dim == 3) {
        // No ray can stop in a cell where f > epsilon everywhere; crossing one lands at most
        // a quarter of a step of epsilon beyond it (less than the distance to any surface).
        so.skip_above = s.epsilon;
        so.skip_nudge = 0.25f * s.epsilon * std::min(relaxation, 1.f);
        // Capped cells (SpatialOptions::cap_per_side) where only hits, normals and hard
        // shadows read the field: their values near the surface are exact, and elsewhere a
        // lower bound is a safe (shorter) step. Soft shadows, occlusion and the f picture
        // read the field away from the surface, so they keep exact cells.
        if (s.shadows != ShadowMode::Soft && !(s.ao > 0.f) && !(aov && aov->has(Aov::F))) {
          // A quarter of the cell: rays cross a capped cell in a few steps. Capped tapes shrink
          // faster, so leaves may be longer (fewer levels to build). On 10,000 random spheres
          // at 640 x 360: 1.8 s uncapped with leaves of 128, 0.7 s so (leaves of 256). With
          // a sphere in two instructions (dist3, min), leaves of 64 ran 10,000 spheres in 2.5 G
          // instructions (192: 3.6 G), 100 spheres in 0.77 G (96 and more: 1.0 G, the tape
          // hardly split).
          // A cell keeps the shapes within about its cap plus the blends' k of it: where the
          // field has smooth unions, whose k outreaches a small cell's cap, a cap twice as
          // large keeps a few more shapes and halves the capped steps, and run_chain leaves
          // out the spheres beyond a nearer one's blend, so a longer chain costs less than
          // its length. On molecule.json (k = 0.026) half-cell caps and leaves of 128 took
          // 101.9 ms a frame on 2 threads against 119.1 (the index 27 ms against 39, 2.6 M
          // evaluations down to 1.8 M); caps of one and two cells gained no more. On 10,000
          // sharp random spheres the same took 74.6 ms against 67.7 (the index 28 against 20).
          // With the chains trimmed (SpatialOptions::trim) a blended cell's tape shrinks
          // faster, and leaves of 96 balance the index against the evaluations: on
          // molecule.json 110.4 ms against 113.3 with leaves of 128 and 114.6 with 64
          // (medians of eleven, alternating; the index 27, 22 and 39 ms).
          // (Blended: most of the field's unions are smooth.)
          const size_t smooth = tape.count(Op::SmoothMin);
          const bool blended = smooth * 2 > smooth + tape.count(Op::Min);
          so.cap_per_side = blended ? 0.5f : 0.25f;
          so.leaf_size = blended ? 96 : 64;
          // Exact at the hit test (|f| < epsilon) and at the normals' samples (f < epsilon +
          // L h, L the field's Lipschitz bound, 1 / relaxation under "auto").
          so.cap_floor = 2.f * (s.epsilon + s.normal_h / std::min(relaxation, 1.f));
        }
      }
      // A finite shape is indexed finely within its bounds, the rest of the view coarsely.
      Bounds outer = region;
      bool two = false;
      if (scene.dim == 3 && scene.shape && scene.shape->bounds.finite()) {
        const Bounds& sb = scene.shape->bounds;
        // Padded by at least two cells of the outer grid, so that an outer cell holding points
        // outside the inner region is a cell's width from the shape: empty, crossed in a step.
        const vec3 extent = region.hull(sb).hi - region.hull(sb).lo;
        const float outer_cell =
            std::max({extent.x, extent.y, extent.z}) / static_cast<float>(1u << (so.top + so.outer_block));
        const vec3 pad = max((sb.hi - sb.lo) * 0.2f, vec3(2.f * outer_cell)) + vec3(1e-3f);
        cull = Bounds::box(sb.lo - pad, sb.hi + pad);
        Bounds inner = cull->intersect(region);
        if (inner.lo.x < inner.hi.x && inner.lo.y < inner.hi.y && inner.lo.z < inner.hi.z) {
          // The whole box indexed: outside it there is no surface (SpatialField::clearance).
          so.outside_free = true;
          for (int a = 0; a < 3; ++a)
            so.outside_free = so.outside_free && inner.lo[a] == cull->lo[a] && inner.hi[a] == cull->hi[a];
          outer = region.hull(inner);
          region = inner;
          // Outside the box only soft shadows' rays (their penumbra) and occlusion's samples
          // read the field; the other rays cross to the box or end (march_packet), so the
          // outer grid is built only for those.
          two = s.shadows == ShadowMode::Soft || s.ao > 0.f;
        }
      }
      // A field of one material needs no tags in its cells (the hits take it unevaluated):
      // the index is built over the values alone (a third fewer instructions on
      // molecule.json, whose 1,001 spheres are all one material).
      const bool one_material = scene.dim == 3 && tape.count(Op::Material) > 0 && uniform_material(tape) >= 0;
      spatial = std::make_unique<SpatialField>(one_material ? values_only(tape) : tape, region, scene.dim, so,
                                               two ? &outer : nullptr);
    }
  }
  // The whole tape as machine code, shared by the workers (the cells' tapes are interpreted).
  // The first worker compiles it while the others start on tiles with the interpreter (the
  // same floats, bit for bit), and each takes the compiled code up at its next tile.
  std::shared_ptr<JitKernel> kernel;
  bool reused = false;
  std::string jit_missing;
  const double jit_work = static_cast<double>(s.width) * s.height * s.samples;
  // With a spatial index the whole tape serves only points outside its region: not compiled
  // unless asked for.
  // (jit_built() loads the compiler, so it is asked last: a render that would not compile
  // never loads it.)
  const bool worth = opts.jit == RenderOptions::Jit::Auto && !spatial && jit_work >= kJitFrom;
  const bool compiling = opts.jit == RenderOptions::Jit::On || (worth && jit_built());
  if (compiling)
    ;
  else if (opts.jit == RenderOptions::Jit::Off)
    jit_missing = "--no-jit";
  else if (worth || !jit_configured())
    JitKernel::compile(tape, &jit_missing);  // says why (not built, or its module did not load)
  else
    jit_missing = spatial ? "the spatial index's cell tapes are interpreted; --jit compiles the whole tape"
                          : "the render is too small to pay for compiling; --jit compiles";
  for (int i = 0; i < threads; ++i)
    workers.push_back(std::make_unique<Worker>(scene, tape, lights, images, spatial.get(), nullptr));
  for (auto& w : workers) w->batch.portable_marching = opts.portable_marching;
  if (spatial && cull)
    for (auto& w : workers) {
      w->batch.set_cull(&*cull);
      // (Rays a cone takes to their end are never evaluated: the steps and f layers would
      // tell, so with those asked for, rays march from the eye.)
      w->cones = spatial->has_clearance() && !scene.clip && opts.free_space &&
                 !(aov && (aov->has(Aov::Steps) || aov->has(Aov::F)));
    }
  // Without an index (whose empty cells and shape's box serve the same end), the boxes of the
  // view where the field lies above epsilon, where a ray whose end lies in the same box ends
  // without stepping on: above a ground plane's tallest shape, say. A ray so ended is a miss
  // all the same, so only the layers of steps, reasons, depth and f could tell; with
  // layers asked for, rays march to their end.
  FreeBoxes free;
  // (`--no-prune` is the brute-force path: no interval skipping of either kind.)
  if (scene.dim == 3 && !spatial && !aov && opts.free_space && opts.prune != RenderOptions::Prune::Off) {
    free = free_boxes(tape, view_region(true), s.epsilon);
    if (free.count > 0)
      for (auto& w : workers) w->batch.set_free(&free);
  }
  std::atomic<const JitKernel*> compiled{nullptr};
  if (compiling) {
    KernelCache& cache = kernel_cache();
    std::lock_guard<std::mutex> lock(cache.m);
    if (cache.kernel && cache.tape.same_as(tape)) {
      kernel = cache.kernel;
      reused = true;
      compiled.store(kernel.get(), std::memory_order_release);
    }
  }
  const bool want_slots = jit_work >= kJitSlotsFrom || opts.jit == RenderOptions::Jit::On;
  auto work = [&](int id) {
    Worker& w = *workers[id];
    if (id == 0 && compiling && !reused) {
      // The evaluating entry first; the one for materials at hits, for large renders, after
      // it is out (until then, or without it, the interpreter follows the materials).
      kernel = JitKernel::compile(tape, &jit_missing, false);
      compiled.store(kernel.get(), std::memory_order_release);
      if (kernel && want_slots) kernel->add_slots(tape);
      if (kernel) {
        KernelCache& cache = kernel_cache();
        std::lock_guard<std::mutex> lock(cache.m);
        cache.tape = tape;
        cache.kernel = kernel;
      }
    } else if (id == 0 && reused) {
      // A tape rendered again: its second entry now pays for itself (compiled once).
      kernel->add_slots(tape);
    }
    const JitKernel* mine = nullptr;
    for (int t; (t = next.fetch_add(1)) < tiles;) {
      if (compiling && !mine && (mine = compiled.load(std::memory_order_acquire))) w.batch.use_kernel(mine);
      w.tile(t % tiles_x, t / tiles_x, result.image, aov);
      int d = done.fetch_add(1) + 1;
      if (id == 0 && opts.progress) opts.progress(static_cast<double>(d) / tiles);
    }
  };
  std::vector<std::thread> pool;
  for (int i = 1; i < threads; ++i) pool.emplace_back(work, i);
  work(0);
  for (std::thread& t : pool) t.join();
  if (opts.progress) opts.progress(1.0);
  RenderStats& st = result.stats;
  st.free_boxes = free.count;
  for (const auto& w : workers) {
    st.primary_rays += w->stats.primary_rays;
    st.shadow_rays += w->stats.shadow_rays;
    st.primary_steps += w->stats.primary_steps;
    st.shadow_steps += w->stats.shadow_steps;
    st.max_steps_seen = std::max(st.max_steps_seen, w->stats.max_steps_seen);
    for (int r = 0; r < 3; ++r) st.reasons[r] += w->stats.reasons[r];
    st.ended_inside += w->stats.ended_inside;
    st.cone_rays += w->stats.cone_rays;
    st.tiles_missed += w->stats.tiles_missed;
    st.tape_instructions += w->batch.tape_instructions;
    st.tape_groups += w->batch.groups;
    st.tape_lanes += w->batch.lanes;
  }
  if (spatial) {
    st.pruned = true;
    st.prune = spatial->stats();
  }
  st.jit = kernel != nullptr;
  st.jit_reused = reused;
  st.jit_seconds = kernel && !reused ? kernel->compile_seconds() : 0.0;
  st.jit_missing = jit_missing;
  st.threads = threads;
  st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

}  // namespace sdfray
