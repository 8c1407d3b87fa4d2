// The 2D primitives of the catalog beyond the thesis set (Quilez, "distance functions").
#include "sdfray/shapes/catalog_2d.hpp"

#include <cmath>

#include "sdfray/shapes/registry.hpp"

namespace sdfray {

namespace {

Bounds c2d(float hx, float hy) { return Bounds::centered({hx, hy, 0}); }
Bounds box2(vec2 lo, vec2 hi) { return Bounds::box({lo.x, lo.y, 0}, {hi.x, hi.y, 0}); }
Bounds hull_pts(const float* a, int n, float pad = 0.f) {
  vec2 lo{a[0], a[1]}, hi = lo;
  for (int i = 1; i < n; ++i) {
    lo = min(lo, vec2{a[2 * i], a[2 * i + 1]});
    hi = max(hi, vec2{a[2 * i], a[2 * i + 1]});
  }
  return box2(lo - vec2(pad), hi + vec2(pad));
}

}  // namespace

void append_catalog_primitives_2d(std::vector<PrimitiveDef>& defs) {
  using P = ParamType;
  std::vector<PrimitiveDef> c = {
      {"rounded_box", 2,
       {{"b", P::Vec2, "half-size"},
        {"r", P::Vec4, "corner radii"}},
       true, 1.f, "rectangle of half-size b, corner radii r = (x>0 y>0, x>0 y<0, x<0 y>0, x<0 y<0)", SDFRAY_PRIM(d2::RoundedBox2),
       [](const float* a) { return c2d(a[0], a[1]); }},
      {"chamfer_box", 2, {{"b", P::Vec2, "half-size"}, {"chamfer", P::Number, "corner cut"}}, true, 1.f,
       "rectangle of half-size b with 45-degree chamfered corners", SDFRAY_PRIM(d2::ChamferBox),
       [](const float* a) { return c2d(a[0], a[1]); }},
      {"oriented_box", 2, {{"a", P::Vec2, "end point"}, {"b", P::Vec2, "end point"}, {"th", P::Number, "thickness"}},
       true, 1.f, "rectangle of thickness th along the segment a-b", SDFRAY_PRIM(d2::OrientedBox),
       [](const float* a) { return hull_pts(a, 2, 0.5f * a[4]); }},
      {"rhombus", 2, {{"b", P::Vec2, "half-diagonals"}}, true, 1.f, "rhombus of half-diagonals b",
       SDFRAY_PRIM(d2::Rhombus), [](const float* a) { return c2d(a[0], a[1]); }},
      {"trapezoid", 2,
       {{"r1", P::Number, "bottom half-width"}, {"r2", P::Number, "top half-width"}, {"he", P::Number, "half-height"}},
       true, 1.f, "isosceles trapezoid, half-widths r1 (bottom) and r2 (top)", SDFRAY_PRIM(d2::Trapezoid),
       [](const float* a) { return c2d(std::fmax(a[0], a[1]), a[2]); }},
      {"parallelogram", 2,
       {{"wi", P::Number, "half-width"}, {"he", P::Number, "half-height"}, {"sk", P::Number, "skew"}}, true, 1.f,
       "parallelogram of half-width wi, half-height he, top shifted by sk", SDFRAY_PRIM(d2::Parallelogram),
       [](const float* a) { return c2d(a[0] + std::fabs(a[2]), a[1]); }},
      {"equilateral_triangle", 2, {{"r", P::Number, "half-side"}}, true, 1.f,
       "equilateral triangle of half-side r, centred, apex up", SDFRAY_PRIM(d2::EquilateralTriangle),
       [](const float* a) { return c2d(a[0], 2.f * a[0] / std::sqrt(3.f)); }},
      {"isosceles_triangle", 2, {{"q", P::Vec2, "base half-width, height"}}, true, 1.f,
       "isosceles triangle, apex at the origin, base of half-width q.x at y = q.y",
       SDFRAY_PRIM(d2::IsoscelesTriangle),
       [](const float* a) { return box2({-std::fabs(a[0]), std::fmin(a[1], 0.f)}, {std::fabs(a[0]), std::fmax(a[1], 0.f)}); }},
      {"triangle", 2, {{"p0", P::Vec2, "vertex"}, {"p1", P::Vec2, "vertex"}, {"p2", P::Vec2, "vertex"}}, true,
       1.f, "triangle of vertices p0, p1, p2", SDFRAY_PRIM(d2::Triangle2),
       [](const float* a) { return hull_pts(a, 3); }},
      {"uneven_capsule", 2,
       {{"r1", P::Number, "bottom radius"}, {"r2", P::Number, "top radius"}, {"h", P::Number, "height"}}, true,
       1.f, "hull of the discs r1 at the origin and r2 at (0, h)", SDFRAY_PRIM(d2::UnevenCapsule),
       [](const float* a) {
         float m = std::fmax(a[0], a[1]);
         return box2({-m, -a[0]}, {m, a[2] + a[1]});
       }},
      {"pentagon", 2, {{"r", P::Number, "apothem"}}, true, 1.f, "regular pentagon of apothem r, edge on top",
       SDFRAY_PRIM(d2::Pentagon), [](const float* a) { float R = a[0] / std::cos(kPi / 5.f); return c2d(R, R); }},
      {"hexagon", 2, {{"r", P::Number, "apothem"}}, true, 1.f, "regular hexagon of apothem r, edge on top",
       SDFRAY_PRIM(d2::Hexagon), [](const float* a) { float R = a[0] / std::cos(kPi / 6.f); return c2d(R, R); }},
      {"octagon", 2, {{"r", P::Number, "apothem"}}, true, 1.f, "regular octagon of apothem r, edge on top",
       SDFRAY_PRIM(d2::Octagon), [](const float* a) { float R = a[0] / std::cos(kPi / 8.f); return c2d(R, R); }},
      {"hexagram", 2, {{"r", P::Number, "apothem of the triangles"}}, true, 1.f,
       "six-pointed star: two equilateral triangles of apothem r", SDFRAY_PRIM(d2::Hexagram),
       [](const float* a) { return c2d(2.f * a[0], 2.f * a[0]); }},
      {"star5", 2, {{"r", P::Number, "outer radius"}, {"rf", P::Number, "inner radius / r"}}, true, 1.f,
       "five-pointed star, tips at radius r, inner vertices at r*rf", SDFRAY_PRIM(d2::Star5),
       [](const float* a) { return c2d(a[0], a[0]); }},
      {"star", 2,
       {{"r", P::Number, "outer radius"}, {"n", P::Number, "number of tips"}, {"m", P::Number, "inner angle, 2..n"}},
       true, 1.f, "regular star of n tips at radius r; m = 2 is the n-gon", SDFRAY_PRIM(d2::StarN),
       [](const float* a) { return c2d(a[0], a[0]); }},
      {"pie", 2, {{"angle", P::Number, "half-aperture"}, {"r", P::Number, "radius"}}, true, 1.f,
       "circular sector of radius r, half-aperture angle about +y", SDFRAY_PRIM(d2::Pie),
       [](const float* a) { return c2d(a[1], a[1]); }},
      {"cut_disk", 2, {{"r", P::Number, "radius"}, {"h", P::Number, "cut height"}}, true, 1.f,
       "disc of radius r above the line y = h", SDFRAY_PRIM(d2::CutDisk),
       [](const float* a) { return c2d(a[0], a[0]); }},
      {"arc", 2,
       {{"angle", P::Number, "half-aperture"}, {"ra", P::Number, "radius"}, {"rb", P::Number, "thickness"}},
       true, 1.f, "circular arc of radius ra about +y, thickened by rb", SDFRAY_PRIM(d2::Arc),
       [](const float* a) { return c2d(a[1] + a[2], a[1] + a[2]); }},
      {"ring", 2,
       {{"angle", P::Number, "half-aperture"}, {"r", P::Number, "radius"}, {"th", P::Number, "thickness"}},
       true, 1.f, "annular sector of radius r and thickness th about +y, flat ends", SDFRAY_PRIM(d2::Ring),
       [](const float* a) { return c2d(a[1] + 0.5f * a[2], a[1] + 0.5f * a[2]); }},
      {"vesica", 2, {{"r", P::Number, "radius"}, {"d", P::Number, "centre offset"}}, true, 1.f,
       "intersection of the discs of radius r at (+-d, 0)", SDFRAY_PRIM(d2::Vesica),
       [](const float* a) { return c2d(a[0] - a[1], std::sqrt(a[0] * a[0] - a[1] * a[1])); }},
      {"oriented_vesica", 2,
       {{"a", P::Vec2, "tip"}, {"b", P::Vec2, "tip"}, {"w", P::Number, "half-width"}}, true, 1.f,
       "vesica with tips a and b and half-width w", SDFRAY_PRIM(d2::OrientedVesica),
       [](const float* a) { return hull_pts(a, 2, a[4]); }},
      {"moon", 2,
       {{"d", P::Number, "offset"}, {"ra", P::Number, "outer radius"}, {"rb", P::Number, "cut radius"}}, true,
       1.f, "disc ra at the origin minus disc rb at (d, 0)", SDFRAY_PRIM(d2::Moon),
       [](const float* a) { return c2d(a[1], a[1]); }},
      {"rounded_cross", 2, {{"h", P::Number, "vertical tip"}}, true, 1.f,
       "tips (+-1, 0) and (0, +-h) joined by concave circular arcs", SDFRAY_PRIM(d2::RoundedCross),
       [](const float* a) { return c2d(1.f, std::fmax(a[0], 1.f)); }},
      {"egg", 2, {{"ra", P::Number, "radius"}, {"rb", P::Number, "rounding"}}, true, 1.f,
       "egg: lower half-disc ra and a pointed top, rounded by rb", SDFRAY_PRIM(d2::Egg),
       [](const float* a) { return box2({-a[0], -a[0]}, {a[0], std::sqrt(3.f) * (a[0] - a[1]) + a[1]}); }},
      {"heart", 2, {}, true, 1.f, "heart with its tip at the origin", SDFRAY_PRIM(d2::Heart),
       [](const float*) { return box2({-0.62f, 0.f}, {0.62f, 1.11f}); }},
      {"cross_2d", 2, {{"b", P::Vec2, "arm half-length, half-width"}, {"r", P::Number, "inward offset"}}, false,
       1.f, "plus-shaped cross (for b.x >= 2 b.y); exact at r = 0, a bound otherwise", SDFRAY_PRIM(d2::Cross2),
       [](const float* a) { float m = std::fmax(a[0], a[1]); return c2d(m, m); }},
      {"rounded_x", 2, {{"w", P::Number, "width"}, {"r", P::Number, "thickness"}}, false, 1.f,
       "X of diagonal segments to (+-w/2, +-w/2), thickened by r; exact outside, a bound inside", SDFRAY_PRIM(d2::RoundedX),
       [](const float* a) { float m = 0.5f * a[0] + a[1]; return c2d(m, m); }},
      {"ellipse", 2, {{"ab", P::Vec2, "semi-axes"}}, true, 1.f,
       "ellipse of semi-axes ab (6 Newton steps: exact to float precision off the centre)",
       SDFRAY_PRIM(d2::Ellipse), [](const float* a) { return c2d(a[0], a[1]); }},
      {"parabola", 2, {{"k", P::Number, "curvature"}}, true, 1.f, "the region y > k x^2",
       SDFRAY_PRIM(d2::Parabola), nullptr},
      {"parabola_segment", 2, {{"wi", P::Number, "half-width"}, {"he", P::Number, "height"}}, true, 1.f,
       "region under the parabolic arch from (+-wi, 0) to (0, he), above y = 0",
       SDFRAY_PRIM(d2::ParabolaSegment), [](const float* a) { return box2({-a[0], 0.f}, {a[0], a[1]}); }},
      {"bezier", 2, {{"A", P::Vec2, "end point"}, {"B", P::Vec2, "control point"}, {"C", P::Vec2, "end point"}},
       true, 1.f, "quadratic Bezier curve from A to C (unsigned)", SDFRAY_PRIM(d2::Bezier2),
       [](const float* a) { return hull_pts(a, 3); }},
      {"blobby_cross", 2, {{"he", P::Number, "bulge"}}, true, 1.f,
       "tips (+-1, 0), (0, +-1) joined by parabolic arcs", SDFRAY_PRIM(d2::BlobbyCross),
       [](const float* a) { float m = 1.f + std::fmax(-a[0], 0.f); return c2d(m, m); }},
      {"tunnel", 2, {{"wh", P::Vec2, "half-width, depth"}}, true, 1.f,
       "box |x| < w, -h < y < 0 topped by a half-disc of radius w", SDFRAY_PRIM(d2::Tunnel),
       [](const float* a) { return box2({-a[0], -a[1]}, {a[0], a[0]}); }},
      {"circle_wave", 2, {{"tb", P::Number, "aperture, 0..1"}, {"ra", P::Number, "radius"}}, true, 1.f,
       "periodic wave of circular arcs along x (unsigned)", SDFRAY_PRIM(d2::CircleWave),
       [](const float* a) {
         float tb = 5.f * kPi / 6.f * std::fmax(a[0], 1e-4f), cy = a[1] * std::cos(tb);
         return Bounds::box({-Bounds::kInf, 2.f * cy - a[1], 0}, {Bounds::kInf, a[1], 0});
       }},
      {"horseshoe", 2,
       {{"angle", P::Number, "half-aperture of the arc"}, {"r", P::Number, "radius"},
        {"w", P::Vec2, "leg length, half-width"}},
       true, 1.f, "arc of radius r about +y continued by straight tangent legs of length w.x, half-width w.y",
       SDFRAY_PRIM(d2::Horseshoe), [](const float* a) { float m = a[1] + a[2] + a[3]; return c2d(m, m); }},
      {"stairs", 2, {{"wh", P::Vec2, "step width, height"}, {"n", P::Number, "number of steps (1..64)"}}, true,
       1.f, "n steps of size wh rising from the origin, solid down to y = 0", SDFRAY_PRIM(d2::Stairs),
       [](const float* a) {
         float n = std::fmin(std::fmax(std::nearbyint(a[2]), 1.f), 64.f);
         return box2({0.f, 0.f}, {n * a[0], n * a[1]});
       }},
      {"quadratic_circle", 2, {}, true, 1.f,
       "circle of radius about 1 made of four parabolic arcs through (+-1, 0), (0, +-1)",
       SDFRAY_PRIM(d2::QuadraticCircle), [](const float*) { return c2d(1.f, 1.f); }},
      {"hyperbola", 2, {{"k", P::Number, "branch constant"}, {"he", P::Number, "half-height"}},
       true, 1.f, "region beyond the branches of x^2 - y^2 = 2k, cut to |y| < he", SDFRAY_PRIM(d2::Hyperbola),
       [](const float* a) { return Bounds::box({-Bounds::kInf, -a[1], 0}, {Bounds::kInf, a[1], 0}); }},
      {"cool_s", 2, {}, false, 1.f,
       "the Cool S, 0.8 wide and 2 high; its inner strokes are zero lines too: exact outside, a bound inside",
       SDFRAY_PRIM(d2::CoolS), [](const float*) { return c2d(0.4f, 1.f); }},
      {"polygon", 2, {{"v", P::Vec2List, "vertices"}}, true, 1.f,
       "simple polygon of vertices v, in either winding", SDFRAY_PRIM(d2::Polygon),
       [](const float* a) { return hull_pts(a + 1, static_cast<int>(a[0])); }},
  };
  defs.insert(defs.end(), c.begin(), c.end());
}

}  // namespace sdfray
