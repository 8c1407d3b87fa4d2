// Evaluator conformance: every opcode of the table, on awkward inputs (signed zeros, multiples of
// pi and their neighbours, huge and tiny values, denormals, NaN, infinities) and random ones,
// through every evaluator, against the point evaluator (the reference):
//   - the batch evaluator: the same float, bit for bit (any NaN where the reference is NaN);
//   - the compiled evaluator (eval/jit.hpp, in builds with LLVM): the same float, bit for bit;
//   - the gradient evaluator's value: the same float, bit for bit;
//   - the interval evaluator: the enclosure of [v, v] contains the reference value, and on
//     random boxes the enclosure contains the reference at random points of the box, for single
//     ops and for random composed tapes; a decided choice is the value of the chosen argument.
// Then tape simplification: on random scenes and boxes, the simplified tape gives the same
// float and the same material at random points of the box.
#include <array>
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "sdfray/eval/batch.hpp"
#include "sdfray/eval/gradient.hpp"
#include "sdfray/eval/interval.hpp"
#include "sdfray/eval/jit.hpp"
#include "sdfray/eval/point.hpp"
#include "sdfray/eval/run.hpp"
#include "sdfray/eval/trim.hpp"
#include "sdfray/ir/builder.hpp"
#include "sdfray/ir/simplify.hpp"
#include "sdfray/lang/evaluate.hpp"
#include "sdfray/scene/scene.hpp"

namespace {

using namespace sdfray;

constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

const Op kAllOps[] = {
#define SDFRAY_X(name, num, arity, text, rule) Op::name,
    SDFRAY_OPCODES(SDFRAY_X)
#undef SDFRAY_X
};

// Per opcode: where its random arguments come from. The switch has no default, so a new opcode
// does not compile until it has a case here (and the test below checks each one is filled in).
struct OpCase {
  bool defined = false;
  float lo = -10.f, hi = 10.f;  // random arguments (each argument) are drawn from here
};

OpCase case_for(Op op) {
  switch (op) {
    case Op::Const:
    case Op::VarX:
    case Op::VarY:
    case Op::VarZ:
    case Op::Neg:
    case Op::Abs:
    case Op::Square:
    case Op::Floor:
    case Op::Fract:
    case Op::Sign:
    case Op::Add:
    case Op::Sub:
    case Op::Mul:
    case Op::Div:
    case Op::Min:
    case Op::Max:
    case Op::Atan2:
    case Op::Mod:
    case Op::Material:
    case Op::MulAdd:
    case Op::AddImm:
    case Op::Length3:
    case Op::Dist3:
    case Op::Atan:
    case Op::Tan:
      return {true, -10.f, 10.f};
    case Op::Sqrt:
    case Op::Ln:
      return {true, -1.f, 20.f};
    case Op::Sin:
    case Op::Cos:
      return {true, -40.f, 40.f};
    case Op::Asin:
    case Op::Acos:
      return {true, -1.25f, 1.25f};
    case Op::Exp:
      return {true, -100.f, 100.f};
    case Op::Pow:
      return {true, -4.f, 4.f};
    case Op::Less:
    case Op::LessEqual:
    case Op::Equal:
    case Op::Select:
      return {true, -2.f, 2.f};
    case Op::SmoothMin:
      return {true, -1.f, 1.f};
  }
  return {};
}

std::vector<float> awkward_values() {
  using lim = std::numeric_limits<float>;
  const float tiny = lim::denorm_min(), least = lim::min(), most = lim::max();
  std::vector<float> v = {0.f,   -0.f,   1.f,    -1.f,    0.5f,    -0.5f,   2.f,   -2.f,  3.f,
                          1e30f, -1e30f, 1e-30f, -1e-30f, 1e-40f,  -1e-40f, tiny,  least, most,
                          kNaN,  kInf,   -kInf,  65536.f, 65537.f, 1e6f,    0.25f, 100.5f};
  for (float m : {0.5f, 1.f, 1.5f, 2.f, 3.f, 100.f}) {
    for (float s : {1.f, -1.f}) {
      const float x = s * m * kPi;
      v.push_back(x);
      v.push_back(std::nextafter(x, kInf));
      v.push_back(std::nextafter(x, -kInf));
    }
  }
  return v;
}

// The random tests are deterministic; SDFRAY_CONFORMANCE_SEED=n shifts every seed by n (to
// search further by hand).
unsigned seed(unsigned base) {
  const char* s = std::getenv("SDFRAY_CONFORMANCE_SEED");
  return base + (s ? static_cast<unsigned>(std::strtoul(s, nullptr, 10)) : 0u);
}

bool same(float a, float b) {
  return (a != a && b != b) || std::bit_cast<uint32_t>(a) == std::bit_cast<uint32_t>(b);
}

std::string show(float v) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.9g (0x%08x)", v, std::bit_cast<uint32_t>(v));
  return buf;
}

// x, y, z and then the op over them (Dist3, which reads the point, with offsets of every sign).
Tape single_op(Op op, float imm = 0.f) {
  Tape t;
  t.code = {{Op::VarX}, {Op::VarY}, {Op::VarZ}};
  t.code.push_back(has_offsets(op) ? dist3_instr(-0.75f, 1.5f, 0.f, imm) : Instr{op, 0, 1, 2, imm});
  return t;
}

Interval interval_of(float v) { return Interval::point(v); }

// A float drawn inside a box (its ends included, NaN when the box allows it).
float sample(const Interval& b, std::mt19937& rng) {
  std::uniform_int_distribution<int> pick(0, 15);
  const int p = pick(rng);
  if (b.maybe_nan && p == 0) return kNaN;
  if (p == 1) return b.lo;
  if (p == 2) return b.hi;
  double lo = std::isfinite(b.lo) ? b.lo : -3.4e38, hi = std::isfinite(b.hi) ? b.hi : 3.4e38;
  if (lo > hi) return b.lo;
  double t = std::uniform_real_distribution<double>(0.0, 1.0)(rng);
  if (p == 3) t = t * t * t * 1e-3;  // close to the lower end
  float v = static_cast<float>(lo + t * (hi - lo));
  return std::min(std::max(v, b.lo), b.hi);
}

float random_value(const OpCase& oc, const std::vector<float>& awk, std::mt19937& rng) {
  if (std::uniform_int_distribution<int>(0, 3)(rng) == 0)
    return awk[std::uniform_int_distribution<size_t>(0, awk.size() - 1)(rng)];
  return std::uniform_real_distribution<float>(oc.lo, oc.hi)(rng);
}

Interval random_box(const OpCase& oc, const std::vector<float>& awk, std::mt19937& rng) {
  float a = random_value(oc, awk, rng), b = random_value(oc, awk, rng);
  if (std::uniform_int_distribution<int>(0, 4)(rng) == 0) b = a;  // a point
  const bool nan = a != a || b != b || std::uniform_int_distribution<int>(0, 19)(rng) == 0;
  if (a != a) a = -kInf;
  if (b != b) b = kInf;
  if (b < a) std::swap(a, b);
  return {a, b, nan};
}

TEST(Conformance, EveryOpcodeHasACase) {
  EXPECT_EQ(std::size(kAllOps), static_cast<size_t>(kOpCount));
  for (Op op : kAllOps) EXPECT_TRUE(case_for(op).defined) << op_info(op).text;
}

// Runs every evaluator at the given argument triples of one op and compares.
void check_points(Op op, const std::vector<std::array<float, 3>>& args, int* compared) {
  const OpInfo& info = op_info(op);
  std::unique_ptr<JitKernel> kernel;  // the op's tape compiled, once
  for (size_t start = 0; start < args.size(); start += BatchEvaluator::kLanes) {
    const int n = static_cast<int>(std::min<size_t>(BatchEvaluator::kLanes, args.size() - start));
    float x[BatchEvaluator::kLanes] = {}, y[BatchEvaluator::kLanes] = {},
          z[BatchEvaluator::kLanes] = {};
    float out[BatchEvaluator::kLanes] = {};
    // Const reads its immediate: one tape per value, so the batch runs one lane at a time.
    if (op == Op::Const) {
      for (int i = 0; i < n; ++i) {
        const float imm = args[start + i][0];
        Tape t = single_op(op, imm);
        BatchEvaluator batch(t);
        batch.eval(x, y, z, 1, out);
        const float ref = PointEvaluator(t).eval(0.f, 0.f, 0.f);
        EXPECT_TRUE(same(ref, out[0])) << "const " << show(imm);
        if (std::unique_ptr<JitKernel> k = JitKernel::compile(t)) {
          BatchEvaluator compiled(t);
          compiled.use_kernel(k.get());
          compiled.eval(x, y, z, 1, out);
          EXPECT_TRUE(same(ref, out[0])) << "compiled const " << show(imm);
        }
        EXPECT_TRUE(same(ref, GradientEvaluator(t).eval({0.f, 0.f, 0.f}).v));
        IntervalEvaluator iv(t);
        EXPECT_TRUE(iv.eval({0, 0}, {0, 0}, {0, 0}).contains(ref)) << show(imm);
        ++*compared;
      }
      continue;
    }
    const float imm = op == Op::Material ? 3.f : op == Op::AddImm ? -0.75f : op == Op::Dist3 ? -0.5f : 0.f;
    Tape t = single_op(op, imm);
    for (int i = 0; i < n; ++i) {
      x[i] = args[start + i][0];
      y[i] = args[start + i][1];
      z[i] = args[start + i][2];
    }
    BatchEvaluator batch(t);
    batch.eval(x, y, z, n, out);
    // The runner of a pruned field's tapes: over all n lanes (blocks of 16), and five at a
    // time (its path for groups of at most eight points, in blocks of 8).
    TapeRunner runner;
    float run_out[BatchEvaluator::kLanes] = {}, small_out[BatchEvaluator::kLanes] = {};
    runner.eval(t, x, y, z, n, run_out);
    for (int s = 0; s < n; s += 5) runner.eval(t, x + s, y + s, z + s, std::min(5, n - s), small_out + s);
    float jit_out[BatchEvaluator::kLanes] = {};
    if (!kernel) kernel = JitKernel::compile(t);
    EXPECT_EQ(kernel != nullptr, jit_built());
    if (kernel) {
      BatchEvaluator compiled(t);
      compiled.use_kernel(kernel.get());
      compiled.eval(x, y, z, n, jit_out);
    }
    PointEvaluator point(t);
    GradientEvaluator grad(t);
    IntervalEvaluator iv(t);
    for (int i = 0; i < n; ++i) {
      const float ref = point.eval(x[i], y[i], z[i]);
      std::string where = std::string(info.text) + "(" + show(x[i]);
      if (info.arity >= 2 || has_offsets(op)) where += ", " + show(y[i]);
      if (info.arity >= 3 || has_offsets(op)) where += ", " + show(z[i]);
      where += ") = " + show(ref);
      EXPECT_TRUE(same(ref, out[i])) << "batch: " << show(out[i]) << " at " << where;
      EXPECT_TRUE(same(ref, run_out[i])) << "tape runner: " << show(run_out[i]) << " at " << where;
      EXPECT_TRUE(same(ref, small_out[i])) << "tape runner, 5 lanes: " << show(small_out[i]) << " at " << where;
      if (kernel) {
        EXPECT_TRUE(same(ref, jit_out[i])) << "compiled: " << show(jit_out[i]) << " at " << where;
      }
      const float dv = grad.eval({x[i], y[i], z[i]}).v;
      EXPECT_TRUE(same(ref, dv)) << "gradient: " << show(dv) << " at " << where;
      const Interval r = iv.eval(interval_of(x[i]), interval_of(y[i]), interval_of(z[i]));
      EXPECT_TRUE(r.contains(ref)) << "interval [" << show(r.lo) << ", " << show(r.hi) << "] nan "
                                   << r.maybe_nan << " at " << where;
      ++*compared;
    }
  }
}

TEST(Conformance, AwkwardInputsEveryEvaluator) {
  const std::vector<float> awk = awkward_values();
  for (Op op : kAllOps) {
    // (Dist3 reads the whole point: every triple, as for three arguments.)
    const int arity = has_offsets(op) ? 3 : op_info(op).arity;
    std::vector<std::array<float, 3>> args;
    for (float a : awk) {
      if (arity < 2) {
        args.push_back({a, 0.f, 0.f});
        continue;
      }
      for (float b : awk) {
        if (arity < 3) {
          args.push_back({a, b, 0.f});
          continue;
        }
        for (float c : awk) args.push_back({a, b, c});
      }
    }
    int compared = 0;
    check_points(op, args, &compared);
    EXPECT_EQ(compared, static_cast<int>(args.size()));
  }
}

// A smooth minimum whose blend k is a constant (as every scene's are): the batch evaluators
// take a shorter path for k > 0, which must give the point evaluator's floats, NaN where it
// gives NaN. Every awkward pair (a, b), for blends from the least subnormal to infinity, and
// k <= 0 and NaN (the general path).
TEST(Conformance, SmoothMinOfAConstantBlend) {
  const std::vector<float> awk = awkward_values();
  const float tiny = std::numeric_limits<float>::denorm_min();
  int compared = 0;
  for (float k : {tiny, 1e-30f, 0.026f, 1.f, 3.f, 1e30f, kInf, 0.f, -0.f, -1.f, kNaN}) {
    Tape t;
    t.code = {{Op::VarX}, {Op::VarY}, {Op::Const, 0, 0, 0, k}, {Op::SmoothMin, 0, 1, 2, 0.f}};
    PointEvaluator point(t);
    BatchEvaluator batch(t);
    TapeRunner runner;
    std::vector<std::array<float, 2>> pairs;
    for (float a : awk)
      for (float b : awk) pairs.push_back({a, b});
    for (size_t start = 0; start < pairs.size(); start += 16) {
      const int n = static_cast<int>(std::min<size_t>(16, pairs.size() - start));
      float x[16] = {}, y[16] = {}, z[16] = {}, out[16], run_out[16], small_out[16];
      for (int i = 0; i < n; ++i) x[i] = pairs[start + i][0], y[i] = pairs[start + i][1];
      batch.eval(x, y, z, n, out);
      runner.eval(t, x, y, z, n, run_out);
      for (int s = 0; s < n; s += 5) runner.eval(t, x + s, y + s, z + s, std::min(5, n - s), small_out + s);
      for (int i = 0; i < n; ++i) {
        const float ref = point.eval(x[i], y[i], 0.f);
        EXPECT_TRUE(same(ref, smooth_min(x[i], y[i], k)));
        const bool ok = same(ref, out[i]) && same(ref, run_out[i]) && same(ref, small_out[i]);
        EXPECT_TRUE(ok) << "smooth-min(" << show(x[i]) << ", " << show(y[i]) << ", " << show(k) << "): point "
                        << show(ref) << ", batch " << show(out[i]) << ", runner " << show(run_out[i]) << " / "
                        << show(small_out[i]);
        compared += ok;
      }
    }
  }
  EXPECT_EQ(compared, 11 * static_cast<int>(awk.size() * awk.size()));
}

TEST(Conformance, RandomInputsEveryEvaluator) {
  std::mt19937 rng(seed(1234));
  for (Op op : kAllOps) {
    const OpCase oc = case_for(op);
    std::uniform_real_distribution<float> u(oc.lo, oc.hi);
    std::vector<std::array<float, 3>> args;
    for (int i = 0; i < 2000; ++i) args.push_back({u(rng), u(rng), u(rng)});
    int compared = 0;
    check_points(op, args, &compared);
    EXPECT_EQ(compared, 2000);
  }
}

// The argument a decided choice stands for (see ir/simplify.cpp).
int chosen_arg(const Instr& in, uint8_t choice) {
  if (choice == kBoth) return -1;
  if (in.op == Op::Select) return static_cast<int>(choice == kFirst ? in.b : in.c);
  return static_cast<int>(choice == kFirst ? in.a : in.b);
}

// Every slot's enclosure contains the reference slot value at `p`, and every decided choice's
// value is its chosen argument's, bit for bit. Returns false (after reporting) on a failure.
bool check_box_point(const Tape& t, const IntervalEvaluator& iv, const float p[3],
                     std::vector<float>& slots, const std::string& what) {
  run_tape<float>(t, p, slots);
  const auto& encl = iv.values();
  const auto& ch = iv.choices();
  for (size_t i = 0; i < t.code.size(); ++i) {
    if (!encl[i].contains(slots[i])) {
      ADD_FAILURE() << what << ": instruction " << i << " (" << op_info(t.code[i].op).text
                    << ") value " << show(slots[i]) << " outside [" << show(encl[i].lo) << ", "
                    << show(encl[i].hi) << "] nan " << encl[i].maybe_nan << " at (" << show(p[0])
                    << ", " << show(p[1]) << ", " << show(p[2]) << ")\n"
                    << t.to_text();
      return false;
    }
    const int c = chosen_arg(t.code[i], ch[i]);
    if (c >= 0 && !same(slots[i], slots[c])) {
      ADD_FAILURE() << what << ": choice " << int(ch[i]) << " of instruction " << i << " ("
                    << op_info(t.code[i].op).text << ") gives " << show(slots[c]) << ", the op "
                    << show(slots[i]) << "\n"
                    << t.to_text();
      return false;
    }
  }
  return true;
}

TEST(Conformance, IntervalSingleOpsOnRandomBoxes) {
  std::mt19937 rng(seed(99));
  const std::vector<float> awk = awkward_values();
  std::vector<float> slots;
  for (Op op : kAllOps) {
    const OpCase oc = case_for(op);
    int decided = 0, points = 0;
    for (int trial = 0; trial < 3000; ++trial) {
      const float imm = op == Op::Const ? random_value(oc, awk, rng) : 3.f;
      const Tape t = single_op(op, imm);
      Interval box[3];
      for (auto& b : box) b = random_box(oc, awk, rng);
      IntervalEvaluator iv(t);
      iv.eval(box[0], box[1], box[2]);
      decided += iv.choices().back() != kBoth;
      bool ok = true;
      for (int k = 0; k < 24 && ok; ++k) {
        const float p[3] = {sample(box[0], rng), sample(box[1], rng), sample(box[2], rng)};
        ok = check_box_point(t, iv, p, slots, op_info(op).text.data());
        ++points;
      }
      if (!ok) break;
    }
    EXPECT_EQ(points, 3000 * 24) << op_info(op).text;
    if (op == Op::Min || op == Op::Max || op == Op::Select || op == Op::SmoothMin) {
      EXPECT_GT(decided, 300) << op_info(op).text;
    }
  }
}

// A random tape: x, y, z, a few constants, then `ops` random instructions whose arguments lean
// towards the most recent values (so the tape is deep: depth ~6 for 12 instructions).
Tape random_tape(std::mt19937& rng, const std::vector<float>& awk, int ops) {
  Tape t;
  t.code = {{Op::VarX}, {Op::VarY}, {Op::VarZ}};
  std::uniform_real_distribution<float> u(-3.f, 3.f);
  for (int i = 0; i < 3; ++i) {
    const bool odd = std::uniform_int_distribution<int>(0, 5)(rng) == 0;
    t.code.push_back(
        {Op::Const, 0, 0, 0,
         odd ? awk[std::uniform_int_distribution<size_t>(0, awk.size() - 1)(rng)] : u(rng)});
  }
  for (int i = 0; i < ops; ++i) {
    const Op op = kAllOps[std::uniform_int_distribution<int>(4, kOpCount - 1)(rng)];
    const uint32_t n = static_cast<uint32_t>(t.code.size());
    auto arg = [&] {
      const uint32_t back = std::uniform_int_distribution<uint32_t>(1, std::min(n, 4u))(rng);
      return std::uniform_int_distribution<int>(0, 2)(rng) == 0
                 ? std::uniform_int_distribution<uint32_t>(0, n - 1)(rng)
                 : n - back;
    };
    Instr in{op, arg(), arg(), arg(), 0.f};
    if (op == Op::Material) in.imm = float(std::uniform_int_distribution<int>(2, 9)(rng));
    auto immediate = [&] {
      return std::uniform_int_distribution<int>(0, 5)(rng) == 0
                 ? awk[std::uniform_int_distribution<size_t>(0, awk.size() - 1)(rng)]
                 : u(rng);
    };
    if (op == Op::AddImm) in.imm = immediate();
    if (op == Op::Dist3) {
      const float ox = immediate(), oy = immediate(), oz = immediate();
      in = dist3_instr(ox, oy, oz, immediate());
    }
    t.code.push_back(in);
  }
  return t;
}

TEST(Conformance, IntervalComposedTapesOnRandomBoxes) {
  std::mt19937 rng(seed(2024));
  const std::vector<float> awk = awkward_values();
  const OpCase wide{true, -4.f, 4.f};
  std::vector<float> slots;
  int points = 0;
  for (int trial = 0; trial < 4000; ++trial) {
    const Tape t = random_tape(rng, awk, 12);
    IntervalEvaluator iv(t);
    for (int boxes = 0; boxes < 4; ++boxes) {
      Interval box[3];
      for (auto& b : box) b = random_box(wide, awk, rng);
      iv.eval(box[0], box[1], box[2]);
      bool ok = true;
      for (int k = 0; k < 16 && ok; ++k) {
        const float p[3] = {sample(box[0], rng), sample(box[1], rng), sample(box[2], rng)};
        ok = check_box_point(t, iv, p, slots, "composed");
        points += ok;
      }
      if (!ok) return;
    }
  }
  EXPECT_EQ(points, 4000 * 4 * 16);
}

// The compiled evaluator on random composed tapes (every opcode, awkward constants) at random
// and awkward points: the batch evaluator's floats and materials, bit for bit. Without LLVM in the build,
// compile() must say so.
TEST(Conformance, CompiledTapesMatchTheInterpreter) {
  std::string why;
  if (!jit_built()) {
    EXPECT_EQ(JitKernel::compile(single_op(Op::Add, 0.f), &why), nullptr);
    EXPECT_EQ(why, "this build has no compiled evaluator (LLVM was not found when it was configured)");
    return;
  }
  std::mt19937 rng(seed(77));
  const std::vector<float> awk = awkward_values();
  constexpr int L = BatchEvaluator::kLanes;
  int compared = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const Tape t = random_tape(rng, awk, 24);
    std::unique_ptr<JitKernel> kernel = JitKernel::compile(t, &why);
    ASSERT_NE(kernel, nullptr) << why;
    BatchEvaluator interp(t), compiled(t);
    compiled.use_kernel(kernel.get());
    alignas(64) float x[L], y[L], z[L], a[L], b[L];
    std::uniform_real_distribution<float> u(-4.f, 4.f);
    for (int i = 0; i < L; ++i) {
      auto value = [&] {
        return std::uniform_int_distribution<int>(0, 7)(rng) == 0
                   ? awk[std::uniform_int_distribution<size_t>(0, awk.size() - 1)(rng)]
                   : u(rng);
      };
      x[i] = value(), y[i] = value(), z[i] = value();
    }
    const int n = 1 + trial % L;  // every lane count, with the padding of the last block
    interp.eval(x, y, z, n, a);
    compiled.eval(x, y, z, n, b);
    for (int i = 0; i < n; ++i) {
      ASSERT_TRUE(same(a[i], b[i])) << "tape\n" << t.to_text() << "at (" << show(x[i]) << ", " << show(y[i])
                                    << ", " << show(z[i]) << "): interpreted " << show(a[i]) << ", compiled "
                                    << show(b[i]);
      ++compared;
    }
    // Materials: the compiled code leaves the slots the materials are followed through.
    MaterialSample ma[L], mb[L];
    interp.eval_material(x, y, z, n, a, ma);
    compiled.eval_material(x, y, z, n, b, mb);
    for (int i = 0; i < n; ++i) {
      ASSERT_TRUE(same(a[i], b[i]));
      ASSERT_EQ(ma[i].id, mb[i].id) << t.to_text();
      ASSERT_EQ(ma[i].other, mb[i].other) << t.to_text();
      ASSERT_TRUE(same(ma[i].weight, mb[i].weight)) << t.to_text();
    }
  }
  int expected = 0;
  for (int trial = 0; trial < 300; ++trial) expected += 1 + trial % L;
  EXPECT_EQ(compared, expected);
}

// ---- simplification ---------------------------------------------------------------------------

// A random scene-like field: primitives (spheres, boxes, planes) under materials, combined by
// min, max, max(a, -b), smooth minimums and selects.
struct SceneGen {
  std::mt19937& rng;
  TapeBuilder& b;
  float u(float lo, float hi) { return std::uniform_real_distribution<float>(lo, hi)(rng); }
  int pick(int n) { return std::uniform_int_distribution<int>(0, n - 1)(rng); }
  Sym x() { return Sym(&b, b.var(0)); }
  Sym y() { return Sym(&b, b.var(1)); }
  Sym z() { return Sym(&b, b.var(2)); }
  Sym tag(Sym s) { return sym_op(Op::Material, s, Sym(), Sym(), float(2 + pick(5))); }
  Sym primitive() {
    const float cx = u(-2, 2), cy = u(-2, 2), cz = u(-2, 2);
    Sym px = x() - cx, py = y() - cy, pz = z() - cz;
    Sym d;
    switch (pick(3)) {
      case 0:
        d = sqrt(fma(px, px, fma(py, py, pz * pz))) - u(0.1f, 1.f);
        break;
      case 1: {
        Sym qx = abs(px) - u(0.1f, 1.f), qy = abs(py) - u(0.1f, 1.f), qz = abs(pz) - u(0.1f, 1.f);
        d = max(max(qx, qy), qz);
        break;
      }
      default:
        d = y() - u(-2, 0);
        break;
    }
    return pick(2) ? tag(d) : d;
  }
  Sym tree(int depth) {
    if (depth == 0 || pick(4) == 0) return primitive();
    Sym l = tree(depth - 1), r = tree(depth - 1);
    switch (pick(6)) {
      case 0:
      case 1:
        return min(l, r);
      case 2:
        return max(l, r);
      case 3:
        return max(l, -r);
      case 4: {
        const float k = pick(4) == 0 ? (pick(2) ? 0.f : -0.1f) : u(0.01f, 0.5f);
        return smooth_min(l, r, Sym(k));
      }
      default:
        return select(less(x(), Sym(u(-2, 2))), l, r);
    }
  }
};

void expect_same_material(const MaterialSample& a, const MaterialSample& b, const char* what) {
  EXPECT_EQ(a.id, b.id) << what;
  EXPECT_EQ(a.other, b.other) << what;
  EXPECT_TRUE(same(a.weight, b.weight)) << what;
}

// `ceilings`: the choices also go through IntervalEvaluator::drop_irrelevant.
void check_simplified_scenes(bool ceilings, size_t* kept) {
  std::mt19937 rng(seed(7));
  Simplifier simplifier;
  Tape small;
  size_t before = 0, after = 0;
  int shrunk = 0, points = 0, trials = 0;
  for (int scene = 0; scene < 300; ++scene) {
    TapeBuilder b;
    SceneGen gen{rng, b};
    Sym f = gen.tree(5);
    if (f.is_const()) continue;
    const Tape t = b.finish(f.id, 3);
    IntervalEvaluator iv(t);
    PointEvaluator full(t);
    for (int box = 0; box < 20; ++box) {
      Interval bx[3];
      const float half = gen.u(0.01f, 1.5f);
      for (auto& i : bx) {
        const float c = gen.u(-2.5f, 2.5f);
        i = {c - half, c + half, false};
      }
      iv.eval(bx[0], bx[1], bx[2]);
      Tape fused;
      if (ceilings) iv.specialise(&fused);  // drop_irrelevant(), then the one-pass simplifier
      SimplifyStats st;
      simplifier.run(t, iv.choices().data(), &small, &st);
      if (ceilings) {
        // The one-pass simplification is the simplifier's tape, instruction for instruction.
        ASSERT_EQ(fused.to_text(), small.to_text());
        ASSERT_EQ(fused.dim, small.dim);
      }
      ++trials;
      EXPECT_EQ(st.before, t.size());
      EXPECT_EQ(st.after, small.size());
      ASSERT_LE(small.size(), t.size());
      before += t.size();
      after += small.size();
      shrunk += small.size() < t.size();
      PointEvaluator part(small);
      for (int k = 0; k < 32; ++k) {
        const vec3 p{sample(bx[0], rng), sample(bx[1], rng), sample(bx[2], rng)};
        MaterialSample ma, mb;
        const float va = full.eval_material(p, &ma), vb = part.eval_material(p, &mb);
        ASSERT_TRUE(same(va, vb)) << show(va) << " vs " << show(vb) << "\n"
                                  << t.to_text() << "---\n"
                                  << small.to_text();
        expect_same_material(ma, mb, "material");
        ++points;
      }
    }
  }
  EXPECT_GT(trials, 4000);
  EXPECT_EQ(points, trials * 32);
  // Small boxes decide most choices: the tapes get much shorter on average.
  EXPECT_GT(shrunk, trials / 2);
  EXPECT_LT(after * 2, before);
  *kept = after;
}

TEST(Conformance, SimplifiedTapesAgreeInsideTheirBoxes) {
  size_t plain = 0, ceilings = 0;
  check_simplified_scenes(false, &plain);
  check_simplified_scenes(true, &ceilings);
  EXPECT_LT(ceilings, plain);  // the same boxes: the ceilings drop more
}

// A chain of smooth unions, ((s1 | s2) | s3) | ..., of small spheres along a random walk
// (atoms along a molecule's chain, as in molecule.json), seen from boxes at the surface of
// the walk's last spheres: the interval of the prefix overlaps the near spheres', so the
// interval choices alone keep the spheres that approach the box one by one; the ceilings
// keep those near it. Both keep the whole tape's floats and materials inside the box.
// n spheres of radius 0.032 along a random walk of steps of 0.03 (or `step`), each with a
// material, joined left to right by smooth unions (k = 0.026) or by min; their centres in *centre.
Tape sphere_chain(SceneGen& gen, int n, bool smooth, std::vector<vec3>* centre, float k = 0.026f,
                  float step = 0.03f) {
  vec3 c{0, 0, 0}, heading{1, 0, 0};
  Sym acc;
  for (int i = 0; i < n; ++i) {
    heading = normalize(heading * 4.f + vec3{gen.u(-1, 1), gen.u(-1, 1), gen.u(-1, 1)});
    c = c + heading * step;
    centre->push_back(c);
    Sym px = gen.x() - c.x, py = gen.y() - c.y, pz = gen.z() - c.z;
    Sym d = gen.tag(sqrt(fma(px, px, fma(py, py, pz * pz))) - 0.032f);
    acc = i == 0 ? d : smooth ? smooth_min(acc, d, Sym(k)) : min(acc, d);
  }
  return gen.b.finish(acc.id, 3);
}

// The cells' chains of unions of spheres (eval/batch.hpp, run_chain): the cell tapes of a
// chain of smooth unions and of one of mins, specialised over boxes along it, capped and not,
// are chains, and run_chain (its AVX or AVX-512 code and its portable loops) gives TapeRunner's and the
// point evaluator's floats at points in and around each box and at awkward points, for every
// number of lanes up to 40. Tapes of other shapes are not chains.
TEST(Conformance, SphereChainsRunAsTheirTapes) {
  std::mt19937 rng(seed(17));
  const std::vector<float> awk = awkward_values();
  int chains = 0, compared = 0, spheres = 0;
  for (int smooth = 0; smooth < 2; ++smooth) {
    TapeBuilder b;
    SceneGen gen{rng, b};
    std::vector<vec3> centre;
    const Tape t = values_only(sphere_chain(gen, 60, smooth != 0, &centre));
    IntervalEvaluator iv(t);
    TapeRunner runner;
    for (int trial = 0; trial < 60; ++trial) {
      const vec3 c = centre[static_cast<size_t>(gen.pick(static_cast<int>(centre.size())))];
      const float half = gen.u(0.005f, 0.2f);
      const Interval bx{c.x - half, c.x + half, false}, by{c.y - half, c.y + half, false},
          bz{c.z - half, c.z + half, false};
      iv.eval(bx, by, bz);
      Tape cell;
      iv.specialise(&cell, trial % 3 == 0 ? IntervalEvaluator::kNoCap : std::max(0.25f * half, 0.01f));
      std::vector<uint32_t> idx = {7};  // (appended to)
      const SphereChain ch = sdfray::sphere_chain(cell, &idx);
      ASSERT_NE(ch.join, SphereChain::kNone) << cell.to_text();
      EXPECT_EQ(ch.first, 1u);
      EXPECT_EQ(ch.join, cell.count(Op::SmoothMin) > 0 ? SphereChain::kSmooth : SphereChain::kMin);
      ++chains;
      spheres += ch.count;
      float x[40], y[40], z[40], run_out[40], avx[40], portable[40];
      for (int i = 0; i < 40; ++i) {
        x[i] = gen.u(bx.lo, bx.hi), y[i] = gen.u(by.lo, by.hi), z[i] = gen.u(bz.lo, bz.hi);
        if (i % 7 == 3) x[i] = awk[static_cast<size_t>(gen.pick(static_cast<int>(awk.size())))];
      }
      for (int n : {1, 3, 8, 9, 16, 17, 31, 32, 33, 40}) {
        runner.eval(cell, x, y, z, n, run_out);
        std::fill(avx, avx + 40, -7.f);
        std::fill(portable, portable + 40, -7.f);
        run_chain(cell, ch, idx.data(), x, y, z, n, avx);
        run_chain(cell, ch, idx.data(), x, y, z, n, portable, true);
        PointEvaluator part(cell);
        for (int i = 0; i < n; ++i) {
          const float p = part.eval(x[i], y[i], z[i]);
          const bool ok = same(p, run_out[i]) && same(p, avx[i]) && same(p, portable[i]);
          EXPECT_TRUE(ok) << "at (" << show(x[i]) << ", " << show(y[i]) << ", " << show(z[i]) << "): point "
                          << show(p) << ", runner " << show(run_out[i]) << ", chain " << show(avx[i]) << " / "
                          << show(portable[i]) << "\n" << cell.to_text();
          compared += ok;
        }
        // Lanes past n are not written.
        EXPECT_EQ(avx[n < 40 ? n : 39], n < 40 ? -7.f : avx[39]);
        EXPECT_EQ(portable[n < 40 ? n : 39], n < 40 ? -7.f : portable[39]);
      }
    }
  }
  EXPECT_EQ(chains, 120);
  EXPECT_GT(spheres, 120 * 4);  // most cells keep several spheres
  EXPECT_EQ(compared, 120 * (1 + 3 + 8 + 9 + 16 + 17 + 31 + 32 + 33 + 40));
  // Not chains: a join with the running value second, blends of two sizes, min and smooth
  // minimums mixed, another op, a dist3 used twice; the index list is left as it was.
  auto tape_of = [](std::vector<Instr> code) {
    Tape t;
    t.code = std::move(code);
    return t;
  };
  const Instr s0 = dist3_instr(0.f, 0.f, 0.f, -1.f), s1 = dist3_instr(1.f, 0.f, 0.f, -1.f),
              s2 = dist3_instr(0.f, 1.f, 0.f, -1.f);
  const Tape swapped = tape_of({s0, s1, {Op::Min, 1, 0, 0, 0.f}});
  const Tape two_k = tape_of({s0, s1, {Op::Const, 0, 0, 0, 0.5f}, {Op::SmoothMin, 0, 1, 2, 0.f}, s2,
                              {Op::Const, 0, 0, 0, 0.25f}, {Op::SmoothMin, 3, 4, 5, 0.f}});
  const Tape mixed = tape_of({s0, s1, {Op::Min, 0, 1, 0, 0.f}, s2, {Op::Const, 0, 0, 0, 0.5f},
                              {Op::SmoothMin, 2, 3, 4, 0.f}});
  const Tape other = tape_of({s0, s1, {Op::Max, 0, 1, 0, 0.f}});
  const Tape twice = tape_of({s0, s1, {Op::Min, 0, 1, 0, 0.f}, {Op::Min, 2, 1, 0, 0.f}});
  const Tape zero_k = tape_of({s0, s1, {Op::Const, 0, 0, 0, 0.f}, {Op::SmoothMin, 0, 1, 2, 0.f}});
  for (const Tape* bad : {&swapped, &two_k, &mixed, &other, &twice, &zero_k}) {
    std::vector<uint32_t> idx = {7};
    EXPECT_EQ(sdfray::sphere_chain(*bad, &idx).join, SphereChain::kNone) << bad->to_text();
    EXPECT_EQ(idx, std::vector<uint32_t>{7});
  }
  // One sphere, capped: a chain of one.
  std::vector<uint32_t> idx;
  const SphereChain one = sdfray::sphere_chain(tape_of({s1, {Op::Const, 0, 0, 0, 0.125f}, {Op::Min, 0, 1, 0, 0.f}}), &idx);
  EXPECT_EQ(one.join, SphereChain::kMin);
  EXPECT_EQ(one.count, 1u);
  EXPECT_TRUE(one.capped);
  EXPECT_EQ(one.cap, 0.125f);
}

// Trimmed chains (eval/trim.hpp): a cell tape of a chain of smooth unions, specialised over a
// box (capped and not), trimmed over the same box, gives the cell tape's floats at every point
// of the box: at random points, at its corners and on its faces. Boxes of several sizes, on
// the chain and beside it, for two blends and two spacings; the trim must leave out a good
// part of what the intervals kept where the spheres approach the box one by one, and the
// trimmed tape is still a chain. Chains of mins, other tapes and boxes that are not finite are
// refused.
TEST(Conformance, TrimmedChainsKeepTheirFloats) {
  std::mt19937 rng(seed(29));
  size_t cell_spheres = 0, trimmed_spheres = 0, compared = 0;
  int boxes = 0, trimmed = 0;
  TrimWork work;
  // Steps of 0.03 with blends of 0.026 and 0.05 (neighbours within a blend of each other), and
  // of 0.06 (as far apart as molecule.json's atoms are, for its blend).
  for (auto [k, step] : {std::pair{0.026f, 0.03f}, std::pair{0.05f, 0.03f}, std::pair{0.026f, 0.06f}, std::pair{0.04f, 0.05f}}) {
    TapeBuilder b;
    SceneGen gen{rng, b};
    std::vector<vec3> centre;
    const Tape t = values_only(sphere_chain(gen, 120, true, &centre, k, step));
    size_t before = cell_spheres, after = trimmed_spheres;
    IntervalEvaluator iv(t);
    for (int trial = 0; trial < 150; ++trial) {
      const vec3 c = centre[static_cast<size_t>(gen.pick(static_cast<int>(centre.size())))] +
                     vec3{gen.u(-0.1f, 0.1f), gen.u(-0.1f, 0.1f), gen.u(-0.1f, 0.1f)} * (trial % 2 ? 1.f : 0.2f);
      const float half = trial % 5 == 0 ? gen.u(0.05f, 0.2f) : gen.u(0.003f, 0.05f);
      const Interval box[3] = {{c.x - half, c.x + half, false}, {c.y - half, c.y + half, false},
                               {c.z - half, c.z + half, false}};
      iv.eval(box[0], box[1], box[2]);
      Tape cell;
      iv.specialise(&cell, trial % 3 == 0 ? IntervalEvaluator::kNoCap : std::max(0.5f * half, 0.01f));
      std::vector<uint32_t> idx;
      const SphereChain ch = sdfray::sphere_chain(cell, &idx);
      ASSERT_NE(ch.join, SphereChain::kNone) << cell.to_text();
      if (ch.count < 2) continue;  // (one sphere: nothing to trim)
      ++boxes;
      cell_spheres += ch.count;
      Tape out;
      if (!trim_chain(cell, box, work, &out)) {
        trimmed_spheres += ch.count;
        continue;
      }
      ++trimmed;
      std::vector<uint32_t> idx2;
      const SphereChain tc = sdfray::sphere_chain(out, &idx2);
      ASSERT_NE(tc.join, SphereChain::kNone) << out.to_text();
      ASSERT_LT(tc.count, ch.count);
      EXPECT_EQ(tc.capped, ch.capped);
      trimmed_spheres += tc.count;
      PointEvaluator whole(cell), part(out);
      auto check = [&](float x, float y, float z) {
        const float a = whole.eval(x, y, z), v = part.eval(x, y, z);
        ASSERT_TRUE(same(a, v)) << "at (" << show(x) << ", " << show(y) << ", " << show(z) << "): " << show(a)
                                << " vs " << show(v) << "\ncell:\n" << cell.to_text() << "trimmed:\n" << out.to_text();
        ++compared;
      };
      for (int i = 0; i < 8; ++i)
        check(i & 1 ? box[0].hi : box[0].lo, i & 2 ? box[1].hi : box[1].lo, i & 4 ? box[2].hi : box[2].lo);
      for (int i = 0; i < 400; ++i) {
        float p[3] = {sample(box[0], rng), sample(box[1], rng), sample(box[2], rng)};
        if (i % 4 == 0) p[i / 4 % 3] = i % 8 == 0 ? box[i / 4 % 3].lo : box[i / 4 % 3].hi;  // on a face
        check(p[0], p[1], p[2]);
      }
    }
    std::fprintf(stderr, "k %g, steps %g: %zu spheres in the cells, %zu trimmed\n", k, step, cell_spheres - before,
                 trimmed_spheres - after);
    if (k == 0.026f && step == 0.03f) {
      // Measured: 7,523 spheres in the cells, 4,750 trimmed (a chain whose neighbours all
      // blend keeps more; 0.05 blends reach past every step).
      EXPECT_LT((trimmed_spheres - after) * 4, (cell_spheres - before) * 3);
    }
  }
  std::fprintf(stderr, "%d boxes, %d trimmed: %zu spheres in the cells, %zu trimmed\n", boxes, trimmed, cell_spheres,
               trimmed_spheres);
  EXPECT_EQ(compared, static_cast<size_t>(trimmed) * 408);
  EXPECT_GT(trimmed * 4, boxes);
  // Refused: a chain of mins, a tape that is not a chain, a box that is not finite.
  std::vector<uint32_t> centre_ids;
  TapeBuilder b;
  SceneGen gen{rng, b};
  std::vector<vec3> centre;
  const Tape mins = values_only(sphere_chain(gen, 30, false, &centre));
  const Interval near[3] = {{centre[29].x - 0.01f, centre[29].x + 0.01f, false},
                            {centre[29].y - 0.01f, centre[29].y + 0.01f, false},
                            {centre[29].z - 0.01f, centre[29].z + 0.01f, false}};
  Tape out;
  out.code.push_back(Instr{Op::Const, 0, 0, 0, 3.f});
  EXPECT_FALSE(trim_chain(mins, near, work, &out));
  const Tape smooth = values_only(sphere_chain(gen, 30, true, &centre));
  EXPECT_FALSE(trim_chain(sphere_chain(gen, 30, true, &centre), near, work, &out));  // (material tags)
  Interval open[3] = {near[0], near[1], {-std::numeric_limits<float>::infinity(), 0.f, false}};
  EXPECT_FALSE(trim_chain(smooth, open, work, &out));
  open[2] = {0.f, 0.f, true};
  EXPECT_FALSE(trim_chain(smooth, open, work, &out));
  // Spheres so far out that the float squares overflow (the chain is NaN at the origin,
  // inf - inf, where its last sphere alone would be inf): refused.
  Tape far;
  far.code = {Instr{Op::Const, 0, 0, 0, 1.f}, dist3_instr(-3e20f, 0.f, 0.f, -1.f), dist3_instr(-2e20f, 0.f, 0.f, -1.f),
              Instr{Op::SmoothMin, 1, 2, 0, 0.f}, dist3_instr(-1e20f, 0.f, 0.f, -1.f), Instr{Op::SmoothMin, 3, 4, 0, 0.f}};
  const Interval unit[3] = {{-1.f, 1.f, false}, {-1.f, 1.f, false}, {-1.f, 1.f, false}};
  ASSERT_EQ(sdfray::sphere_chain(far, &centre_ids).join, SphereChain::kSmooth);
  EXPECT_FALSE(trim_chain(far, unit, work, &out));
  ASSERT_EQ(out.code.size(), 1u);  // left alone
  EXPECT_EQ(out.code[0].imm, 3.f);
}

// Whole chains, longer than the run of spheres run_chain buffers at once (64), at points
// near their spheres (where blends and nearer spheres later in the chain decide which
// spheres it may leave out) and at awkward points: the point evaluator's floats.
TEST(Conformance, LongSphereChainsRunAsTheirTapes) {
  std::mt19937 rng(seed(23));
  const std::vector<float> awk = awkward_values();
  int compared = 0;
  for (int smooth = 0; smooth < 2; ++smooth)
    for (int spheres : {63, 64, 65, 150}) {
      TapeBuilder b;
      SceneGen gen{rng, b};
      std::vector<vec3> centre;
      const Tape t = values_only(sphere_chain(gen, spheres, smooth != 0, &centre));
      std::vector<uint32_t> idx;
      const SphereChain ch = sdfray::sphere_chain(t, &idx);
      ASSERT_EQ(ch.join, smooth ? SphereChain::kSmooth : SphereChain::kMin);
      ASSERT_EQ(ch.count, static_cast<uint32_t>(spheres));
      PointEvaluator point(t);
      for (int trial = 0; trial < 20; ++trial) {
        float x[40], y[40], z[40], avx[40], portable[40];
        // Lanes near spheres picked anew for each (trials 0 to 9 close, 10 to 14 farther),
        // or, as a cell's points are, all near one sphere (15 to 19).
        const vec3 shared = centre[static_cast<size_t>(gen.pick(spheres))];
        for (int i = 0; i < 40; ++i) {
          const vec3 c = trial >= 15 ? shared : centre[static_cast<size_t>(gen.pick(spheres))];
          const float r = trial < 10 ? 0.06f : trial < 15 ? 0.3f : 0.03f;
          x[i] = c.x + gen.u(-r, r), y[i] = c.y + gen.u(-r, r), z[i] = c.z + gen.u(-r, r);
          if (i % 11 == 5 && trial < 15) y[i] = awk[static_cast<size_t>(gen.pick(static_cast<int>(awk.size())))];
        }
        const int n = 1 + gen.pick(40);
        run_chain(t, ch, idx.data(), x, y, z, n, avx);
        run_chain(t, ch, idx.data(), x, y, z, n, portable, true);
        for (int i = 0; i < n; ++i) {
          const float p = point.eval(x[i], y[i], z[i]);
          const bool ok = same(p, avx[i]) && same(p, portable[i]);
          EXPECT_TRUE(ok) << spheres << " spheres, at (" << show(x[i]) << ", " << show(y[i]) << ", " << show(z[i])
                          << "): point " << show(p) << ", chain " << show(avx[i]) << " / " << show(portable[i]);
          compared += ok;
        }
      }
    }
  EXPECT_GT(compared, 8 * 20 * 10);
}

// Two cells' chains run together (run_chain_pair) give each chain's floats as run_chain
// gives them alone, for every pair of lane counts up to a register; chains of mins, longer
// chains and more points are refused.
TEST(Conformance, SphereChainPairsRunAsEachAlone) {
  std::mt19937 rng(seed(29));
  TapeBuilder b;
  SceneGen gen{rng, b};
  std::vector<vec3> centre;
  // (60 spheres: a cell along a chain keeps the spheres that approach it, each within the
  // blend of the one before, up to the whole chain.) Two chains of two blends, their cells
  // taken in turn, so that each pair joins two blends.
  std::vector<vec3> centre2;
  const Tape tapes[2] = {values_only(sphere_chain(gen, 60, true, &centre)),
                         values_only(sphere_chain(gen, 60, true, &centre2, 0.05f))};
  IntervalEvaluator ivs[2] = {IntervalEvaluator(tapes[0]), IntervalEvaluator(tapes[1])};
  std::vector<Tape> cells(12);
  std::vector<SphereChain> chains;
  std::vector<uint32_t> idx;
  std::vector<std::array<float, 3>> middle;
  for (Tape& cell : cells) {
    const int which = static_cast<int>(chains.size() % 2);
    const std::vector<vec3>& along = which ? centre2 : centre;
    IntervalEvaluator& iv = ivs[which];
    const vec3 c = along[static_cast<size_t>(gen.pick(static_cast<int>(along.size())))];
    const float half = gen.u(0.01f, 0.04f);
    iv.eval({c.x - half, c.x + half, false}, {c.y - half, c.y + half, false}, {c.z - half, c.z + half, false});
    iv.specialise(&cell, (chains.size() % 4 < 2 ? 1.f : 0.5f) * half);
    chains.push_back(sdfray::sphere_chain(cell, &idx));
    ASSERT_EQ(chains.back().join, SphereChain::kSmooth) << cell.to_text();
    ASSERT_GE(chains.back().count, 3u);
    EXPECT_EQ(chains.back().k, which ? 0.05f : 0.026f);
    middle.push_back({c.x, c.y, c.z});
  }
#if defined(__AVX512F__)
  constexpr int kPairs = 16;  // the lanes of a register, as the library was built
#elif defined(__AVX2__) && defined(__FMA__)
  constexpr int kPairs = 8;
#else
  constexpr int kPairs = 0;
#endif
  const int width = kPairs > 0 ? kPairs : 8;
  int paired = 0, compared = 0;
  for (size_t a = 0; a + 1 < cells.size(); ++a) {
    const size_t bb = a + 1;
    float x[2][16], y[2][16], z[2][16];
    for (int s = 0; s < 2; ++s)
      for (int i = 0; i < 16; ++i) {
        const auto& c = middle[s ? bb : a];
        x[s][i] = c[0] + gen.u(-0.1f, 0.1f), y[s][i] = c[1] + gen.u(-0.1f, 0.1f), z[s][i] = c[2] + gen.u(-0.1f, 0.1f);
      }
    for (int na = 1; na <= width; ++na)
      for (int nb : {1, width / 2 + 1, width}) {
        float pa[16], pb[16], sa[16], sb[16];
        std::fill(pa, pa + 16, -7.f);
        std::fill(pb, pb + 16, -7.f);
        const bool ran = run_chain_pair(cells[a], chains[a], x[0], y[0], z[0], na, pa, cells[bb], chains[bb], x[1], y[1],
                                        z[1], nb, pb, idx.data());
        if (!ran) continue;  // (the portable build pairs nothing: checked below)
        ++paired;
        run_chain(cells[a], chains[a], idx.data(), x[0], y[0], z[0], na, sa);
        run_chain(cells[bb], chains[bb], idx.data(), x[1], y[1], z[1], nb, sb);
        for (int i = 0; i < na; ++i) {
          EXPECT_TRUE(same(pa[i], sa[i])) << show(pa[i]) << " vs " << show(sa[i]);
          compared += same(pa[i], sa[i]);
        }
        for (int i = 0; i < nb; ++i) {
          EXPECT_TRUE(same(pb[i], sb[i])) << show(pb[i]) << " vs " << show(sb[i]);
          compared += same(pb[i], sb[i]);
        }
        if (na < 16) {
          EXPECT_EQ(pa[na], -7.f);  // lanes past n are not written
        }
        if (nb < 16) {
          EXPECT_EQ(pb[nb], -7.f);
        }
      }
  }
  float x[32] = {}, o[32];
  if (kPairs > 0) {
    EXPECT_EQ(paired, 11 * width * 3);
    EXPECT_EQ(compared, 11 * 3 * (width * (width + 1) / 2) + 11 * width * (1 + width / 2 + 1 + width));
    // Refused: more points than a register, a chain of mins.
    EXPECT_FALSE(run_chain_pair(cells[0], chains[0], x, x, x, width + 1, o, cells[1], chains[1], x, x, x, 1, o, idx.data()));
    SphereChain mins = chains[1];
    mins.join = SphereChain::kMin;
    EXPECT_FALSE(run_chain_pair(cells[0], chains[0], x, x, x, 1, o, cells[1], mins, x, x, x, 1, o, idx.data()));
    // ... and a chain of more than 64 spheres (the whole of one of 65).
    std::vector<vec3> unused;
    const Tape long_chain = values_only(sphere_chain(gen, 65, true, &unused));
    std::vector<uint32_t> long_idx;
    const SphereChain lc = sdfray::sphere_chain(long_chain, &long_idx);
    ASSERT_EQ(lc.count, 65u);
    EXPECT_FALSE(run_chain_pair(long_chain, lc, x, x, x, 1, o, long_chain, lc, x, x, x, 1, o, long_idx.data()));
    EXPECT_FALSE(chain_pairs(lc, 1));
    SphereChain sixty_four = lc;
    sixty_four.count = 64;
    EXPECT_TRUE(chain_pairs(sixty_four, 1));
  } else {
    EXPECT_EQ(paired, 0);
  }
}

TEST(Conformance, CeilingsShortenChainsOfSmoothUnions) {
  std::mt19937 rng(seed(11));
  TapeBuilder b;
  SceneGen gen{rng, b};
  constexpr int kSpheres = 200;
  std::vector<vec3> centre;
  const Tape t = sphere_chain(gen, kSpheres, true, &centre);
  IntervalEvaluator iv(t);
  PointEvaluator full(t);
  Simplifier simplifier;
  Tape small;
  size_t plain = 0, ceilings = 0;
  for (int box = 0; box < 50; ++box) {
    // A box of side 0.02 just off one of the last ten spheres.
    const vec3 o = centre[kSpheres - 1 - box % 10];
    const vec3 dir = normalize(vec3{gen.u(-1, 1), gen.u(-1, 1), gen.u(-1, 1)});
    const vec3 m = o + dir * 0.04f;
    Interval bx[3] = {{m.x - 0.01f, m.x + 0.01f, false}, {m.y - 0.01f, m.y + 0.01f, false},
                      {m.z - 0.01f, m.z + 0.01f, false}};
    iv.eval(bx[0], bx[1], bx[2]);
    simplifier.run(t, iv.choices().data(), &small);
    plain += small.size();
    iv.drop_irrelevant();
    simplifier.run(t, iv.choices().data(), &small);
    ceilings += small.size();
    PointEvaluator part(small);
    for (int k = 0; k < 64; ++k) {
      const vec3 p{sample(bx[0], rng), sample(bx[1], rng), sample(bx[2], rng)};
      MaterialSample ma, mb;
      const float va = full.eval_material(p, &ma), vb = part.eval_material(p, &mb);
      ASSERT_TRUE(same(va, vb)) << show(va) << " vs " << show(vb);
      expect_same_material(ma, mb, "material");
    }
  }
  std::fprintf(stderr, "chain of %d spheres (%zu instructions): %zu per box by the intervals, %zu with ceilings\n",
               kSpheres, t.size(), plain / 50, ceilings / 50);
  // Measured: the interval choices keep most of the chain, the ceilings a few spheres.
  EXPECT_GT(plain, 50u * t.size() / 2);
  EXPECT_LT(ceilings * 4, plain);
}

// Capped tapes (specialise(out, cap)): over the box they compute min(f, cap) of the whole
// tape's f, bit for bit, and f's material wherever f < cap; they are never longer than the
// uncapped tapes (but for the min with the cap), and lower caps make them shorter. Chains of 200 small spheres, joined by
// min and by smooth unions, seen from boxes of several sizes near the chain.
TEST(Conformance, CappedTapesComputeTheCappedField) {
  std::mt19937 rng(seed(12));
  for (int smooth = 0; smooth < 2; ++smooth) {
    TapeBuilder b;
    SceneGen gen{rng, b};
    constexpr int kSpheres = 200;
    std::vector<vec3> centre;
    const Tape t = sphere_chain(gen, kSpheres, smooth != 0, &centre);
    IntervalEvaluator iv(t);
    IntervalBatch batch(t);
    PointEvaluator full(t);
    const float kCaps[3] = {0.005f, 0.02f, 0.08f};
    size_t uncapped = 0, capped[3] = {0, 0, 0}, below = 0, at_cap = 0;
    Tape exact, mine, theirs;
    for (int box = 0; box < 40; ++box) {
      const vec3 o = centre[static_cast<size_t>(gen.u(0, kSpheres - 1))];
      // Half the boxes at the surface, half a little off it (where the exact tape keeps
      // every sphere that may be nearest somewhere in the box).
      const vec3 m = o + normalize(vec3{gen.u(-1, 1), gen.u(-1, 1), gen.u(-1, 1)}) *
                             (box % 2 ? gen.u(0.f, 0.05f) : gen.u(0.07f, 0.15f));
      const float h = gen.u(0.005f, 0.03f);
      Interval bx[3] = {{m.x - h, m.x + h, false}, {m.y - h, m.y + h, false}, {m.z - h, m.z + h, false}};
      iv.eval(bx[0], bx[1], bx[2]);
      iv.specialise(&exact);
      uncapped += exact.size();
      for (int ci = 0; ci < 3; ++ci) {
        const float cap = kCaps[ci];
        iv.eval(bx[0], bx[1], bx[2]);
        iv.specialise(&theirs, cap);
        ASSERT_LE(theirs.size(), exact.size() + 2);  // at most the min with the cap more
        capped[ci] += theirs.size();
        // The batch, the box in every lane under the same cap: the same tape.
        Interval xs[8], ys[8], zs[8], outs[8];
        float caps[8];
        for (int k = 0; k < 8; ++k) xs[k] = bx[0], ys[k] = bx[1], zs[k] = bx[2], caps[k] = cap;
        batch.eval(xs, ys, zs, 8, outs);
        batch.specialise(3, &mine);
        EXPECT_EQ(mine.to_text(), exact.to_text());
        batch.eval(xs, ys, zs, 8, outs);
        Tape* one[8] = {nullptr, nullptr, nullptr, nullptr, nullptr, &mine, nullptr, nullptr};
        batch.specialise_all(one, caps);
        ASSERT_EQ(mine.to_text(), theirs.to_text()) << "cap " << cap;
        PointEvaluator part(theirs);
        for (int k = 0; k < 64; ++k) {
          const vec3 p{sample(bx[0], rng), sample(bx[1], rng), sample(bx[2], rng)};
          MaterialSample ma, mb;
          const float va = full.eval_material(p, &ma), vb = part.eval_material(p, &mb);
          ASSERT_TRUE(same(std::min(va, cap), vb)) << show(va) << " capped at " << show(cap) << " vs " << show(vb);
          if (va < cap) {
            expect_same_material(ma, mb, "material below the cap");
            ++below;
          } else {
            ++at_cap;
          }
        }
      }
    }
    std::fprintf(stderr, "%s chain: %zu instructions per box, capped at %g / %g / %g: %zu / %zu / %zu\n",
                 smooth ? "smooth" : "sharp", uncapped / 40, kCaps[0], kCaps[1], kCaps[2], capped[0] / 40,
                 capped[1] / 40, capped[2] / 40);
    EXPECT_GT(below, 1000u);  // both sides of the cap were sampled
    EXPECT_GT(at_cap, 1000u);
    // A low cap keeps less: about half of the sharp chain (measured 20 to 22 instructions a
    // box against 40 to 46 over seven seeds), a quarter to a half less of the smooth one
    // (whose blends reach further: 150 to 344 against 283 to 590).
    if (smooth) EXPECT_LT(capped[0] * 8, uncapped * 7);
    else EXPECT_LT(capped[0] * 3, uncapped * 2);
    EXPECT_LE(capped[0], capped[1]);
    EXPECT_LE(capped[1], capped[2]);
  }
}

// IntervalBatch, the eight-box evaluator: for every box, the enclosure IntervalEvaluator gives
// (bounds bit for bit, the NaN flag) and the tape its specialise() gives, instruction for
// instruction: every opcode as op(x, y, z) and op(x, x, z) (the squares) on random boxes with
// awkward ends, random composed tapes, and random scenes of min, max and smooth unions.
std::string show_iv(const Interval& r) {
  // (Appended piece by piece: "[" + a string set off GCC 12's false -Wrestrict.)
  std::string s = "[";
  s += show(r.lo);
  s += ", ";
  s += show(r.hi);
  s += r.maybe_nan ? "] nan" : "]";
  return s;
}
bool same_iv(const Interval& a, const Interval& b) {
  return std::bit_cast<uint32_t>(a.lo) == std::bit_cast<uint32_t>(b.lo) &&
         std::bit_cast<uint32_t>(a.hi) == std::bit_cast<uint32_t>(b.hi) && a.maybe_nan == b.maybe_nan;
}
// Returns the number of lanes compared (0 at the first difference).
int check_batch(const Tape& t, const Interval (*box)[3], int n, const char* what) {
  IntervalBatch batch(t);
  Interval x[IntervalBatch::kLanes], y[IntervalBatch::kLanes], z[IntervalBatch::kLanes], out[IntervalBatch::kLanes];
  for (int k = 0; k < n; ++k) x[k] = box[k][0], y[k] = box[k][1], z[k] = box[k][2];
  batch.eval(x, y, z, n, out);
  IntervalEvaluator one(t);
  Tape mine, theirs[IntervalBatch::kLanes];
  for (int k = 0; k < n; ++k) {
    const Interval r = one.eval(x[k], y[k], z[k]);
    EXPECT_TRUE(same_iv(r, out[k])) << what << " lane " << k << ": " << show_iv(out[k]) << " vs "
                                    << show_iv(r) << "\n" << t.to_text();
    if (!same_iv(r, out[k])) return 0;
    one.specialise(&theirs[k]);
    batch.specialise(k, &mine);
    EXPECT_EQ(mine.to_text(), theirs[k].to_text()) << what << " lane " << k << "\n" << t.to_text();
    if (mine.to_text() != theirs[k].to_text()) return 0;
  }
  // All the lanes in one pass, and every other lane alone.
  Tape all[IntervalBatch::kLanes];
  Tape* outs[IntervalBatch::kLanes] = {};
  for (int pass = 0; pass < 2; ++pass) {
    for (int k = 0; k < n; ++k) outs[k] = pass == 0 || k % 2 == 0 ? &all[k] : nullptr;
    batch.specialise_all(outs);
    for (int k = 0; k < n; ++k) {
      if (!outs[k]) continue;
      EXPECT_EQ(all[k].to_text(), theirs[k].to_text()) << what << " all lanes, lane " << k << "\n" << t.to_text();
      if (all[k].to_text() != theirs[k].to_text()) return 0;
    }
  }
  // Under caps (every third lane uncapped; the others at the middle of their enclosure): the
  // tapes of the evaluator's specialise(out, cap).
  float caps[IntervalBatch::kLanes];
  for (int k = 0; k < n; ++k) {
    const Interval& r = out[k];
    const bool finite = std::isfinite(r.lo) && std::isfinite(r.hi);
    caps[k] = k % 3 == 2 ? IntervalEvaluator::kNoCap : finite ? 0.5f * r.lo + 0.5f * r.hi : 0.25f;
    outs[k] = &all[k];
  }
  batch.eval(x, y, z, n, out);
  batch.specialise_all(outs, caps);
  std::mt19937 rng(static_cast<unsigned>(t.size() * 31 + static_cast<size_t>(n)));
  PointEvaluator whole(t);
  for (int k = 0; k < n; ++k) {
    one.eval(x[k], y[k], z[k]);
    one.specialise(&theirs[k], caps[k]);
    EXPECT_EQ(all[k].to_text(), theirs[k].to_text()) << what << " capped at " << show(caps[k]) << ", lane " << k
                                                     << "\n" << t.to_text();
    if (all[k].to_text() != theirs[k].to_text()) return 0;
    // And the capped tape computes min(f, cap) of the whole tape's f in its box.
    PointEvaluator part(all[k]);
    for (int j = 0; j < 8; ++j) {
      const vec3 p{sample(x[k], rng), sample(y[k], rng), sample(z[k], rng)};
      const float f = whole.eval(p), capped = part.eval(p);
      const float expected = std::isinf(caps[k]) ? f : (f != f ? f : std::min(f, caps[k]));
      EXPECT_TRUE(same(expected, capped) || (expected == 0.f && capped == 0.f))
          << what << " capped at " << show(caps[k]) << ": " << show(capped) << " for " << show(f) << "\n" << t.to_text();
      if (!(same(expected, capped) || (expected == 0.f && capped == 0.f))) return 0;
    }
  }
  return n;
}

TEST(Conformance, IntervalBatchIsTheEvaluatorPerBox) {
  std::mt19937 rng(seed(31));
  const std::vector<float> awk = awkward_values();
  constexpr int L = IntervalBatch::kLanes;
  Interval box[L][3];
  int lanes = 0, expected = 0;
  for (Op op : kAllOps) {
    const OpCase oc = case_for(op);
    for (int form = 0; form < 2; ++form) {
      for (int trial = 0; trial < 300; ++trial) {
        const float imm = op == Op::Const ? random_value(oc, awk, rng) : 3.f;
        Tape t = single_op(op, imm);
        if (form == 1) t.code.back().b = 0;
        const int n = 1 + std::uniform_int_distribution<int>(0, L - 1)(rng);
        for (int k = 0; k < n; ++k)
          for (auto& b : box[k]) b = random_box(oc, awk, rng);
        lanes += check_batch(t, box, n, op_info(op).text.data());
        expected += n;
      }
    }
  }
  const OpCase wide{true, -4.f, 4.f};
  for (int trial = 0; trial < 1500; ++trial) {
    const Tape t = random_tape(rng, awk, 12);
    for (int k = 0; k < L; ++k)
      for (auto& b : box[k]) b = random_box(wide, awk, rng);
    lanes += check_batch(t, box, L, "composed");
    expected += L;
  }
  for (int scene = 0; scene < 150; ++scene) {
    TapeBuilder b;
    SceneGen gen{rng, b};
    Sym f = gen.tree(5);
    if (f.is_const()) continue;
    const Tape t = b.finish(f.id, 3);
    // A box and its eight octants, as the spatial index evaluates a cell's children.
    const float half = gen.u(0.02f, 1.5f);
    const vec3 c{gen.u(-2.5f, 2.5f), gen.u(-2.5f, 2.5f), gen.u(-2.5f, 2.5f)};
    for (int k = 0; k < L; ++k)
      for (int a = 0; a < 3; ++a) {
        const float lo = c[a] - half + (((k >> a) & 1) ? half : 0.f);
        box[k][a] = {lo, lo + half, false};
      }
    lanes += check_batch(t, box, L, "scene");
    expected += L;
  }
  EXPECT_EQ(lanes, expected);
}

// IntervalBatch::specialise_signs: on random scenes of unions, intersections, differences,
// smooth unions and selects, over boxes at the surface and their octants, each lane's tape
// is below 0 exactly where the whole tape is, and NaN exactly where it is, at points inside
// the box and on its faces; and it keeps less than specialise_all does.
TEST(Conformance, SignTapesKeepTheSign) {
  std::mt19937 rng(seed(41));
  constexpr int L = IntervalBatch::kLanes;
  size_t exact_total = 0, sign_total = 0, points = 0, inside = 0, nans = 0;
  for (int scene = 0; scene < 400; ++scene) {
    TapeBuilder b;
    SceneGen gen{rng, b};
    Sym f = gen.tree(6);
    if (scene % 5 == 0) f = max(f, sqrt(gen.x() - gen.u(-1.f, 1.f)));  // NaN on a half-space
    if (f.is_const()) continue;
    const Tape t = b.finish(f.id, 3);
    PointEvaluator whole(t);
    // A point near the surface (the first sample, of a few, closest to it), and a box about
    // it and its eight octants.
    vec3 c{0.f, 0.f, 0.f};
    float best = kInf;
    for (int k = 0; k < 16; ++k) {
      const vec3 p{gen.u(-2.5f, 2.5f), gen.u(-2.5f, 2.5f), gen.u(-2.5f, 2.5f)};
      const float v = std::fabs(whole.eval(p));
      if (v < best) best = v, c = p;
    }
    const float half = gen.u(0.02f, 1.f);
    Interval x[L], y[L], z[L], out[L];
    for (int k = 0; k < L; ++k) {
      const bool whole_box = scene % 2 == 0 && k == 0;
      Interval box[3];
      for (int a = 0; a < 3; ++a) {
        const float lo = whole_box ? c[a] - half : c[a] - half + (((k >> a) & 1) ? half : 0.f);
        box[a] = {lo, whole_box ? c[a] + half : lo + half, false};
      }
      x[k] = box[0], y[k] = box[1], z[k] = box[2];
    }
    IntervalBatch batch(t);
    Tape exact[L], signs[L];
    Tape* outs[L];
    for (int k = 0; k < L; ++k) outs[k] = &exact[k];
    batch.eval(x, y, z, L, out);
    batch.specialise_all(outs);
    for (int k = 0; k < L; ++k) outs[k] = &signs[k];
    batch.specialise_signs(outs);
    for (int k = 0; k < L; ++k) {
      exact_total += exact[k].size();
      sign_total += signs[k].size();
      PointEvaluator part(signs[k]);
      for (int j = 0; j < 48; ++j) {
        const vec3 p{sample(x[k], rng), sample(y[k], rng), sample(z[k], rng)};
        const float va = whole.eval(p), vb = part.eval(p);
        ++points;
        inside += va < 0.f;
        nans += va != va;
        ASSERT_EQ(va < 0.f, vb < 0.f) << show(va) << " vs " << show(vb) << " at " << p.x << " " << p.y << " "
                                      << p.z << "\n" << t.to_text() << "\nkept:\n" << signs[k].to_text();
        ASSERT_EQ(va != va, vb != vb) << show(va) << " vs " << show(vb) << "\n" << t.to_text();
      }
    }
  }
  std::fprintf(stderr, "sign tapes: %zu instructions against %zu; %zu points, %zu inside, %zu NaN\n", sign_total,
               exact_total, points, inside, nans);
  // Both signs and NaN were met, and the sign tapes are shorter (about half the exact ones:
  // 0.47 to 0.55 over seven seeds).
  EXPECT_GT(inside, points / 20);
  EXPECT_GT(points - inside - nans, points / 20);
  EXPECT_GT(nans, 100u);
  EXPECT_LT(sign_total * 3, exact_total * 2);
}

// The sign tapes where a side is exactly 0 on the box's face: -0 is not below 0, so a side
// that reaches 0 decides nothing by being at or below 0 (one ulp off, these fail).
TEST(Conformance, SignTapesAtZero) {
  for (int form = 0; form < 2; ++form) {
    TapeBuilder b;
    Sym x(&b, b.var(0)), y(&b, b.var(1));
    // Over x, y in [0, 1] the sides of the inner min or max overlap (neither is taken on
    // intervals alone), and the one that is 0 at x = 0 must stay: there the whole is -0.
    const Sym f = form == 0 ? -min(y - 0.5f, abs(x)) : min(max(y - 0.5f, -abs(x)), y + 5.f);
    const Tape t = b.finish(f.id, 2);
    IntervalBatch batch(t);
    Interval xs[1] = {{0.f, 1.f, false}}, ys[1] = {{0.f, 1.f, false}}, zs[1] = {{0.f, 0.f, false}}, out[1];
    batch.eval(xs, ys, zs, 1, out);
    Tape g;
    Tape* outs[1] = {&g};
    batch.specialise_signs(outs);
    PointEvaluator whole(t), part(g);
    int white = 0;
    for (float px : {0.f, 0.25f, 1.f})
      for (float py : {0.f, 0.5f, 1.f}) {
        const float va = whole.eval({px, py, 0.f}), vb = part.eval({px, py, 0.f});
        white += !(va < 0.f);
        EXPECT_EQ(va < 0.f, vb < 0.f) << "form " << form << " at " << px << ", " << py << ": " << show(va) << " vs "
                                      << show(vb) << "\nkept:\n" << g.to_text();
      }
    EXPECT_EQ(white, 7) << "form " << form;
  }
}

TEST(Conformance, SimplifyKeepsOutputAndMaterial) {
  // min(material 5 (x - 1), material 7 (x + 1)) over x in [2, 3]: the first side alone.
  TapeBuilder b;
  Sym x(&b, b.var(0));
  Sym l = sym_op(Op::Material, x - 1.f, Sym(), Sym(), 5.f);
  Sym r = sym_op(Op::Material, x + 1.f, Sym(), Sym(), 7.f);
  const Tape t = b.finish(min(l, r).id, 3);
  IntervalEvaluator iv(t);
  const Interval v = iv.eval({2.f, 3.f}, {0.f, 0.f}, {0.f, 0.f});
  EXPECT_EQ(v.lo, 1.f);
  EXPECT_EQ(v.hi, 2.f);
  EXPECT_EQ(iv.choices().back(), kFirst);
  SimplifyStats st;
  const Tape s = simplify(t, iv.choices(), &st);
  EXPECT_EQ(st.decided, 1u);
  ASSERT_EQ(s.size(), 3u);  // x, x - 1 (an add of -1, fused), material
  EXPECT_EQ(s.code.back().op, Op::Material);
  EXPECT_EQ(s.code.back().imm, 5.f);
  MaterialSample m;
  EXPECT_EQ(PointEvaluator(s).eval_material({2.5f, 0.f, 0.f}, &m), 1.5f);
  EXPECT_EQ(m.id, 5);
  // max instead: undecided over nothing here either, the second side alone.
  const Tape t2 = b.finish(max(l, r).id, 3);
  IntervalEvaluator iv2(t2);
  iv2.eval({2.f, 3.f}, {0.f, 0.f}, {0.f, 0.f});
  EXPECT_EQ(iv2.choices().back(), kSecond);
  const Tape s2 = simplify(t2, iv2.choices());
  EXPECT_EQ(PointEvaluator(s2).eval_material({2.5f, 0.f, 0.f}, &m), 3.5f);
  EXPECT_EQ(m.id, 7);
}

TEST(Conformance, SmoothMinChoiceNeedsTheBlendOff) {
  Tape t = single_op(Op::SmoothMin);
  IntervalEvaluator iv(t);
  // a in [0, 1], b in [1.5, 2]: apart by 0.5. With k = 0.5 the blend is off; with 0.6 it is on.
  iv.eval({0.f, 1.f}, {1.5f, 2.f}, {0.5f, 0.5f});
  EXPECT_EQ(iv.choices().back(), kFirst);
  const Interval on = iv.eval({0.f, 1.f}, {1.5f, 2.f}, {0.6f, 0.6f});
  EXPECT_EQ(iv.choices().back(), kBoth);
  // The enclosure is tight: the smallest value is smooth_min(0, 1.5, 0.6) = 0, the largest
  // smooth_min(1, 2, 0.6) = 1; with b in [1.5, 1.5] it is smooth_min(1, 1.5, 0.6), blended.
  EXPECT_NEAR(on.lo, 0.f, 1e-5f);
  EXPECT_NEAR(on.hi, 1.f, 1e-5f);
  const Interval blended = iv.eval({0.f, 1.f}, {1.5f, 1.5f}, {0.6f, 0.6f});
  EXPECT_NEAR(blended.hi, 1.f - 0.15f / 36.f, 1e-5f);
  EXPECT_GE(blended.hi, smooth_min(1.f, 1.5f, 0.6f));
  EXPECT_FALSE(on.maybe_nan);
  iv.eval({3.f, 4.f}, {0.f, 1.f}, {0.f, 0.f});  // k = 0: the sharp minimum
  EXPECT_EQ(iv.choices().back(), kSecond);
}

TEST(Conformance, IntervalRangesOfTrigAndDomains) {
  auto run1 = [](Op op, Interval a) {
    Tape t = single_op(op);
    return IntervalEvaluator(t).eval(a, {0, 0}, {0, 0});
  };
  const Interval s = run1(Op::Sin, {0.1f, 0.2f});
  EXPECT_NEAR(s.lo, std::sin(0.1f), 2e-6f);
  EXPECT_NEAR(s.hi, std::sin(0.2f), 2e-6f);
  const Interval top = run1(Op::Sin, {1.f, 2.f});  // passes pi/2
  EXPECT_GE(top.hi, 1.f);
  EXPECT_LT(top.hi, 1.00001f);
  EXPECT_NEAR(top.lo, std::sin(1.f), 2e-6f);
  const Interval c = run1(Op::Cos, {3.f, 3.5f});  // passes pi
  EXPECT_LE(c.lo, -1.f);
  EXPECT_GT(c.lo, -1.00001f);
  const Interval sq = run1(Op::Sqrt, {-1.f, 4.f});
  EXPECT_EQ(sq.lo, 0.f);
  EXPECT_EQ(sq.hi, 2.f);
  EXPECT_TRUE(sq.maybe_nan);
  const Interval neg = run1(Op::Sqrt, {-4.f, -1.f});
  EXPECT_TRUE(neg.maybe_nan);
  const Interval tn = run1(Op::Tan, {1.f, 2.f});  // passes the pole
  EXPECT_EQ(tn.lo, -kInf);
  EXPECT_EQ(tn.hi, kInf);
  Tape md = single_op(Op::Mod);  // a repetition: a box over several cells stays within [0, 2]
  const Interval rep = IntervalEvaluator(md).eval({-10.f, 10.f}, {2.f, 2.f}, {0, 0});
  EXPECT_GT(rep.lo, -1e-5f);
  EXPECT_LE(rep.lo, 0.f);
  EXPECT_EQ(rep.hi, 2.f);
  EXPECT_FALSE(rep.maybe_nan);
  Tape d = single_op(Op::Div);
  const Interval q = IntervalEvaluator(d).eval({1.f, 2.f}, {-1.f, 1.f}, {0, 0});
  EXPECT_EQ(q.lo, -kInf);
  EXPECT_EQ(q.hi, kInf);
  EXPECT_FALSE(q.maybe_nan);  // no 0 / 0 possible
}

TEST(Conformance, IntervalArithmeticIsExactWhereItCanBe) {
  auto run2 = [](Op op, Interval a, Interval b, Interval c = {0.f, 0.f}) {
    Tape t = single_op(op);
    return IntervalEvaluator(t).eval(a, b, c);
  };
  auto expect = [](Interval r, float lo, float hi, const char* what) {
    EXPECT_EQ(r.lo, lo) << what;
    EXPECT_EQ(r.hi, hi) << what;
    EXPECT_FALSE(r.maybe_nan) << what;
  };
  expect(run2(Op::Add, {1.f, 2.f}, {3.f, 4.f}), 4.f, 6.f, "add");
  expect(run2(Op::Sub, {1.f, 2.f}, {3.f, 4.f}), -3.f, -1.f, "sub");
  expect(run2(Op::Mul, {-1.f, 2.f}, {3.f, 4.f}), -4.f, 8.f, "mul");
  expect(run2(Op::Div, {1.f, 2.f}, {4.f, 8.f}), 0.125f, 0.5f, "div");
  expect(run2(Op::Square, {-2.f, 1.f}, {0.f, 0.f}), 0.f, 4.f, "square");
  expect(run2(Op::Abs, {-3.f, 1.f}, {0.f, 0.f}), 0.f, 3.f, "abs");
  expect(run2(Op::Min, {0.f, 5.f}, {1.f, 2.f}), 0.f, 2.f, "min");
  expect(run2(Op::Max, {0.f, 5.f}, {1.f, 2.f}), 1.f, 5.f, "max");
  expect(run2(Op::Floor, {-1.5f, 2.5f}, {0.f, 0.f}), -2.f, 2.f, "floor");
  expect(run2(Op::Sign, {-1.5f, 0.f}, {0.f, 0.f}), -1.f, 0.f, "sign");
  expect(run2(Op::Fract, {1.25f, 1.75f}, {0.f, 0.f}), 0.25f, 0.75f, "fract");
  expect(run2(Op::Sqrt, {4.f, 9.f}, {0.f, 0.f}), 2.f, 3.f, "sqrt");
  expect(run2(Op::MulAdd, {1.f, 2.f}, {-1.f, 3.f}, {0.5f, 1.f}), -1.5f, 7.f, "mul-add");
  expect(run2(Op::Less, {0.f, 1.f}, {2.f, 3.f}), 1.f, 1.f, "less, decided");
  expect(run2(Op::Less, {0.f, 2.f}, {2.f, 3.f}), 0.f, 1.f, "less, open");
  expect(run2(Op::LessEqual, {0.f, 2.f}, {2.f, 3.f}), 1.f, 1.f, "less-equal at the tie");
  expect(run2(Op::Equal, {0.f, 1.f}, {2.f, 3.f}), 0.f, 0.f, "equal, apart");
  const Interval p2 = run2(Op::Pow, {-2.f, 3.f}, {2.f, 2.f});  // the C library's: widened
  EXPECT_EQ(p2.lo, 0.f);
  EXPECT_GE(p2.hi, 9.f);
  EXPECT_NEAR(p2.hi, 9.f, 1e-5f);
  expect(run2(Op::Select, {1.f, 2.f}, {5.f, 6.f}, {-1.f, 0.f}), 5.f, 6.f, "select, then");
  expect(run2(Op::Select, {0.f, 0.f}, {5.f, 6.f}, {-1.f, 0.f}), -1.f, 0.f, "select, else");
  expect(run2(Op::Select, {0.f, 1.f}, {5.f, 6.f}, {-1.f, 0.f}), -1.f, 6.f, "select, both");
  // A NaN argument: comparisons are false, never NaN; min propagates the flag.
  const Interval nan = Interval::everything();
  expect(run2(Op::Less, nan, {2.f, 3.f}), 0.f, 1.f, "less of NaN");
  EXPECT_TRUE(run2(Op::Min, nan, {2.f, 3.f}).maybe_nan);
  EXPECT_TRUE(run2(Op::Mul, {0.f, 1.f}, {1.f, kInf}).maybe_nan);    // 0 * inf
  EXPECT_TRUE(run2(Op::Add, {-kInf, 0.f}, {0.f, kInf}).maybe_nan);  // -inf + inf
  EXPECT_FALSE(run2(Op::Add, {-kInf, 0.f}, {-kInf, 0.f}).maybe_nan);
}

// ---- the thesis scene -------------------------------------------------------------------------

TEST(Conformance, ThesisSceneSimplifiesPerBox) {
  LoadResult r = load_scene_file(SDFRAY_SHARED_DIR "/bench/thesis/thesis.sdfr");
  ASSERT_TRUE(r) << "the benchmark scene is missing: " SDFRAY_SHARED_DIR "/bench/thesis/thesis.sdfr (the tests read "
                 "../shared)";
  const Tape t = compile(*r.scene);
  IntervalEvaluator iv(t);
  Simplifier simplifier;
  Tape small;
  PointEvaluator full(t);
  struct Box {
    const char* name;
    Interval x, y, z;
  };
  const Box boxes[] = {
      {"red box", {-0.1f, 0.1f}, {0.2f, 0.4f}, {-0.1f, 0.1f}},
      {"twisted box", {-1.3f, -1.1f}, {0.4f, 0.6f}, {-0.1f, 0.1f}},
      {"whole scene", {-3.f, 3.f}, {-1.f, 3.f}, {-3.f, 3.f}},
  };
  std::mt19937 rng(seed(5));
  for (const Box& b : boxes) {
    iv.eval(b.x, b.y, b.z);
    SimplifyStats st;
    simplifier.run(t, iv.choices().data(), &small, &st);
    PointEvaluator part(small);
    for (int k = 0; k < 2000; ++k) {
      const vec3 p{sample(b.x, rng), sample(b.y, rng), sample(b.z, rng)};
      MaterialSample ma, mb;
      ASSERT_TRUE(same(full.eval_material(p, &ma), part.eval_material(p, &mb))) << b.name;
      expect_same_material(ma, mb, b.name);
    }
    // Timing per call, in this thread's CPU time (the load of other processes does not count):
    // the interval evaluation, then the simplification (best of 5 runs).
    auto cpu_us = [] {
      timespec ts;
      clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
      return ts.tv_sec * 1e6 + ts.tv_nsec * 1e-3;
    };
    const int reps = 20000;
    double eval_us = 1e9, simplify_us = 1e9;
    for (int run = 0; run < 5; ++run) {
      const double t0 = cpu_us();
      for (int i = 0; i < reps; ++i) iv.eval(b.x, b.y, b.z);
      const double t1 = cpu_us();
      for (int i = 0; i < reps; ++i) simplifier.run(t, iv.choices().data(), &small);
      const double t2 = cpu_us();
      eval_us = std::min(eval_us, (t1 - t0) / reps);
      simplify_us = std::min(simplify_us, (t2 - t1) / reps);
    }
    std::printf(
        "thesis %-12s: %zu -> %zu instructions (%zu decided); eval %.2f us, simplify %.2f us\n",
        b.name, st.before, st.after, st.decided, eval_us, simplify_us);
    if (std::string(b.name) == "red box") {
      EXPECT_LT(st.after * 2, st.before);
    }
    if (std::string(b.name) == "whole scene") {
      EXPECT_EQ(st.after, st.before);
    }
  }
}

}  // namespace
