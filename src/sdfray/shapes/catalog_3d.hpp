// Formulas of the 3D catalog primitives, generic over the number type (see primitives.hpp).
// Written from the mathematics of Quilez's "distance functions" article. Each formula is one
// branch-free template: where the distance has cases, every case is computed and the right one
// chosen with select(); square roots and divisions of values an unselected case could make
// negative or zero are guarded so that Dual gradients stay finite. Angles replace his sin/cos
// pairs; everything derived from parameters alone is computed in float.
#pragma once

#include <cmath>

#include "sdfray/shapes/primitives.hpp"

namespace sdfray::prim {

template <class T>
T dot2(const vec<2, T>& v) { return dot(v, v); }
template <class T>
T dot2(const vec<3, T>& v) { return dot(v, v); }
template <class T>
vec<2, T> cv2(float x, float y) { return {T(x), T(y)}; }
template <class T>
vec<3, T> cv3(const vec3& v) { return {T(v.x), T(v.y), T(v.z)}; }
inline vec3 fv3(const float* a) { return {a[0], a[1], a[2]}; }
// a && b for 0/1 values.
template <class T>
T both(const T& a, const T& b) { return a * b; }

// round_box(b, r): box of (outer) half-size b with edges rounded by r.
struct RoundBox {
  template <class T>
  static T f(const vec<3, T>& p, const float* a) {
    vec<3, T> q = abs(p) - pv3<T>(a) + T(a[3]);
    return length(max(q, T(0.f))) + min(max(q.x, max(q.y, q.z)), T(0.f)) - T(a[3]);
  }
};

// box_frame(b, e): the edges of a box of half-size b, as bars of half-thickness e.
struct BoxFrame {
  template <class T>
  static T f(const vec<3, T>& p0, const float* a) {
    const T e(a[3]);
    vec<3, T> p = abs(p0) - pv3<T>(a);
    vec<3, T> q = abs(p + e) - e;
    auto part = [](const T& x, const T& y, const T& z) {
      return length(max(vec<3, T>{x, y, z}, T(0.f))) + min(max(x, max(y, z)), T(0.f));
    };
    return min(min(part(p.x, q.y, q.z), part(q.x, p.y, q.z)), part(q.x, q.y, p.z));
  }
};

// capped_torus(angle, ra, rb): a torus in the xy plane (axis z) cut to the arc within `angle`
// of the +y axis on both sides.
struct CappedTorus {
  template <class T>
  static T f(const vec<3, T>& p0, const float* a) {
    const float s = std::sin(a[0]), c = std::cos(a[0]), ra = a[1], rb = a[2];
    vec<3, T> p{abs(p0.x), p0.y, p0.z};
    T k = select(less(T(s) * p.y, T(c) * p.x), T(s) * p.x + T(c) * p.y, length(xy(p)));
    return sqrt(max(dot(p, p) + T(ra * ra) - T(2.f * ra) * k, T(0.f))) - T(rb);
  }
};

// link(le, r1, r2): a chain link: a torus (in xy, axis z) stretched by le along y.
struct Link {
  template <class T>
  static T f(const vec<3, T>& p, const float* a) {
    vec<2, T> qxy{p.x, max(abs(p.y) - T(a[0]), T(0.f))};
    return length(vec<2, T>{length(qxy) - T(a[1]), p.z}) - T(a[2]);
  }
};

// cone(angle, h): apex at the origin, opening downwards with half-angle `angle`, base at y = -h.
struct Cone {
  template <class T>
  static T f(const vec<3, T>& p, const float* a) {
    const float h = a[1];
    const vec2 qf{h * std::tan(a[0]), -h};
    const float qq = dot(qf, qf), k = qf.y < 0.f ? -1.f : 1.f;
    vec<2, T> q = cv2<T>(qf.x, qf.y);
    vec<2, T> w{length(xz(p)), p.y};
    vec<2, T> ea = w - q * clamp(dot(w, q) * T(1.f / qq), T(0.f), T(1.f));
    vec<2, T> eb = w - q * vec<2, T>{clamp(w.x * T(1.f / qf.x), T(0.f), T(1.f)), T(1.f)};
    T d = min(dot2(ea), dot2(eb));
    T s = max(T(k) * (w.x * T(qf.y) - w.y * T(qf.x)), T(k) * (w.y - T(qf.y)));
    return sqrt(d) * sign(s);
  }
};
// cone_bound(angle, h): the same cone as the intersection of its lateral half-space (in the
// (length(p.xz), y) half-plane) and the base half-space: a 1-Lipschitz lower bound.
struct ConeBound {
  template <class T>
  static T f(const vec<3, T>& p, const float* a) {
    const float s = std::sin(a[0]), c = std::cos(a[0]);
    return max(T(c) * length(xz(p)) + T(s) * p.y, T(-a[1]) - p.y);
  }
};
// infinite_cone(angle): apex at the origin, opening downwards with half-angle `angle`.
struct InfiniteCone {
  template <class T>
  static T f(const vec<3, T>& p, const float* a) {
    const float s = std::sin(a[0]), c = std::cos(a[0]);
    vec<2, T> q{length(xz(p)), -p.y}, cc = cv2<T>(s, c);
    T d = length(q - cc * max(dot(q, cc), T(0.f)));
    return select(less(q.x * T(c) - q.y * T(s), T(0.f)), -d, d);
  }
};

// hex_prism(h): hexagon of inradius h.x in xy (flat sides at y = +-h.x), half-length h.y in z.
struct HexPrism {
  template <class T>
  static T f(const vec<3, T>& p0, const float* a) {
    const float kx = -0.8660254037844386f, ky = 0.5f, kz = 0.5773502691896258f;
    const float hx = a[0], hy = a[1];
    vec<3, T> p = abs(p0);
    T m = T(2.f) * min(T(kx) * p.x + T(ky) * p.y, T(0.f));
    vec<2, T> pxy{p.x - m * T(kx), p.y - m * T(ky)};
    vec<2, T> d{length(pxy - vec<2, T>{clamp(pxy.x, T(-kz * hx), T(kz * hx)), T(hx)}) *
                    sign(pxy.y - T(hx)),
                p.z - T(hy)};
    return min(max(d.x, d.y), T(0.f)) + length(max(d, T(0.f)));
  }
};
// tri_prism(h): equilateral triangle in xy (apex up, inradius h.x / 2), half-length h.y in z.
// The intersection of its face half-spaces: a 1-Lipschitz lower bound (not exact near edges).
struct TriPrism {
  template <class T>
  static T f(const vec<3, T>& p, const float* a) {
    vec<3, T> q = abs(p);
    return max(q.z - T(a[1]),
               max(q.x * T(0.8660254037844386f) + p.y * T(0.5f), -p.y) - T(a[0] * 0.5f));
  }
};

// vertical_capsule(h, r): the segment from the origin to (0, h, 0) thickened by r.
struct VerticalCapsule {
  template <class T>
  static T f(const vec<3, T>& p, const float* a) {
    vec<3, T> q{p.x, p.y - clamp(p.y, T(0.f), T(a[0])), p.z};
    return length(q) - T(a[1]);
  }
};
// capped_cylinder(h, r): along y, half-height h, radius r.
struct CappedCylinder {
  template <class T>
  static T f(const vec<3, T>& p, const float* a) {
    vec<2, T> d = abs(vec<2, T>{length(xz(p)), p.y}) - cv2<T>(a[1], a[0]);
    return min(max(d.x, d.y), T(0.f)) + length(max(d, T(0.f)));
  }
};
// capped_cylinder(a, b, r): from a to b, radius r.
struct CappedCylinderAB {
  template <class T>
  static T f(const vec<3, T>& p, const float* a) {
    const vec3 av = fv3(a), bav = fv3(a + 3) - av;
    const float baba = dot(bav, bav), r = a[6];
    vec<3, T> ba = cv3<T>(bav), pa = p - cv3<T>(av);
    T paba = dot(pa, ba);
    T x = length(pa * T(baba) - ba * paba) - T(r * baba);
    T y = abs(paba - T(baba * 0.5f)) - T(baba * 0.5f);
    T x2 = x * x, y2 = y * y * T(baba);
    T outside = select(less(T(0.f), x), x2, T(0.f)) + select(less(T(0.f), y), y2, T(0.f));
    T d = select(less(max(x, y), T(0.f)), -min(x2, y2), outside);
    return sign(d) * sqrt(abs(d)) * T(1.f / baba);
  }
};
// rounded_cylinder(ra, rb, h): along y, outer radius ra, outer half-height h, edges rounded by rb.
struct RoundedCylinder {
  template <class T>
  static T f(const vec<3, T>& p, const float* a) {
    const float ra = a[0], rb = a[1], h = a[2];
    vec<2, T> d{length(xz(p)) - T(ra - rb), abs(p.y) - T(h - rb)};
    return min(max(d.x, d.y), T(0.f)) + length(max(d, T(0.f))) - T(rb);
  }
};
// capped_cone(h, r1, r2): along y, radius r1 at y = -h and r2 at y = h.
struct CappedCone {
  template <class T>
  static T f(const vec<3, T>& p, const float* a) {
    const float h = a[0], r1 = a[1], r2 = a[2];
    const vec2 k1{r2, h}, k2{r2 - r1, 2.f * h};
    const float k2k2 = dot(k2, k2);
    vec<2, T> q{length(xz(p)), p.y};
    T rr = select(less(q.y, T(0.f)), T(r1), T(r2));
    vec<2, T> ca{q.x - min(q.x, rr), abs(q.y) - T(h)};
    vec<2, T> k1t = cv2<T>(k1.x, k1.y), k2t = cv2<T>(k2.x, k2.y);
    vec<2, T> cb = q - k1t + k2t * clamp(dot(k1t - q, k2t) * T(1.f / k2k2), T(0.f), T(1.f));
    T s = select(both(less(cb.x, T(0.f)), less(ca.y, T(0.f))), T(-1.f), T(1.f));
    return s * sqrt(min(dot2(ca), dot2(cb)));
  }
};
// capped_cone(a, b, ra, rb): from a (radius ra) to b (radius rb).
struct CappedConeAB {
  template <class T>
  static T f(const vec<3, T>& p, const float* a) {
    const vec3 av = fv3(a), bav = fv3(a + 3) - av;
    const float ra = a[6], rb = a[7], rba = rb - ra, baba = dot(bav, bav);
    const float k = rba * rba + baba;
    vec<3, T> pa = p - cv3<T>(av), ba = cv3<T>(bav);
    T paba = dot(pa, ba) * T(1.f / baba);
    // the distance from the axis, as the length of the perpendicular part (no cancellation)
    T x = length(pa - ba * paba);
    T cax = max(T(0.f), x - select(less(paba, T(0.5f)), T(ra), T(rb)));
    T cay = abs(paba - T(0.5f)) - T(0.5f);
    T f = clamp((T(rba) * (x - T(ra)) + paba * T(baba)) * T(1.f / k), T(0.f), T(1.f));
    T cbx = x - T(ra) - f * T(rba);
    T cby = paba - f;
    T s = select(both(less(cbx, T(0.f)), less(cay, T(0.f))), T(-1.f), T(1.f));
    return s * sqrt(min(cax * cax + cay * cay * T(baba), cbx * cbx + cby * cby * T(baba)));
  }
};

// solid_angle(angle, ra): the part of the sphere of radius ra within `angle` of the +y axis.
struct SolidAngle {
  template <class T>
  static T f(const vec<3, T>& p, const float* a) {
    const float s = std::sin(a[0]), c = std::cos(a[0]), ra = a[1];
    vec<2, T> q{length(xz(p)), p.y}, cc = cv2<T>(s, c);
    T l = length(q) - T(ra);
    T m = length(q - cc * clamp(dot(q, cc), T(0.f), T(ra)));
    return max(l, m * sign(T(c) * q.x - T(s) * q.y));
  }
};
// cut_sphere(r, h): the ball of radius r above the plane y = h (the cap).
struct CutSphere {
  template <class T>
  static T f(const vec<3, T>& p, const float* a) {
    const float r = a[0], h = a[1], w = std::sqrt(std::max(r * r - h * h, 0.f));
    vec<2, T> q{length(xz(p)), p.y};
    T s = max(T(h - r) * q.x * q.x + T(w * w) * (T(h + r) - T(2.f) * q.y),
              T(h) * q.x - T(w) * q.y);
    T rim = length(q - cv2<T>(w, h));
    return select(less(s, T(0.f)), length(q) - T(r),
                  select(less(q.x, T(w)), T(h) - q.y, rim));
  }
};
// cut_hollow_sphere(r, h, t): the shell of radius r (half-thickness t) below the plane y = h.
struct CutHollowSphere {
  template <class T>
  static T f(const vec<3, T>& p, const float* a) {
    const float r = a[0], h = a[1], t = a[2], w = std::sqrt(std::max(r * r - h * h, 0.f));
    vec<2, T> q{length(xz(p)), p.y};
    return select(less(T(h) * q.x, T(w) * q.y), length(q - cv2<T>(w, h)),
                  abs(length(q) - T(r))) - T(t);
  }
};
// death_star(ra, rb, d): the sphere of radius ra minus the sphere of radius rb at (d, 0, 0).
struct DeathStar {
  template <class T>
  static T f(const vec<3, T>& p3, const float* a) {
    const float ra = a[0], rb = a[1], d = a[2];
    const float ca = (ra * ra - rb * rb + d * d) / (2.f * d);
    const float cb = std::sqrt(std::max(ra * ra - ca * ca, 0.f));
    vec<2, T> p{p3.x, length(yz(p3))};
    T rim = length(p - cv2<T>(ca, cb));
    T body = max(length(p) - T(ra), -(length(p - cv2<T>(d, 0.f)) - T(rb)));
    return select(less(T(d) * max(T(cb) - p.y, T(0.f)), p.x * T(cb) - p.y * T(ca)), rim, body);
  }
};
// round_cone(r1, r2, h): spheres of radii r1 at the origin and r2 at (0, h, 0), and their hull.
struct RoundCone {
  template <class T>
  static T f(const vec<3, T>& p, const float* a) {
    const float r1 = a[0], r2 = a[1], h = a[2];
    const float b = (r1 - r2) / h, c = std::sqrt(std::max(1.f - b * b, 0.f));
    vec<2, T> q{length(xz(p)), p.y};
    T k = dot(q, cv2<T>(-b, c));
    T top = length(q - cv2<T>(0.f, h)) - T(r2);
    T side = dot(q, cv2<T>(c, b)) - T(r1);
    return select(less(k, T(0.f)), length(q) - T(r1), select(less(T(c * h), k), top, side));
  }
};
// round_cone(a, b, r1, r2): spheres of radii r1 at a and r2 at b, and their hull.
struct RoundConeAB {
  template <class T>
  static T f(const vec<3, T>& p, const float* a) {
    const vec3 av = fv3(a), bav = fv3(a + 3) - av;
    const float r1 = a[6], r2 = a[7];
    const float l2 = dot(bav, bav), rr = r1 - r2, a2 = l2 - rr * rr, il2 = 1.f / l2;
    const float srr = rr > 0.f ? 1.f : (rr < 0.f ? -1.f : 0.f);
    vec<3, T> ba = cv3<T>(bav), pa = p - cv3<T>(av);
    T y = dot(pa, ba);
    T z = y - T(l2);
    T x2 = dot2(pa * T(l2) - ba * y);
    T y2 = y * y * T(l2);
    T z2 = z * z * T(l2);
    T k = T(srr * rr * rr) * x2;
    T dz = sqrt(x2 + z2) * T(il2) - T(r2);
    T dy = sqrt(x2 + y2) * T(il2) - T(r1);
    T ds = (sqrt(max(x2 * T(a2 * il2), T(0.f))) + y * T(rr)) * T(il2) - T(r1);
    return select(less(k, sign(z) * T(a2) * z2), dz, select(less(sign(y) * T(a2) * y2, k), dy, ds));
  }
};

// ellipsoid(r): semi-axes r. (length(p / r) - 1) * min(r): a lower bound of the distance,
// 1-Lipschitz (length(p / r) is 1/min(r)-Lipschitz), exact for a sphere.
struct Ellipsoid {
  template <class T>
  static T f(const vec<3, T>& p, const float* a) {
    const float rmin = std::min(a[0], std::min(a[1], a[2]));
    vec<3, T> q{p.x * T(1.f / a[0]), p.y * T(1.f / a[1]), p.z * T(1.f / a[2])};
    return (length(q) - T(1.f)) * T(rmin);
  }
};
// vesica_segment(a, b, w): the lens of revolution with tips a and b and half-width w.
struct VesicaSegment {
  template <class T>
  static T f(const vec<3, T>& p, const float* a) {
    const vec3 av = fv3(a), bv = fv3(a + 3), cv = (av + bv) * 0.5f;
    const float l = length(bv - av), w = a[6];
    const vec3 v = (bv - av) / l;
    const float r = 0.5f * l, d = 0.5f * (r * r - w * w) / w;
    vec<3, T> pc = p - cv3<T>(cv), vt = cv3<T>(v);
    T y = dot(pc, vt);
    vec<2, T> q{length(pc - vt * y), abs(y)};
    T tip = length(q - cv2<T>(0.f, r));
    T arc = length(q - cv2<T>(-d, 0.f)) - T(d + w);
    return select(less(T(r) * q.x, T(d) * (q.y - T(r))), tip, arc);
  }
};
// rhombus(la, lb, h, ra): rhombus of half-diagonals la (x) and lb (z), rounded by ra, of
// half-thickness h in y.
struct Rhombus {
  template <class T>
  static T f(const vec<3, T>& p0, const float* a) {
    const float la = a[0], lb = a[1], h = a[2], ra = a[3], bb = la * la + lb * lb;
    vec<3, T> p = abs(p0);
    // ndot(b, b - 2 p.xz) = la (la - 2 x) - lb (lb - 2 z)
    T f = clamp((T(la) * (T(la) - T(2.f) * p.x) - T(lb) * (T(lb) - T(2.f) * p.z)) * T(1.f / bb),
                T(-1.f), T(1.f));
    vec<2, T> e{p.x - T(0.5f * la) * (T(1.f) - f), p.z - T(0.5f * lb) * (T(1.f) + f)};
    vec<2, T> q{length(e) * sign(p.x * T(lb) + p.z * T(la) - T(la * lb)) - T(ra), p.y - T(h)};
    return min(max(q.x, q.y), T(0.f)) + length(max(q, T(0.f)));
  }
};
// octahedron(s): |x| + |y| + |z| <= s, exact.
struct Octahedron {
  template <class T>
  static T f(const vec<3, T>& p0, const float* a) {
    const float s = a[0];
    vec<3, T> p = abs(p0);
    T m = p.x + p.y + p.z - T(s);
    T cx = less(T(3.f) * p.x, m), cy = less(T(3.f) * p.y, m), cz = less(T(3.f) * p.z, m);
    vec<3, T> q{select(cx, p.x, select(cy, p.y, p.z)), select(cx, p.y, select(cy, p.z, p.x)),
                select(cx, p.z, select(cy, p.x, p.y))};
    T k = clamp(T(0.5f) * (q.z - q.y + T(s)), T(0.f), T(s));
    T dv = length(vec<3, T>{q.x, q.y - T(s) + k, q.z - k});
    return select(max(cx, max(cy, cz)), dv, m * T(0.57735027f));
  }
};
// octahedron_bound(s): the face plane distance, a 1-Lipschitz lower bound.
struct OctahedronBound {
  template <class T>
  static T f(const vec<3, T>& p, const float* a) {
    vec<3, T> q = abs(p);
    return (q.x + q.y + q.z - T(a[0])) * T(0.57735027f);
  }
};
// pyramid(h): square base [-0.5, 0.5]^2 at y = 0, apex at (0, h, 0). Quilez's formula gives the
// distance to the four sloping faces; the base closes the solid: below y = 0 the nearest point is
// on the base square, and inside the base may be nearer than the faces.
struct Pyramid {
  template <class T>
  static T f(const vec<3, T>& p0, const float* a) {
    const float h = a[0], m2 = h * h + 0.25f;
    T ax = abs(p0.x), az = abs(p0.z);
    T px = max(ax, az) - T(0.5f), pz = min(ax, az) - T(0.5f), py = p0.y;
    vec<3, T> q{pz, T(h) * py - T(0.5f) * px, T(h) * px + T(0.5f) * py};
    T s = max(-q.x, T(0.f));
    T t = clamp((q.y - T(0.5f) * pz) * T(1.f / (m2 + 0.25f)), T(0.f), T(1.f));
    T ea = T(m2) * square(q.x + s) + q.y * q.y;
    T eb = T(m2) * square(q.x + T(0.5f) * t) + square(q.y - T(m2) * t);
    T d2 = select(less(T(0.f), min(q.y, -q.x * T(m2) - q.y * T(0.5f))), T(0.f), min(ea, eb));
    T faces = sqrt((d2 + q.z * q.z) * T(1.f / m2));
    T base = length(vec<3, T>{max(ax - T(0.5f), T(0.f)), py, max(az - T(0.5f), T(0.f))});
    return select(less(py, T(0.f)), base, select(less(q.z, T(0.f)), -min(faces, py), faces));
  }
};

// The unsigned distance to the segment from o (float) with direction e, for the point offset v.
template <class T>
T seg_dist2(const vec<3, T>& v, const vec3& e) {
  const float ee = dot(e, e);
  vec<3, T> et = cv3<T>(e);
  T h = ee == 0.f ? T(0.f) : clamp(dot(et, v) * T(1.f / ee), T(0.f), T(1.f));
  return dot2(et * h - v);
}
// triangle(a, b, c): the unsigned distance to the triangle.
struct Triangle {
  template <class T>
  static T f(const vec<3, T>& p, const float* a) {
    const vec3 A = fv3(a), B = fv3(a + 3), C = fv3(a + 6);
    const vec3 ba = B - A, cb = C - B, ac = A - C, nor = cross(ba, ac);
    const float nn = dot(nor, nor);
    vec<3, T> pa = p - cv3<T>(A), pb = p - cv3<T>(B), pc = p - cv3<T>(C);
    T sides = sign(dot(cv3<T>(cross(ba, nor)), pa)) + sign(dot(cv3<T>(cross(cb, nor)), pb)) +
              sign(dot(cv3<T>(cross(ac, nor)), pc));
    T edges = min(min(seg_dist2(pa, ba), seg_dist2(pb, cb)), seg_dist2(pc, ac));
    if (nn == 0.f) return sqrt(edges);
    T pl = dot(cv3<T>(nor), pa);
    return sqrt(max(select(less(sides, T(2.f)), edges, pl * pl * T(1.f / nn)), T(0.f)));
  }
};
// quad(a, b, c, d): the unsigned distance to the planar quadrilateral a b c d.
struct Quad {
  template <class T>
  static T f(const vec<3, T>& p, const float* a) {
    const vec3 A = fv3(a), B = fv3(a + 3), C = fv3(a + 6), D = fv3(a + 9);
    const vec3 ba = B - A, cb = C - B, dc = D - C, ad = A - D, nor = cross(ba, ad);
    const float nn = dot(nor, nor);
    vec<3, T> pa = p - cv3<T>(A), pb = p - cv3<T>(B), pc = p - cv3<T>(C), pd = p - cv3<T>(D);
    T sides = sign(dot(cv3<T>(cross(ba, nor)), pa)) + sign(dot(cv3<T>(cross(cb, nor)), pb)) +
              sign(dot(cv3<T>(cross(dc, nor)), pc)) + sign(dot(cv3<T>(cross(ad, nor)), pd));
    T edges = min(min(seg_dist2(pa, ba), seg_dist2(pb, cb)),
                  min(seg_dist2(pc, dc), seg_dist2(pd, ad)));
    if (nn == 0.f) return sqrt(edges);
    T pl = dot(cv3<T>(nor), pa);
    return sqrt(max(select(less(sides, T(3.f)), edges, pl * pl * T(1.f / nn)), T(0.f)));
  }
};

}  // namespace sdfray::prim
