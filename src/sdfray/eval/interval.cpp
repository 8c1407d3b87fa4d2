#include "sdfray/eval/interval.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>

#if defined(__AVX__)
#include <immintrin.h>
#endif

#include "sdfray/math/scalar.hpp"

namespace sdfray {

namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr double kPiD = 3.14159265358979323846;
// The widest value sin and cos can return: the polynomials are within 2 ulp of the true value.
constexpr float kTrigBound = 1.000001f;
// Absolute slack on the exact sin and cos ranges (the polynomials' error, 2 ulp of 1 at most).
constexpr double kTrigSlack = 1e-6;
// The ulps by which the values of the C library's functions are widened: their error is
// within 1 ulp, so 2 would do for a monotone function; 4 leaves room.
constexpr int kLibUlps = 4;

// std::nextafter(x, -inf) and std::nextafter(x, +inf), n times, on the bits.
float down(float x, int n = 1) {
  for (int i = 0; i < n; ++i) {
    if (x != x || x == -kInf) return x;
    if (x == 0.f) {
      x = -std::numeric_limits<float>::denorm_min();
      continue;
    }
    const uint32_t b = std::bit_cast<uint32_t>(x);
    x = std::bit_cast<float>(x > 0.f ? b - 1u : b + 1u);
  }
  return x;
}
float up(float x, int n = 1) {
  for (int i = 0; i < n; ++i) {
    if (x != x || x == kInf) return x;
    if (x == 0.f) {
      x = std::numeric_limits<float>::denorm_min();
      continue;
    }
    const uint32_t b = std::bit_cast<uint32_t>(x);
    x = std::bit_cast<float>(x > 0.f ? b + 1u : b - 1u);
  }
  return x;
}
// The float at or below (above) a double.
float float_down(double d) {
  float f = static_cast<float>(d);
  return static_cast<double>(f) > d ? down(f) : f;
}
float float_up(double d) {
  float f = static_cast<float>(d);
  return static_cast<double>(f) < d ? up(f) : f;
}
bool has_inf(const Interval& a) { return a.lo == -kInf || a.hi == kInf; }
bool has_zero(const Interval& a) { return a.lo <= 0.f && a.hi >= 0.f; }

// The safety net after every op: a bound that came out NaN becomes infinite and flags NaN.
Interval fix(Interval r) {
  if (r.lo != r.lo) r.lo = -kInf, r.maybe_nan = true;
  if (r.hi != r.hi) r.hi = kInf, r.maybe_nan = true;
  return r;
}
Interval hull(const Interval& a, const Interval& b) {
  return {std::min(a.lo, b.lo), std::max(a.hi, b.hi), a.maybe_nan || b.maybe_nan};
}

// A function of the C library that is increasing: its values at the ends, widened by kLibUlps
// each way (its error is below 1 ulp, so a neighbour inside the interval cannot be lower).
template <class F>
Interval increasing(F f, float lo, float hi, bool nan) {
  return fix({down(f(lo), kLibUlps), up(f(hi), kLibUlps), nan});
}

// min and max of f over the four corners, or nothing (NaN at a corner: the caller falls back).
template <class F>
bool corners(F f, const Interval& a, const Interval& b, float* lo, float* hi) {
  const float v[4] = {f(a.lo, b.lo), f(a.lo, b.hi), f(a.hi, b.lo), f(a.hi, b.hi)};
  *lo = v[0];
  *hi = v[0];
  for (float x : v) {
    if (x != x) return false;
    *lo = std::min(*lo, x);
    *hi = std::max(*hi, x);
  }
  return true;
}

Interval add_iv(const Interval& a, const Interval& b) {
  const bool nan = (a.lo == -kInf && b.hi == kInf) || (a.hi == kInf && b.lo == -kInf);
  return fix({a.lo + b.lo, a.hi + b.hi, a.maybe_nan || b.maybe_nan || nan});
}
Interval sub_iv(const Interval& a, const Interval& b) {
  const bool nan = (a.hi == kInf && b.hi == kInf) || (a.lo == -kInf && b.lo == -kInf);
  return fix({a.lo - b.hi, a.hi - b.lo, a.maybe_nan || b.maybe_nan || nan});
}
// Products of correctly rounded ops are monotone in each argument: the corners bound them.
Interval mul_iv(const Interval& a, const Interval& b) {
  const bool nan =
      a.maybe_nan || b.maybe_nan || (has_inf(a) && has_zero(b)) || (has_inf(b) && has_zero(a));
  float lo, hi;
  if (!corners([](float x, float y) { return x * y; }, a, b, &lo, &hi))
    return Interval::everything();
  return fix({lo, hi, nan});
}
Interval div_iv(const Interval& a, const Interval& b) {
  const bool nan_in = a.maybe_nan || b.maybe_nan;
  if (has_zero(b)) return {-kInf, kInf, nan_in || has_zero(a) || (has_inf(a) && has_inf(b))};
  float lo, hi;
  if (!corners([](float x, float y) { return x / y; }, a, b, &lo, &hi))
    return Interval::everything();
  return fix({lo, hi, nan_in || (has_inf(a) && has_inf(b))});
}
Interval min_iv(const Interval& a, const Interval& b) {
  return {std::min(a.lo, b.lo), std::min(a.hi, b.hi), a.maybe_nan || b.maybe_nan};
}
Interval max_iv(const Interval& a, const Interval& b) {
  return {std::max(a.lo, b.lo), std::max(a.hi, b.hi), a.maybe_nan || b.maybe_nan};
}
Interval abs_iv(const Interval& a) {
  if (a.lo >= 0.f) return {a.lo, a.hi, a.maybe_nan};
  if (a.hi <= 0.f) return {-a.hi, -a.lo, a.maybe_nan};
  return {0.f, std::max(-a.lo, a.hi), a.maybe_nan};
}
Interval floor_iv(const Interval& a) { return {std::floor(a.lo), std::floor(a.hi), a.maybe_nan}; }
// sqrt: NaN for negative arguments; the rest is monotone and correctly rounded.
Interval sqrt_iv(const Interval& a) {
  if (a.hi < 0.f) return Interval::everything();
  return {std::sqrt(std::max(a.lo, 0.f)), std::sqrt(a.hi), a.maybe_nan || a.lo < 0.f};
}
// The fused x * x + c: rounded once, monotone in |x| and c (a product of [-s, s] with itself
// would give [-s^2, s^2] and send a later sqrt to "maybe NaN").
Interval square_add_iv(const Interval& x, const Interval& c) {
  const float m_lo = x.lo > 0.f ? x.lo : (x.hi < 0.f ? -x.hi : 0.f);
  const float m_hi = std::max(std::fabs(x.lo), std::fabs(x.hi));
  // inf + -inf: an infinite x with c at -inf (the ends alone do not show it).
  const bool inf_nan = m_hi == kInf && c.lo == -kInf;
  const Interval r{std::fma(m_lo, m_lo, c.lo), std::fma(m_hi, m_hi, c.hi), x.maybe_nan || c.maybe_nan || inf_nan};
  if (r.lo != r.lo || r.hi != r.hi) return Interval::everything();
  return r;
}
// length3(a, b, c) = sqrt(a * a + (b * b + square(c))), as the instructions it fuses.
Interval length3_iv(const Interval& a, const Interval& b, const Interval& c) {
  const Interval m = abs_iv(c);
  return sqrt_iv(square_add_iv(a, square_add_iv(b, {m.lo * m.lo, m.hi * m.hi, c.maybe_nan})));
}

// Dist3: |p + o| + r, as the instructions it fuses (three x + constant, length3, + r).
Interval dist3_iv(const Interval* p, float ox, float oy, float oz, float r) {
  const Interval l = length3_iv(add_iv(p[0], Interval::point(ox)), add_iv(p[1], Interval::point(oy)),
                                add_iv(p[2], Interval::point(oz)));
  return add_iv(l, Interval::point(r));
}

// sin over [lo, hi] (finite, |x| <= kTrigReduceLimit) from the true function in double; the
// maxima are at pi/2 + 2 pi k, the minima at -pi/2 + 2 pi k. `phase` shifts to cos.
Interval sin_range(float lo, float hi, double phase, bool nan) {
  const double l = static_cast<double>(lo) + phase, h = static_cast<double>(hi) + phase;
  if (h - l >= 2.0 * kPiD) return {-kTrigBound, kTrigBound, nan};
  auto reaches = [&](double at) {
    const double k = std::ceil((l - at) / (2.0 * kPiD));
    return at + 2.0 * kPiD * k <= h;
  };
  const double sl = std::sin(l), sh = std::sin(h);
  const double top = reaches(kPiD / 2) ? 1.0 : std::max(sl, sh);
  const double bottom = reaches(-kPiD / 2) ? -1.0 : std::min(sl, sh);
  return {float_down(bottom - kTrigSlack), float_up(top + kTrigSlack), nan};
}
Interval trig_iv(const Interval& a, double phase) {
  if (has_inf(a)) return {-kTrigBound, kTrigBound, true};
  if (!(std::max(-a.lo, a.hi) <= kTrigReduceLimit)) return {-kTrigBound, kTrigBound, a.maybe_nan};
  return sin_range(a.lo, a.hi, phase, a.maybe_nan);
}

Interval tan_iv(const Interval& a) {
  constexpr float kTanLimit = 1e6f;
  if (!(std::max(-a.lo, a.hi) <= kTanLimit)) return {-kInf, kInf, true};
  const double l = a.lo, h = a.hi;
  // The first pole at or above lo, with a margin for the double arithmetic.
  const double k = std::ceil((l - kPiD / 2) / kPiD);
  const double pole = kPiD / 2 + kPiD * k;
  if (pole <= h + 1e-9 * std::max(1.0, std::fabs(h)) ||
      pole - kPiD >= l - 1e-9 * std::max(1.0, std::fabs(l)))
    return {-kInf, kInf, a.maybe_nan};
  return increasing([](float x) { return std::tan(x); }, a.lo, a.hi, a.maybe_nan);
}

Interval pow_iv(const Interval& a, const Interval& b) {
  const bool nan_in = a.maybe_nan || b.maybe_nan;
  auto p = [](float x, float y) { return std::pow(x, y); };
  if (b.lo == b.hi && !b.maybe_nan && std::isfinite(b.lo) && std::floor(b.lo) == b.lo) {
    const float y = b.lo;
    if (y == 0.f) return {1.f, 1.f, false};  // pow(x, 0) is 1 for every x, NaN included
    const bool odd = std::fmod(std::fabs(y), 2.f) == 1.f;
    const Interval m = abs_iv(a);
    Interval r;
    if (y > 0.f) {
      r = odd ? Interval{down(p(a.lo, y), kLibUlps), up(p(a.hi, y), kLibUlps)}
              : Interval{down(p(m.lo, y), kLibUlps), up(p(m.hi, y), kLibUlps)};
    } else if (has_zero(a)) {
      r = odd ? Interval{-kInf, kInf} : Interval{down(p(m.hi, y), kLibUlps), kInf};
    } else {
      r = odd ? Interval{down(p(a.hi, y), kLibUlps), up(p(a.lo, y), kLibUlps)}
              : Interval{down(p(m.hi, y), kLibUlps), up(p(m.lo, y), kLibUlps)};
    }
    if (!odd) r.lo = std::max(r.lo, 0.f);  // an even power is never negative
    r.maybe_nan = a.maybe_nan;
    return fix(r);
  }
  // pow on x > 0 is monotone in each argument: the corners bound it.
  float lo, hi;
  if (a.lo > 0.f) {
    if (!corners(p, a, b, &lo, &hi)) return Interval::everything();
    return fix({down(lo, kLibUlps), up(hi, kLibUlps), nan_in});
  }
  // Negative or zero bases: |pow(x, y)| = pow(|x|, y) where it is a number.
  if (!corners(p, abs_iv(a), b, &lo, &hi)) return Interval::everything();
  hi = up(hi, kLibUlps);
  return fix({-hi, hi, nan_in || a.lo < 0.f});
}

Interval atan2_iv(const Interval& y, const Interval& x) {
  const bool nan = y.maybe_nan || x.maybe_nan;
  const float pi_up = up(kPi);  // kPi is above pi already; atan2 returns at most kPi
  float lo, hi;
  if ((x.lo > 0.f || y.lo > 0.f || y.hi < 0.f) &&
      corners([](float a, float b) { return std::atan2(a, b); }, y, x, &lo, &hi))
    return fix({std::max(down(lo, kLibUlps), -pi_up), std::min(up(hi, kLibUlps), pi_up), nan});
  return {-pi_up, pi_up, nan};
}

// mod(a, b) = fma(-b, floor(a / b), a). First as its parts, with the product widened by one
// ulp (which bounds the fused and the unfused rounding both). Then, for b of one sign and
// |a / b| < 2^22: floor(a / b) is n = floor of the exact quotient, or n + 1 when the division
// rounded up to it, so the exact a - b q lies in [0, b) (b > 0), or within b ulp(n + 1) / 2
// below 0: the value is in [-(|a| + |b|) 2^-22, b]; mirrored for b < 0.
Interval mod_iv(const Interval& a, const Interval& b) {
  Interval prod = mul_iv(b, floor_iv(div_iv(a, b)));
  prod.lo = down(prod.lo);
  prod.hi = up(prod.hi);
  Interval r = sub_iv(a, prod);
  const bool finite = std::isfinite(a.lo) && std::isfinite(a.hi) && std::isfinite(b.lo) &&
                      std::isfinite(b.hi) && !a.maybe_nan && !b.maybe_nan;
  if (finite && (b.lo > 0.f || b.hi < 0.f)) {
    const float amax = std::max(-a.lo, a.hi);
    const float bmin = std::min(std::fabs(b.lo), std::fabs(b.hi));
    const float bmax = std::max(std::fabs(b.lo), std::fabs(b.hi));
    if (amax / bmin < 0x1p22f) {
      const float slack = up((amax + bmax) * 0x1p-22f);
      if (b.lo > 0.f) {
        r.lo = std::max(r.lo, -slack);
        r.hi = std::min(r.hi, b.hi);
      } else {
        r.lo = std::max(r.lo, b.lo);
        r.hi = std::min(r.hi, slack);
      }
    }
  }
  return r;
}

// fract(x) = x - floor(x) lies in [0, 1] (1 itself for tiny negative x).
Interval fract_iv(const Interval& a) {
  if (has_inf(a)) return {0.f, 1.f, true};
  const float fl = std::floor(a.lo);
  if (fl == std::floor(a.hi)) return fix({a.lo - fl, a.hi - fl, a.maybe_nan});
  return {0.f, 1.f, a.maybe_nan};
}

// The fused multiply-add rounds once: its value is monotone in the exact a * b + c, whose
// extremes over the box are at the corners of a and b with c at its ends.
Interval fma_iv(const Interval& a, const Interval& b, const Interval& c) {
  const bool nan = a.maybe_nan || b.maybe_nan || c.maybe_nan ||
                   ((has_inf(a) || has_inf(b)) && (has_zero(a) || has_zero(b) || has_inf(c)));
  float lo0, hi0, lo1, hi1;
  if (!corners([&](float x, float y) { return std::fma(x, y, c.lo); }, a, b, &lo0, &hi0) ||
      !corners([&](float x, float y) { return std::fma(x, y, c.hi); }, a, b, &lo1, &hi1))
    return Interval::everything();
  return fix({lo0, hi1, nan});
}

Interval compare_iv(bool always, bool never, bool nan) {
  // A NaN argument makes every comparison false.
  if (always && !nan) return {1.f, 1.f, false};
  if (never) return {0.f, 0.f, false};
  return {0.f, 1.f, false};
}

// The smooth minimum's float formula (math/scalar.hpp) for finite a, b and k > 0.
//
// Its rounding error: with u = 2^-24, |a - b| comes within u |a - b| <= u k of the true
// difference wherever the blend is on, so h (in [0, 1]) within about 3u, h^2 within 7u, h^2 k
// within 8u k, and the fused last step adds u |value|: within u (|min(a, b)| + 2.25 k) of the
// exact smooth minimum, plus a few subnormal units where values underflow. At a corner of the
// enclosure and at any point inside, that is within 4.5u (|m| + k) of both, |m| the larger
// magnitude of min(a, b)'s bounds: less than a third of the slack 2^-20 (|m| + k) the bounds
// are widened by. (In float, with the ceilings below, the eight-box passes over molecule.json's
// tape take 40 % less time than with the corners and the ceilings in double.)
[[gnu::always_inline]] inline float smooth_formula(float a, float b, float k) {
  const float h = std::max(k - std::fabs(a - b), 0.f) / k;
  return std::fma(-(h * h * k), 0.25f, std::min(a, b));
}
constexpr float kSmoothSlack = 0x1p-20f;
constexpr float kSmoothSubnormals = 8.f * std::numeric_limits<float>::denorm_min();

// smooth_min(a, b, k) is min(a, b) for k <= 0 (or NaN) and min(a, b) - h^2 k / 4 with
// h = max(k - |a - b|, 0) / k otherwise. For k > 0 it is increasing in a and b and decreasing
// in k, and 0 <= h^2 k / 4 <= k / 4 holds in floats as well.
Interval smooth_min_iv(const Interval& a, const Interval& b, const Interval& k) {
  const Interval m = min_iv(a, b);
  const bool sharp = k.maybe_nan || k.lo <= 0.f;
  if (!(k.hi > 0.f)) return m;
  // The float bounds: min(a, b) - k / 4 <= value <= min(a, b).
  float lo = down(m.lo - k.hi * 0.25f), hi = m.hi;
  const bool finite = std::isfinite(a.lo) && std::isfinite(a.hi) && std::isfinite(b.lo) &&
                      std::isfinite(b.hi) && std::isfinite(k.hi);
  if (finite) {
    // The corners, widened by the slack (above).
    const float kl = std::max(k.lo, 0.f);
    const float scale = std::max(std::fabs(m.lo), std::fabs(m.hi)) + k.hi;
    const float slack = std::fma(scale, kSmoothSlack, kSmoothSubnormals);
    lo = std::max(lo, down(smooth_formula(a.lo, b.lo, k.hi) - slack));
    if (kl > 0.f) hi = std::min(hi, up(smooth_formula(a.hi, b.hi, kl) + slack));
  }
  const bool nan = a.maybe_nan || b.maybe_nan || k.hi == kInf || (a.hi == kInf && b.hi == kInf) ||
                   (a.lo == -kInf && b.lo == -kInf);
  Interval r = fix({lo, hi, nan});
  return sharp ? hull(r, m) : r;
}

}  // namespace

uint8_t interval_choice(Op op, const Interval& a, const Interval& b, const Interval& c) {
  switch (op) {
    case Op::Min:
      // Ties go to a (b < a ? b : a), so a.hi == b.lo still decides a.
      if (a.maybe_nan || b.maybe_nan) return kBoth;
      if (a.hi <= b.lo) return kFirst;
      if (b.hi < a.lo) return kSecond;
      return kBoth;
    case Op::Max:
      if (a.maybe_nan || b.maybe_nan) return kBoth;
      if (b.hi <= a.lo) return kFirst;
      if (b.lo > a.hi) return kSecond;
      return kBoth;
    case Op::SmoothMin: {
      // One side alone only where the blend is off everywhere: |a - b| >= k in floats, so
      // h = 0 and the value is exactly min(a, b).
      if (a.maybe_nan || b.maybe_nan || c.maybe_nan || !(c.hi < kInf)) return kBoth;
      if (a.hi < b.lo && (c.hi <= 0.f || b.lo - a.hi >= c.hi)) return kFirst;
      if (b.hi < a.lo && (c.hi <= 0.f || a.lo - b.hi >= c.hi)) return kSecond;
      return kBoth;
    }
    case Op::Select:
      // A NaN condition is != 0, so it takes the first branch too.
      if (a.lo > 0.f || a.hi < 0.f) return kFirst;
      if (a.lo == 0.f && a.hi == 0.f && !a.maybe_nan) return kSecond;
      return kBoth;
    default:
      return kBoth;
  }
}

Interval interval_op(Op op, const Interval& a, const Interval& b, const Interval& c, float imm,
                     const Interval point[3]) {
  switch (op) {
    case Op::Const:
      return Interval::point(imm);
    case Op::VarX:
      return point[0];
    case Op::VarY:
      return point[1];
    case Op::VarZ:
      return point[2];
    case Op::Neg:
      return {-a.hi, -a.lo, a.maybe_nan};
    case Op::Abs:
      return abs_iv(a);
    case Op::Sqrt:
      return sqrt_iv(a);
    case Op::Square: {
      const Interval m = abs_iv(a);
      return {m.lo * m.lo, m.hi * m.hi, a.maybe_nan};
    }
    case Op::Sin:
      return trig_iv(a, 0.0);
    case Op::Cos:
      return trig_iv(a, kPiD / 2);
    case Op::Tan:
      return tan_iv(a);
    case Op::Asin:
    case Op::Acos: {
      if (a.hi < -1.f || a.lo > 1.f) return Interval::everything();
      const bool nan = a.maybe_nan || a.lo < -1.f || a.hi > 1.f;
      const float lo = std::max(a.lo, -1.f), hi = std::min(a.hi, 1.f);
      if (op == Op::Asin) return increasing([](float x) { return std::asin(x); }, lo, hi, nan);
      return fix({down(std::acos(hi), kLibUlps), up(std::acos(lo), kLibUlps), nan});
    }
    case Op::Atan:
      return increasing([](float x) { return std::atan(x); }, a.lo, a.hi, a.maybe_nan);
    case Op::Exp: {
      Interval r = increasing([](float x) { return std::exp(x); }, a.lo, a.hi, a.maybe_nan);
      r.lo = std::max(r.lo, 0.f);
      return r;
    }
    case Op::Ln:
      if (a.hi < 0.f) return Interval::everything();
      return increasing([](float x) { return std::log(x); }, std::max(a.lo, 0.f), a.hi,
                        a.maybe_nan || a.lo < 0.f);
    case Op::Floor:
      return floor_iv(a);
    case Op::Fract:
      return fract_iv(a);
    case Op::Sign:
      return {sign(a.lo), sign(a.hi), a.maybe_nan};
    case Op::Add:
      return add_iv(a, b);
    case Op::Sub:
      return sub_iv(a, b);
    case Op::Mul:
      return mul_iv(a, b);
    case Op::Div:
      return div_iv(a, b);
    case Op::Min:
      return min_iv(a, b);
    case Op::Max:
      return max_iv(a, b);
    case Op::Pow:
      return pow_iv(a, b);
    case Op::Atan2:
      return atan2_iv(a, b);
    case Op::Mod:
      return mod_iv(a, b);
    case Op::Less:
      return compare_iv(a.hi < b.lo, a.lo >= b.hi, a.maybe_nan || b.maybe_nan);
    case Op::LessEqual:
      return compare_iv(a.hi <= b.lo, a.lo > b.hi, a.maybe_nan || b.maybe_nan);
    case Op::Equal:
      return compare_iv(a.lo == a.hi && b.lo == b.hi && a.lo == b.lo, a.hi < b.lo || b.hi < a.lo,
                        a.maybe_nan || b.maybe_nan);
    case Op::Select:
      switch (interval_choice(op, a, b, c)) {
        case kFirst:
          return b;
        case kSecond:
          return c;
        default:
          return hull(b, c);
      }
    case Op::SmoothMin:
      return smooth_min_iv(a, b, c);
    case Op::Material:
      return a;
    case Op::MulAdd:
      return fma_iv(a, b, c);
    case Op::AddImm:
      return add_iv(a, Interval::point(imm));
    case Op::Length3:
      return length3_iv(a, b, c);
    case Op::Dist3:  // (its offsets are in the instruction: read where it is at hand)
      return Interval::everything();
  }
  return Interval::everything();
}

Interval IntervalEvaluator::eval(Interval x, Interval y, Interval z) {
  const auto& code = tape_->code;
  const size_t n = code.size();
  slots_.resize(n);
  choices_.resize(n);
  const Interval point[3] = {x, y, z};
  Interval* v = slots_.data();
  uint8_t* ch = choices_.data();
  for (size_t i = 0; i < n; ++i) {
    const Instr& in = code[i];
    uint8_t choice = kBoth;
    // The commonest opcodes inline (the same arithmetic as interval_op), the rest through it.
    switch (in.op) {
      case Op::Const:
        v[i] = Interval::point(in.imm);
        break;
      case Op::VarX:
        v[i] = x;
        break;
      case Op::VarY:
        v[i] = y;
        break;
      case Op::VarZ:
        v[i] = z;
        break;
      case Op::Add:
        v[i] = add_iv(v[in.a], v[in.b]);
        break;
      case Op::Sub:
        v[i] = sub_iv(v[in.a], v[in.b]);
        break;
      case Op::Neg:
        v[i] = {-v[in.a].hi, -v[in.a].lo, v[in.a].maybe_nan};
        break;
      case Op::Sqrt:
        v[i] = sqrt_iv(v[in.a]);
        break;
      case Op::AddImm:
        v[i] = add_iv(v[in.a], Interval::point(in.imm));
        break;
      case Op::Length3:
        v[i] = length3_iv(v[in.a], v[in.b], v[in.c]);
        break;
      case Op::Dist3:
        v[i] = dist3_iv(point, offset_of(in, 0), offset_of(in, 1), offset_of(in, 2), in.imm);
        break;
      case Op::Min:
        v[i] = min_iv(v[in.a], v[in.b]);
        choice = interval_choice(Op::Min, v[in.a], v[in.b], v[in.b]);
        break;
      case Op::Max:
        v[i] = max_iv(v[in.a], v[in.b]);
        choice = interval_choice(Op::Max, v[in.a], v[in.b], v[in.b]);
        break;
      case Op::Mul:
      case Op::MulAdd:
        if (in.a == in.b) {
          // x * x is a square, never negative: the general product of [-s, s] with itself would
          // give [-s^2, s^2] and send a later sqrt to "maybe NaN". The fused x * x + c rounds
          // once and is monotone in |x| and c.
          const Interval& xa = v[in.a];
          if (in.op == Op::Mul) {
            const float m_lo = xa.lo > 0.f ? xa.lo : (xa.hi < 0.f ? -xa.hi : 0.f);
            const float m_hi = std::max(std::fabs(xa.lo), std::fabs(xa.hi));
            v[i] = {m_lo * m_lo, m_hi * m_hi, xa.maybe_nan};
          } else {
            v[i] = square_add_iv(xa, v[in.c]);
          }
        } else if (in.op == Op::Mul) {
          v[i] = mul_iv(v[in.a], v[in.b]);
        } else {
          v[i] = interval_op(in.op, v[in.a], v[in.b], v[in.c], in.imm, point);
        }
        break;
      default:
        v[i] = interval_op(in.op, v[in.a], v[in.b], v[in.c], in.imm, point);
        if (in.op == Op::SmoothMin || in.op == Op::Select) choice = interval_choice(in.op, v[in.a], v[in.b], v[in.c]);
        break;
    }
    ch[i] = choice;
  }
  return n ? v[n - 1] : Interval::everything();
}

namespace {

// The margin of the smooth minimum's ceilings: 2^-18 (|x| + k), 64 times the unit u = 2^-24,
// against the few u of the float formula's rounding (smooth_formula) and of the ceilings'
// own arithmetic (below: within u (|x| + 7k)). Float arithmetic, lane by lane the same in the
// eight-box pass.
constexpr float kCeilingSlack = 0x1p-18f;

// C + k, and a little more for the rounding of the smooth minimum's float formula.
[[gnu::always_inline]] inline float above(float C, float k) {
  const float v = C + k;
  return up(std::fma(std::fabs(v) + k, kCeilingSlack, v));
}

// In smooth_min(a, b, k) whose value matters below C: the ceiling for a, given b's enclosure
// B. Where a >= B.hi + k the blend is off and b is the value; where a >= X the value is at
// least smooth_min(X, B.lo) (the function grows with each argument), which is C for
// X = L + k - 2 sqrt(k (L - C)) = C + (sqrt(k) - sqrt(L - C))^2, L = B.lo in [C, C + k]
// (solving the blend's quadratic; the second form loses nothing to cancellation); for any b,
// X = C + k will do (b is the value or the value is at least C). Rounded up.
[[gnu::always_inline]] inline float smooth_ceiling(float C, const Interval& B, float k) {
  if (C == kInf) return B.maybe_nan ? kInf : above(B.hi, k);
  float x = C + k;
  if (!B.maybe_nan && B.lo > C) {
    const float d = B.lo - C;
    if (d >= k) {
      x = C;
    } else {
      const float q = std::sqrt(k) - std::sqrt(d);
      x = std::min(x, C + q * q);
    }
  }
  if (!B.maybe_nan) x = std::min(x, B.hi + k);
  return up(std::fma(std::fabs(x) + k, kCeilingSlack, x));
}

// A smooth minimum's part of drop_irrelevant, its ceiling C: its choice decided further (*ch)
// and the ceilings it passes to its arguments, raise(0, 1 or 2 for a, b or the blend k, c).
template <class Raise>
void smooth_min_ceilings(float C, const Interval& A, const Interval& B, const Interval& K, uint8_t* ch, Raise raise) {
  raise(2, kInf);
  if (K.maybe_nan || !(K.lo > 0.f) || !(K.hi < kInf)) {
    if (*ch != kSecond) raise(0, kInf);
    if (*ch != kFirst) raise(1, kInf);
    return;
  }
  const float k = K.hi;
  // Both sides infinite of one sign make the blend NaN (inf - inf), which its users do not
  // ignore: then neither side can stand for the node.
  const bool inf_nan = (A.hi == kInf && B.hi == kInf) || (A.lo == -kInf && B.lo == -kInf);
  if (*ch == kBoth && C < kInf && !inf_nan) {
    // A side at or above C + k everywhere: where the value is below C, the blend is off and
    // the other side is the value.
    if (!B.maybe_nan && B.lo >= above(C, k)) *ch = kFirst;
    else if (!A.maybe_nan && A.lo >= above(C, k)) *ch = kSecond;
  }
  if (*ch == kFirst) raise(0, C);
  else if (*ch == kSecond) raise(1, C);
  else {
    raise(0, smooth_ceiling(C, B, k));
    raise(1, smooth_ceiling(C, A, k));
  }
}

// The end of a tape specialised under a cap: min(f, cap), unless f's enclosure lies below it
// (then f never reaches the cap and the tape is exact as it is).
void append_cap(Tape* out, const Interval& f, float cap) {
  if (!(cap < kInf) || out->code.empty() || (!f.maybe_nan && f.hi < cap)) return;
  const uint32_t top = static_cast<uint32_t>(out->code.size() - 1);
  out->code.push_back(Instr{Op::Const, 0, 0, 0, cap});
  out->code.push_back(Instr{Op::Min, top, top + 1, 0, 0.f});
}

}  // namespace

void IntervalEvaluator::drop_irrelevant(float cap) {
  const auto& code = tape_->code;
  const size_t n = code.size();
  if (n == 0 || slots_.size() != n) return;
  // ceiling_[i]: values of instruction i at or above it do not change the output (nor its
  // material); -inf: not used by anything live.
  ceiling_.assign(n, -kInf);
  ceiling_[n - 1] = cap;
  // live_[i]: the simplified tape needs instruction i (the output, every argument of a kept
  // instruction, the chosen argument of a decided choice); a node's choice is final once it
  // has been visited, so its arguments are marked then.
  live_.assign(n, 0);
  live_[n - 1] = 1;
  auto raise = [&](uint32_t arg, float c) { ceiling_[arg] = std::max(ceiling_[arg], c); };
  auto mark = [&](const Instr& in, uint8_t ch) {
    const bool select = in.op == Op::Select;
    const bool choice = select || in.op == Op::Min || in.op == Op::Max || in.op == Op::SmoothMin;
    if (choice && ch == kFirst) {
      live_[select ? in.b : in.a] = 1;
    } else if (choice && ch == kSecond) {
      live_[select ? in.c : in.b] = 1;
    } else {
      const int arity = op_arity(in.op);
      if (arity >= 1) live_[in.a] = 1;
      if (arity >= 2) live_[in.b] = 1;
      if (arity >= 3) live_[in.c] = 1;
    }
  };
  // Decides node i's choice further from its ceiling and passes ceilings to its arguments.
  auto decide = [&](size_t i) {
    const float C = ceiling_[i];
    const Instr& in = code[i];
    uint8_t& ch = choices_[i];
    switch (in.op) {
      case Op::Min: {
        const Interval &A = slots_[in.a], &B = slots_[in.b];
        if (ch == kBoth) {
          // min(a, b) < C forces the smaller side below C: a side that never is cannot be the
          // one taken there (a tie takes a, which is also below C then).
          if (!B.maybe_nan && B.lo >= C) ch = kFirst;
          else if (!A.maybe_nan && A.lo >= C) ch = kSecond;
        }
        if (ch == kFirst) raise(in.a, C);
        else if (ch == kSecond) raise(in.b, C);
        else {
          raise(in.a, std::min(C, up(B.hi)));  // a > b.hi: b is taken
          raise(in.b, std::min(C, A.hi));      // b >= a.hi: a is taken (ties too)
        }
        break;
      }
      case Op::SmoothMin:
        smooth_min_ceilings(C, slots_[in.a], slots_[in.b], slots_[in.c], &ch,
                            [&](int arg, float c) { raise(arg == 0 ? in.a : arg == 1 ? in.b : in.c, c); });
        break;
      case Op::Max:
        // max(a, b) >= C wherever either side is.
        if (ch != kSecond) raise(in.a, C);
        if (ch != kFirst) raise(in.b, C);
        break;
      case Op::Material:
        raise(in.a, C);
        break;
      case Op::Select:
        raise(in.a, kInf);
        if (ch != kSecond) raise(in.b, C);
        if (ch != kFirst) raise(in.c, C);
        break;
      default: {
        const int arity = op_arity(in.op);
        if (arity >= 1) raise(in.a, kInf);
        if (arity >= 2) raise(in.b, kInf);
        if (arity >= 3) raise(in.c, kInf);
        break;
      }
    }
  };
  for (size_t i = n; i-- > 0;) {
    if (!live_[i]) continue;
    // A needed node whose value never matters (ceiling -inf) has nothing more to decide.
    if (ceiling_[i] != -kInf) decide(i);
    mark(code[i], choices_[i]);
  }
}

void IntervalEvaluator::specialise(Tape* out, float cap) {
  drop_irrelevant(cap);
  const auto& code = tape_->code;
  const size_t n = code.size();
  out->dim = tape_->dim;
  out->code.clear();
  if (n == 0 || slots_.size() != n) return;
  // One pass forward: a decided choice stands for its chosen argument, every other needed
  // instruction is emitted with its arguments renumbered (they are needed too, and earlier).
  alias_.resize(n);
  out->code.reserve(n);
  uint32_t count = 0;
  for (uint32_t i = 0; i < n; ++i) {
    if (!live_[i]) continue;
    const Instr& in = code[i];
    const uint8_t ch = choices_[i];
    if (ch != kBoth) {
      const bool select = in.op == Op::Select;
      if (select || in.op == Op::Min || in.op == Op::Max || in.op == Op::SmoothMin) {
        const uint32_t arg = ch == kFirst ? (select ? in.b : in.a) : (select ? in.c : in.b);
        alias_[i] = alias_[arg];
        continue;
      }
    }
    out->code.push_back(renumbered(in, [&](uint32_t arg) { return alias_[arg]; }));
    alias_[i] = count++;
  }
  append_cap(out, slots_[n - 1], cap);
}

// ---- IntervalBatch -------------------------------------------------------------------------
// Each vectorised case below is the arithmetic of the scalar case (IntervalEvaluator::eval and
// the helpers above), term for term and in the same order (the order of min and max decides
// the sign of a zero), with every branch turned into a select. The lanes are GCC's vector
// extension (which clang shares): one AVX register of 8 floats.

namespace {

typedef float v8f __attribute__((vector_size(32)));
typedef int32_t v8i __attribute__((vector_size(32)));  // masks: 0 or -1 per lane
static_assert(IntervalBatch::kLanes == 8);

inline v8f load(const float* p) {
  v8f v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline v8i load(const int32_t* p) {
  v8i v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline void store(float* p, v8f v) { std::memcpy(p, &v, sizeof v); }
inline void store(int32_t* p, v8i v) { std::memcpy(p, &v, sizeof v); }
inline v8f splat(float f) { return v8f{f, f, f, f, f, f, f, f}; }  // (0 + f would lose -0)
// m ? a : b, lane by lane.
inline v8f pick(v8i m, v8f a, v8f b) {
  return reinterpret_cast<v8f>((reinterpret_cast<v8i>(a) & m) | (reinterpret_cast<v8i>(b) & ~m));
}
inline v8i pick(v8i m, v8i a, v8i b) { return (a & m) | (b & ~m); }
// std::min and std::max: (b < a ? b : a) and (a < b ? b : a).
inline v8f vmin(v8f a, v8f b) { return pick(b < a, b, a); }
inline v8f vmax(v8f a, v8f b) { return pick(a < b, b, a); }
inline v8f vabs(v8f a) { return reinterpret_cast<v8f>(reinterpret_cast<v8i>(a) & 0x7fffffff); }
inline v8f vsqrt(v8f a) {
  alignas(32) float t[8];
  store(t, a);
  for (float& x : t) x = std::sqrt(x);
  return load(t);
}
inline v8f vfma(v8f a, v8f b, v8f c) {
  alignas(32) float x[8], y[8], z[8];
  store(x, a), store(y, b), store(z, c);
  for (int k = 0; k < 8; ++k) x[k] = std::fma(x[k], y[k], z[k]);
  return load(x);
}
inline v8i isnan(v8f a) { return a != a; }
// Bit k: lane k of the mask is set.
inline unsigned lane_bits(v8i m) {
#if defined(__AVX__)
  return static_cast<unsigned>(_mm256_movemask_ps(reinterpret_cast<__m256>(m)));
#else
  unsigned bits = 0;
  for (int k = 0; k < 8; ++k) bits |= (static_cast<unsigned>(m[k]) & 1u) << k;
  return bits;
#endif
}


// std::nextafter(x, +inf) for x not NaN, lane by lane.
// (The bits stepped as unsigned: -0 and the other negatives would overflow as signed.)
typedef uint32_t v8u __attribute__((vector_size(32)));
inline v8i step_bits(v8f x, bool up_for_positive) {
  const v8u bits = reinterpret_cast<v8u>(x);
  const v8i pos = x > splat(0.f);
  const v8i inc = reinterpret_cast<v8i>(bits + 1u), dec = reinterpret_cast<v8i>(bits - 1u);
  return up_for_positive ? pick(pos, inc, dec) : pick(pos, dec, inc);
}
inline v8f vup(v8f x) {
  const v8i bits = reinterpret_cast<v8i>(x);
  const v8i zero = x == splat(0.f), top = x == splat(kInf);
  const v8i next = step_bits(x, true);
  return reinterpret_cast<v8f>(pick(top, bits, pick(zero, v8i{} + 1, next)));
}
// std::nextafter(x, -inf) lane by lane (NaN stays NaN).
inline v8f vdown(v8f x) {
  const v8i bits = reinterpret_cast<v8i>(x);
  const v8i keep = isnan(x) | (x == splat(-kInf));
  const v8i next = step_bits(x, false);
  const v8i zero = x == splat(0.f);
  return reinterpret_cast<v8f>(
      pick(keep, bits, pick(zero, reinterpret_cast<v8i>(splat(-std::numeric_limits<float>::denorm_min())), next)));
}

// smooth_formula, lane by lane.
inline v8f smooth_formula8(v8f a, v8f b, v8f k) {
  const v8f h = vmax(k - vabs(a - b), splat(0.f)) / k;
  return vfma(-(h * h * k), splat(0.25f), vmin(a, b));
}

// above() and smooth_ceiling(), lane by lane (B: its bounds and NaN flag).
inline v8f above8(v8f C, v8f k) {
  const v8f v = C + k;
  return vup(vfma(vabs(v) + k, splat(kCeilingSlack), v));
}
inline v8f smooth_ceiling8(v8f C, v8f bl, v8f bh, v8i bn, v8f k) {
  const v8f inf = splat(kInf);
  v8f x = C + k;
  const v8f d = bl - C;
  const v8f q = vsqrt(k) - vsqrt(vmax(d, splat(0.f)));
  x = pick(~bn & (bl > C), pick(d >= k, C, vmin(x, C + q * q)), x);
  x = pick(bn, x, vmin(x, bh + k));
  const v8f r = vup(vfma(vabs(x) + k, splat(kCeilingSlack), x));
  return pick(C == inf, pick(bn, inf, above8(bh, k)), r);
}

// smooth_min_iv over eight lanes: the same arithmetic, bounds bit for bit.
void smooth_min_lanes(v8f al, v8f ah, v8i an, v8f bl, v8f bh, v8i bn, v8f kl, v8f kh, v8i kn, v8f* lo, v8f* hi,
                      v8i* nan) {
  const v8f inf = splat(kInf), ninf = splat(-kInf), zero = splat(0.f);
  const v8f m_lo = vmin(al, bl), m_hi = vmin(ah, bh);
  const v8i m_nan = an | bn;
  const v8i sharp = kn | (kl <= zero);
  const v8i no_blend = ~(kh > zero);
  v8f l = vdown(m_lo - kh * splat(0.25f)), h = m_hi;
  auto finite = [&](v8f x) { return (x == x) & (x != inf) & (x != ninf); };
  const v8i fin = finite(al) & finite(ah) & finite(bl) & finite(bh) & finite(kh);
  {
    const v8f kl0 = vmax(kl, zero);
    const v8f scale = vmax(vabs(m_lo), vabs(m_hi)) + kh;
    const v8f slack = vfma(scale, splat(kSmoothSlack), splat(kSmoothSubnormals));
    const v8f l_fin = vmax(l, vdown(smooth_formula8(al, bl, kh) - slack));
    const v8f h_fin = pick(kl0 > zero, vmin(h, vup(smooth_formula8(ah, bh, kl0) + slack)), h);
    l = pick(fin, l_fin, l);
    h = pick(fin, h_fin, h);
  }
  v8i n = m_nan | (kh == inf) | ((ah == inf) & (bh == inf)) | ((al == ninf) & (bl == ninf));
  const v8i ln = isnan(l), hn = isnan(h);
  l = pick(ln, ninf, l);
  h = pick(hn, inf, h);
  n = n | ln | hn;
  // A sharp blend (k may be <= 0 or NaN): the hull with min(a, b).
  const v8f s_lo = pick(sharp, vmin(l, m_lo), l), s_hi = pick(sharp, vmax(h, m_hi), h);
  const v8i s_n = pick(sharp, n | m_nan, n);
  *lo = pick(no_blend, m_lo, s_lo);
  *hi = pick(no_blend, m_hi, s_hi);
  *nan = pick(no_blend, m_nan, s_n);
}
}  // namespace

// Eight lanes of enclosures.
struct Lanes {
  v8f lo, hi;
  v8i nan;
};
inline Lanes point_lanes(float v) {
  const Interval p = Interval::point(v);
  return {splat(p.lo), splat(p.hi), v8i{} - (p.maybe_nan ? 1 : 0)};
}
// add_iv lane by lane.
[[gnu::always_inline]] inline Lanes add_lanes(const Lanes& a, const Lanes& b) {
  const v8f inf = splat(kInf), ninf = splat(-kInf);
  const v8f l = a.lo + b.lo, h = a.hi + b.hi;
  const v8i inf_nan = ((a.lo == ninf) & (b.hi == inf)) | ((a.hi == inf) & (b.lo == ninf));
  const v8i ln = isnan(l), hn = isnan(h);
  return {pick(ln, ninf, l), pick(hn, inf, h), a.nan | b.nan | inf_nan | ln | hn};
}
// length3_iv lane by lane: square(c) (abs_iv's magnitudes), two fused squares added (the
// evaluator's magnitudes), the square root.
[[gnu::always_inline]] inline Lanes length3_lanes(const Lanes& a, const Lanes& b, const Lanes& c) {
  const v8f inf = splat(kInf), ninf = splat(-kInf), zero = splat(0.f);
  const v8i all = v8i{} - 1;
  const v8i pos = c.lo >= zero, neg = c.hi <= zero;
  const v8f cm_lo = pick(pos, c.lo, pick(neg, -c.hi, zero)), cm_hi = pick(pos, c.hi, pick(neg, -c.lo, vmax(-c.lo, c.hi)));
  v8f sl = cm_lo * cm_lo, sh = cm_hi * cm_hi;
  v8i sn = c.nan;
  auto square_add = [&](const Lanes& x) {
    const v8f ml = pick(x.lo > zero, x.lo, pick(x.hi < zero, -x.hi, zero)), mh = vmax(vabs(x.lo), vabs(x.hi));
    const v8f l = vfma(ml, ml, sl), h = vfma(mh, mh, sh);
    const v8i bad = isnan(l) | isnan(h);
    const v8i inf_nan = (mh == inf) & (sl == ninf);
    sl = pick(bad, ninf, l), sh = pick(bad, inf, h), sn = pick(bad, all, x.nan | sn | inf_nan);
  };
  square_add(b);
  square_add(a);
  const v8i none = sh < zero;
  return {pick(none, ninf, vsqrt(vmax(sl, zero))), pick(none, inf, vsqrt(vmax(sh, zero))), pick(none, all, sn | (sl < zero))};
}

void IntervalBatch::eval(const Interval* x, const Interval* y, const Interval* z, int n, Interval* out) {
  constexpr int L = kLanes;
  const auto& code = tape_->code;
  const size_t len = code.size();
  n = std::max(0, std::min(n, L));
  n_ = n;
  if (lo_.size() < len * L) {
    lo_.resize(len * L);
    hi_.resize(len * L);
    nan_.resize(len * L);
    choices_.resize(len * L);
  }
  // Lanes past n repeat lane 0 (their values are computed and never read).
  Interval bx[3][L];
  v8f var_lo[3], var_hi[3];
  v8i var_nan[3];
  for (int k = 0; k < L; ++k) {
    const int j = k < n ? k : 0;
    bx[0][k] = x[j], bx[1][k] = y[j], bx[2][k] = z[j];
    for (int a = 0; a < 3; ++a) {
      var_lo[a][k] = bx[a][k].lo, var_hi[a][k] = bx[a][k].hi;
      var_nan[a][k] = bx[a][k].maybe_nan ? -1 : 0;
    }
  }
  // Every box finite and never NaN (as the spatial index's cells are): dist3 takes its short form.
  bool box_finite = true;
  for (int a = 0; a < 3; ++a)
    for (int k = 0; k < L; ++k)
      box_finite = box_finite && std::isfinite(var_lo[a][k]) && std::isfinite(var_hi[a][k]) && var_nan[a][k] == 0;
  float* lo = lo_.data();
  float* hi = hi_.data();
  int32_t* nn = nan_.data();
  int32_t* ch = choices_.data();
  auto lane = [&](uint32_t i, int k) { return Interval{lo[i * L + k], hi[i * L + k], nn[i * L + k] != 0}; };
  const v8f inf = splat(kInf), ninf = splat(-kInf), zero = splat(0.f);
  const v8i all = v8i{} - 1;
  for (size_t i = 0; i < len; ++i) {
    const Instr& in = code[i];
    float* ol = lo + i * L;
    float* oh = hi + i * L;
    int32_t* on = nn + i * L;
    int32_t* oc = ch + i * L;
    // (Only the choosing ops store their choices: the passes after read no others.)
    const size_t ia = size_t(in.a) * L, ib = size_t(in.b) * L, ic = size_t(in.c) * L;
    switch (in.op) {
      // Whole vectors stored (a later load of the lanes from scalar stores would stall).
      case Op::Const: {
        const Interval p = Interval::point(in.imm);
        store(ol, splat(p.lo));
        store(oh, splat(p.hi));
        store(on, v8i{} - (p.maybe_nan ? 1 : 0));
        break;
      }
      case Op::VarX:
      case Op::VarY:
      case Op::VarZ: {
        const int a = in.op == Op::VarX ? 0 : in.op == Op::VarY ? 1 : 2;
        store(ol, var_lo[a]);
        store(oh, var_hi[a]);
        store(on, var_nan[a]);
        break;
      }
      case Op::Add:
      case Op::AddImm:
      case Op::Sub: {
        const v8f al = load(lo + ia), ah = load(hi + ia);
        const v8i an = load(nn + ia);
        v8f bl, bh;
        v8i bn;
        if (in.op == Op::AddImm) {  // the second argument is the immediate's point
          const Interval p = Interval::point(in.imm);
          bl = splat(p.lo), bh = splat(p.hi), bn = v8i{} - (p.maybe_nan ? 1 : 0);
        } else {
          bl = load(lo + ib), bh = load(hi + ib), bn = load(nn + ib);
        }
        v8f l, h;
        v8i inf_nan;
        if (in.op != Op::Sub) {
          l = al + bl, h = ah + bh;
          inf_nan = ((al == ninf) & (bh == inf)) | ((ah == inf) & (bl == ninf));
        } else {
          l = al - bh, h = ah - bl;
          inf_nan = ((ah == inf) & (bh == inf)) | ((al == ninf) & (bl == ninf));
        }
        const v8i ln = isnan(l), hn = isnan(h);
        store(ol, pick(ln, ninf, l));
        store(oh, pick(hn, inf, h));
        store(on, an | bn | inf_nan | ln | hn);
        break;
      }
      case Op::Neg:
        store(ol, -load(hi + ia));
        store(oh, -load(lo + ia));
        store(on, load(nn + ia));
        break;
      case Op::Abs: {
        const v8f al = load(lo + ia), ah = load(hi + ia);
        const v8i pos = al >= zero, neg = ah <= zero;
        store(ol, pick(pos, al, pick(neg, -ah, zero)));
        store(oh, pick(pos, ah, pick(neg, -al, vmax(-al, ah))));
        store(on, load(nn + ia));
        break;
      }
      case Op::Sqrt: {
        const v8f al = load(lo + ia), ah = load(hi + ia);
        const v8i none = ah < zero;
        store(ol, pick(none, ninf, vsqrt(vmax(al, zero))));
        store(oh, pick(none, inf, vsqrt(vmax(ah, zero))));
        store(on, pick(none, all, load(nn + ia) | (al < zero)));
        break;
      }
      case Op::Length3: {
        auto at = [&](size_t ix) { return Lanes{load(lo + ix), load(hi + ix), load(nn + ix)}; };
        const Lanes r = length3_lanes(at(ia), at(ib), at(ic));
        store(ol, r.lo);
        store(oh, r.hi);
        store(on, r.nan);
        break;
      }
      case Op::Dist3: {
        const float off[3] = {offset_of(in, 0), offset_of(in, 1), offset_of(in, 2)};
        if (box_finite && std::isfinite(off[0]) && std::isfinite(off[1]) && std::isfinite(off[2]) &&
            std::isfinite(in.imm)) {
          // Finite boxes and offsets (as the spatial index's): add_lanes, length3_lanes and the
          // radius's add_lanes below without their tests for NaN and infinities, which none
          // of these sums, squares and roots can meet (an overflow is +inf, no NaN): the same
          // bounds, a third of the instructions.
          v8f l[3], h[3];
          for (int a = 0; a < 3; ++a) l[a] = var_lo[a] + splat(off[a]), h[a] = var_hi[a] + splat(off[a]);
          const v8i pos = l[2] >= zero, neg = h[2] <= zero;
          const v8f cm_lo = pick(pos, l[2], pick(neg, -h[2], zero)), cm_hi = pick(pos, h[2], pick(neg, -l[2], vmax(-l[2], h[2])));
          v8f sl = cm_lo * cm_lo, sh = cm_hi * cm_hi;
          for (int a = 1; a >= 0; --a) {
            const v8f ml = pick(l[a] > zero, l[a], pick(h[a] < zero, -h[a], zero)), mh = vmax(vabs(l[a]), vabs(h[a]));
            sl = vfma(ml, ml, sl), sh = vfma(mh, mh, sh);
          }
          store(ol, vsqrt(vmax(sl, zero)) + splat(in.imm));
          store(oh, vsqrt(vmax(sh, zero)) + splat(in.imm));
          store(on, v8i{});
          break;
        }
        Lanes d[3];
        for (int a = 0; a < 3; ++a) d[a] = add_lanes(Lanes{var_lo[a], var_hi[a], var_nan[a]}, point_lanes(offset_of(in, a)));
        const Lanes r = add_lanes(length3_lanes(d[0], d[1], d[2]), point_lanes(in.imm));
        store(ol, r.lo);
        store(oh, r.hi);
        store(on, r.nan);
        break;
      }
      case Op::Min:
      case Op::Max: {
        const v8f al = load(lo + ia), ah = load(hi + ia), bl = load(lo + ib), bh = load(hi + ib);
        const v8i nan = load(nn + ia) | load(nn + ib);
        const bool is_min = in.op == Op::Min;
        store(ol, is_min ? vmin(al, bl) : vmax(al, bl));
        store(oh, is_min ? vmin(ah, bh) : vmax(ah, bh));
        store(on, nan);
        const v8i first = is_min ? ah <= bl : bh <= al;
        const v8i second = is_min ? bh < al : bl > ah;
        store(oc, pick(nan, v8i{}, pick(first, v8i{} + int32_t{kFirst}, pick(second, v8i{} + int32_t{kSecond}, v8i{}))));
        break;
      }
      case Op::Square:
      case Op::Mul:
      case Op::MulAdd: {
        const v8f al = load(lo + ia), ah = load(hi + ia);
        const v8i an = load(nn + ia);
        if (in.op == Op::Mul && in.a != in.b) {
          // mul_iv: the corners, everything where one is NaN.
          const v8f bl = load(lo + ib), bh = load(hi + ib);
          const v8i a_inf = (al == ninf) | (ah == inf), b_inf = (bl == ninf) | (bh == inf);
          const v8i a_zero = (al <= zero) & (ah >= zero), b_zero = (bl <= zero) & (bh >= zero);
          const v8i nan = an | load(nn + ib) | (a_inf & b_zero) | (b_inf & a_zero);
          const v8f v0 = al * bl, v1 = al * bh, v2 = ah * bl, v3 = ah * bh;
          const v8i any_nan = isnan(v0) | isnan(v1) | isnan(v2) | isnan(v3);
          v8f l = v0, h = v0;
          l = vmin(l, v1), h = vmax(h, v1);
          l = vmin(l, v2), h = vmax(h, v2);
          l = vmin(l, v3), h = vmax(h, v3);
          store(ol, pick(any_nan, ninf, l));
          store(oh, pick(any_nan, inf, h));
          store(on, pick(any_nan, all, nan));
          break;
        }
        if (in.op == Op::MulAdd && in.a != in.b) {
          for (int k = 0; k < L; ++k) {
            const Interval point[3] = {bx[0][k], bx[1][k], bx[2][k]};
            const Interval r = interval_op(in.op, lane(in.a, k), lane(in.b, k), lane(in.c, k), in.imm, point);
            ol[k] = r.lo, oh[k] = r.hi, on[k] = r.maybe_nan ? -1 : 0;
          }
          break;
        }
        // A square (x * x, square(x), or the fused x * x + c): monotone in |x| (and c). The
        // magnitudes as abs_iv gives them for square(), as the evaluator's own case for the rest.
        v8f ml, mh;
        if (in.op == Op::Square) {
          const v8i pos = al >= zero, neg = ah <= zero;
          ml = pick(pos, al, pick(neg, -ah, zero));
          mh = pick(pos, ah, pick(neg, -al, vmax(-al, ah)));
        } else {
          ml = pick(al > zero, al, pick(ah < zero, -ah, zero));
          mh = vmax(vabs(al), vabs(ah));
        }
        if (in.op == Op::MulAdd) {
          const v8f cl = load(lo + ic);
          const v8f l = vfma(ml, ml, cl), h = vfma(mh, mh, load(hi + ic));
          const v8i bad = isnan(l) | isnan(h);
          store(ol, pick(bad, ninf, l));
          store(oh, pick(bad, inf, h));
          store(on, pick(bad, all, an | load(nn + ic) | ((mh == inf) & (cl == ninf))));
        } else {
          store(ol, ml * ml);
          store(oh, mh * mh);
          store(on, an);
        }
        break;
      }
      case Op::Material:
        store(ol, load(lo + ia));
        store(oh, load(hi + ia));
        store(on, load(nn + ia));
        break;
      case Op::SmoothMin: {
        const v8f al = load(lo + ia), ah = load(hi + ia), bl = load(lo + ib), bh = load(hi + ib);
        const v8f kl = load(lo + ic), kh = load(hi + ic);
        const v8i an = load(nn + ia), bn = load(nn + ib), kn = load(nn + ic);
        v8f l, h;
        v8i nan;
        smooth_min_lanes(al, ah, an, bl, bh, bn, kl, kh, kn, &l, &h, &nan);
        store(ol, l);
        store(oh, h);
        store(on, nan);
        // interval_choice: one side alone only where the blend is off everywhere.
        const v8i open = ~(an | bn | kn) & (kh < splat(kInf));
        const v8i off = kh <= splat(0.f);
        const v8i first = open & (ah < bl) & (off | (bl - ah >= kh));
        const v8i second = open & ~first & (bh < al) & (off | (al - bh >= kh));
        store(oc, pick(first, v8i{} + int32_t{kFirst}, pick(second, v8i{} + int32_t{kSecond}, v8i{})));
        break;
      }
      default: {
        const bool chooses = in.op == Op::Select;
        for (int k = 0; k < L; ++k) {
          const Interval a = lane(in.a, k), b = lane(in.b, k), c = lane(in.c, k);
          const Interval point[3] = {bx[0][k], bx[1][k], bx[2][k]};
          const Interval r = interval_op(in.op, a, b, c, in.imm, point);
          ol[k] = r.lo, oh[k] = r.hi, on[k] = r.maybe_nan ? -1 : 0;
          if (chooses) oc[k] = interval_choice(in.op, a, b, c);
        }
        break;
      }
    }
  }
  for (int k = 0; k < n; ++k) out[k] = len ? lane(static_cast<uint32_t>(len - 1), k) : Interval::everything();
}

// IntervalEvaluator::drop_irrelevant for the eight lanes at once: the same ceilings and
// choices, each lane's `live` and `ceiling` a lane of a vector (lanes that do not need an
// instruction leave it alone, as the scalar pass skips it).
template <bool kSigns>
void IntervalBatch::drop_irrelevant(unsigned wanted, const float* caps) {
  constexpr int L = kLanes;
  const auto& code = tape_->code;
  const size_t len = code.size();
  if (len == 0) return;
  // Every entry is at rest (ceiling -inf, floor +inf, not live) between calls: grown at
  // rest, and each put back at rest when the pass reaches it (it is read there and never
  // again), so no clearing of len * 8 entries before each pass.
  if (ceil_.size() < len * L) ceil_.resize(len * L, -kInf), live_.resize(len * L, 0);
  if (kSigns && floor_.size() < len * L) floor_.resize(len * L, kInf);
  live_bits_.resize(len);
  const v8f inf = splat(kInf), ninf = splat(-kInf);
  store(&ceil_[(len - 1) * L], inf);
  if (caps)
    for (int k = 0; k < n_; ++k) ceil_[(len - 1) * L + k] = caps[k];
  // Signs alone: the output's values below 0 are all alike, and so are those at or above 0.
  if (kSigns) store(&ceil_[(len - 1) * L], splat(0.f)), store(&floor_[(len - 1) * L], splat(0.f));
  for (int k = 0; k < L; ++k) live_[(len - 1) * L + k] = ((wanted >> k) & 1u) ? -1 : 0;
  float* cl = ceil_.data();
  float* fl = floor_.data();
  int32_t* lv = live_.data();
  auto raise = [&](uint32_t arg, v8i m, v8f c) {
    float* p = cl + size_t(arg) * L;
    const v8f old = load(p);
    store(p, pick(m, vmax(old, c), old));
  };
  // Floors (kSigns): values of instruction i below floor_[i] (strictly) do not change the
  // output; +inf at rest, -inf where every value matters. Lowered to the least a user sets.
  auto lower = [&](uint32_t arg, v8i m, v8f f) {
    if constexpr (kSigns) {
      float* p = fl + size_t(arg) * L;
      const v8f old = load(p);
      store(p, pick(m, vmin(old, f), old));
    }
  };
  auto mark = [&](uint32_t arg, v8i m) {
    int32_t* p = lv + size_t(arg) * L;
    store(p, load(p) | m);
  };
  for (size_t i = len; i-- > 0;) {
    const v8i live = load(lv + i * L);
    const v8f C = load(cl + i * L);
    v8f F = ninf;
    store(lv + i * L, v8i{});  // back at rest
    store(cl + i * L, ninf);
    if constexpr (kSigns) F = load(fl + i * L), store(fl + i * L, inf);
    const unsigned bits = lane_bits(live);
    live_bits_[i] = static_cast<uint8_t>(bits);  // final: every user of i comes after it
    if (!bits) continue;
    const Instr& in = code[i];
    // A needed node whose value never matters (ceiling -inf) has nothing more to decide.
    const v8i decide = live & (C != ninf);
    // The common case: no choice to make, every argument needed below any ceiling.
    const bool select = in.op == Op::Select;
    const bool choice = select || in.op == Op::Min || in.op == Op::Max || in.op == Op::SmoothMin;
    if (kSigns && in.op == Op::Neg) {
      // -x < F where x >= up(-F); -x >= C where x < up(-C) (x <= -C).
      raise(in.a, decide, vup(-F));
      lower(in.a, decide, pick(C == inf, ninf, vup(-C)));
      mark(in.a, live);
      continue;
    }
    if (!choice && in.op != Op::Material) {
      const int arity = op_arity(in.op);
      if (arity >= 1) raise(in.a, decide, inf), lower(in.a, decide, ninf), mark(in.a, live);
      if (arity >= 2) raise(in.b, decide, inf), lower(in.b, decide, ninf), mark(in.b, live);
      if (arity >= 3) raise(in.c, decide, inf), lower(in.c, decide, ninf), mark(in.c, live);
      continue;
    }
    if (in.op == Op::Material) {  // the tag passes its ceiling on (it has no choice)
      raise(in.a, decide, C);
      lower(in.a, decide, F);
      mark(in.a, live);
      continue;
    }
    int32_t* chp = &choices_[i * L];
    v8i ch = load(chp);
    const v8i both = ch == int32_t{kBoth}, first = ch == int32_t{kFirst}, second = ch == int32_t{kSecond};
    switch (in.op) {
      case Op::Min: {
        const size_t ia = size_t(in.a) * L, ib = size_t(in.b) * L;
        const v8f al = load(lo_.data() + ia), ah = load(hi_.data() + ia), bl = load(lo_.data() + ib),
                  bh = load(hi_.data() + ib);
        const v8i an = load(nan_.data() + ia), bn = load(nan_.data() + ib);
        v8i to_first = decide & both & ~bn & (bl >= C);
        v8i to_second = decide & both & ~to_first & ~an & (al >= C);
        if constexpr (kSigns) {
          // A side below the floor everywhere (neither side NaN): the node is too, and that
          // side stands for it.
          const v8i neither = decide & both & ~to_first & ~to_second & ~an & ~bn;
          const v8i a_low = neither & (ah < F);
          to_first |= a_low;
          to_second |= neither & ~a_low & (bh < F);
        }
        ch = pick(to_first, v8i{} + int32_t{kFirst}, pick(to_second, v8i{} + int32_t{kSecond}, ch));
        const v8i f = ch == int32_t{kFirst}, sc = ch == int32_t{kSecond}, b = ~(f | sc);
        raise(in.a, decide & f, C);
        raise(in.b, decide & sc, C);
        raise(in.a, decide & b, vmin(C, vup(bh)));
        raise(in.b, decide & b, vmin(C, ah));
        // min(a, b) < F wherever either side is.
        lower(in.a, decide & ~sc, F);
        lower(in.b, decide & ~f, F);
        break;
      }
      case Op::SmoothMin: {
        // smooth_min_ceilings, in the same float arithmetic.
        const size_t ia = size_t(in.a) * L, ib = size_t(in.b) * L, ic = size_t(in.c) * L;
        const v8f al = load(lo_.data() + ia), ah = load(hi_.data() + ia), bl = load(lo_.data() + ib),
                  bh = load(hi_.data() + ib), kl = load(lo_.data() + ic), k = load(hi_.data() + ic);
        const v8i an = load(nan_.data() + ia), bn = load(nan_.data() + ib), kn = load(nan_.data() + ic);
        const v8f zero = splat(0.f);
        raise(in.c, decide, inf);
        const v8i bad_k = kn | ~(kl > zero) | ~(k < inf);
        const v8i ok = decide & ~bad_k;
        const v8i inf_nan = ((ah == inf) & (bh == inf)) | ((al == ninf) & (bl == ninf));
        const v8f at = above8(C, k);
        const v8i can = ok & both & (C < inf) & ~inf_nan;
        const v8i to_first = can & ~bn & (bl >= at);
        const v8i to_second = can & ~to_first & ~an & (al >= at);
        ch = pick(to_first, v8i{} + int32_t{kFirst}, pick(to_second, v8i{} + int32_t{kSecond}, ch));
        const v8i f = ch == int32_t{kFirst}, sc = ch == int32_t{kSecond}, b = ~(f | sc);
        raise(in.a, decide & bad_k & ~sc, inf);
        raise(in.b, decide & bad_k & ~f, inf);
        raise(in.a, ok & f, C);
        raise(in.b, ok & sc, C);
        const v8i blend = ok & b;
        if (lane_bits(blend)) {
          raise(in.a, blend, smooth_ceiling8(C, bl, bh, bn, k));
          raise(in.b, blend, smooth_ceiling8(C, al, ah, an, k));
        }
        lower(in.a, decide, ninf), lower(in.b, decide, ninf), lower(in.c, decide, ninf);
        break;
      }
      case Op::Max:
        if constexpr (kSigns) {
          // The mirror of min: max(a, b) >= F forces the larger side to F or above, and a
          // side at or above C everywhere (neither side NaN) makes the node so too.
          const size_t ia = size_t(in.a) * L, ib = size_t(in.b) * L;
          const v8f al = load(lo_.data() + ia), ah = load(hi_.data() + ia), bl = load(lo_.data() + ib),
                    bh = load(hi_.data() + ib);
          const v8i an = load(nan_.data() + ia), bn = load(nan_.data() + ib);
          const v8i to_first = decide & both & ~bn & (bh < F);
          const v8i to_second = decide & both & ~to_first & ~an & (ah < F);
          const v8i neither = decide & both & ~to_first & ~to_second & ~an & ~bn;
          const v8i a_high = neither & (al >= C);
          ch = pick(to_first | a_high, v8i{} + int32_t{kFirst},
                    pick(to_second | (neither & ~a_high & (bl >= C)), v8i{} + int32_t{kSecond}, ch));
          const v8i f = ch == int32_t{kFirst}, sc = ch == int32_t{kSecond}, b = ~(f | sc);
          raise(in.a, decide & ~sc, C);
          raise(in.b, decide & ~f, C);
          lower(in.a, decide & f, F);
          lower(in.b, decide & sc, F);
          lower(in.a, decide & b, vmax(F, bl));  // a < b.lo: b is taken
          lower(in.b, decide & b, vmax(F, al));  // b < a.lo: a is taken
          break;
        }
        raise(in.a, decide & ~second, C);
        raise(in.b, decide & ~first, C);
        break;
      case Op::Select:
        raise(in.a, decide, inf);
        lower(in.a, decide, ninf);
        raise(in.b, decide & ~second, C);
        raise(in.c, decide & ~first, C);
        lower(in.b, decide & ~second, F);
        lower(in.c, decide & ~first, F);
        break;
      default: {
        const int arity = op_arity(in.op);
        if (arity >= 1) raise(in.a, decide, inf), lower(in.a, decide, ninf);
        if (arity >= 2) raise(in.b, decide, inf), lower(in.b, decide, ninf);
        if (arity >= 3) raise(in.c, decide, inf), lower(in.c, decide, ninf);
        break;
      }
    }
    store(chp, ch);
    // The arguments this node needs, with its choice final.
    if (choice) {
      const v8i f = ch == int32_t{kFirst}, sc = ch == int32_t{kSecond}, b = ~(f | sc);
      if (select) {
        mark(in.a, live & b);
        mark(in.b, live & ~sc);
        mark(in.c, live & ~f);
      } else {
        mark(in.a, live & ~sc);
        mark(in.b, live & ~f);
        if (in.op == Op::SmoothMin) mark(in.c, live & b);  // the blend, while both sides are kept
      }
    } else {
      const int arity = op_arity(in.op);
      if (arity >= 1) mark(in.a, live);
      if (arity >= 2) mark(in.b, live);
      if (arity >= 3) mark(in.c, live);
    }
  }
}

void IntervalBatch::specialise(int k, Tape* out) {
  Tape* outs[kLanes] = {};
  if (k < 0 || k >= n_) k = 0;
  outs[k] = out;
  specialise_all(outs);
}

void IntervalBatch::specialise_all(Tape* const* outs, const float* caps) { specialise_lanes(outs, caps, false); }

void IntervalBatch::specialise_signs(Tape* const* outs) { specialise_lanes(outs, nullptr, true); }

void IntervalBatch::specialise_lanes(Tape* const* outs, const float* caps, bool signs) {
  constexpr int L = kLanes;
  const auto& code = tape_->code;
  const size_t len = code.size();
  unsigned wanted = 0;
  for (int k = 0; k < n_; ++k)
    if (outs[k]) {
      wanted |= 1u << k;
      outs[k]->dim = tape_->dim;
      outs[k]->code.clear();
    }
  if (len == 0 || !wanted) return;
  if (signs) drop_irrelevant<true>(wanted, nullptr);
  else drop_irrelevant<false>(wanted, caps);
  // IntervalEvaluator::specialise's forward pass, for the wanted lanes together: a decided
  // choice stands for its chosen argument, every other needed instruction is emitted with its
  // arguments renumbered.
  // Each lane's instructions go to its part of emit_ (grown once, never cleared), then to its
  // tape in one copy.
  // The lanes' counts and aliases are vector lanes (no lane waits on another's store); each
  // lane's instructions go to its part of emit_ (grown once, never cleared), then to its tape
  // in one copy.
  alias_.resize(len * L);
  if (emit_.size() < len * L) emit_.resize(len * L);
  Instr* dst[L];
  for (int k = 0; k < L; ++k) dst[k] = emit_.data() + size_t(k) * len;
  int32_t* alias = reinterpret_cast<int32_t*>(alias_.data());
  // The wanted lanes, the same for every instruction: a loop over them has a trip count the
  // branch predictor learns at once (the lanes that are not wanted are not written).
  int wl[L], nw = 0;
  for (int k = 0; k < n_; ++k)
    if ((wanted >> k) & 1u) wl[nw++] = k;
  v8i count{};
  for (uint32_t i = 0; i < len; ++i) {
    const unsigned bits = live_bits_[i];
    if (!bits) continue;
    const Instr& in = code[i];
    const bool select = in.op == Op::Select;
    const bool chooser = select || in.op == Op::Min || in.op == Op::Max || in.op == Op::SmoothMin;
    const int arity = op_arity(in.op);
    const v8i lanes = ((v8i{} + static_cast<int32_t>(bits)) & v8i{1, 2, 4, 8, 16, 32, 64, 128}) != 0;
    const v8i aa = arity >= 1 ? load(alias + size_t(in.a) * L) : v8i{};
    const v8i ab = arity >= 2 ? load(alias + size_t(in.b) * L) : v8i{};
    const v8i ac = arity >= 3 ? load(alias + size_t(in.c) * L) : v8i{};
    v8i decided{}, chosen{};
    if (chooser) {
      const v8i ch = load(choices_.data() + size_t(i) * L);
      decided = ch != int32_t{kBoth};
      chosen = pick(ch == int32_t{kFirst}, select ? ab : aa, select ? ac : ab);
    }
    store(alias + size_t(i) * L, pick(decided, chosen, count));
    const v8i emit = lanes & ~decided;
    unsigned e = lane_bits(emit);
    if (!e) continue;
    // Every wanted lane's slot is written, without a test (a lane that does not emit leaves
    // its count where it was, so its next instruction overwrites this one); lanes taken one
    // by one through the bits of `emit`, which change from instruction to instruction,
    // mispredicted and stalled on the spilled vectors.
    if (has_offsets(in.op)) {
      for (int j = 0; j < nw; ++j) dst[wl[j]][count[wl[j]]] = in;
    } else {
      alignas(32) int32_t a8[L], b8[L], c8[L], n8[L];
      store(a8, aa), store(b8, ab), store(c8, ac), store(n8, count);
      for (int j = 0; j < nw; ++j) {
        const int k = wl[j];
        dst[k][n8[k]] = Instr{in.op, static_cast<uint32_t>(a8[k]), static_cast<uint32_t>(b8[k]),
                              static_cast<uint32_t>(c8[k]), in.imm};
      }
    }
    count = count - emit;  // each emitting lane's mask is -1
  }
  alignas(32) int32_t n_out[L];
  store(n_out, count);
  for (int k = 0; k < L; ++k)
    if ((wanted >> k) & 1u) {
      if (caps) outs[k]->code.reserve(static_cast<size_t>(n_out[k]) + 2);  // room for the cap
      outs[k]->code.assign(dst[k], dst[k] + n_out[k]);
      if (caps) append_cap(outs[k], lane(static_cast<uint32_t>(len - 1), k), caps[k]);
    }
}

}  // namespace sdfray
