// The primitives' distance formulas, each written once over the number type T of the point.
// Parameters arrive as floats (they are constants of the scene), flattened in declaration
// order: a vec3 parameter takes three slots. Formulas follow Quilez's articles and the thesis.
#pragma once

#include "sdfray/math/vec.hpp"

namespace sdfray::prim {

template <class T>
vec<2, T> pv2(const float* a) { return {T(a[0]), T(a[1])}; }
template <class T>
vec<3, T> pv3(const float* a) { return {T(a[0]), T(a[1]), T(a[2])}; }

// Thesis 5: circle, length(p) - r.
struct Circle {
  template <class T>
  static T f(const vec<3, T>& p, const float* a) { return length(xy(p)) - T(a[0]); }
};
// Thesis 5: rectangle, length(max(q, 0)) + min(max(q.x, q.y), 0) with q = abs(p) - s.
struct Box2 {
  template <class T>
  static T f(const vec<3, T>& p, const float* a) {
    vec<2, T> q = abs(xy(p)) - pv2<T>(a);
    return length(max(q, T(0.f))) + min(max(q.x, q.y), T(0.f));
  }
};
// Thesis 5: segment, length(v - proj01(v, w)) with v = p - a, w = b - a.
struct Segment2 {
  template <class T>
  static T f(const vec<3, T>& p, const float* a) {
    vec2 w = vec2{a[2], a[3]} - vec2{a[0], a[1]};
    float ww = dot(w, w);
    vec<2, T> v = xy(p) - pv2<T>(a), wt{T(w.x), T(w.y)};
    T h = ww == 0.f ? T(0.f) : clamp(dot(v, wt) * T(1.f / ww), T(0.f), T(1.f));
    return length(v - wt * h);
  }
};
struct Sphere {
  template <class T>
  static T f(const vec<3, T>& p, const float* a) { return length(p) - T(a[0]); }
};
struct Box3 {
  template <class T>
  static T f(const vec<3, T>& p, const float* a) {
    vec<3, T> q = abs(p) - pv3<T>(a);
    return length(max(q, T(0.f))) + min(max(q.x, max(q.y, q.z)), T(0.f));
  }
};
// plane(n, h): dot(p, n) + h with n normalised.
struct Plane {
  template <class T>
  static T f(const vec<3, T>& p, const float* a) {
    vec3 n = normalize(vec3{a[0], a[1], a[2]});
    return dot(p, vec<3, T>{T(n.x), T(n.y), T(n.z)}) + T(a[3]);
  }
};
struct Segment3 {
  template <class T>
  static T f(const vec<3, T>& p, const float* a) {
    vec3 w = vec3{a[3], a[4], a[5]} - vec3{a[0], a[1], a[2]};
    float ww = dot(w, w);
    vec<3, T> v = p - pv3<T>(a), wt{T(w.x), T(w.y), T(w.z)};
    T h = ww == 0.f ? T(0.f) : clamp(dot(v, wt) * T(1.f / ww), T(0.f), T(1.f));
    return length(v - wt * h);
  }
};
struct Capsule {
  template <class T>
  static T f(const vec<3, T>& p, const float* a) { return Segment3::f(p, a) - T(a[6]); }
};
// Torus: the revolution of a circle, length(vec2(length(p.xz) - R, p.y)) - r.
struct Torus {
  template <class T>
  static T f(const vec<3, T>& p, const float* a) {
    vec<2, T> q{length(xz(p)) - T(a[0]), p.y};
    return length(q) - T(a[1]);
  }
};
// Infinite cylinder along y: a circle in the projection onto the xz plane.
struct Cylinder {
  template <class T>
  static T f(const vec<3, T>& p, const float* a) { return length(xz(p)) - T(a[0]); }
};

}  // namespace sdfray::prim
