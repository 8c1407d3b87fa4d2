// GLSL-named vectors over any number type T (float, Dual, Sym...): vec2/vec3/vec4 with
// component-wise arithmetic, scalar broadcast, and the GLSL functions. Swizzles are spelled as
// functions (xz(p)) since C++ has no swizzle syntax.
#pragma once

#include <type_traits>

#include "sdfray/math/scalar.hpp"

namespace sdfray {

template <int N, class T>
struct vec;

template <class T>
struct vec<2, T> {
  T x{}, y{};
  SDFRAY_HD vec() = default;
  SDFRAY_HD vec(T x_, T y_) : x(x_), y(y_) {}
  SDFRAY_HD explicit vec(T s) : x(s), y(s) {}
  template <class U>
  SDFRAY_HD explicit vec(const vec<2, U>& o) : x(T(o.x)), y(T(o.y)) {}
  SDFRAY_HD T& operator[](int i) { return i == 0 ? x : y; }
  SDFRAY_HD const T& operator[](int i) const { return i == 0 ? x : y; }
};

template <class T>
struct vec<3, T> {
  T x{}, y{}, z{};
  SDFRAY_HD vec() = default;
  SDFRAY_HD vec(T x_, T y_, T z_) : x(x_), y(y_), z(z_) {}
  SDFRAY_HD explicit vec(T s) : x(s), y(s), z(s) {}
  SDFRAY_HD vec(const vec<2, T>& v, T z_) : x(v.x), y(v.y), z(z_) {}
  template <class U>
  SDFRAY_HD explicit vec(const vec<3, U>& o) : x(T(o.x)), y(T(o.y)), z(T(o.z)) {}
  SDFRAY_HD T& operator[](int i) { return i == 0 ? x : (i == 1 ? y : z); }
  SDFRAY_HD const T& operator[](int i) const { return i == 0 ? x : (i == 1 ? y : z); }
};

template <class T>
struct vec<4, T> {
  T x{}, y{}, z{}, w{};
  SDFRAY_HD vec() = default;
  SDFRAY_HD vec(T x_, T y_, T z_, T w_) : x(x_), y(y_), z(z_), w(w_) {}
  SDFRAY_HD explicit vec(T s) : x(s), y(s), z(s), w(s) {}
  SDFRAY_HD T& operator[](int i) { return i == 0 ? x : (i == 1 ? y : (i == 2 ? z : w)); }
  SDFRAY_HD const T& operator[](int i) const {
    return i == 0 ? x : (i == 1 ? y : (i == 2 ? z : w));
  }
};

template <class T = float>
using vec2_t = vec<2, T>;
template <class T = float>
using vec3_t = vec<3, T>;
using vec2 = vec<2, float>;
using vec3 = vec<3, float>;
using vec4 = vec<4, float>;

// Component-wise application of a function to one, two or three vectors.
template <int N, class T, class F>
SDFRAY_HD SDFRAY_INLINE vec<N, T> map(const vec<N, T>& a, F f) {
  vec<N, T> r;
  for (int i = 0; i < N; ++i) r[i] = f(a[i]);
  return r;
}
template <int N, class T, class F>
SDFRAY_HD SDFRAY_INLINE vec<N, T> map(const vec<N, T>& a, const vec<N, T>& b, F f) {
  vec<N, T> r;
  for (int i = 0; i < N; ++i) r[i] = f(a[i], b[i]);
  return r;
}

#define SDFRAY_VEC_BINOP(OP)                                                          \
  template <int N, class T>                                                           \
  SDFRAY_HD SDFRAY_INLINE vec<N, T> operator OP(const vec<N, T>& a, const vec<N, T>& b) {           \
    return map(a, b, [](const T& u, const T& v) { return u OP v; });                  \
  }                                                                                   \
  template <int N, class T>                                                           \
  SDFRAY_HD SDFRAY_INLINE vec<N, T> operator OP(const vec<N, T>& a, const std::type_identity_t<T>& s) {                   \
    return map(a, [&](const T& u) { return u OP s; });                                \
  }                                                                                   \
  template <int N, class T>                                                           \
  SDFRAY_HD SDFRAY_INLINE vec<N, T> operator OP(const std::type_identity_t<T>& s, const vec<N, T>& a) {                   \
    return map(a, [&](const T& u) { return s OP u; });                                \
  }                                                                                   \
  template <int N, class T>                                                           \
  SDFRAY_HD vec<N, T>& operator OP##=(vec<N, T>& a, const vec<N, T>& b) {             \
    return a = a OP b;                                                                \
  }
SDFRAY_VEC_BINOP(+)
SDFRAY_VEC_BINOP(-)
SDFRAY_VEC_BINOP(*)
SDFRAY_VEC_BINOP(/)
#undef SDFRAY_VEC_BINOP

template <int N, class T>
SDFRAY_HD vec<N, T> operator-(const vec<N, T>& a) {
  return map(a, [](const T& u) { return -u; });
}

// Accumulated with fused multiply-adds, last component first: one rounding per term.
template <int N, class T>
SDFRAY_HD SDFRAY_INLINE T dot(const vec<N, T>& a, const vec<N, T>& b) {
  T s = a[N - 1] * b[N - 1];
  for (int i = N - 2; i >= 0; --i) s = fma(a[i], b[i], s);
  return s;
}
template <int N, class T>
SDFRAY_HD SDFRAY_INLINE T length(const vec<N, T>& a) {
  return sqrt(dot(a, a));
}
template <int N, class T>
SDFRAY_HD T distance(const vec<N, T>& a, const vec<N, T>& b) {
  return length(a - b);
}
template <int N, class T>
SDFRAY_HD SDFRAY_INLINE vec<N, T> normalize(const vec<N, T>& a) {
  return a / length(a);
}
template <class T>
SDFRAY_HD vec<3, T> cross(const vec<3, T>& a, const vec<3, T>& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
template <int N, class T>
SDFRAY_HD vec<N, T> abs(const vec<N, T>& a) {
  return map(a, [](const T& u) { return abs(u); });
}
template <int N, class T>
SDFRAY_HD vec<N, T> max(const vec<N, T>& a, const vec<N, T>& b) {
  return map(a, b, [](const T& u, const T& v) { return max(u, v); });
}
template <int N, class T>
SDFRAY_HD vec<N, T> min(const vec<N, T>& a, const vec<N, T>& b) {
  return map(a, b, [](const T& u, const T& v) { return min(u, v); });
}
template <int N, class T>
SDFRAY_HD vec<N, T> max(const vec<N, T>& a, const std::type_identity_t<T>& s) {
  return map(a, [&](const T& u) { return max(u, s); });
}
template <int N, class T>
SDFRAY_HD vec<N, T> min(const vec<N, T>& a, const std::type_identity_t<T>& s) {
  return map(a, [&](const T& u) { return min(u, s); });
}
template <int N, class T>
SDFRAY_HD vec<N, T> clamp(const vec<N, T>& a, const vec<N, T>& lo, const vec<N, T>& hi) {
  return min(max(a, lo), hi);
}
template <int N, class T>
SDFRAY_HD vec<N, T> floor(const vec<N, T>& a) {
  return map(a, [](const T& u) { return floor(u); });
}
template <int N, class T>
SDFRAY_HD T max_component(const vec<N, T>& a) {
  T m = a[0];
  for (int i = 1; i < N; ++i) m = max(m, a[i]);
  return m;
}
template <int N, class T>
SDFRAY_HD T min_component(const vec<N, T>& a) {
  T m = a[0];
  for (int i = 1; i < N; ++i) m = min(m, a[i]);
  return m;
}

template <class T>
SDFRAY_HD vec<2, T> xy(const vec<3, T>& p) { return {p.x, p.y}; }
template <class T>
SDFRAY_HD vec<2, T> xz(const vec<3, T>& p) { return {p.x, p.z}; }
template <class T>
SDFRAY_HD vec<2, T> yz(const vec<3, T>& p) { return {p.y, p.z}; }

// Rotation of a 2D point by angle a (counter-clockwise).
template <class T>
SDFRAY_HD vec<2, T> rotate2(const vec<2, T>& p, const T& c, const T& s) {
  return {c * p.x - s * p.y, s * p.x + c * p.y};
}

}  // namespace sdfray
