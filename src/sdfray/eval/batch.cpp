#include "sdfray/eval/batch.hpp"

#include <cmath>
#include <cstdlib>
#include <limits>

#include "sdfray/math/scalar.hpp"

namespace sdfray {

void BatchEvaluator::Free::operator()(float* p) const { std::free(p); }

BatchEvaluator::BatchEvaluator(const Tape& tape) : tape_(&tape) {
  const size_t n = tape.code.size() * kLanes;
  slots_.reset(static_cast<float*>(std::aligned_alloc(64, ((n * sizeof(float) + 63) / 64) * 64)));
  // Constants are the same in every call: fill their lanes once.
  for (size_t i = 0; i < tape.code.size(); ++i) {
    if (tape.code[i].op == Op::Const) {
      float* o = slots_.get() + i * kLanes;
      for (int l = 0; l < kLanes; ++l) o[l] = tape.code[i].imm;
    } else {
      program_.push_back(static_cast<uint32_t>(i));
    }
  }
}

namespace {
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
}

void BatchEvaluator::eval(const float* __restrict x, const float* __restrict y, const float* __restrict z,
                          int n, float* __restrict out) {
  const Instr* code = tape_->code.data();
  float* base = slots_.get();
  for (uint32_t idx : program_) {
    const Instr& in = code[idx];
    float* __restrict o = base + size_t(idx) * kLanes;
    const float* __restrict a = base + size_t(in.a) * kLanes;
    const float* __restrict b = base + size_t(in.b) * kLanes;
    const float* __restrict c = base + size_t(in.c) * kLanes;
#define SDFRAY_LANES(expr) \
  for (int i = 0; i < n; ++i) o[i] = (expr);
    switch (in.op) {
      case Op::Const: break;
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
      case Op::Tan: SDFRAY_LANES(std::tan(a[i])) break;
      case Op::Asin: SDFRAY_LANES(std::asin(a[i])) break;
      case Op::Acos: SDFRAY_LANES(std::acos(a[i])) break;
      case Op::Atan: SDFRAY_LANES(std::atan(a[i])) break;
      case Op::Exp: SDFRAY_LANES(std::exp(a[i])) break;
      case Op::Ln: SDFRAY_LANES(std::log(a[i])) break;
      case Op::Floor: SDFRAY_LANES(std::floor(a[i])) break;
      case Op::Fract: SDFRAY_LANES(a[i] - std::floor(a[i])) break;
      case Op::Sign: SDFRAY_LANES(a[i] > 0.f ? 1.f : (a[i] < 0.f ? -1.f : a[i])) break;
      case Op::Add: SDFRAY_LANES(a[i] + b[i]) break;
      case Op::Sub: SDFRAY_LANES(a[i] - b[i]) break;
      case Op::Mul: SDFRAY_LANES(a[i] * b[i]) break;
      case Op::Div: SDFRAY_LANES(a[i] / b[i]) break;
      case Op::Min:
        SDFRAY_LANES((a[i] != a[i] || b[i] != b[i]) ? kNaN : (b[i] < a[i] ? b[i] : a[i])) break;
      case Op::Max:
        SDFRAY_LANES((a[i] != a[i] || b[i] != b[i]) ? kNaN : (b[i] > a[i] ? b[i] : a[i])) break;
      case Op::Pow: SDFRAY_LANES(std::pow(a[i], b[i])) break;
      case Op::Atan2: SDFRAY_LANES(std::atan2(a[i], b[i])) break;
      case Op::Mod: SDFRAY_LANES(std::fma(-b[i], std::floor(a[i] / b[i]), a[i])) break;
      case Op::Less: SDFRAY_LANES(a[i] < b[i] ? 1.f : 0.f) break;
      case Op::LessEqual: SDFRAY_LANES(a[i] <= b[i] ? 1.f : 0.f) break;
      case Op::Equal: SDFRAY_LANES(a[i] == b[i] ? 1.f : 0.f) break;
      case Op::Select: SDFRAY_LANES(a[i] != 0.f ? b[i] : c[i]) break;
      case Op::SmoothMin:
        for (int i = 0; i < n; ++i) o[i] = smooth_min(a[i], b[i], c[i]);
        break;
      case Op::Material: SDFRAY_LANES(a[i]) break;
      case Op::MulAdd: SDFRAY_LANES(std::fma(a[i], b[i], c[i])) break;
    }
#undef SDFRAY_LANES
  }
  const float* r = base + size_t(tape_->code.size() - 1) * kLanes;
  for (int i = 0; i < n; ++i) out[i] = r[i];
}

}  // namespace sdfray
