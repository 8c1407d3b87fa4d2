// The 3D primitives of the catalog beyond the thesis set (Quilez, "distance functions").
#include "sdfray/shapes/catalog_3d.hpp"

#include <algorithm>
#include <cmath>

#include "sdfray/shapes/registry.hpp"

namespace sdfray {

namespace {

vec3 v3(const float* a) { return {a[0], a[1], a[2]}; }
// The box around the points a and b, grown by r.
Bounds hull2(const float* a, const float* b, float r) {
  return Bounds::box(min(v3(a), v3(b)), max(v3(a), v3(b))).expanded(r);
}

}  // namespace

void append_catalog_primitives_3d(std::vector<PrimitiveDef>& defs) {
  using P = ParamType;
  constexpr float kInf = Bounds::kInf;
  std::vector<PrimitiveDef> cat = {
      {"round_box", 3, {{"b", P::Vec3, "half-size"}, {"r", P::Number, "rounding radius"}}, true, 1.f,
       "box of half-size b with edges rounded by r", SDFRAY_PRIM(RoundBox),
       [](const float* a) { return Bounds::centered(v3(a)); }},
      {"box_frame", 3, {{"b", P::Vec3, "half-size"}, {"e", P::Number, "edge half-thickness"}}, true, 1.f,
       "the edges of a box of half-size b, bars of half-thickness e", SDFRAY_PRIM(BoxFrame),
       [](const float* a) { return Bounds::centered(v3(a)); }},
      {"capped_torus", 3,
       {{"angle", P::Number, "half-angle of the arc from +y"}, {"ra", P::Number, "major radius"},
        {"rb", P::Number, "minor radius"}},
       true, 1.f, "torus in the xy plane cut to the arc within angle of +y", SDFRAY_PRIM(CappedTorus),
       [](const float* a) { return Bounds::centered({a[1] + a[2], a[1] + a[2], a[2]}); }},
      {"link", 3,
       {{"le", P::Number, "half-length of the straight part"}, {"r1", P::Number, "major radius"},
        {"r2", P::Number, "minor radius"}},
       true, 1.f, "chain link: a torus in xy stretched by le along y", SDFRAY_PRIM(Link),
       [](const float* a) { return Bounds::centered({a[1] + a[2], a[0] + a[1] + a[2], a[2]}); }},
      {"cone", 3, {{"angle", P::Number, "half-angle"}, {"h", P::Number, "height"}}, true, 1.f,
       "cone, apex at the origin, base at y = -h", SDFRAY_PRIM(Cone),
       [](const float* a) { float r = a[1] * std::tan(a[0]); return Bounds::box({-r, -a[1], -r}, {r, 0, r}); }},
      {"cone_bound", 3, {{"angle", P::Number, "half-angle"}, {"h", P::Number, "height"}}, false, 1.f,
       "cone (as `cone`) as the intersection of its side and base half-spaces: a bound",
       SDFRAY_PRIM(ConeBound),
       [](const float* a) { float r = a[1] * std::tan(a[0]); return Bounds::box({-r, -a[1], -r}, {r, 0, r}); }},
      {"infinite_cone", 3, {{"angle", P::Number, "half-angle"}}, true, 1.f,
       "infinite cone, apex at the origin, opening downwards", SDFRAY_PRIM(InfiniteCone),
       [](const float*) { return Bounds::box({-kInf, -kInf, -kInf}, {kInf, 0, kInf}); }},
      {"hex_prism", 3, {{"h", P::Vec2, "inradius (xy), half-length (z)"}}, true, 1.f,
       "hexagonal prism along z, flat sides at y = +-h.x", SDFRAY_PRIM(HexPrism),
       [](const float* a) { return Bounds::centered({a[0] * 1.1547005f, a[0], a[1]}); }},
      {"tri_prism", 3, {{"h", P::Vec2, "size (xy), half-length (z)"}}, false, 1.f,
       "triangular prism along z (apex up, inradius h.x / 2): a bound", SDFRAY_PRIM(TriPrism),
       [](const float* a) {
         return Bounds::box({-0.8660254f * a[0], -0.5f * a[0], -a[1]}, {0.8660254f * a[0], a[0], a[1]});
       }},
      {"vertical_capsule", 3, {{"h", P::Number, "height"}, {"r", P::Number, "radius"}}, true, 1.f,
       "segment from the origin to (0, h, 0) thickened by r", SDFRAY_PRIM(VerticalCapsule),
       [](const float* a) { return Bounds::box({-a[1], -a[1], -a[1]}, {a[1], a[0] + a[1], a[1]}); }},
      {"capped_cylinder", 3, {{"h", P::Number, "half-height"}, {"r", P::Number, "radius"}}, true, 1.f,
       "cylinder along y of half-height h and radius r", SDFRAY_PRIM(CappedCylinder),
       [](const float* a) { return Bounds::centered({a[1], a[0], a[1]}); }},
      {"capped_cylinder", 3,
       {{"a", P::Vec3, "end point"}, {"b", P::Vec3, "end point"}, {"r", P::Number, "radius"}}, true, 1.f,
       "cylinder from a to b of radius r", SDFRAY_PRIM(CappedCylinderAB),
       [](const float* a) { return hull2(a, a + 3, a[6]); }},
      {"rounded_cylinder", 3,
       {{"ra", P::Number, "radius"}, {"rb", P::Number, "rounding radius"}, {"h", P::Number, "half-height"}},
       true, 1.f, "cylinder along y of radius ra and half-height h, edges rounded by rb",
       SDFRAY_PRIM(RoundedCylinder), [](const float* a) { return Bounds::centered({a[0], a[2], a[0]}); }},
      {"capped_cone", 3,
       {{"h", P::Number, "half-height"}, {"r1", P::Number, "bottom radius"}, {"r2", P::Number, "top radius"}},
       true, 1.f, "truncated cone along y, radius r1 at y = -h and r2 at y = h", SDFRAY_PRIM(CappedCone),
       [](const float* a) { float r = std::max(a[1], a[2]); return Bounds::centered({r, a[0], r}); }},
      {"capped_cone", 3,
       {{"a", P::Vec3, "end point"}, {"b", P::Vec3, "end point"}, {"ra", P::Number, "radius at a"},
        {"rb", P::Number, "radius at b"}},
       true, 1.f, "truncated cone from a (radius ra) to b (radius rb)", SDFRAY_PRIM(CappedConeAB),
       [](const float* a) { return hull2(a, a + 3, std::max(a[6], a[7])); }},
      {"solid_angle", 3, {{"angle", P::Number, "half-angle"}, {"ra", P::Number, "radius"}}, true, 1.f,
       "the part of the ball of radius ra within angle of +y", SDFRAY_PRIM(SolidAngle),
       [](const float* a) { return Bounds::centered(vec3(a[1])); }},
      {"cut_sphere", 3, {{"r", P::Number, "radius"}, {"h", P::Number, "cut height"}}, true, 1.f,
       "ball of radius r above the plane y = h", SDFRAY_PRIM(CutSphere),
       [](const float* a) { return Bounds::box({-a[0], std::max(a[1], -a[0]), -a[0]}, vec3(a[0])); }},
      {"cut_hollow_sphere", 3,
       {{"r", P::Number, "radius"}, {"h", P::Number, "cut height"}, {"t", P::Number, "half-thickness"}},
       true, 1.f, "spherical shell of radius r and half-thickness t below the plane y = h",
       SDFRAY_PRIM(CutHollowSphere),
       [](const float* a) {
         float e = a[0] + a[2];
         return Bounds::box(vec3(-e), {e, std::min(a[1], a[0]) + a[2], e});
       }},
      {"death_star", 3,
       {{"ra", P::Number, "radius"}, {"rb", P::Number, "radius of the bite"}, {"d", P::Number, "offset of the bite"}},
       true, 1.f, "ball of radius ra minus the ball of radius rb at (d, 0, 0)", SDFRAY_PRIM(DeathStar),
       [](const float* a) { return Bounds::centered(vec3(a[0])); }},
      {"round_cone", 3,
       {{"r1", P::Number, "bottom radius"}, {"r2", P::Number, "top radius"}, {"h", P::Number, "height"}},
       true, 1.f, "hull of balls of radius r1 at the origin and r2 at (0, h, 0)", SDFRAY_PRIM(RoundCone),
       [](const float* a) {
         float r = std::max(a[0], a[1]);
         return Bounds::box({-r, -a[0], -r}, {r, a[2] + a[1], r});
       }},
      {"round_cone", 3,
       {{"a", P::Vec3, "end point"}, {"b", P::Vec3, "end point"}, {"r1", P::Number, "radius at a"},
        {"r2", P::Number, "radius at b"}},
       true, 1.f, "hull of balls of radius r1 at a and r2 at b", SDFRAY_PRIM(RoundConeAB),
       [](const float* a) { return hull2(a, a + 3, std::max(a[6], a[7])); }},
      {"ellipsoid", 3, {{"r", P::Vec3, "semi-axes"}}, false, 1.f,
       "ellipsoid of semi-axes r: (length(p / r) - 1) * min(r), a 1-Lipschitz bound (exact for a sphere)",
       SDFRAY_PRIM(Ellipsoid), [](const float* a) { return Bounds::centered(v3(a)); }},
      {"vesica_segment", 3,
       {{"a", P::Vec3, "tip"}, {"b", P::Vec3, "tip"}, {"w", P::Number, "half-width"}}, true, 1.f,
       "lens of revolution with tips a and b and half-width w", SDFRAY_PRIM(VesicaSegment),
       [](const float* a) { return hull2(a, a + 3, a[6]); }},
      {"rhombus", 3,
       {{"la", P::Number, "half-diagonal along x"}, {"lb", P::Number, "half-diagonal along z"},
        {"h", P::Number, "half-thickness"}, {"ra", P::Number, "rounding radius"}},
       true, 1.f, "rhombus slab in xz, rounded by ra, half-thickness h in y", SDFRAY_PRIM(Rhombus),
       [](const float* a) { return Bounds::centered({a[0] + a[3], a[2], a[1] + a[3]}); }},
      {"octahedron", 3, {{"s", P::Number, "half-diagonal"}}, true, 1.f,
       "octahedron |x| + |y| + |z| <= s", SDFRAY_PRIM(Octahedron),
       [](const float* a) { return Bounds::centered(vec3(a[0])); }},
      {"octahedron_bound", 3, {{"s", P::Number, "half-diagonal"}}, false, 1.f,
       "octahedron |x| + |y| + |z| <= s by its face planes: a bound", SDFRAY_PRIM(OctahedronBound),
       [](const float* a) { return Bounds::centered(vec3(a[0])); }},
      {"pyramid", 3, {{"h", P::Number, "height"}}, true, 1.f,
       "square pyramid, base [-0.5, 0.5]^2 at y = 0, apex at (0, h, 0)", SDFRAY_PRIM(Pyramid),
       [](const float* a) { return Bounds::box({-0.5f, 0, -0.5f}, {0.5f, a[0], 0.5f}); }},
      {"triangle", 3,
       {{"a", P::Vec3, "corner"}, {"b", P::Vec3, "corner"}, {"c", P::Vec3, "corner"}}, true, 1.f,
       "triangle a b c (unsigned distance)", SDFRAY_PRIM(Triangle),
       [](const float* a) {
         return Bounds::box(min(v3(a), min(v3(a + 3), v3(a + 6))), max(v3(a), max(v3(a + 3), v3(a + 6))));
       }},
      {"quad", 3,
       {{"a", P::Vec3, "corner"}, {"b", P::Vec3, "corner"}, {"c", P::Vec3, "corner"}, {"d", P::Vec3, "corner"}},
       true, 1.f, "planar quadrilateral a b c d (unsigned distance)", SDFRAY_PRIM(Quad),
       [](const float* a) {
         return Bounds::box(min(min(v3(a), v3(a + 3)), min(v3(a + 6), v3(a + 9))),
                            max(max(v3(a), v3(a + 3)), max(v3(a + 6), v3(a + 9))));
       }},
  };
  defs.insert(defs.end(), cat.begin(), cat.end());
}

}  // namespace sdfray
