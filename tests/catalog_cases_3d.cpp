// The 3D catalog's verification cases: for every 3D primitive (the thesis set and the catalog),
// an expression with concrete parameters, an inside test written directly from the geometry
// (not from the formula under test), and a sampling region a little larger than the shape.
// Unsigned shapes (segment, triangle, quad) have no inside.
#include <algorithm>
#include <cmath>

#include "catalog_cases.hpp"

namespace sdfray::test {

namespace {

float len2(float x, float y) { return std::sqrt(x * x + y * y); }
float len3(vec3 p) { return std::sqrt(p.x * p.x + p.y * p.y + p.z * p.z); }
float radial(vec3 p) { return len2(p.x, p.z); }  // distance from the y axis
vec3 sub(vec3 a, vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
float dot3(vec3 a, vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
// The 2D signed "inside the convex polygon" test for counter-clockwise vertices.
bool in_convex(float x, float y, std::initializer_list<vec2> poly) {
  std::vector<vec2> v(poly);
  for (size_t i = 0; i < v.size(); ++i) {
    vec2 a = v[i], b = v[(i + 1) % v.size()];
    if ((b.x - a.x) * (y - a.y) - (b.y - a.y) * (x - a.x) < 0.f) return false;
  }
  return true;
}
// Distance from p to the segment ab.
float seg_dist(vec3 p, vec3 a, vec3 b) {
  vec3 ba = sub(b, a), pa = sub(p, a);
  float h = std::clamp(dot3(pa, ba) / dot3(ba, ba), 0.f, 1.f);
  return len3(sub(pa, {ba.x * h, ba.y * h, ba.z * h}));
}
bool never(vec3) { return false; }

}  // namespace

std::vector<CatalogCase> catalog_cases_3d() {
  const float kPi = 3.14159265358979f;
  std::vector<CatalogCase> c;
  // ---- the thesis set ----
  c.push_back({"sphere(1)", [](vec3 p) { return len3(p) <= 1.f; }, vec3(-1.5f), vec3(1.5f), {}});
  c.push_back({"box([1, 0.5, 0.75])",
               [](vec3 p) { return std::fabs(p.x) <= 1 && std::fabs(p.y) <= 0.5f && std::fabs(p.z) <= 0.75f; },
               vec3(-1.5f), vec3(1.5f), {}});
  c.push_back({"torus(1, 0.25)", [](vec3 p) { return len2(radial(p) - 1.f, p.y) <= 0.25f; },
               {-1.5f, -0.5f, -1.5f}, {1.5f, 0.5f, 1.5f}, {}});
  c.push_back({"cylinder(0.5)", [](vec3 p) { return radial(p) <= 0.5f; }, vec3(-1), vec3(1), {}});
  c.push_back({"plane([0, 1, 0], 0.25)", [](vec3 p) { return p.y + 0.25f <= 0.f; }, vec3(-1), vec3(1), {}});
  c.push_back({"capsule([0, -0.5, 0], [0.5, 0.5, 0], 0.3)",
               [](vec3 p) { return seg_dist(p, {0, -0.5f, 0}, {0.5f, 0.5f, 0}) <= 0.3f; },
               vec3(-1), vec3(1), {}});
  c.push_back({"segment([0, -0.5, 0], [0.5, 0.5, 0])", never, vec3(-1), vec3(1), {}});
  // ---- the catalog ----
  c.push_back({"round_box([1, 0.5, 0.5], 0.1)",
               [](vec3 p) {
                 // the box shrunk by r, grown by a ball of radius r
                 float dx = std::max(std::fabs(p.x) - 0.9f, 0.f), dy = std::max(std::fabs(p.y) - 0.4f, 0.f),
                       dz = std::max(std::fabs(p.z) - 0.4f, 0.f);
                 return std::fabs(p.x) <= 1 && std::fabs(p.y) <= 0.5f && std::fabs(p.z) <= 0.5f &&
                        dx * dx + dy * dy + dz * dz <= 0.01f;
               },
               {-1.3f, -0.8f, -0.8f}, {1.3f, 0.8f, 0.8f}, {}});
  c.push_back({"box_frame([1, 0.8, 0.6], 0.1)",
               [](vec3 p) {
                 float x = std::fabs(p.x), y = std::fabs(p.y), z = std::fabs(p.z);
                 if (x > 1 || y > 0.8f || z > 0.6f) return false;
                 // in a bar: near two of the three faces
                 int near = (x >= 0.8f) + (y >= 0.6f) + (z >= 0.4f);
                 return near >= 2;
               },
               {-1.3f, -1.1f, -0.9f}, {1.3f, 1.1f, 0.9f}, {}});
  c.push_back({"capped_torus(2, 1, 0.25)",  // the arc within 2 rad of +y
               [](vec3 p) {
                 // nearest point of the arc: the circle point if its angle from +y is within 2,
                 // else the nearer end
                 float ang = std::atan2(std::fabs(p.x), p.y);
                 float d;
                 if (ang <= 2.f) d = len2(len2(p.x, p.y) - 1.f, p.z);
                 else d = len3(sub({std::fabs(p.x), p.y, p.z}, {std::sin(2.f), std::cos(2.f), 0}));
                 return d <= 0.25f;
               },
               {-1.5f, -1.5f, -0.5f}, {1.5f, 1.5f, 0.5f}, {}});
  c.push_back({"link(0.5, 0.8, 0.2)",
               [](vec3 p) {
                 // a torus of radii 0.8, 0.2 in xy, cut at y = 0 and pulled apart by 2 le
                 float y = std::fabs(p.y) <= 0.5f ? 0.f : std::fabs(p.y) - 0.5f;
                 return len2(len2(p.x, y) - 0.8f, p.z) <= 0.2f;
               },
               {-1.2f, -1.7f, -0.4f}, {1.2f, 1.7f, 0.4f}, {}});
  c.push_back({"cone(0.5, 1.5)",
               [](vec3 p) { return p.y <= 0 && p.y >= -1.5f && radial(p) <= -p.y * std::tan(0.5f); },
               {-1.2f, -1.8f, -1.2f}, {1.2f, 0.4f, 1.2f}, {}});
  c.push_back({"cone_bound(0.5, 1.5)",
               [](vec3 p) { return p.y <= 0 && p.y >= -1.5f && radial(p) <= -p.y * std::tan(0.5f); },
               {-1.2f, -1.8f, -1.2f}, {1.2f, 0.4f, 1.2f}, {}});
  c.push_back({"infinite_cone(0.5)",
               [](vec3 p) { return p.y <= 0 && radial(p) <= -p.y * std::tan(0.5f); },
               {-1.5f, -2.f, -1.5f}, {1.5f, 1.f, 1.5f}, {}});
  c.push_back({"hex_prism([0.8, 0.5])",
               [kPi](vec3 p) {
                 if (std::fabs(p.z) > 0.5f) return false;
                 // inside all six sides, at normals 90 + 60 k degrees, distance 0.8
                 for (int k = 0; k < 6; ++k) {
                   float a = kPi / 2 + k * kPi / 3;
                   if (p.x * std::cos(a) + p.y * std::sin(a) > 0.8f) return false;
                 }
                 return true;
               },
               {-1.2f, -1.1f, -0.8f}, {1.2f, 1.1f, 0.8f}, {}});
  c.push_back({"tri_prism([1, 0.5])",
               [](vec3 p) {
                 const float s = 0.8660254f;  // vertices (0, 1), (-s, -0.5), (s, -0.5)
                 return std::fabs(p.z) <= 0.5f && in_convex(p.x, p.y, {{0, 1}, {-s, -0.5f}, {s, -0.5f}});
               },
               {-1.2f, -0.8f, -0.8f}, {1.2f, 1.3f, 0.8f}, {}});
  c.push_back({"vertical_capsule(1, 0.4)",
               [](vec3 p) { return seg_dist(p, {0, 0, 0}, {0, 1, 0}) <= 0.4f; },
               {-0.7f, -0.7f, -0.7f}, {0.7f, 1.7f, 0.7f}, {}});
  c.push_back({"capped_cylinder(0.8, 0.5)",
               [](vec3 p) { return std::fabs(p.y) <= 0.8f && p.x * p.x + p.z * p.z <= 0.25f; },
               {-0.8f, -1.1f, -0.8f}, {0.8f, 1.1f, 0.8f}, {}});
  c.push_back({"capped_cylinder([-0.5, -0.5, 0], [0.5, 0.7, 0.3], 0.4)",
               [](vec3 p) {
                 vec3 a{-0.5f, -0.5f, 0}, ba{1.f, 1.2f, 0.3f}, pa = sub(p, a);
                 float t = dot3(pa, ba) / dot3(ba, ba);
                 vec3 r = sub(pa, {ba.x * t, ba.y * t, ba.z * t});
                 return t >= 0 && t <= 1 && len3(r) <= 0.4f;
               },
               vec3(-1.2f), vec3(1.2f), {}});
  c.push_back({"rounded_cylinder(0.6, 0.15, 0.8)",
               [](vec3 p) {
                 // the rectangle [0, 0.6] x [-0.8, 0.8] in (radius, y) with corners rounded
                 float r = radial(p), y = std::fabs(p.y);
                 if (r > 0.6f || y > 0.8f) return false;
                 float dr = std::max(r - 0.45f, 0.f), dy = std::max(y - 0.65f, 0.f);
                 return dr * dr + dy * dy <= 0.15f * 0.15f;
               },
               {-0.9f, -1.1f, -0.9f}, {0.9f, 1.1f, 0.9f}, {}});
  c.push_back({"capped_cone(0.8, 0.6, 0.2)",
               [](vec3 p) {
                 if (std::fabs(p.y) > 0.8f) return false;
                 float t = (p.y + 0.8f) / 1.6f;
                 return radial(p) <= 0.6f + (0.2f - 0.6f) * t;
               },
               {-0.9f, -1.1f, -0.9f}, {0.9f, 1.1f, 0.9f}, {}});
  c.push_back({"capped_cone([0, -0.6, -0.2], [0.3, 0.6, 0.2], 0.5, 0.2)",
               [](vec3 p) {
                 vec3 a{0, -0.6f, -0.2f}, ba{0.3f, 1.2f, 0.4f}, pa = sub(p, a);
                 float t = dot3(pa, ba) / dot3(ba, ba);
                 vec3 r = sub(pa, {ba.x * t, ba.y * t, ba.z * t});
                 return t >= 0 && t <= 1 && len3(r) <= 0.5f + (0.2f - 0.5f) * t;
               },
               vec3(-1.1f), vec3(1.1f), {}});
  c.push_back({"solid_angle(0.7, 1)",
               [](vec3 p) { return len3(p) <= 1.f && std::atan2(radial(p), p.y) <= 0.7f; },
               vec3(-1.3f), vec3(1.3f), {}});
  c.push_back({"cut_sphere(1, 0.3)", [](vec3 p) { return len3(p) <= 1.f && p.y >= 0.3f; },
               vec3(-1.3f), vec3(1.3f), {}});
  c.push_back({"cut_sphere(1, -0.4)", [](vec3 p) { return len3(p) <= 1.f && p.y >= -0.4f; },
               vec3(-1.3f), vec3(1.3f), {}});
  c.push_back({"cut_hollow_sphere(1, 0.4, 0.1)",
               [](vec3 p) {
                 // the arc of the circle of radius 1 below y = 0.4, thickened by 0.1
                 const float h = 0.4f, w = std::sqrt(1.f - h * h);
                 float q = radial(p), d;
                 if (h * q < w * p.y) d = len2(q - w, p.y - h);  // above the rim's direction
                 else d = std::fabs(len3(p) - 1.f);
                 return d <= 0.1f;
               },
               vec3(-1.3f), vec3(1.3f), {}});
  c.push_back({"death_star(1, 0.8, 1.1)",
               [](vec3 p) { return len3(p) <= 1.f && len3(sub(p, {1.1f, 0, 0})) > 0.8f; },
               vec3(-1.3f), vec3(1.3f), {}});
  c.push_back({"round_cone(0.5, 0.2, 1)",
               [](vec3 p) {
                 // the hull of two balls: inside either ball, or inside the tangent frustum
                 float r = radial(p), y = p.y;
                 if (len2(r, y) <= 0.5f || len2(r, y - 1.f) <= 0.2f) return true;
                 const float b = 0.3f, a = std::sqrt(1.f - b * b);  // side normal (a, b)
                 // tangent points: y = 0.5 b at the bottom ball, 1 + 0.2 b at the top
                 if (y < 0.5f * b || y > 1.f + 0.2f * b) return false;
                 return r * a + y * b <= 0.5f;
               },
               {-0.8f, -0.8f, -0.8f}, {0.8f, 1.5f, 0.8f}, {}});
  c.push_back({"round_cone([-0.5, -0.3, 0], [0.5, 0.5, 0.2], 0.4, 0.15)",
               [](vec3 p) {
                 vec3 a{-0.5f, -0.3f, 0}, b{0.5f, 0.5f, 0.2f}, ba = sub(b, a), pa = sub(p, a);
                 const float r1 = 0.4f, r2 = 0.15f, l = len3(ba);
                 if (len3(pa) <= r1 || len3(sub(p, b)) <= r2) return true;
                 float y = dot3(pa, ba) / l;  // along the axis
                 vec3 rv = sub(pa, {ba.x * y / l, ba.y * y / l, ba.z * y / l});
                 float r = len3(rv);
                 const float sb = (r1 - r2) / l, ca = std::sqrt(1.f - sb * sb);
                 if (y < r1 * sb || y > l + r2 * sb) return false;
                 return r * ca + y * sb <= r1;
               },
               vec3(-1.f), vec3(1.f), {}});
  c.push_back({"ellipsoid([1, 0.6, 0.4])",
               [](vec3 p) { return square(p.x) + square(p.y / 0.6f) + square(p.z / 0.4f) <= 1.f; },
               {-1.3f, -0.9f, -0.7f}, {1.3f, 0.9f, 0.7f}, {}});
  c.push_back({"vesica_segment([0, -0.8, 0], [0.3, 0.8, 0.2], 0.3)",
               [](vec3 p) {
                 // the intersection of the balls whose spheres pass through both tips and lie
                 // w from the axis at the middle: inside the lens <=> inside the ball about
                 // every centre on the circle of radius d around the axis
                 vec3 a{0, -0.8f, 0}, b{0.3f, 0.8f, 0.2f}, ba = sub(b, a);
                 vec3 m{(a.x + b.x) / 2, (a.y + b.y) / 2, (a.z + b.z) / 2}, pm = sub(p, m);
                 float l = len3(ba), y = dot3(pm, ba) / l;
                 vec3 rv = sub(pm, {ba.x * y / l, ba.y * y / l, ba.z * y / l});
                 float r = len3(rv), h = l / 2, w = 0.3f, d = (h * h - w * w) / (2 * w);
                 // the profile: the arc of the circle centred (-d, 0) of radius d + w
                 return std::fabs(y) <= h && len2(r + d, y) <= d + w;
               },
               vec3(-1.1f), vec3(1.1f), {}});
  c.push_back({"rhombus(0.8, 0.5, 0.2, 0.1)",
               [](vec3 p) {
                 if (std::fabs(p.y) > 0.2f) return false;
                 // the rhombus |x|/0.8 + |z|/0.5 <= 1 grown by 0.1: distance to it <= 0.1
                 float x = std::fabs(p.x), z = std::fabs(p.z);
                 if (x / 0.8f + z / 0.5f <= 1.f) return true;
                 return seg_dist({x, z, 0}, {0.8f, 0, 0}, {0, 0.5f, 0}) <= 0.1f;
               },
               {-1.1f, -0.5f, -0.8f}, {1.1f, 0.5f, 0.8f}, {}});
  c.push_back({"octahedron(1)",
               [](vec3 p) { return std::fabs(p.x) + std::fabs(p.y) + std::fabs(p.z) <= 1.f; },
               vec3(-1.3f), vec3(1.3f), {}});
  c.push_back({"octahedron_bound(1)",
               [](vec3 p) { return std::fabs(p.x) + std::fabs(p.y) + std::fabs(p.z) <= 1.f; },
               vec3(-1.3f), vec3(1.3f), {}});
  c.push_back({"pyramid(1.2)",
               [](vec3 p) {
                 if (p.y < 0 || p.y > 1.2f) return false;
                 float half = 0.5f * (1.f - p.y / 1.2f);
                 return std::fabs(p.x) <= half && std::fabs(p.z) <= half;
               },
               {-0.8f, -0.3f, -0.8f}, {0.8f, 1.5f, 0.8f}, {}});
  c.push_back({"triangle([-0.6, -0.4, 0.1], [0.7, -0.2, -0.3], [0.1, 0.6, 0.4])", never,
               vec3(-1.f), vec3(1.f), {}});
  c.push_back({"quad([-0.6, -0.5, 0], [0.6, -0.5, 0.2], [0.6, 0.5, 0.2], [-0.6, 0.5, 0])", never,
               vec3(-1.f), vec3(1.f), {}});
  return c;
}

}  // namespace sdfray::test
