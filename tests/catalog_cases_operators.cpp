// Verification cases of the operators: each applied to a simple shape, with an inside test
// written from the operator's geometric meaning (not from its formula).
#include <algorithm>
#include <cmath>
#include <string>

#include "catalog_cases.hpp"

namespace sdfray::test {

namespace {

bool in_box(vec3 p, vec3 b) { return std::fabs(p.x) < b.x && std::fabs(p.y) < b.y && std::fabs(p.z) < b.z; }
bool in_box2(vec3 p, float bx, float by) { return std::fabs(p.x) < bx && std::fabs(p.y) < by; }
bool in_sphere(vec3 p, float r) { return dot(p, p) < r * r; }
vec3 rot_y(vec3 p, float a) {  // the point turned by -a about y (undoing a turn of the shape by +a)
  float c = std::cos(a), s = std::sin(a);
  return {c * p.x - s * p.z, p.y, s * p.x + c * p.z};
}
constexpr float kDeg = 3.14159265f / 180.f;
float sphere_d(vec3 p, vec3 c, float r) { return length(p - c) - r; }
float box_d(vec3 p, vec3 b) {  // the exact distance to the box of half-size b
  vec3 q = abs(p) - b;
  return length(max(q, 0.f)) + std::min(std::max(q.x, std::max(q.y, q.z)), 0.f);
}
// The smooth minimum by each kernel's definition (in double): the quadratic polynomial; the
// exponential -w ln(e^(-a/w) + e^(-b/w)), w = k / (4 ln 2); the root (a + b - sqrt((a - b)^2 + w^2)) / 2,
// w = k / 2. All three lower min(a, b) by k / 4 where a = b.
double smin_def(double a, double b, double k, const std::string& kernel) {
  if (kernel == "exp") {
    double w = k / (4 * std::log(2.0));
    return -w * std::log(std::exp(-a / w) + std::exp(-b / w));
  }
  if (kernel == "root") {
    double w = k / 2;
    return 0.5 * (a + b - std::sqrt((a - b) * (a - b) + w * w));
  }
  double h = std::max(k - std::fabs(a - b), 0.0) / k;
  return std::min(a, b) - h * h * k / 4;
}
std::string kernel_arg(const std::string& kernel) { return kernel.empty() ? "" : ", kernel: \"" + kernel + "\""; }

}  // namespace

static std::vector<CatalogCase> base_cases();

static std::vector<CatalogCase> smooth_cases() {
  std::vector<CatalogCase> c;
  for (std::string kernel : {"", "exp", "root"}) {
    const std::string kn = kernel.empty() ? "poly" : kernel;
    if (!kernel.empty())
      c.push_back({"smooth_union(sphere(0.4).translate([-0.3, 0, 0]), sphere(0.4).translate([0.3, 0, 0]), 0.2" + kernel_arg(kernel) + ")",
                   [kn](vec3 p) {
                     return smin_def(sphere_d(p, {-0.3f, 0, 0}, 0.4f), sphere_d(p, {0.3f, 0, 0}, 0.4f), 0.2, kn) < 0;
                   },
                   {-1, -1, -1}, {1, 1, 1}, {}});
    c.push_back({"smooth_intersection(sphere(0.6), box([0.4, 0.4, 0.4]), 0.2" + kernel_arg(kernel) + ")",
                 [kn](vec3 p) { return -smin_def(-sphere_d(p, {}, 0.6f), -box_d(p, vec3(0.4f)), 0.2, kn) < 0; },
                 {-1, -1, -1}, {1, 1, 1}, {}});
    c.push_back({"smooth_difference(box([0.5, 0.5, 0.5]), sphere(0.6), 0.2" + kernel_arg(kernel) + ")",
                 [kn](vec3 p) { return -smin_def(-box_d(p, vec3(0.5f)), sphere_d(p, {}, 0.6f), 0.2, kn) < 0; },
                 {-1, -1, -1}, {1, 1, 1}, {}});
  }
  return c;
}

static std::vector<CatalogCase> more_cases() {
  return {
      {"sphere(0.3).elongate([0.3, 0.2, 0.1], form: \"exact\")",
       [](vec3 p) { return length(p - clamp(p, vec3{-0.3f, -0.2f, -0.1f}, vec3{0.3f, 0.2f, 0.1f})) < 0.3f; },
       {-1, -1, -1}, {1, 1, 1}, {}},
      {"circle(0.3).elongate([0.4, 0.2], form: \"exact\")",
       [](vec3 p) { return std::hypot(p.x - std::clamp(p.x, -0.4f, 0.4f), p.y - std::clamp(p.y, -0.2f, 0.2f)) < 0.3f; },
       {-1, -1, 0}, {1, 1, 0}, {}},
      {"sphere(0.2).repeat([0.6, 0, 0])",
       [](vec3 p) {
         for (int n = -3; n <= 3; ++n)
           if (in_sphere(p - vec3{0.6f * n, 0, 0}, 0.2f)) return true;
         return false;
       },
       {-1, -0.5f, -0.5f}, {1, 0.5f, 0.5f}, {}},
      {"circle(0.2).translate([0.15, 0.1]).repeat_mirrored([1, 0])",
       [](vec3 p) {
         // Copies at every whole x, the odd ones mirrored: centres (n +- 0.15, 0.1).
         for (int n = -3; n <= 3; ++n) {
           float cx = n + (n % 2 ? -0.15f : 0.15f);
           if (std::hypot(p.x - cx, p.y - 0.1f) < 0.2f) return true;
         }
         return false;
       },
       {-1.5f, -0.6f, 0}, {1.5f, 0.6f, 0}, {}},
      {"sphere(0.5).displace(p => 0.05 * sin(10 * p.x), lipschitz: 1.5)",
       [](vec3 p) { return length(p) - 0.5f + 0.05f * std::sin(10 * p.x) < 0; }, {-1, -1, -1}, {1, 1, 1}, {}},
  };
}

std::vector<CatalogCase> catalog_cases_operators() {
  std::vector<CatalogCase> c = base_cases();
  for (auto* more : {&smooth_cases, &more_cases}) {
    std::vector<CatalogCase> m = more();
    c.insert(c.end(), m.begin(), m.end());
  }
  return c;
}

static std::vector<CatalogCase> base_cases() {
  const vec3 b{0.5f, 0.3f, 0.4f};
  return {
      {"union(sphere(0.5), box([0.3, 0.3, 0.3]).translate([0.6, 0, 0]))",
       [](vec3 p) { return in_sphere(p, 0.5f) || in_box(p - vec3{0.6f, 0, 0}, vec3(0.3f)); }, {-1, -1, -1}, {1.2f, 1, 1}, {}},
      {"intersection(sphere(0.6), box([0.4, 0.4, 0.4]))",
       [](vec3 p) { return in_sphere(p, 0.6f) && in_box(p, vec3(0.4f)); }, {-1, -1, -1}, {1, 1, 1}, {}},
      {"difference(box([0.5, 0.5, 0.5]), sphere(0.6))",
       [](vec3 p) { return in_box(p, vec3(0.5f)) && !in_sphere(p, 0.6f); }, {-1, -1, -1}, {1, 1, 1}, {}},
      {"xor(sphere(0.5), box([0.4, 0.4, 0.4]).translate([0.3, 0, 0]))",
       [](vec3 p) { return in_sphere(p, 0.5f) != in_box(p - vec3{0.3f, 0, 0}, vec3(0.4f)); }, {-1, -1, -1}, {1, 1, 1}, {}},
      {"smooth_union(sphere(0.4).translate([-0.3, 0, 0]), sphere(0.4).translate([0.3, 0, 0]), 0.2)",
       [](vec3 p) {
         // The definition: inside where the classic quadratic smooth minimum of the two
         // spheres' distances is negative.
         float a = length(p - vec3{-0.3f, 0, 0}) - 0.4f, c = length(p - vec3{0.3f, 0, 0}) - 0.4f, k = 0.2f;
         float h = std::max(k - std::fabs(a - c), 0.f) / k;
         return std::min(a, c) - h * h * k / 4 < 0;
       },
       {-1, -1, -1}, {1, 1, 1}, {}},
      {"box([0.5, 0.3, 0.4]).translate([0.2, -0.1, 0.1])",
       [b](vec3 p) { return in_box(p - vec3{0.2f, -0.1f, 0.1f}, b); }, {-1, -1, -1}, {1, 1, 1}, {}},
      {"box([0.5, 0.3, 0.4]).rotate_y(30deg)", [b](vec3 p) { return in_box(rot_y(p, 30 * kDeg), b); },
       {-1, -1, -1}, {1, 1, 1}, {}},
      {"box([0.5, 0.3, 0.4]).rotate([1, 1, 0], 40deg)",
       [b](vec3 p) {
         // Undo a turn of 40 degrees about (1, 1, 0)/sqrt(2) (Rodrigues, angle -40).
         vec3 k = normalize(vec3{1, 1, 0});
         float a = -40 * kDeg, c = std::cos(a), s = std::sin(a);
         vec3 q = p * c + cross(k, p) * s + k * (dot(k, p) * (1 - c));
         return in_box(q, b);
       },
       {-1, -1, -1}, {1, 1, 1}, {}},
      {"box([0.25, 0.15, 0.2]).scale(2)", [b](vec3 p) { return in_box(p, b); }, {-1, -1, -1}, {1, 1, 1}, {}},
      {"sphere(0.5).scale([1.6, 1, 0.8])",
       [](vec3 p) { return in_sphere(vec3{p.x / 1.6f, p.y, p.z / 0.8f}, 0.5f); }, {-1, -1, -1}, {1, 1, 1}, {}},
      {"sphere(0.3).translate([0.4, 0, 0]).mirror([1, 0, 0])",
       [](vec3 p) { return in_sphere(vec3{std::fabs(p.x) - 0.4f, p.y, p.z}, 0.3f); }, {-1, -1, -1}, {1, 1, 1}, {}},
      {"box([0.3, 0.2, 0.2]).translate([0.3, 0, 0]).reflect([1, 0, 0], 0.1)",
       [](vec3 p) { return in_box(vec3{-0.2f - p.x - 0.3f, p.y, p.z}, vec3{0.3f, 0.2f, 0.2f}); }, {-1, -1, -1}, {1, 1, 1}, {}},
      {"box([0.3, 0.6, 0.3]).twist(1.5)",
       [](vec3 p) { return in_box(rot_y(p, 1.5f * p.y), vec3{0.3f, 0.6f, 0.3f}); }, {-1, -1, -1}, {1, 1, 1}, {}},
      {"box([0.8, 0.1, 0.2]).bend(0.8)",
       [](vec3 p) {
         float a = 0.8f * p.x, c = std::cos(a), s = std::sin(a);
         return in_box(vec3{c * p.x + s * p.y, -s * p.x + c * p.y, p.z}, vec3{0.8f, 0.1f, 0.2f});
       },
       {-1, -1, -1}, {1, 1, 1}, {}},
      {"box([0.4, 0.2, 0.3]).round(0.1)",
       [](vec3 p) {
         vec3 q = max(abs(p) - vec3{0.4f, 0.2f, 0.3f}, 0.f);
         return dot(q, q) < 0.01f;
       },
       {-1, -1, -1}, {1, 1, 1}, {}},
      {"sphere(0.6).onion(0.1)", [](vec3 p) { return std::fabs(length(p) - 0.6f) < 0.1f; }, {-1, -1, -1}, {1, 1, 1}, {}},
      {"sphere(0.3).elongate([0.3, 0, 0.1])",
       [](vec3 p) {
         vec3 q = p - clamp(p, vec3{-0.3f, 0, -0.1f}, vec3{0.3f, 0, 0.1f});
         return in_sphere(q, 0.3f);
       },
       {-1, -1, -1}, {1, 1, 1}, {}},
      {"sphere(0.2).repeat([0.6, 0, 0], [1, 0, 0])",
       [](vec3 p) { return in_sphere(p, 0.2f) || in_sphere(p - vec3{0.6f, 0, 0}, 0.2f) || in_sphere(p + vec3{0.6f, 0, 0}, 0.2f); },
       {-1, -0.5f, -0.5f}, {1, 0.5f, 0.5f}, {}},
      {"sphere(0.15).translate([0.5, 0, 0]).repeat_polar(6)",
       [](vec3 p) {
         for (int k = 0; k < 6; ++k) {
           float a = k * 60 * kDeg;
           if (in_sphere(p - vec3{0.5f * std::cos(a), 0, 0.5f * std::sin(a)}, 0.15f)) return true;
         }
         return false;
       },
       {-1, -0.5f, -1}, {1, 0.5f, 1}, {}},
      {"circle(0.4).extrude(0.3)",
       [](vec3 p) { return p.x * p.x + p.y * p.y < 0.16f && std::fabs(p.z) < 0.3f; }, {-1, -1, -1}, {1, 1, 1}, {}},
      {"circle(0.2).revolve(0.5)",
       [](vec3 p) {
         float q = std::sqrt(p.x * p.x + p.z * p.z) - 0.5f;
         return q * q + p.y * p.y < 0.04f;
       },
       {-1, -1, -1}, {1, 1, 1}, {}},
      {"box([0.6, 0.3]).rotate(30deg)",
       [](vec3 p) {
         float c = std::cos(-30 * kDeg), s = std::sin(-30 * kDeg);
         return in_box2(vec3{c * p.x - s * p.y, s * p.x + c * p.y, 0}, 0.6f, 0.3f);
       },
       {-1, -1, 0}, {1, 1, 0}, {}},
      {"circle(0.3).translate([0.2, 0.1]) | box([0.2, 0.5])",
       [](vec3 p) { return (p.x - 0.2f) * (p.x - 0.2f) + (p.y - 0.1f) * (p.y - 0.1f) < 0.09f || in_box2(p, 0.2f, 0.5f); },
       {-1, -1, 0}, {1, 1, 0}, {}},
      {"segment([-0.2, -0.2], [0.3, 0.4]).reflect([0.2, 0.2], [0, 0.1]).round(0.05)",
       [](vec3 p) {
         // Mirror p across the line through (0.2, 0.2) and (0, 0.1), then test the distance to
         // the segment against the rounding radius.
         vec2 a{0.2f, 0.2f}, d = normalize(vec2{0, 0.1f} - a), q{p.x, p.y};
         vec2 m = (a + d * dot(q - a, d)) * 2.f - q;
         vec2 s0{-0.2f, -0.2f}, s1{0.3f, 0.4f};
         float t = std::clamp(dot(m - s0, s1 - s0) / dot(s1 - s0, s1 - s0), 0.f, 1.f);
         return length(m - (s0 + (s1 - s0) * t)) < 0.05f;
       },
       {-1, -1, 0}, {1, 1, 0}, {}},
  };
}

}  // namespace sdfray::test
