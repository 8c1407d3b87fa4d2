// Dual numbers for forward-mode automatic differentiation: a value and its gradient with
// respect to the three coordinates of the evaluated point.
#pragma once

#include "sdfray/math/scalar.hpp"
#include "sdfray/math/vec.hpp"

namespace sdfray {

struct Dual {
  float v = 0.f;
  vec3 d{0.f, 0.f, 0.f};
  SDFRAY_HD Dual() = default;
  SDFRAY_HD Dual(float value) : v(value) {}  // NOLINT: constants promote implicitly
  SDFRAY_HD Dual(float value, vec3 grad) : v(value), d(grad) {}
  static SDFRAY_HD Dual variable(float value, int axis) {
    Dual r(value);
    r.d[axis] = 1.f;
    return r;
  }
};

SDFRAY_HD inline Dual operator+(Dual a, Dual b) { return {a.v + b.v, a.d + b.d}; }
SDFRAY_HD inline Dual operator-(Dual a, Dual b) { return {a.v - b.v, a.d - b.d}; }
SDFRAY_HD inline Dual operator-(Dual a) { return {-a.v, -a.d}; }
SDFRAY_HD inline Dual operator*(Dual a, Dual b) { return {a.v * b.v, a.d * b.v + b.d * a.v}; }
SDFRAY_HD inline Dual operator/(Dual a, Dual b) {
  return {a.v / b.v, (a.d * b.v - b.d * a.v) / (b.v * b.v)};
}
SDFRAY_HD inline Dual fma(Dual a, Dual b, Dual c) {
  return {std::fma(a.v, b.v, c.v), a.d * b.v + b.d * a.v + c.d};
}
SDFRAY_HD inline Dual chain(Dual a, float value, float derivative) {
  return {value, a.d * derivative};
}
SDFRAY_HD inline Dual min(Dual a, Dual b) {
  if (a.v != a.v) return a;
  if (b.v != b.v) return b;
  return b.v < a.v ? b : a;
}
SDFRAY_HD inline Dual max(Dual a, Dual b) {
  if (a.v != a.v) return a;
  if (b.v != b.v) return b;
  return b.v > a.v ? b : a;
}
// The value is fabs's (abs(-0) is +0, as in the point evaluator); the slope follows the sign.
SDFRAY_HD inline Dual abs(Dual a) { return {std::fabs(a.v), a.v < 0.f ? -a.d : a.d}; }
SDFRAY_HD inline Dual sqrt(Dual a) {
  float s = std::sqrt(a.v);
  // The derivative at 0 is infinite; report 0 there (a medial point), not NaN.
  return chain(a, s, s > 0.f ? 0.5f / s : 0.f);
}
SDFRAY_HD inline Dual square(Dual a) { return chain(a, a.v * a.v, 2.f * a.v); }
SDFRAY_HD inline Dual sin(Dual a) { return chain(a, sdfray::sin(a.v), sdfray::cos(a.v)); }
SDFRAY_HD inline Dual cos(Dual a) { return chain(a, sdfray::cos(a.v), -sdfray::sin(a.v)); }
SDFRAY_HD inline Dual tan(Dual a) {
  float t = std::tan(a.v);
  return chain(a, t, 1.f + t * t);
}
SDFRAY_HD inline Dual asin(Dual a) { return chain(a, std::asin(a.v), 1.f / std::sqrt(1.f - a.v * a.v)); }
SDFRAY_HD inline Dual acos(Dual a) { return chain(a, std::acos(a.v), -1.f / std::sqrt(1.f - a.v * a.v)); }
SDFRAY_HD inline Dual atan(Dual a) { return chain(a, std::atan(a.v), 1.f / (1.f + a.v * a.v)); }
SDFRAY_HD inline Dual atan2(Dual y, Dual x) {
  float r2 = x.v * x.v + y.v * y.v;
  if (!(r2 > 0.f)) return Dual(std::atan2(y.v, x.v));
  return {std::atan2(y.v, x.v), (y.d * x.v - x.d * y.v) / r2};
}
SDFRAY_HD inline Dual exp(Dual a) {
  float e = std::exp(a.v);
  return chain(a, e, e);
}
SDFRAY_HD inline Dual log(Dual a) { return chain(a, std::log(a.v), 1.f / a.v); }
SDFRAY_HD inline Dual pow(Dual a, Dual b) {
  float p = std::pow(a.v, b.v);
  vec3 d = a.d * (a.v != 0.f ? b.v * std::pow(a.v, b.v - 1.f) : 0.f);
  if (a.v > 0.f) d = d + b.d * (p * std::log(a.v));
  return {p, d};
}
SDFRAY_HD inline Dual floor(Dual a) { return Dual(std::floor(a.v)); }
SDFRAY_HD inline Dual fract(Dual a) { return {a.v - std::floor(a.v), a.d}; }
SDFRAY_HD inline Dual mod(Dual a, Dual b) {
  float q = std::floor(a.v / b.v);
  return {std::fma(-b.v, q, a.v), a.d - b.d * q};
}
SDFRAY_HD inline Dual sign(Dual a) { return Dual(sdfray::sign(a.v)); }
SDFRAY_HD inline Dual clamp(Dual x, Dual lo, Dual hi) { return min(max(x, lo), hi); }
SDFRAY_HD inline Dual mix(Dual a, Dual b, Dual t) { return a + (b - a) * t; }
SDFRAY_HD inline Dual less(Dual a, Dual b) { return Dual(a.v < b.v ? 1.f : 0.f); }
SDFRAY_HD inline Dual less_equal(Dual a, Dual b) { return Dual(a.v <= b.v ? 1.f : 0.f); }
SDFRAY_HD inline Dual equal(Dual a, Dual b) { return Dual(a.v == b.v ? 1.f : 0.f); }
SDFRAY_HD inline Dual select(Dual c, Dual a, Dual b) { return c.v != 0.f ? a : b; }
SDFRAY_HD inline Dual smooth_min(Dual a, Dual b, Dual k) {
  if (!(k.v > 0.f)) return min(a, b);
  Dual h = max(k - abs(a - b), Dual(0.f)) / k;
  Dual m = min(a, b), s = h * h * k * Dual(0.25f);
  // The value fused as in the float smooth_min.
  return {std::fma(-(h.v * h.v * k.v), 0.25f, m.v), m.d - s.d};
}

}  // namespace sdfray
