// Formulas of the 2D catalog primitives, generic over the number type (see primitives.hpp).
// Each is branch-free in T: comparisons of point-dependent values go through less/select so
// that the same text traces to a tape (Sym), differentiates (Dual) and evaluates (float).
// The mathematics follows Quilez's "2D distance functions" article; parameter-derived
// constants are computed in float.
#pragma once

#include <cmath>

#include "sdfray/shapes/primitives.hpp"

namespace sdfray::prim {

namespace c2 {

template <class T>
vec<2, T> cv(float x, float y) { return {T(x), T(y)}; }
template <class T>
vec<2, T> cv(vec2 v) { return {T(v.x), T(v.y)}; }
template <class T>
T dot2(const vec<2, T>& v) { return dot(v, v); }
template <class T>
T cross2(const vec<2, T>& a, const vec<2, T>& b) { return a.x * b.y - a.y * b.x; }
template <class T>
vec<2, T> vsel(const T& c, const vec<2, T>& a, const vec<2, T>& b) {
  return {select(c, a.x, b.x), select(c, a.y, b.y)};
}
// Reflects p across the line through the origin with unit normal n where dot(n, p) < 0.
template <class T>
vec<2, T> fold_neg(const vec<2, T>& p, vec2 n) {
  vec<2, T> nt = cv<T>(n);
  return p - nt * (T(2.f) * min(dot(nt, p), T(0.f)));
}
template <class T>
vec<2, T> fold_pos(const vec<2, T>& p, vec2 n) {
  vec<2, T> nt = cv<T>(n);
  return p - nt * (T(2.f) * max(dot(nt, p), T(0.f)));
}
template <class T>
T cbrt_s(const T& x) { return sign(x) * pow(abs(x), T(1.f / 3.f)); }
// The abscissa x >= 0 of the point of the parabola y = k x^2 nearest to (px >= 0, py): the
// largest real root of the depressed cubic 2k^2 x^3 + (1 - 2k py) x - px = 0 (Cardano, or the
// trigonometric form where it has three real roots).
template <class T>
T parabola_foot(const T& px, const T& py, float k) {
  const float ik = 1.f / k;
  T pp = (py - T(0.5f * ik)) * T(ik / 3.f);
  T q = px * T(0.25f * ik * ik);
  T h = q * q - pp * pp * pp;
  T r = sqrt(abs(h));
  T x1 = cbrt_s(q + r) + cbrt_s(q - r);
  T x2 = T(2.f) * cos(atan2(r, q) / T(3.f)) * sqrt(max(pp, T(0.f)));
  T x = select(less(T(0.f), h), x1, x2);
  // One Newton step on the cubic polishes the float rounding of the closed forms.
  T g = (T(2.f * k * k) * x * x + T(1.f) - T(2.f * k) * py) * x - px;
  T dg = T(6.f * k * k) * x * x + T(1.f) - T(2.f * k) * py;
  return select(less(T(0.25f), dg), x - g / max(dg, T(0.25f)), x);
}
// Signed distance to the regular n-gon of apothem r with a flat edge on top, after the
// folds: p already in the fundamental wedge next to the top edge (half-edge r*t).
template <class T>
T edge_top(vec<2, T> p, float r, float t) {
  p = p - vec<2, T>{clamp(p.x, T(-r * t), T(r * t)), T(r)};
  return length(p) * sign(p.y);
}

}  // namespace c2

// The 2D catalog's structs live in their own namespace: names like Rhombus or Triangle are
// also 3D catalog structs.
namespace d2 {
using namespace c2;

// rounded_box(b, r): corner radii r = (x>0 y>0, x>0 y<0, x<0 y>0, x<0 y<0).
struct RoundedBox2 {
  template <class T>
  static T f(const vec<3, T>& p3, const float* a) {
    vec<2, T> p = xy(p3);
    T px = less(T(0.f), p.x), py = less(T(0.f), p.y);
    T r = select(px, select(py, T(a[2]), T(a[3])), select(py, T(a[4]), T(a[5])));
    vec<2, T> q = abs(p) - c2::cv<T>(a[0], a[1]) + vec<2, T>(r);
    return min(max(q.x, q.y), T(0.f)) + length(max(q, T(0.f))) - r;
  }
};

// chamfer_box(b, chamfer): the rectangle with its corners cut at 45 degrees by `chamfer`.
struct ChamferBox {
  template <class T>
  static T f(const vec<3, T>& p3, const float* a) {
    vec<2, T> q = abs(xy(p3)) - c2::cv<T>(a[0], a[1]);
    vec<2, T> p{max(q.x, q.y), min(q.x, q.y)};
    p.y = p.y + T(a[2]);
    const float k = 1.f - std::sqrt(2.f);
    T c1 = less(p.y, T(0.f)) * less(p.y + p.x * T(k), T(0.f));
    T c2v = less(p.x, p.y);
    return select(c1, p.x, select(c2v, (p.x + p.y) * T(std::sqrt(0.5f)), length(p)));
  }
};

// oriented_box(a, b, th): the rectangle of width th along the segment a-b.
struct OrientedBox {
  template <class T>
  static T f(const vec<3, T>& p3, const float* a) {
    vec2 A{a[0], a[1]}, B{a[2], a[3]};
    float l = length(B - A);
    vec2 d = (B - A) * (1.f / l);
    vec<2, T> q = xy(p3) - c2::cv<T>((A + B) * 0.5f);
    q = vec<2, T>{T(d.x) * q.x + T(d.y) * q.y, T(-d.y) * q.x + T(d.x) * q.y};
    q = abs(q) - c2::cv<T>(0.5f * l, 0.5f * a[4]);
    return length(max(q, T(0.f))) + min(max(q.x, q.y), T(0.f));
  }
};

// rhombus(b): diagonals of half-lengths b.x, b.y.
struct Rhombus {
  template <class T>
  static T f(const vec<3, T>& p3, const float* a) {
    vec2 b{a[0], a[1]};
    vec<2, T> p = abs(xy(p3)), bt = c2::cv<T>(b);
    vec<2, T> u = bt - p * T(2.f);
    T h = clamp((u.x * T(b.x) - u.y * T(b.y)) * T(1.f / dot(b, b)), T(-1.f), T(1.f));
    T d = length(p - vec<2, T>{T(0.5f * b.x) * (T(1.f) - h), T(0.5f * b.y) * (T(1.f) + h)});
    return d * sign(p.x * T(b.y) + p.y * T(b.x) - T(b.x * b.y));
  }
};

// trapezoid(r1, r2, he): bottom half-width r1 at y = -he, top half-width r2 at y = he.
struct Trapezoid {
  template <class T>
  static T f(const vec<3, T>& p3, const float* a) {
    const float r1 = a[0], r2 = a[1], he = a[2];
    vec2 k1{r2, he}, k2{r2 - r1, 2.f * he};
    vec<2, T> p = xy(p3);
    p.x = abs(p.x);
    T rr = select(less(p.y, T(0.f)), T(r1), T(r2));
    vec<2, T> ca{p.x - min(p.x, rr), abs(p.y) - T(he)};
    vec<2, T> k1t = c2::cv<T>(k1), k2t = c2::cv<T>(k2);
    vec<2, T> cb = p - k1t + k2t * clamp(dot(k1t - p, k2t) * T(1.f / dot(k2, k2)), T(0.f), T(1.f));
    T s = select(less(cb.x, T(0.f)) * less(ca.y, T(0.f)), T(-1.f), T(1.f));
    return s * sqrt(min(c2::dot2(ca), c2::dot2(cb)));
  }
};

// parallelogram(wi, he, sk): half-width wi, half-height he, top edge shifted by sk.
struct Parallelogram {
  template <class T>
  static T f(const vec<3, T>& p3, const float* a) {
    const float wi = a[0], he = a[1], sk = a[2];
    vec2 e{sk, he};
    vec<2, T> p = xy(p3), et = c2::cv<T>(e);
    p = c2::vsel(less(p.y, T(0.f)), -p, p);
    vec<2, T> w = p - et;
    w.x = w.x - clamp(w.x, T(-wi), T(wi));
    vec<2, T> d{c2::dot2(w), -w.y};
    T s = p.x * T(e.y) - p.y * T(e.x);
    p = c2::vsel(less(s, T(0.f)), -p, p);
    vec<2, T> v = p - c2::cv<T>(wi, 0.f);
    v = v - et * clamp(dot(v, et) * T(1.f / dot(e, e)), T(-1.f), T(1.f));
    d = min(d, vec<2, T>{c2::dot2(v), T(wi * he) - abs(s)});
    return sqrt(d.x) * sign(-d.y);
  }
};

// equilateral_triangle(r): vertices (+-r, -r/sqrt3), (0, 2r/sqrt3).
struct EquilateralTriangle {
  template <class T>
  static T f(const vec<3, T>& p3, const float* a) {
    const float r = a[0], k = std::sqrt(3.f);
    vec<2, T> p = xy(p3);
    p.x = abs(p.x) - T(r);
    p.y = p.y + T(r / k);
    vec<2, T> rp = vec<2, T>{p.x - T(k) * p.y, T(-k) * p.x - p.y} * T(0.5f);
    p = c2::vsel(less(T(0.f), p.x + T(k) * p.y), rp, p);
    p.x = p.x - clamp(p.x, T(-2.f * r), T(0.f));
    return -length(p) * sign(p.y);
  }
};

// isosceles_triangle(q): apex at the origin, base at y = q.y of half-width q.x.
struct IsoscelesTriangle {
  template <class T>
  static T f(const vec<3, T>& p3, const float* a) {
    vec2 q{a[0], a[1]};
    vec<2, T> p = xy(p3), qt = c2::cv<T>(q);
    p.x = abs(p.x);
    vec<2, T> A = p - qt * clamp(dot(p, qt) * T(1.f / dot(q, q)), T(0.f), T(1.f));
    vec<2, T> B = p - qt * vec<2, T>{clamp(p.x * T(1.f / q.x), T(0.f), T(1.f)), T(1.f)};
    const float s = q.y > 0.f ? -1.f : (q.y < 0.f ? 1.f : 0.f);
    vec<2, T> d = min(vec<2, T>{c2::dot2(A), T(s) * (p.x * T(q.y) - p.y * T(q.x))},
                      vec<2, T>{c2::dot2(B), T(s) * (p.y - T(q.y))});
    return -sqrt(d.x) * sign(d.y);
  }
};

// triangle(p0, p1, p2).
struct Triangle2 {
  template <class T>
  static T f(const vec<3, T>& p3, const float* a) {
    vec2 P[3] = {{a[0], a[1]}, {a[2], a[3]}, {a[4], a[5]}};
    vec2 e0 = P[1] - P[0], e2 = P[0] - P[2];
    const float s = (e0.x * e2.y - e0.y * e2.x) > 0.f ? 1.f : -1.f;
    vec<2, T> p = xy(p3);
    vec<2, T> d{T(1e30f), T(1e30f)};
    for (int i = 0; i < 3; ++i) {
      vec2 e = P[(i + 1) % 3] - P[i];
      vec<2, T> et = c2::cv<T>(e), v = p - c2::cv<T>(P[i]);
      vec<2, T> pq = v - et * clamp(dot(v, et) * T(1.f / dot(e, e)), T(0.f), T(1.f));
      d = min(d, vec<2, T>{c2::dot2(pq), T(s) * (v.x * T(e.y) - v.y * T(e.x))});
    }
    return -sqrt(d.x) * sign(d.y);
  }
};

// uneven_capsule(r1, r2, h): discs r1 at the origin and r2 at (0, h) and their hull.
struct UnevenCapsule {
  template <class T>
  static T f(const vec<3, T>& p3, const float* a) {
    const float r1 = a[0], r2 = a[1], h = a[2];
    const float b = std::fmin(std::fmax((r1 - r2) / h, -1.f), 1.f), aa = std::sqrt(1.f - b * b);  // |b| > 1: one disc holds the other
    vec<2, T> p = xy(p3);
    p.x = abs(p.x);
    T k = dot(p, c2::cv<T>(-b, aa));
    T d0 = length(p) - T(r1);
    T d1 = length(p - c2::cv<T>(0.f, h)) - T(r2);
    T d2 = dot(p, c2::cv<T>(aa, b)) - T(r1);
    return select(less(k, T(0.f)), d0, select(less(T(aa * h), k), d1, d2));
  }
};

// pentagon(r), hexagon(r), octagon(r): regular polygons of apothem r, an edge on top.
struct Pentagon {
  template <class T>
  static T f(const vec<3, T>& p3, const float* a) {
    const float kx = 0.809016994f, ky = 0.587785252f, kz = 0.726542528f;
    vec<2, T> p = xy(p3);
    p.x = abs(p.x);
    p = c2::fold_neg(p, vec2{-kx, ky});
    p = c2::fold_neg(p, vec2{kx, ky});
    return c2::edge_top(p, a[0], kz);
  }
};
struct Hexagon {
  template <class T>
  static T f(const vec<3, T>& p3, const float* a) {
    vec<2, T> p = abs(xy(p3));
    p = c2::fold_neg(p, vec2{-0.866025404f, 0.5f});
    return c2::edge_top(p, a[0], 0.577350269f);
  }
};
struct Octagon {
  template <class T>
  static T f(const vec<3, T>& p3, const float* a) {
    const float kx = -0.9238795325f, ky = 0.3826834323f;
    vec<2, T> p = abs(xy(p3));
    p = c2::fold_neg(p, vec2{kx, ky});
    p = c2::fold_neg(p, vec2{-kx, ky});
    return c2::edge_top(p, a[0], 0.4142135623f);
  }
};

// hexagram(r): the union of two equilateral triangles of apothem r.
struct Hexagram {
  template <class T>
  static T f(const vec<3, T>& p3, const float* a) {
    const float r = a[0];
    vec<2, T> p = abs(xy(p3));
    p = c2::fold_neg(p, vec2{-0.5f, 0.8660254038f});
    p = c2::fold_neg(p, vec2{0.8660254038f, -0.5f});
    p = p - vec<2, T>{clamp(p.x, T(r * 0.5773502692f), T(r * 1.7320508076f)), T(r)};
    return length(p) * sign(p.y);
  }
};

// star5(r, rf): five-pointed star, tips at radius r (one on +y), inner vertices at r*rf.
struct Star5 {
  template <class T>
  static T f(const vec<3, T>& p3, const float* a) {
    const float r = a[0], rf = a[1];
    const vec2 k1{0.809016994375f, -0.587785252292f}, k2{-k1.x, k1.y};
    vec<2, T> p = xy(p3);
    p.x = abs(p.x);
    p = c2::fold_pos(p, k1);
    p = c2::fold_pos(p, k2);
    p.x = abs(p.x);
    p.y = p.y - T(r);
    vec2 ba = vec2{-k1.y, k1.x} * rf - vec2{0.f, 1.f};
    vec<2, T> bt = c2::cv<T>(ba);
    T h = clamp(dot(p, bt) * T(1.f / dot(ba, ba)), T(0.f), T(r));
    return length(p - bt * h) * sign(p.y * T(ba.x) - p.x * T(ba.y));
  }
};

// star(r, n, m): regular star of n tips at radius r (one on +y); m in [2, n] sets the
// inner angle (m = 2: the regular n-gon).
struct StarN {
  template <class T>
  static T f(const vec<3, T>& p3, const float* a) {
    const float r = a[0], an = kPi / a[1], en = kPi / a[2];
    const vec2 acs{std::cos(an), std::sin(an)}, ecs{std::cos(en), std::sin(en)};
    vec<2, T> p = xy(p3);
    T bn = mod(atan2(p.x, p.y), T(2.f * an)) - T(an);
    p = vec<2, T>{cos(bn), abs(sin(bn))} * length(p);
    p = p - c2::cv<T>(acs * r);
    vec<2, T> et = c2::cv<T>(ecs);
    p = p + et * clamp(-dot(p, et), T(0.f), T(r * acs.y / ecs.y));
    return length(p) * sign(p.x);
  }
};

// pie(angle, r): the sector of radius r and half-aperture `angle` about +y.
struct Pie {
  template <class T>
  static T f(const vec<3, T>& p3, const float* a) {
    const vec2 c{std::sin(a[0]), std::cos(a[0])};
    const float r = a[1];
    vec<2, T> p = xy(p3), ct = c2::cv<T>(c);
    p.x = abs(p.x);
    T l = length(p) - T(r);
    T m = length(p - ct * clamp(dot(p, ct), T(0.f), T(r)));
    return max(l, m * sign(T(c.y) * p.x - T(c.x) * p.y));
  }
};

// cut_disk(r, h): the disc of radius r above the line y = h.
struct CutDisk {
  template <class T>
  static T f(const vec<3, T>& p3, const float* a) {
    const float r = a[0], h = a[1], w = std::sqrt(std::fmax(r * r - h * h, 0.f));
    vec<2, T> p = xy(p3);
    p.x = abs(p.x);
    T s = max(T(h - r) * p.x * p.x + T(w * w) * (T(h + r) - T(2.f) * p.y), T(h) * p.x - T(w) * p.y);
    return select(less(s, T(0.f)), length(p) - T(r),
                  select(less(p.x, T(w)), T(h) - p.y, length(p - c2::cv<T>(w, h))));
  }
};

// arc(angle, ra, rb): the arc of radius ra and half-aperture `angle` about +y, thickened by rb.
struct Arc {
  template <class T>
  static T f(const vec<3, T>& p3, const float* a) {
    const vec2 sc{std::sin(a[0]), std::cos(a[0])};
    const float ra = a[1], rb = a[2];
    vec<2, T> p = xy(p3);
    p.x = abs(p.x);
    T c = less(T(sc.x) * p.y, T(sc.y) * p.x);
    return select(c, length(p - c2::cv<T>(sc * ra)), abs(length(p) - T(ra))) - T(rb);
  }
};

// ring(angle, r, th): the annulus of radius r and thickness th, half-aperture `angle` about
// +y, cut flat at its ends.
struct Ring {
  template <class T>
  static T f(const vec<3, T>& p3, const float* a) {
    const float c = std::cos(a[0]), s = std::sin(a[0]), r = a[1], th = a[2];
    vec<2, T> p = xy(p3);
    p.x = abs(p.x);
    p = vec<2, T>{T(c) * p.x - T(s) * p.y, T(s) * p.x + T(c) * p.y};
    return max(abs(length(p) - T(r)) - T(th * 0.5f),
               length(vec<2, T>{p.x, max(T(0.f), abs(T(r) - p.y) - T(th * 0.5f))}) * sign(p.x));
  }
};

// vesica(r, d): the intersection of the discs of radius r centred at (+-d, 0).
struct Vesica {
  template <class T>
  static T f(const vec<3, T>& p3, const float* a) {
    const float r = a[0], d = a[1], b = std::sqrt(std::fmax(r * r - d * d, 0.f));
    vec<2, T> p = abs(xy(p3));
    T c = less(p.x * T(b), (p.y - T(b)) * T(d));
    return select(c, length(p - c2::cv<T>(0.f, b)), length(p - c2::cv<T>(-d, 0.f)) - T(r));
  }
};

// oriented_vesica(a, b, w): the vesica with its tips at a and b and half-width w.
struct OrientedVesica {
  template <class T>
  static T f(const vec<3, T>& p3, const float* a) {
    vec2 A{a[0], a[1]}, B{a[2], a[3]};
    const float w = a[4], r = 0.5f * length(B - A), d = 0.5f * (r * r - w * w) / w;
    vec2 v = (B - A) * (1.f / (2.f * r)), c = (A + B) * 0.5f;
    vec<2, T> x = xy(p3) - c2::cv<T>(c);
    vec<2, T> q = abs(vec<2, T>{T(v.y) * x.x - T(v.x) * x.y, T(v.x) * x.x + T(v.y) * x.y});
    T sel = less(T(r) * q.x, T(d) * (q.y - T(r)));
    return select(sel, length(q - c2::cv<T>(0.f, r)), length(q - c2::cv<T>(-d, 0.f)) - T(d + w));
  }
};

// moon(d, ra, rb): the disc ra at the origin minus the disc rb at (d, 0).
struct Moon {
  template <class T>
  static T f(const vec<3, T>& p3, const float* a) {
    const float d = a[0], ra = a[1], rb = a[2];
    const float aa = (ra * ra - rb * rb + d * d) / (2.f * d), b = std::sqrt(std::fmax(ra * ra - aa * aa, 0.f));
    vec<2, T> p = xy(p3);
    p.y = abs(p.y);
    T c = less(T(d * d) * max(T(b) - p.y, T(0.f)), T(d) * (p.x * T(b) - p.y * T(aa)));
    return select(c, length(p - c2::cv<T>(aa, b)),
                  max(length(p) - T(ra), -(length(p - c2::cv<T>(d, 0.f)) - T(rb))));
  }
};

// rounded_cross(h): four tips (+-1, 0), (0, +-h) joined by circular arcs.
struct RoundedCross {
  template <class T>
  static T f(const vec<3, T>& p3, const float* a) {
    const float h = a[0], k = 0.5f * (h + 1.f / h);
    vec<2, T> p = abs(xy(p3));
    T c = less(p.x, T(1.f)) * less(p.y, p.x * T(k - h) + T(h));
    return select(c, T(k) - length(p - c2::cv<T>(1.f, k)),
                  sqrt(min(c2::dot2(p - c2::cv<T>(0.f, h)), c2::dot2(p - c2::cv<T>(1.f, 0.f)))));
  }
};

// egg(ra, rb): a lower half-disc ra, an upper pointed cap, rounded by rb.
struct Egg {
  template <class T>
  static T f(const vec<3, T>& p3, const float* a) {
    const float ra = a[0], rb = a[1], k = std::sqrt(3.f), r = ra - rb;
    vec<2, T> p = xy(p3);
    p.x = abs(p.x);
    T d0 = length(p) - T(r);
    T d1 = length(vec<2, T>{p.x, p.y - T(k * r)});
    T d2 = length(vec<2, T>{p.x + T(r), p.y}) - T(2.f * r);
    return select(less(p.y, T(0.f)), d0, select(less(T(k) * (p.x + T(r)), p.y), d1, d2)) - T(rb);
  }
};

// heart(): tip at the origin, about 1.1 high.
struct Heart {
  template <class T>
  static T f(const vec<3, T>& p3, const float*) {
    vec<2, T> p = xy(p3);
    p.x = abs(p.x);
    T d0 = length(p - c2::cv<T>(0.25f, 0.75f)) - T(std::sqrt(2.f) / 4.f);
    T d1 = sqrt(min(c2::dot2(p - c2::cv<T>(0.f, 1.f)),
                    c2::dot2(p - vec<2, T>(max(p.x + p.y, T(0.f)) * T(0.5f))))) * sign(p.x - p.y);
    return select(less(T(1.f), p.y + p.x), d0, d1);
  }
};

// cross_2d(b, r): arms of half-length b.x and half-width b.y, offset inwards by r.
struct Cross2 {
  template <class T>
  static T f(const vec<3, T>& p3, const float* a) {
    vec<2, T> p0 = abs(xy(p3));
    vec<2, T> p{max(p0.x, p0.y), min(p0.x, p0.y)};
    vec<2, T> q = p - c2::cv<T>(a[0], a[1]);
    T k = max(q.y, q.x);
    vec<2, T> w = c2::vsel(less(T(0.f), k), q, vec<2, T>{T(a[1]) - p.x, -k});
    return sign(k) * length(max(w, T(0.f))) + T(a[2]);
  }
};

// rounded_x(w, r): the two diagonals of an X of width w, thickened by r.
struct RoundedX {
  template <class T>
  static T f(const vec<3, T>& p3, const float* a) {
    vec<2, T> p = abs(xy(p3));
    return length(p - vec<2, T>(min(p.x + p.y, T(a[0])) * T(0.5f))) - T(a[1]);
  }
};

// polygon(v): a simple polygon; the sign by the crossing number of a ray along +x.
struct Polygon {
  template <class T>
  static T f(const vec<3, T>& p3, const float* a) {
    const int n = static_cast<int>(a[0]);
    const float* v = a + 1;
    vec<2, T> p = xy(p3);
    T d = c2::dot2(p - c2::cv<T>(v[0], v[1]));
    T s = T(1.f);
    for (int i = 0, j = n - 1; i < n; j = i, ++i) {
      vec2 vi{v[2 * i], v[2 * i + 1]}, vj{v[2 * j], v[2 * j + 1]};
      vec2 e = vj - vi;
      vec<2, T> et = c2::cv<T>(e), w = p - c2::cv<T>(vi);
      const float ee = dot(e, e);
      vec<2, T> b = w - et * (ee > 0.f ? clamp(dot(w, et) * T(1.f / ee), T(0.f), T(1.f)) : T(0.f));
      d = min(d, c2::dot2(b));
      T c1 = less_equal(T(vi.y), p.y), cc2 = less(p.y, T(vj.y)), c3 = less(T(e.y) * w.x, T(e.x) * w.y);
      T all = c1 * cc2 * c3;
      T none = (T(1.f) - c1) * (T(1.f) - cc2) * (T(1.f) - c3);
      s = s * (T(1.f) - T(2.f) * (all + none));
    }
    return s * sqrt(d);
  }
};


// ellipse(ab): semi-axes ab. The nearest point's eccentric angle by 6 Newton steps on
// g(t) = dot(p - u(t), u'(t)), applied as rotations of (cos t, sin t), from a start on the
// nearer axis; the sign from the implicit equation.
struct Ellipse {
  template <class T>
  static T f(const vec<3, T>& p3, const float* a) {
    const vec2 ab{a[0], a[1]};
    vec<2, T> p = abs(xy(p3));
    vec<2, T> abt = cv<T>(ab);
    vec<2, T> q = abt * (p - abt);
    const vec2 s0 = normalize(vec2{0.01f, 1.f}), s1 = normalize(vec2{1.f, 0.01f});
    vec<2, T> cs = vsel(less(q.x, q.y), cv<T>(s0), cv<T>(s1));
    for (int i = 0; i < 6; ++i) {
      vec<2, T> u = abt * cs, v = abt * vec<2, T>{-cs.y, cs.x};
      T aa = dot(p - u, v);
      T c = dot(p - u, u) + dot(v, v);
      T b = sqrt(max(c * c - aa * aa, T(0.f)));
      cs = vec<2, T>{cs.x * b - cs.y * aa, cs.y * b + cs.x * aa} / c;
    }
    T d = length(p - abt * cs);
    vec<2, T> pn = p / abt;
    return select(less(T(1.f), dot(pn, pn)), d, -d);
  }
};

// parabola(k): the region y > k x^2 (k > 0); the nearest point from the cubic.
struct Parabola {
  template <class T>
  static T f(const vec<3, T>& p3, const float* a) {
    const float k = a[0];
    vec<2, T> p = xy(p3);
    p.x = abs(p.x);
    T x = parabola_foot(p.x, p.y, k);
    return length(p - vec<2, T>{x, T(k) * x * x}) * (T(1.f) - T(2.f) * less(T(k) * p.x * p.x, p.y));
  }
};

// parabola_segment(wi, he): the region under the arch y = he (1 - x^2/wi^2) and above y = 0.
struct ParabolaSegment {
  template <class T>
  static T f(const vec<3, T>& p3, const float* a) {
    const float wi = a[0], he = a[1], k = he / (wi * wi);
    vec<2, T> p = xy(p3);
    p.x = abs(p.x);
    T x = min(parabola_foot(p.x, T(he) - p.y, k), T(wi));
    T da = length(p - vec<2, T>{x, T(he) - T(k) * x * x});
    T db = length(vec<2, T>{max(p.x - T(wi), T(0.f)), p.y});
    T in = less(T(0.f), p.y) * less(T(k) * p.x * p.x, T(he) - p.y);
    return min(da, db) * (T(1.f) - T(2.f) * in);
  }
};

// bezier(A, B, C): the quadratic Bezier curve, unsigned; the nearest parameter from the cubic
// d/dt |B(t) - p|^2 = 0 (Cardano where it has one real root, else the trigonometric form).
struct Bezier2 {
  template <class T>
  static T f(const vec<3, T>& p3, const float* a) {
    vec2 A{a[0], a[1]}, B{a[2], a[3]}, C{a[4], a[5]};
    vec2 ea = B - A, eb = A - B * 2.f + C;
    if (dot(eb, eb) < 1e-10f) {  // a straight, evenly parametrised curve: nudge B
      B = B + vec2{-ea.y, ea.x} * 1e-4f + vec2{1e-5f, 0.f};
      ea = B - A;
      eb = A - B * 2.f + C;
    }
    vec2 ec = ea * 2.f;
    const float kk = 1.f / dot(eb, eb), kx = kk * dot(ea, eb);
    vec<2, T> d = cv<T>(A) - xy(p3), bt = cv<T>(eb), ct = cv<T>(ec);
    T ky = T(kk / 3.f) * (T(2.f * dot(ea, ea)) + dot(d, bt));
    T kz = T(kk) * dot(d, cv<T>(ea));
    T pp = ky - T(kx * kx), p3c = pp * pp * pp;
    T q = T(kx * (2.f * kx * kx)) - T(3.f * kx) * ky + kz;
    T h = q * q + T(4.f) * p3c;
    // One real root.
    T hs = sqrt(max(h, T(0.f)));
    T t1 = clamp(cbrt_s((hs - q) * T(0.5f)) + cbrt_s((-hs - q) * T(0.5f)) - T(kx), T(0.f), T(1.f));
    T r1 = dot2(d + (ct + bt * t1) * t1);
    // Three real roots (the middle one is never the nearest).
    T zs = max(-pp, T(1e-30f)), z = sqrt(zs);
    T v = acos(clamp(q / (T(-2.f) * zs * z), T(-1.f), T(1.f))) / T(3.f);
    T m = cos(v), n = sin(v) * T(1.732050808f);
    T ta = clamp((m + m) * z - T(kx), T(0.f), T(1.f));
    T tb = clamp((-n - m) * z - T(kx), T(0.f), T(1.f));
    T r3 = min(dot2(d + (ct + bt * ta) * ta), dot2(d + (ct + bt * tb) * tb));
    return sqrt(select(less_equal(T(0.f), h), r1, r3));
  }
};

// blobby_cross(he): tips (+-1, 0), (0, +-1) joined by parabolic arcs bulging by he.
struct BlobbyCross {
  template <class T>
  static T f(const vec<3, T>& p3, const float* a) {
    const float he = a[0];
    vec<2, T> q = abs(xy(p3));
    const float is2 = 1.f / std::sqrt(2.f);
    vec<2, T> p = vec<2, T>{abs(q.x - q.y), T(1.f) - q.x - q.y} * T(is2);
    // In (u, he - v) the arc is the parabola y = 2 he u^2, u in [0, 1/sqrt2].
    T x = min(parabola_foot(p.x, T(he) - p.y, 2.f * he), T(is2));
    vec<2, T> z = vec<2, T>{x, T(he) * (T(1.f) - T(2.f) * x * x)} - p;
    return length(z) * sign(z.y);
  }
};

// tunnel(wh): the box |x| < w, -h < y < 0 topped by the half-disc of radius w.
struct Tunnel {
  template <class T>
  static T f(const vec<3, T>& p3, const float* a) {
    const float w = a[0], h = a[1];
    vec<2, T> p = xy(p3);
    p.x = abs(p.x);
    T dbot = dot2(vec<2, T>{max(p.x - T(w), T(0.f)), p.y + T(h)});
    T dy = p.y - clamp(p.y, T(-h), T(0.f));
    T dside = dot2(vec<2, T>{p.x - T(w), dy});
    T darc = square(length(p) - T(w));
    T up = less(T(0.f), p.y);
    T d = sqrt(min(dbot, select(up, darc, dside)));
    T in = select(up, less(length(p), T(w)), less(p.x, T(w)) * less(T(-h), p.y));
    return d * (T(1.f) - T(2.f) * in);
  }
};

// circle_wave(tb, ra): a periodic wave of circular arcs of radius ra, alternately up and
// down; tb in (0, 1] sets the arcs' half-aperture (5 pi / 6 at tb = 1). Unsigned.
struct CircleWave {
  template <class T>
  static T f(const vec<3, T>& p3, const float* a) {
    const float tb = 5.f * kPi / 6.f * std::fmax(a[0], 1e-4f), ra = a[1];
    const vec2 co{ra * std::sin(tb), ra * std::cos(tb)};
    vec<2, T> p = xy(p3);
    p.x = abs(mod(p.x, T(4.f * co.x)) - T(2.f * co.x));
    vec<2, T> p2{abs(p.x - T(2.f * co.x)), T(2.f * co.y) - p.y};
    vec<2, T> cot = cv<T>(co);
    T d1 = select(less(T(co.x) * p.y, T(co.y) * p.x), length(p - cot), abs(length(p) - T(ra)));
    T d2 = select(less(T(co.x) * p2.y, T(co.y) * p2.x), length(p2 - cot), abs(length(p2) - T(ra)));
    return min(d1, d2);
  }
};

// horseshoe(angle, r, w): the arc of radius r about +y with half-aperture `angle` (in (0, pi)),
// continued at both ends by straight tangent legs of length w.x, all of half-width w.y with
// flat ends. Beyond the cut (s > 0) the frame (s, n) is the leg's; before it, the arc's
// (along-path -l, radial l), and the distance is the box's in that frame.
struct Horseshoe {
  template <class T>
  static T f(const vec<3, T>& p3, const float* a) {
    const float c = std::cos(a[0]), s = std::sin(a[0]), r = a[1], wx = a[2], wy = a[3];
    vec<2, T> p = xy(p3);
    p.x = abs(p.x);
    T l = length(p);
    T S = p.x * T(c) - p.y * T(s), N = p.x * T(s) + p.y * T(c);
    T arc = less_equal(S, T(0.f));
    vec<2, T> q{select(arc, -l, S) - T(wx), abs(select(arc, l, N) - T(r)) - T(wy)};
    return length(max(q, T(0.f))) + min(max(q.x, q.y), T(0.f));
  }
};

// quadratic_circle(): a circle of radius about 1 made of four parabolic arcs, one per
// quadrant, meeting with common tangents at (+-1, 0) and (0, +-1). In the frame of the
// diagonal, s = (x - y) / sqrt2 and n = (x + y) / sqrt2, the first quadrant's arc is
// n = (1.5 - s^2) / sqrt2 for |s| <= 1 / sqrt2. After folding into 0 <= y <= x the nearest
// point is on that arc with s in [0, 1 / sqrt2]: the parabola's foot, clamped.
struct QuadraticCircle {
  template <class T>
  static T f(const vec<3, T>& p3, const float*) {
    const float is2 = 0.70710678f, k = is2, n0 = 1.5f * is2;
    vec<2, T> q = abs(xy(p3));
    T sx = max(q.x, q.y), sy = min(q.x, q.y);
    T s = (sx - sy) * T(is2), n = (sx + sy) * T(is2);
    // In (s, n0 - n) the arc is the parabola y = k x^2.
    T x = min(parabola_foot(s, T(n0) - n, k), T(is2));
    vec<2, T> w{s - x, T(n0) - n - T(k) * x * x};
    return length(w) * sign(-w.y);
  }
};

// hyperbola(k, he): the region beyond the two branches of x^2 - y^2 = 2k (k > 0; the branches
// xy = k of the frame turned by 45 degrees), cut to |y| < he: its boundary is the branches'
// arcs for |y| <= he and the rays y = +-he beyond their ends. The arc's nearest point, in the
// turned frame (X, Y) = ((x - y), (x + y)) / sqrt2, is (t, k / t) with t a root of
// t^4 - X t^3 + k Y t - k^2 = 0 (the squared distance's stationary points); after folding into
// y >= 0, t lies in [t_he, sqrt k] (t_he: the end at y = he), where the squared distance has a
// single minimum: bisection on the sign of that quartic, then one Newton step.
struct Hyperbola {
  template <class T>
  static T f(const vec<3, T>& p3, const float* a) {
    const float k = a[0], he = a[1], is2 = 0.70710678f;
    const float t_he = std::sqrt(0.5f * he * he + k) - he * is2, t_0 = std::sqrt(k);
    const float x_end = std::sqrt(2.f * k + he * he);
    vec<2, T> p = abs(xy(p3));
    T X = (p.x - p.y) * T(is2), Y = (p.x + p.y) * T(is2);
    auto g = [&](const T& t) { return ((t - X) * t * t) * t + (T(k) * Y) * t - T(k * k); };
    T lo(t_he), hi(t_0);
    for (int i = 0; i < 22; ++i) {
      T mid = (lo + hi) * T(0.5f);
      T right = less(g(mid), T(0.f));
      lo = select(right, mid, lo);
      hi = select(right, hi, mid);
    }
    T t = (lo + hi) * T(0.5f);
    T dg = ((T(4.f) * t - T(3.f) * X) * t) * t + T(k) * Y;
    T tn = t - g(t) / select(less(T(1e-6f), abs(dg)), dg, T(1.f));
    t = clamp(select(less(T(1e-6f), abs(dg)), tn, t), T(t_he), T(t_0));
    T d_arc = length(vec<2, T>{X - t, Y - T(k) / t});
    T d_ray = length(vec<2, T>{max(T(x_end) - p.x, T(0.f)), p.y - T(he)});
    T in = less(T(2.f * k), p.x * p.x - p.y * p.y) * less(p.y, T(he));
    return min(d_arc, d_ray) * (T(1.f) - T(2.f) * in);
  }
};

// The signed distance to the simple polygon v[0..n): the nearest edge, and the sign by the
// crossing number of a ray along +x (each crossing flips it, branch-free).
template <class T>
T polygon_sd(const vec<2, T>& p, const vec2* v, int n) {
  T d = dot2(p - cv<T>(v[0]));
  T s = T(1.f);
  for (int i = 0, j = n - 1; i < n; j = i, ++i) {
    vec2 e = v[j] - v[i];
    vec<2, T> et = cv<T>(e), w = p - cv<T>(v[i]);
    const float ee = dot(e, e);
    vec<2, T> b = w - et * (ee > 0.f ? clamp(dot(w, et) * T(1.f / ee), T(0.f), T(1.f)) : T(0.f));
    d = min(d, dot2(b));
    T c1 = less_equal(T(v[i].y), p.y), cc2 = less(p.y, T(v[j].y)), c3 = less(T(e.y) * w.x, T(e.x) * w.y);
    T all = c1 * cc2 * c3;
    T none = (T(1.f) - c1) * (T(1.f) - cc2) * (T(1.f) - c3);
    s = s * (T(1.f) - T(2.f) * (all + none));
  }
  return s * sqrt(d);
}

// stairs(wh, n): n steps of width wh.x and height wh.y rising from the origin to the right,
// the solid under them down to y = 0: the polygon (0, 0), (0, h), (w, h), (w, 2h), ...,
// (n w, n h), (n w, 0). n is rounded and taken in [1, 64].
struct Stairs {
  template <class T>
  static T f(const vec<3, T>& p3, const float* a) {
    const float w = a[0], h = a[1];
    const int n = static_cast<int>(std::fmin(std::fmax(std::nearbyint(a[2]), 1.f), 64.f));
    vec2 v[2 * 64 + 2];
    int k = 0;
    for (int i = 0; i < n; ++i) {
      v[k++] = {i * w, i * h};
      v[k++] = {i * w, (i + 1) * h};
    }
    v[k++] = {n * w, n * h};
    v[k++] = {n * w, 0.f};
    return polygon_sd(xy(p3), v, k);
  }
};

// cool_s(): the "Cool S" of the school-book drawing, 0.8 wide and 2 high: columns at
// x = -0.4, 0, 0.4 with vertical strokes for 0.2 <= |y| <= 0.6, peaks at (0, +-1), the
// diagonals of the middle band and the two notches at (+-0.2, 0). The sign is the outline's
// (a twelve-sided polygon); the distance is to the outline and to the six inner strokes (the
// middle columns, the caps' inner slopes and the tails' inner edges), so they draw as zero lines.
struct CoolS {
  template <class T>
  static T f(const vec<3, T>& p3, const float*) {
    const float u = 0.4f;
    const vec2 outline[12] = {{0.f, 2.5f * u}, {-u, 1.5f * u},  {-u, 0.5f * u},   {-0.5f * u, 0.f},
                              {-u, -0.5f * u}, {-u, -1.5f * u}, {0.f, -2.5f * u}, {u, -1.5f * u},
                              {u, -0.5f * u},  {0.5f * u, 0.f}, {u, 0.5f * u},    {u, 1.5f * u}};
    const vec2 inner[6][2] = {
        {{0.f, 0.5f * u}, {0.f, 1.5f * u}},     {{0.f, -1.5f * u}, {0.f, -0.5f * u}},
        {{0.f, 1.5f * u}, {0.5f * u, 2.f * u}}, {{0.f, -1.5f * u}, {-0.5f * u, -2.f * u}},
        {{0.f, 0.5f * u}, {0.5f * u, 0.f}},     {{0.f, -0.5f * u}, {-0.5f * u, 0.f}}};
    vec<2, T> p = xy(p3);
    T d = polygon_sd(p, outline, 12);
    T di = dot2(p - cv<T>(inner[0][0]));
    for (const auto& sg : inner) {
      vec2 e = sg[1] - sg[0];
      vec<2, T> w = p - cv<T>(sg[0]), et = cv<T>(e);
      di = min(di, dot2(w - et * clamp(dot(w, et) * T(1.f / dot(e, e)), T(0.f), T(1.f))));
    }
    return sign(d) * min(abs(d), sqrt(di));
  }
};

}  // namespace d2

}  // namespace sdfray::prim
