#include "sdfray/eval/batch.hpp"

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <type_traits>

#if defined(__AVX2__) && defined(__FMA__)
#include <immintrin.h>
#endif

#include "sdfray/eval/jit.hpp"
#include "sdfray/math/scalar.hpp"

namespace sdfray {

namespace {
void material_program(const Tape& tape, std::vector<uint32_t>* prog, std::vector<int32_t>* slot);
}

void BatchEvaluator::Free::operator()(float* p) const { std::free(p); }

namespace {
// Slots for the tape's instructions over `lanes` lanes, 64-byte aligned, with the constants'
// lanes filled (they are the same in every call), and in *program the other instructions.
void* constant_slots(const Tape& tape, int lanes, std::vector<uint32_t>* program) {
  const size_t n = tape.code.size() * static_cast<size_t>(lanes);
  float* slots = static_cast<float*>(std::aligned_alloc(64, ((n * sizeof(float) + 63) / 64) * 64));
  for (size_t i = 0; i < tape.code.size(); ++i) {
    if (tape.code[i].op == Op::Const) {
      float* o = slots + i * static_cast<size_t>(lanes);
      for (int l = 0; l < lanes; ++l) o[l] = tape.code[i].imm;
    } else {
      program->push_back(static_cast<uint32_t>(i));
    }
  }
  return slots;
}
}  // namespace

BatchEvaluator::BatchEvaluator(const Tape& tape) : tape_(&tape) {
  slots_.reset(static_cast<float*>(constant_slots(tape, kLanes, &program_)));
  material_program(tape, &material_program_, &material_slot_);
  // Values alone run the tape without its material tags, on slots of their own.
  Tape values = values_only(tape);
  if (values.code.size() < tape.code.size()) {
    values_ = std::move(values);
    value_slots_.reset(static_cast<float*>(constant_slots(values_, kLanes, &value_program_)));
  }
}

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr int kBlock = 16;

// m ? x : y by masks, with both values loaded for every lane. A ternary over array elements
// reads one of them under a condition, which the vectoriser turns into masked loads; GCC 12
// gives the second half of a 16-lane block the first half's mask on AVX2, so the lane loops
// never leave it a conditional load.
inline float pick(bool m, float x, float y) {
  const uint32_t mask = 0u - static_cast<uint32_t>(m);
  return std::bit_cast<float>((std::bit_cast<uint32_t>(x) & mask) | (std::bit_cast<uint32_t>(y) & ~mask));
}  // lanes per SIMD block: one AVX-512 register of floats

// smooth_min(a, b, k) for a constant k > 0, without the general path's test of k and its
// NaN tests at each max and min (a third of the vector instructions): the same floats, and NaN
// (the quiet one) wherever a - b is NaN, as smooth_min's NaN-propagating max and min give it
// (`0 > e ? 0 : e` is a maximum that keeps a NaN e).
inline float smooth_min_positive(float a, float b, float k) {
  const float e = k - std::fabs(a - b);
  const float h = (0.f > e ? 0.f : e) / k;
  const float r = std::fma(-(h * h * k), 0.25f, b < a ? b : a);
  return r != r ? kNaN : r;
}

// Runs instructions `prog[0..count)` of `code` over `blocks` blocks of 16 lanes, each
// instruction's lanes in `base + index * kLanes`. The lanes past the caller's count hold copies
// of lane 0, so every loop has a fixed trip count and no remainder. `FillConsts`: a tape seen
// for the first time, run whole (prog is unused: the instructions are 0 .. count - 1), its
// constants broadcast as they come; otherwise the program skips the constants, filled once.
// Each instantiation has one caller, into which GCC inlines it: a second caller of
// run_blocks<false> (an entry without the copies into padded buffers) got it compiled out of
// line, and the interpreter ran 2.5 times slower.
// `L`: the stride of the slots (kLanes, or TapeRunner::kWide). `B`: the lanes of a block,
// kBlock, or 8 for the few points of a small group (one AVX register; most of a pruned field's
// groups hold four points or fewer).
template <bool FillConsts, int L, int B = kBlock>
void run_blocks(const Instr* __restrict code, const uint32_t* prog, size_t count, float* base, const float* x,
                const float* y, const float* z, int blocks) {
  const int n = blocks * B;
  for (size_t pi = 0; pi < count; ++pi) {
    const uint32_t idx = FillConsts ? static_cast<uint32_t>(pi) : prog[pi];
    const Instr& in = code[idx];
    float* __restrict o = base + size_t(idx) * L;
    if (in.op == Op::Dist3) {  // (its argument fields are offsets, not slots)
      const float ox = offset_of(in, 0), oy = offset_of(in, 1), oz = offset_of(in, 2), r = in.imm;
      for (int blk = 0; blk < n; blk += B)
        for (int i = blk; i < blk + B; ++i) {
          const float dx = x[i] + ox, dy = y[i] + oy, dz = z[i] + oz;
          o[i] = std::sqrt(std::fma(dx, dx, std::fma(dy, dy, dz * dz))) + r;
        }
      continue;
    }
    const float* __restrict a = base + size_t(in.a) * L;
    const float* __restrict b = base + size_t(in.b) * L;
    const float* __restrict c = base + size_t(in.c) * L;
#define SDFRAY_LANES(expr)                        \
  for (int blk = 0; blk < n; blk += B)            \
    for (int i = blk; i < blk + B; ++i) o[i] = (expr);
    switch (in.op) {
      case Op::Const:
        if constexpr (FillConsts) {
          const float v = in.imm;
          SDFRAY_LANES(v)
        }
        break;
      case Op::VarX: SDFRAY_LANES(x[i]) break;
      case Op::VarY: SDFRAY_LANES(y[i]) break;
      case Op::VarZ: SDFRAY_LANES(z[i]) break;
      case Op::Neg: SDFRAY_LANES(-a[i]) break;
      case Op::Abs: SDFRAY_LANES(std::fabs(a[i])) break;
      case Op::Sqrt: SDFRAY_LANES(std::sqrt(a[i])) break;
      case Op::Square: SDFRAY_LANES(a[i] * a[i]) break;
      case Op::Sin:
        // The vectorised polynomial for every lane, then the library for the huge arguments.
        SDFRAY_LANES(sin_reduced(a[i]))
        for (int i = 0; i < n; ++i)
          if (!(std::fabs(a[i]) <= kTrigReduceLimit)) o[i] = std::sin(a[i]);
        break;
      case Op::Cos:
        SDFRAY_LANES(cos_reduced(a[i]))
        for (int i = 0; i < n; ++i)
          if (!(std::fabs(a[i]) <= kTrigReduceLimit)) o[i] = std::cos(a[i]);
        break;
      case Op::Tan: for (int i = 0; i < n; ++i) o[i] = std::tan(a[i]); break;
      case Op::Asin: for (int i = 0; i < n; ++i) o[i] = std::asin(a[i]); break;
      case Op::Acos: for (int i = 0; i < n; ++i) o[i] = std::acos(a[i]); break;
      case Op::Atan: for (int i = 0; i < n; ++i) o[i] = std::atan(a[i]); break;
      case Op::Exp: for (int i = 0; i < n; ++i) o[i] = std::exp(a[i]); break;
      case Op::Ln: for (int i = 0; i < n; ++i) o[i] = std::log(a[i]); break;
      case Op::Floor: SDFRAY_LANES(std::floor(a[i])) break;
      case Op::Fract: SDFRAY_LANES(a[i] - std::floor(a[i])) break;
      case Op::Sign: SDFRAY_LANES(a[i] > 0.f ? 1.f : (a[i] < 0.f ? -1.f : a[i])) break;
      case Op::Add: SDFRAY_LANES(a[i] + b[i]) break;
      case Op::Sub: SDFRAY_LANES(a[i] - b[i]) break;
      case Op::Mul: SDFRAY_LANES(a[i] * b[i]) break;
      case Op::Div: SDFRAY_LANES(a[i] / b[i]) break;
      case Op::Min:
        SDFRAY_LANES(pick((a[i] != a[i]) | (b[i] != b[i]), kNaN, pick(b[i] < a[i], b[i], a[i]))) break;
      case Op::Max:
        SDFRAY_LANES(pick((a[i] != a[i]) | (b[i] != b[i]), kNaN, pick(b[i] > a[i], b[i], a[i]))) break;
      case Op::Pow: for (int i = 0; i < n; ++i) o[i] = std::pow(a[i], b[i]); break;
      case Op::Atan2: for (int i = 0; i < n; ++i) o[i] = std::atan2(a[i], b[i]); break;
      case Op::Mod: SDFRAY_LANES(std::fma(-b[i], std::floor(a[i] / b[i]), a[i])) break;
      case Op::Less: SDFRAY_LANES(a[i] < b[i] ? 1.f : 0.f) break;
      case Op::LessEqual: SDFRAY_LANES(a[i] <= b[i] ? 1.f : 0.f) break;
      case Op::Equal: SDFRAY_LANES(a[i] == b[i] ? 1.f : 0.f) break;
      case Op::Select: SDFRAY_LANES(pick(a[i] != 0.f, b[i], c[i])) break;
      case Op::SmoothMin:
        if (code[in.c].op == Op::Const && code[in.c].imm > 0.f) {
          const float k = code[in.c].imm;
          SDFRAY_LANES(smooth_min_positive(a[i], b[i], k))
        } else {
          SDFRAY_LANES(smooth_min(a[i], b[i], c[i]))
        }
        break;
      case Op::Material: SDFRAY_LANES(a[i]) break;
      case Op::MulAdd: SDFRAY_LANES(std::fma(a[i], b[i], c[i])) break;
      case Op::AddImm: {
        const float v = in.imm;
        SDFRAY_LANES(a[i] + v)
        break;
      }
      case Op::Length3: SDFRAY_LANES(std::sqrt(std::fma(a[i], a[i], std::fma(b[i], b[i], c[i] * c[i])))) break;
      case Op::Dist3: break;  // (above)
    }
#undef SDFRAY_LANES
  }
}

// Copies the n points into padded buffers: lanes n.. up to the next block of B hold lane 0.
template <int B = kBlock>
int pad_inputs(const float* x, const float* y, const float* z, int n, float* px, float* py, float* pz) {
  const int blocks = (n + B - 1) / B;
  for (int i = 0; i < n; ++i) px[i] = x[i], py[i] = y[i], pz[i] = z[i];
  for (int i = n; i < blocks * B; ++i) px[i] = x[0], py[i] = y[0], pz[i] = z[0];
  return blocks;
}

}  // namespace

void BatchEvaluator::run(const float* __restrict x, const float* __restrict y, const float* __restrict z,
                         int n, float* __restrict out, bool keep_slots) {
  if (n <= 0) return;
  alignas(64) float px[kLanes], py[kLanes], pz[kLanes];
  const int blocks = pad_inputs(x, y, z, n, px, py, pz);
  // (The materials need the second entry, which may still be compiling: the interpreter
  // stores the same slots meanwhile.)
  if (kernel_ && (!keep_slots || kernel_->has_slots())) {
    alignas(64) float r[kLanes];
    if (keep_slots) kernel_->run_slots(px, py, pz, r, blocks, slots_.get(), kLanes);
    else kernel_->run(px, py, pz, r, blocks);
    for (int i = 0; i < n; ++i) out[i] = r[i];
    return;
  }
  const bool tagless = !keep_slots && value_slots_;
  const Tape& t = tagless ? values_ : *tape_;
  const std::vector<uint32_t>& prog = tagless ? value_program_ : program_;
  float* base = tagless ? value_slots_.get() : slots_.get();
  run_blocks<false, kLanes>(t.code.data(), prog.data(), prog.size(), base, px, py, pz, blocks);
  const float* r = base + size_t(t.code.size() - 1) * kLanes;
  for (int i = 0; i < n; ++i) out[i] = r[i];
}

void BatchEvaluator::eval_blocks(const float* x, const float* y, const float* z, int blocks, float* out) {
  if (blocks <= 0) return;
  if (kernel_) return kernel_->run(x, y, z, out, blocks);
  run(x, y, z, blocks * kBlock, out, false);
}

template <int L>
void TapeRunner::run(const Tape& tape, const float* x, const float* y, const float* z, int n, float* out) {
  if (n <= 0) return;
  alignas(64) float px[L], py[L], pz[L];
  const bool small = n <= 8;
  const int blocks = small ? pad_inputs<8>(x, y, z, n, px, py, pz) : pad_inputs(x, y, z, n, px, py, pz);
  const size_t need = tape.code.size() * L;
  if (capacity_ < need) {
    slots_.reset(static_cast<float*>(std::aligned_alloc(64, need * sizeof(float))));
    capacity_ = need;
  }
  float* base = slots_.get();
  if (small) run_blocks<true, L, 8>(tape.code.data(), nullptr, tape.code.size(), base, px, py, pz, blocks);
  else run_blocks<true, L>(tape.code.data(), nullptr, tape.code.size(), base, px, py, pz, blocks);
  const float* r = base + size_t(tape.code.size() - 1) * L;
  for (int i = 0; i < n; ++i) out[i] = r[i];
}

void TapeRunner::eval(const Tape& tape, const float* x, const float* y, const float* z, int n, float* out) {
  run<BatchEvaluator::kLanes>(tape, x, y, z, n, out);
}

void TapeRunner::eval_wide(const Tape& tape, const float* x, const float* y, const float* z, int n, float* out) {
  run<kWide>(tape, x, y, z, n, out);
}

namespace {

// Which instructions can carry a material: tags, and every instruction with an argument that
// carries one. slot[i] is i's row among them, or -1.
void material_program(const Tape& tape, std::vector<uint32_t>* prog, std::vector<int32_t>* slot) {
  prog->clear();
  slot->assign(tape.code.size(), -1);
  for (size_t i = 0; i < tape.code.size(); ++i) {
    const Instr& in = tape.code[i];
    const OpInfo& info = op_info(in.op);
    bool reached = info.material == MaterialRule::Tag;
    if (info.arity >= 1 && (*slot)[in.a] >= 0) reached = true;
    if (info.arity >= 2 && (*slot)[in.b] >= 0) reached = true;
    if (info.arity >= 3 && (*slot)[in.c] >= 0) reached = true;
    if (!reached) continue;
    (*slot)[i] = static_cast<int32_t>(prog->size());
    prog->push_back(static_cast<uint32_t>(i));
  }
}

// Follows the materials through the program over lanes whose values are in `base` (the rules
// of PointEvaluator::eval_material), writing the output's material of each lane to `out`.
void follow_materials(const Tape& tape, const float* base, int n, const std::vector<uint32_t>& prog,
                      const std::vector<int32_t>& slot, std::vector<MaterialSample>* rows, MaterialSample* out) {
  constexpr int L = BatchEvaluator::kLanes;
  if (rows->size() < prog.size() * L) rows->resize(prog.size() * L);
  const Instr* code = tape.code.data();
  static const MaterialSample kNone{};
  auto row = [&](uint32_t arg) -> const MaterialSample* {
    const int32_t r = slot[arg];
    return r < 0 ? nullptr : &(*rows)[size_t(r) * L];
  };
  for (uint32_t idx : prog) {
    const Instr& in = code[idx];
    const OpInfo& info = op_info(in.op);
    MaterialSample* m = &(*rows)[size_t(slot[idx]) * L];
    const MaterialSample* ma = info.arity >= 1 ? row(in.a) : nullptr;
    const MaterialSample* mb = info.arity >= 2 ? row(in.b) : nullptr;
    const MaterialSample* mc = info.arity >= 3 ? row(in.c) : nullptr;
    auto at = [&](const MaterialSample* r, int i) -> const MaterialSample& { return r ? r[i] : kNone; };
    const float* va = base + size_t(in.a) * L;
    const float* vb = base + size_t(in.b) * L;
    const float* vc = base + size_t(in.c) * L;
    switch (info.material) {
      case MaterialRule::Tag:
        for (int i = 0; i < n; ++i) m[i] = MaterialSample{static_cast<int>(in.imm), 0, 0.f};
        break;
      case MaterialRule::Pick:
        for (int i = 0; i < n; ++i)
          m[i] = (in.op == Op::Min ? vb[i] < va[i] : vb[i] > va[i]) ? at(mb, i) : at(ma, i);
        break;
      case MaterialRule::Choose:
        for (int i = 0; i < n; ++i) m[i] = va[i] != 0.f ? at(mb, i) : at(mc, i);
        break;
      case MaterialRule::Blend:
        for (int i = 0; i < n; ++i) {
          const float a = va[i], b = vb[i], k = vc[i];
          const bool a_wins = !(b < a);
          m[i] = a_wins ? at(ma, i) : at(mb, i);
          const MaterialSample& loser = a_wins ? at(mb, i) : at(ma, i);
          const float h = k > 0.f ? max(k - abs(a - b), 0.f) / k : 0.f;
          if (h > 0.f && loser.id != m[i].id) {
            m[i].other = loser.id;
            m[i].weight = 0.5f * h;
          }
        }
        break;
      case MaterialRule::First:
        for (int i = 0; i < n; ++i) {
          if (at(ma, i).id) m[i] = at(ma, i);
          else if (at(mb, i).id) m[i] = at(mb, i);
          else if (at(mc, i).id) m[i] = at(mc, i);
          else m[i] = kNone;
        }
        break;
    }
  }
  const MaterialSample* r = row(tape.output());
  for (int i = 0; i < n; ++i) out[i] = r ? r[i] : kNone;
}

}  // namespace

void BatchEvaluator::eval_material(const float* x, const float* y, const float* z, int n, float* out,
                                   MaterialSample* mats) {
  if (n <= 0) return;
  run(x, y, z, n, out, true);  // the materials follow the values left in the slots
  follow_materials(*tape_, slots_.get(), n, material_program_, material_slot_, &mats_, mats);
}

void TapeRunner::eval_material(const Tape& tape, const float* x, const float* y, const float* z, int n, float* out,
                               MaterialSample* mats) {
  if (n <= 0) return;
  eval(tape, x, y, z, n, out);
  material_program(tape, &prog_, &slot_);
  follow_materials(tape, slots_.get(), n, prog_, slot_, &mats_, mats);
}

// The lanes the compiled evaluator calls out for (eval/jit.hpp): the same expressions as
// run_blocks above, over one block.
extern "C" void sdfray_lanes16(uint32_t op, const float* a, const float* b, float* o) {
  constexpr int n = JitKernel::kBlock;
  switch (static_cast<Op>(op)) {
    case Op::Sin:
      for (int i = 0; i < n; ++i) o[i] = sin_reduced(a[i]);
      for (int i = 0; i < n; ++i)
        if (!(std::fabs(a[i]) <= kTrigReduceLimit)) o[i] = std::sin(a[i]);
      break;
    case Op::Cos:
      for (int i = 0; i < n; ++i) o[i] = cos_reduced(a[i]);
      for (int i = 0; i < n; ++i)
        if (!(std::fabs(a[i]) <= kTrigReduceLimit)) o[i] = std::cos(a[i]);
      break;
    case Op::Tan: for (int i = 0; i < n; ++i) o[i] = std::tan(a[i]); break;
    case Op::Asin: for (int i = 0; i < n; ++i) o[i] = std::asin(a[i]); break;
    case Op::Acos: for (int i = 0; i < n; ++i) o[i] = std::acos(a[i]); break;
    case Op::Atan: for (int i = 0; i < n; ++i) o[i] = std::atan(a[i]); break;
    case Op::Exp: for (int i = 0; i < n; ++i) o[i] = std::exp(a[i]); break;
    case Op::Ln: for (int i = 0; i < n; ++i) o[i] = std::log(a[i]); break;
    case Op::Pow: for (int i = 0; i < n; ++i) o[i] = std::pow(a[i], b[i]); break;
    case Op::Atan2: for (int i = 0; i < n; ++i) o[i] = std::atan2(a[i], b[i]); break;
    default:
      for (int i = 0; i < n; ++i) o[i] = kNaN;
      break;
  }
}

SphereChain sphere_chain(const Tape& tape, std::vector<uint32_t>* dist3) {
  // (Then every value is used once at most: each join reads the running value, which only the
  // join just before it wrote, and the dist3 just before it, which nothing else reads.)
  const auto& code = tape.code;
  const size_t n = code.size(), base = dist3->size();
  SphereChain c;
  auto fail = [&] {
    dist3->resize(base);
    return SphereChain{};
  };
  uint32_t acc = UINT32_MAX, pending = UINT32_MAX;  // the running value; a dist3 not yet joined
  for (uint32_t i = 0; i < n; ++i) {
    const Instr& in = code[i];
    switch (in.op) {
      case Op::Const:
        break;
      case Op::Dist3:
        if (pending != UINT32_MAX) return fail();
        (acc == UINT32_MAX ? acc : pending) = i;
        dist3->push_back(i);
        break;
      case Op::Min:
      case Op::SmoothMin: {
        const bool smooth = in.op == Op::SmoothMin;
        if (pending == UINT32_MAX) {
          // The cap: min(acc, constant), last.
          if (smooth || i + 1 != n || in.a != acc || code[in.b].op != Op::Const) return fail();
          c.capped = true;
          c.cap = code[in.b].imm;
        } else {
          if (in.a != acc || in.b != pending) return fail();
          const SphereChain::Join j = smooth ? SphereChain::kSmooth : SphereChain::kMin;
          if (c.join != SphereChain::kNone && c.join != j) return fail();
          if (smooth) {
            const Instr& k = code[in.c];
            if (!(k.op == Op::Const && k.imm > 0.f) || (c.join == j && !(k.imm == c.k))) return fail();
            c.k = k.imm;
          }
          c.join = j;
        }
        acc = i, pending = UINT32_MAX;
        break;
      }
      default:
        return fail();
    }
  }
  if (n == 0 || acc != n - 1 || pending != UINT32_MAX) return fail();
  if (c.join == SphereChain::kNone) c.join = SphereChain::kMin;  // one sphere (and its cap)
  c.first = static_cast<uint32_t>(base);
  c.count = static_cast<uint32_t>(dist3->size() - base);
  return c;
}

namespace {
// The generic form: blocks of B lanes (8, or 16 for more points), each step's loop written as
// run_blocks' are, the running value moving between two arrays (in place, GCC left the smooth
// minimum's loop scalar).
template <int B>
void chain_lanes(const Tape& tape, const SphereChain& c, const uint32_t* dist3, const float* __restrict x,
                 const float* __restrict y, const float* __restrict z, int blocks, int count, float* out) {
  constexpr int L = BatchEvaluator::kLanes;
  const int n = blocks * B;
  alignas(64) float d[L], va[L], vb[L];
  float* __restrict acc = va;
  float* __restrict next = vb;
  auto dist = [&](const Instr& in, float* __restrict o) {
    const float ox = offset_of(in, 0), oy = offset_of(in, 1), oz = offset_of(in, 2), r = in.imm;
    for (int blk = 0; blk < n; blk += B)
      for (int i = blk; i < blk + B; ++i) {
        const float dx = x[i] + ox, dy = y[i] + oy, dz = z[i] + oz;
        o[i] = std::sqrt(std::fma(dx, dx, std::fma(dy, dy, dz * dz))) + r;
      }
  };
#define SDFRAY_LANES(expr)             \
  for (int blk = 0; blk < n; blk += B) \
    for (int i = blk; i < blk + B; ++i) next[i] = (expr);
  auto join = [&](const float* __restrict v) {
    if (c.join == SphereChain::kSmooth) {
      const float k = c.k;
      SDFRAY_LANES(smooth_min_positive(acc[i], v[i], k))
    } else {
      SDFRAY_LANES(pick((acc[i] != acc[i]) | (v[i] != v[i]), kNaN, pick(v[i] < acc[i], v[i], acc[i])))
    }
    std::swap(acc, next);
  };
  dist(tape.code[dist3[c.first]], acc);
  for (uint32_t j = 1; j < c.count; ++j) dist(tape.code[dist3[c.first + j]], d), join(d);
  if (c.capped) {
    const float cap = c.cap;
    SDFRAY_LANES(pick((acc[i] != acc[i]) | (cap != cap), kNaN, pick(cap < acc[i], cap, acc[i])))
    std::swap(acc, next);
  }
#undef SDFRAY_LANES
  for (int i = 0; i < count; ++i) out[i] = acc[i];
}

// Spheres whose distances chain_blocks and chain_pair buffer at once (chain_pair takes chains
// of at most this many).
constexpr uint32_t kChainRun = 64;
#if defined(__AVX2__) && defined(__FMA__)
// The same in AVX registers (chain_blocks; GCC left chain_lanes<8>'s smooth minimums
// scalar), read and written in place (a partial block by masks: copies into padded arrays
// took a third of the time). The same operations, so the same floats.
inline __m256 dist8(const Instr& in, __m256 x, __m256 y, __m256 z) {
  const __m256 dx = _mm256_add_ps(x, _mm256_set1_ps(offset_of(in, 0))),
               dy = _mm256_add_ps(y, _mm256_set1_ps(offset_of(in, 1))),
               dz = _mm256_add_ps(z, _mm256_set1_ps(offset_of(in, 2)));
  const __m256 q = _mm256_fmadd_ps(dx, dx, _mm256_fmadd_ps(dy, dy, _mm256_mul_ps(dz, dz)));
  return _mm256_add_ps(_mm256_sqrt_ps(q), _mm256_set1_ps(in.imm));
}
// pick((a != a) | (b != b), NaN, pick(b < a, b, a)): run_blocks' min.
inline __m256 min8(__m256 a, __m256 b) {
  const __m256 m = _mm256_min_ps(b, a);  // (minps: b < a ? b : a, a where either is NaN)
  return _mm256_blendv_ps(m, _mm256_set1_ps(kNaN), _mm256_cmp_ps(a, b, _CMP_UNORD_Q));
}
// smooth_min_positive(a, b, k), but for a NaN's bits: where a or b is NaN the result is a NaN,
// though not necessarily kNaN (canonical8 makes it so, once, at a chain's end). Where |a - b|
// >= k the blend is off (h = 0, and the fused step adds -0 to the min, which leaves it as it
// is). No test skips the blend where every lane is that far: it is on in about two joins in
// three of molecule.json's cells, and the branch's mispredictions cost more than the division
// and products it saved (its chains took a fifth longer).
inline __m256 smooth8(__m256 a, __m256 b, __m256 k) {
  const __m256 sign = _mm256_set1_ps(-0.f), zero = _mm256_setzero_ps();
  const __m256 e = _mm256_sub_ps(k, _mm256_andnot_ps(sign, _mm256_sub_ps(a, b)));
  const __m256 g = _mm256_max_ps(zero, e);  // (maxps: 0 > e ? 0 : e)
  const __m256 h = _mm256_div_ps(g, k);
  const __m256 m = _mm256_min_ps(b, a);
  // -(hk 0.25) + m: the fused step of -hk, 0.25 and m (the negation is exact).
  return _mm256_fnmadd_ps(_mm256_mul_ps(_mm256_mul_ps(h, h), k), _mm256_set1_ps(0.25f), m);
}
// A NaN as kNaN, other values as they are.
inline __m256 canonical8(__m256 a) { return _mm256_blendv_ps(a, _mm256_set1_ps(kNaN), _mm256_cmp_ps(a, a, _CMP_UNORD_Q)); }
// The AVX registers chain_blocks runs in: eight lanes, a partial block by masks.
struct Avx8 {
  using V = __m256;
  static constexpr int kWidth = 8;
  static __m256i mask(int left) {
    return _mm256_cmpgt_epi32(_mm256_set1_epi32(left), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
  }
  static V load(const float* p, int left) { return left >= 8 ? _mm256_loadu_ps(p) : _mm256_maskload_ps(p, mask(left)); }
  static void store(float* p, int left, V v) {
    if (left >= 8) _mm256_storeu_ps(p, v);
    else _mm256_maskstore_ps(p, mask(left), v);
  }
  static V splat(float f) { return _mm256_set1_ps(f); }
  static V dist(const Instr& in, V x, V y, V z) { return dist8(in, x, y, z); }
  static V min(V a, V b) { return min8(a, b); }
  static V smooth(V a, V b, V k) { return smooth8(a, b, k); }
  static V canonical(V a) { return canonical8(a); }
  static V sub(V a, V b) { return _mm256_sub_ps(a, b); }
  static V plain_min(V a, V b) { return _mm256_min_ps(a, b); }
  // Whether a >= b in every one of the first `left` lanes (all eight from eight on).
  static bool all_ge(V a, V b, int left) {
    const int lanes = left >= 8 ? 0xff : (1 << left) - 1;
    return (_mm256_movemask_ps(_mm256_cmp_ps(a, b, _CMP_GE_OQ)) & lanes) == lanes;
  }
};

// A chain over n points in registers of R, two blocks of R::kWidth lanes interleaved (a last
// block alone: two thirds of molecule.json's calls fit one block), read and written in place.
//
// The running value a_j = join(a_{j-1}, d_j) is a chain of dependences, one join after the
// other, where the spheres' distances d_j are not: so the distances of a run of spheres come
// first, each kept in a buffer, and then the joins, of only the spheres that can change the
// running value. A join takes a_{j-1} as it is, bit for bit, wherever d_j >= a_{j-1} + k (a
// smooth minimum's blend is off there, h = 0, and min(a, d) is a). (Chains of plain minimums,
// whose joins are short, run straight.) The running value is never above the smallest
// distance before it, m_{j-1} = min(d_1 .. d_{j-1}): a smooth minimum is min(a, d) less
// h^2 k / 4 >= 0, rounded by a fused step whose exact value is at most min(a, d), itself a
// float. So where d_j - m_{j-1}, rounded, is at least k in every lane of the block, it is so
// for d_j - a_{j-1} too (rounding keeps order), and the sphere is left out. A NaN fails that
// test and keeps its sphere (and a NaN running value stays NaN either way); so does the
// first sphere (m_0 is infinite). On molecule.json's cells, most spheres of a cell lie
// beyond the blend of a nearer one.
template <class R, bool kSmoothJoin>
void chain_blocks(const Tape& tape, const SphereChain& c, const uint32_t* dist3, const float* x, const float* y,
                  const float* z, int n, float* out) {
  using V = typename R::V;
  constexpr int W = R::kWidth;
  constexpr uint32_t kRun = kChainRun;
  const Instr* code = tape.code.data();
  const uint32_t* idx = dist3 + c.first;
  const V k = R::splat(kSmoothJoin ? c.k : 0.f);
  const V inf = R::splat(std::numeric_limits<float>::infinity());
  auto join = [&](V a, V d) {
    if constexpr (kSmoothJoin) return R::smooth(a, d, k);
    else return R::min(a, d);
  };
  V buf0[kRun], buf1[kRun];
  uint32_t need[kRun];
  // One block (left1 == 0) or two, from o0.
  auto blocks = [&](auto two, int o0) {
    constexpr bool kTwo = decltype(two)::value;
    const int o1 = o0 + W, left0 = n - o0, left1 = kTwo ? n - o1 : 0;
    const V x0 = R::load(x + o0, left0), y0 = R::load(y + o0, left0), z0 = R::load(z + o0, left0);
    V x1 = x0, y1 = y0, z1 = z0;
    if constexpr (kTwo) x1 = R::load(x + o1, left1), y1 = R::load(y + o1, left1), z1 = R::load(z + o1, left1);
    V a0 = inf, a1 = inf, m0 = inf, m1 = inf;
    if constexpr (!kSmoothJoin) {
      // A min's latency is short: the joins keep up with the distances, and buffering costs
      // more than it leaves out (1,000 and 10,000 random spheres: 5 to 8 % more time).
      a0 = R::dist(code[idx[0]], x0, y0, z0);
      if constexpr (kTwo) a1 = R::dist(code[idx[0]], x1, y1, z1);
      for (uint32_t j = 1; j < c.count; ++j) {
        const Instr& in = code[idx[j]];
        a0 = R::min(a0, R::dist(in, x0, y0, z0));
        if constexpr (kTwo) a1 = R::min(a1, R::dist(in, x1, y1, z1));
      }
    }
    for (uint32_t base = 0; kSmoothJoin && base < c.count; base += kRun) {
      const uint32_t run = std::min(kRun, c.count - base);
      uint32_t nn = 0;
      for (uint32_t j = 0; j < run; ++j) {
        const Instr& in = code[idx[base + j]];
        const V d0 = R::dist(in, x0, y0, z0);
        buf0[j] = d0;
        bool out_of_reach = R::all_ge(R::sub(d0, m0), k, left0);
        m0 = R::plain_min(m0, d0);
        if constexpr (kTwo) {
          const V d1 = R::dist(in, x1, y1, z1);
          buf1[j] = d1;
          out_of_reach &= R::all_ge(R::sub(d1, m1), k, left1);
          m1 = R::plain_min(m1, d1);
        }
        need[nn] = j;
        nn += !out_of_reach;
      }
      uint32_t s = 0;
      if (base == 0) {  // (the first sphere is never left out)
        a0 = buf0[0], s = 1;
        if constexpr (kTwo) a1 = buf1[0];
      }
      for (; s < nn; ++s) {
        const uint32_t j = need[s];
        a0 = join(a0, buf0[j]);
        if constexpr (kTwo) a1 = join(a1, buf1[j]);
      }
    }
    if constexpr (kSmoothJoin) a0 = R::canonical(a0), a1 = R::canonical(a1);  // (smooth() leaves NaNs' bits)
    if (c.capped) a0 = R::min(a0, R::splat(c.cap)), a1 = R::min(a1, R::splat(c.cap));
    R::store(out + o0, left0, a0);
    if constexpr (kTwo) R::store(out + o1, left1, a1);
  };
  int o0 = 0;
  for (; o0 + W < n; o0 += 2 * W) blocks(std::true_type{}, o0);
  if (o0 < n) blocks(std::false_type{}, o0);
}
// Two chains of smooth unions over two sets of up to R::kWidth points each (one block each)
// and up to kRun spheres each: chain_blocks's steps for each, the distances of one and then
// of the other, and then their joins interleaved: two chains of dependences, where one
// block's joins leave the core waiting on each join's latency. The same floats as
// chain_blocks.
template <class R>
void chain_pair(const Tape& ta, const SphereChain& ca, const float* xa, const float* ya, const float* za, int na,
                float* outa, const Tape& tb, const SphereChain& cb, const float* xb, const float* yb, const float* zb,
                int nb, float* outb, const uint32_t* dist3) {
  using V = typename R::V;
  constexpr uint32_t kRun = kChainRun;
  V buf0[kRun], buf1[kRun];
  uint32_t need0[kRun], need1[kRun];
  // The distances of one chain, and the spheres that can change its running value.
  auto distances = [&](const Tape& t, const SphereChain& c, const float* x, const float* y, const float* z, int n,
                       V* buf, uint32_t* need) {
    const Instr* code = t.code.data();
    const uint32_t* idx = dist3 + c.first;
    const V k = R::splat(c.k), x0 = R::load(x, n), y0 = R::load(y, n), z0 = R::load(z, n);
    V m = R::splat(std::numeric_limits<float>::infinity());
    uint32_t nn = 0;
    for (uint32_t j = 0; j < c.count; ++j) {
      const V d = R::dist(code[idx[j]], x0, y0, z0);
      buf[j] = d;
      const bool out_of_reach = R::all_ge(R::sub(d, m), k, n);
      m = R::plain_min(m, d);
      need[nn] = j;
      nn += !out_of_reach;
    }
    return nn;
  };
  buf0[0] = buf1[0] = R::splat(0.f);  // (both chains have a first sphere: for the compiler)
  const uint32_t n0 = distances(ta, ca, xa, ya, za, na, buf0, need0);
  const uint32_t n1 = distances(tb, cb, xb, yb, zb, nb, buf1, need1);
  const V k0 = R::splat(ca.k), k1 = R::splat(cb.k);
  V a0 = buf0[0], a1 = buf1[0];  // (the first sphere is never left out)
  uint32_t s = 1;
  for (const uint32_t both = std::min(n0, n1); s < both; ++s)
    a0 = R::smooth(a0, buf0[need0[s]], k0), a1 = R::smooth(a1, buf1[need1[s]], k1);
  for (uint32_t s0 = s; s0 < n0; ++s0) a0 = R::smooth(a0, buf0[need0[s0]], k0);
  for (uint32_t s1 = s; s1 < n1; ++s1) a1 = R::smooth(a1, buf1[need1[s1]], k1);
  a0 = R::canonical(a0), a1 = R::canonical(a1);
  if (ca.capped) a0 = R::min(a0, R::splat(ca.cap));
  if (cb.capped) a1 = R::min(a1, R::splat(cb.cap));
  R::store(outa, na, a0);
  R::store(outb, nb, a1);
}
#endif
#if defined(__AVX512F__)
// The chains in 512-bit registers (chain_blocks), sixteen lanes at a time: the same
// operations, so the same floats. Where a core runs 512-bit operations at full width, a call
// of up to sixteen points is one block instead of two.
inline __m512 dist16(const Instr& in, __m512 x, __m512 y, __m512 z) {
  const __m512 dx = _mm512_add_ps(x, _mm512_set1_ps(offset_of(in, 0))),
               dy = _mm512_add_ps(y, _mm512_set1_ps(offset_of(in, 1))),
               dz = _mm512_add_ps(z, _mm512_set1_ps(offset_of(in, 2)));
  const __m512 q = _mm512_fmadd_ps(dx, dx, _mm512_fmadd_ps(dy, dy, _mm512_mul_ps(dz, dz)));
  // (maskz with every lane: GCC 12 warns of _mm512_sqrt_ps's undefined pass-through operand)
  return _mm512_add_ps(_mm512_maskz_sqrt_ps(static_cast<__mmask16>(0xffff), q), _mm512_set1_ps(in.imm));
}
inline __m512 min16(__m512 a, __m512 b) {
  const __m512 m = _mm512_maskz_min_ps(static_cast<__mmask16>(0xffff), b, a);  // (b < a ? b : a)
  return _mm512_mask_blend_ps(_mm512_cmp_ps_mask(a, b, _CMP_UNORD_Q), m, _mm512_set1_ps(kNaN));
}
inline __m512 smooth16(__m512 a, __m512 b, __m512 k) {
  const __m512 zero = _mm512_setzero_ps();
  const __m512 e = _mm512_sub_ps(k, _mm512_abs_ps(_mm512_sub_ps(a, b)));
  const __m512 g = _mm512_maskz_max_ps(static_cast<__mmask16>(0xffff), zero, e);  // (0 > e ? 0 : e)
  const __m512 h = _mm512_div_ps(g, k);
  const __m512 m = _mm512_maskz_min_ps(static_cast<__mmask16>(0xffff), b, a);
  const __m512 hk = _mm512_mul_ps(_mm512_mul_ps(h, h), k);
  return _mm512_fnmadd_ps(hk, _mm512_set1_ps(0.25f), m);  // (as smooth8's)
}
inline __m512 canonical16(__m512 a) {
  return _mm512_mask_blend_ps(_mm512_cmp_ps_mask(a, a, _CMP_UNORD_Q), a, _mm512_set1_ps(kNaN));
}
// The 512-bit registers: sixteen lanes, a partial block by the lanes' masks.
struct Avx16 {
  using V = __m512;
  static constexpr int kWidth = 16;
  static __mmask16 mask(int left) {
    return left >= 16 ? static_cast<__mmask16>(0xffff) : static_cast<__mmask16>((1u << left) - 1u);
  }
  static V load(const float* p, int left) { return _mm512_maskz_loadu_ps(mask(left), p); }
  static void store(float* p, int left, V v) { _mm512_mask_storeu_ps(p, mask(left), v); }
  static V splat(float f) { return _mm512_set1_ps(f); }
  static V dist(const Instr& in, V x, V y, V z) { return dist16(in, x, y, z); }
  static V min(V a, V b) { return min16(a, b); }
  static V smooth(V a, V b, V k) { return smooth16(a, b, k); }
  static V canonical(V a) { return canonical16(a); }
  static V sub(V a, V b) { return _mm512_sub_ps(a, b); }
  static V plain_min(V a, V b) { return _mm512_maskz_min_ps(static_cast<__mmask16>(0xffff), a, b); }
  static bool all_ge(V a, V b, int left) {
    const __mmask16 lanes = mask(left);
    return _mm512_mask_cmp_ps_mask(lanes, a, b, _CMP_GE_OQ) == lanes;
  }
};
#endif
}  // namespace

bool chain_pairs(const SphereChain& c, int n) {
#if defined(__AVX512F__)
  constexpr int kWidth = 16;
#elif defined(__AVX2__) && defined(__FMA__)
  constexpr int kWidth = 8;
#else
  constexpr int kWidth = 0;
#endif
  return c.join == SphereChain::kSmooth && c.count >= 1 && c.count <= kChainRun && n > 0 && n <= kWidth;
}

bool run_chain_pair(const Tape& ta, const SphereChain& ca, const float* xa, const float* ya, const float* za, int na,
                    float* outa, const Tape& tb, const SphereChain& cb, const float* xb, const float* yb,
                    const float* zb, int nb, float* outb, const uint32_t* dist3) {
  if (!chain_pairs(ca, na) || !chain_pairs(cb, nb)) return false;
#if defined(__AVX512F__)
  chain_pair<Avx16>(ta, ca, xa, ya, za, na, outa, tb, cb, xb, yb, zb, nb, outb, dist3);
  return true;
#elif defined(__AVX2__) && defined(__FMA__)
  chain_pair<Avx8>(ta, ca, xa, ya, za, na, outa, tb, cb, xb, yb, zb, nb, outb, dist3);
  return true;
#else
  (void)ta, (void)xa, (void)ya, (void)za, (void)outa, (void)tb, (void)xb, (void)yb, (void)zb, (void)outb, (void)dist3;
  return false;
#endif
}

void run_chain(const Tape& tape, const SphereChain& chain, const uint32_t* dist3, const float* x, const float* y,
               const float* z, int n, float* out, bool portable) {
  if (n <= 0 || chain.join == SphereChain::kNone) return;
#if defined(__AVX2__) && defined(__FMA__)
  if (!portable) {
#if defined(__AVX512F__)
    if (chain.join == SphereChain::kSmooth) chain_blocks<Avx16, true>(tape, chain, dist3, x, y, z, n, out);
    else chain_blocks<Avx16, false>(tape, chain, dist3, x, y, z, n, out);
    return;
#endif
    if (chain.join == SphereChain::kSmooth) chain_blocks<Avx8, true>(tape, chain, dist3, x, y, z, n, out);
    else chain_blocks<Avx8, false>(tape, chain, dist3, x, y, z, n, out);
    return;
  }
#endif
  constexpr int L = BatchEvaluator::kLanes;
  alignas(64) float px[L], py[L], pz[L];
  if (n <= 8) {
    const int blocks = pad_inputs<8>(x, y, z, n, px, py, pz);
    chain_lanes<8>(tape, chain, dist3, px, py, pz, blocks, n, out);
  } else {
    const int blocks = pad_inputs(x, y, z, n, px, py, pz);
    chain_lanes<kBlock>(tape, chain, dist3, px, py, pz, blocks, n, out);
  }
}

}  // namespace sdfray
