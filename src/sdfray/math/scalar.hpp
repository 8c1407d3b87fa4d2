// GLSL-named scalar functions over float, with GLSL's semantics (sign(0) = 0, fract, mod).
// Every number type the shapes are written over (float, Dual, Sym, ...) provides the same set,
// so that one formula text serves every evaluator.
#pragma once

#include <cmath>
#include <limits>

#if defined(__CUDACC__)
#define SDFRAY_HD __host__ __device__
#else
#define SDFRAY_HD
#endif
// For the small vector functions (math/vec.hpp) that GCC would otherwise call out of large
// functions such as the shading loop: inlined, their results are the same (floating-point
// contraction is off, cmake/Warnings.cmake), and they cost a call no more.
#if defined(__GNUC__) && !defined(__CUDACC__)
#define SDFRAY_INLINE __attribute__((always_inline)) inline
#else
#define SDFRAY_INLINE inline
#endif

namespace sdfray {

constexpr float kPi = 3.14159265358979323846f;
constexpr float kTau = 6.28318530717958647692f;

// min and max propagate NaN: a field that is NaN anywhere stays visibly NaN.
SDFRAY_HD inline float min(float a, float b) {
  return (a != a || b != b) ? std::numeric_limits<float>::quiet_NaN() : (b < a ? b : a);
}
SDFRAY_HD inline float max(float a, float b) {
  return (a != a || b != b) ? std::numeric_limits<float>::quiet_NaN() : (b > a ? b : a);
}
SDFRAY_HD inline float abs(float a) { return std::fabs(a); }
SDFRAY_HD inline float sqrt(float a) { return std::sqrt(a); }
SDFRAY_HD inline float square(float a) { return a * a; }
// sin and cos: Cody-Waite reduction by pi/2 and minimax polynomials on [-pi/4, pi/4] (the
// coefficients of Cephes' sinf/cosf), branch-free so that loops over lanes vectorise, and the
// same in every evaluator so that they agree bit for bit. Within 2 ulp of the true value for
// |a| <= kTrigReduceLimit; beyond it (where a float has no fractional digits left) the C
// library's reduction takes over.
constexpr float kTrigReduceLimit = 65536.f;
SDFRAY_HD inline void sincos_reduced(float a, float* s, float* c) {
  const float q = std::nearbyint(a * 0.636619772367581343f);  // a / (pi/2)
  float r = std::fma(-q, 1.57079637050628662109375f, a);      // pi/2, high part
  r = std::fma(-q, -4.37113900018624283e-8f, r);              // pi/2, low part
  r = q == 0.f ? a : r;                                       // keeps the sign of -0
  const float z = r * r;
  const float sr = std::fma(std::fma(std::fma(-1.9515295891e-4f, z, 8.3321608736e-3f), z, -1.6666654611e-1f) * z, r, r);
  const float cr = std::fma(std::fma(std::fma(2.443315711809948e-5f, z, -1.388731625493765e-3f), z,
                                     4.166664568298827e-2f) * z, z, std::fma(-0.5f, z, 1.f));
  const int quadrant = static_cast<int>(q) & 3;
  const float ss = (quadrant & 1) ? cr : sr, cc = (quadrant & 1) ? sr : cr;
  *s = (quadrant & 2) ? -ss : ss;
  *c = ((quadrant + 1) & 2) ? -cc : cc;
}
SDFRAY_HD inline float sin_reduced(float a) {
  float s, c;
  sincos_reduced(a, &s, &c);
  return s;
}
SDFRAY_HD inline float cos_reduced(float a) {
  float s, c;
  sincos_reduced(a, &s, &c);
  return c;
}
SDFRAY_HD inline float sin(float a) {
  if (!(std::fabs(a) <= kTrigReduceLimit)) return std::sin(a);
  float s, c;
  sincos_reduced(a, &s, &c);
  return s;
}
SDFRAY_HD inline float cos(float a) {
  if (!(std::fabs(a) <= kTrigReduceLimit)) return std::cos(a);
  float s, c;
  sincos_reduced(a, &s, &c);
  return c;
}
SDFRAY_HD inline float tan(float a) { return std::tan(a); }
SDFRAY_HD inline float asin(float a) { return std::asin(a); }
SDFRAY_HD inline float acos(float a) { return std::acos(a); }
SDFRAY_HD inline float atan(float a) { return std::atan(a); }
SDFRAY_HD inline float atan2(float y, float x) { return std::atan2(y, x); }
SDFRAY_HD inline float exp(float a) { return std::exp(a); }
SDFRAY_HD inline float log(float a) { return std::log(a); }
SDFRAY_HD inline float pow(float a, float b) { return std::pow(a, b); }
SDFRAY_HD inline float floor(float a) { return std::floor(a); }
SDFRAY_HD inline float fract(float a) { return a - std::floor(a); }
// mod and smooth_min fuse their last multiply-add explicitly, so that every evaluator and every
// build (with or without FMA contraction) rounds them alike.
SDFRAY_HD inline float mod(float a, float b) { return std::fma(-b, std::floor(a / b), a); }
SDFRAY_HD inline float sign(float a) { return a > 0.f ? 1.f : (a < 0.f ? -1.f : a); }
// a * b + c with one rounding: dot products and lengths are computed with it.
SDFRAY_HD inline float fma(float a, float b, float c) { return std::fma(a, b, c); }
SDFRAY_HD inline float clamp(float x, float lo, float hi) { return min(max(x, lo), hi); }
SDFRAY_HD inline float mix(float a, float b, float t) { return a + (b - a) * t; }
SDFRAY_HD inline float radians(float deg) { return deg * (kPi / 180.f); }
// Comparisons yield 1 or 0, as numbers, so that they can flow through a tape.
SDFRAY_HD inline float less(float a, float b) { return a < b ? 1.f : 0.f; }
SDFRAY_HD inline float less_equal(float a, float b) { return a <= b ? 1.f : 0.f; }
SDFRAY_HD inline float equal(float a, float b) { return a == b ? 1.f : 0.f; }
SDFRAY_HD inline float select(float c, float a, float b) { return c != 0.f ? a : b; }

// Quilez's quadratic polynomial smooth minimum, classic form (LANGUAGE.md):
// h = max(k - |a - b|, 0) / k; min(a, b) - h * h * k / 4.  k <= 0 is the sharp minimum.
SDFRAY_HD inline float smooth_min(float a, float b, float k) {
  if (!(k > 0.f)) return min(a, b);
  float h = max(k - abs(a - b), 0.f) / k;
  return std::fma(-(h * h * k), 0.25f, min(a, b));
}

}  // namespace sdfray
