// The 2D catalog's verification cases: an expression, an inside test written from the
// geometry (not from the formula), and a sampling region a little larger than the shape.
#include <cmath>
#include <functional>
#include <vector>

#include "catalog_cases.hpp"

namespace sdfray::test {

namespace {

using Pts = std::vector<vec2>;

// Crossing-number point-in-polygon test.
bool in_poly(const Pts& v, vec2 p) {
  bool in = false;
  for (size_t i = 0, j = v.size() - 1; i < v.size(); j = i++) {
    if ((v[i].y > p.y) != (v[j].y > p.y)) {
      float x = v[j].x + (p.y - v[j].y) * (v[i].x - v[j].x) / (v[i].y - v[j].y);
      if (p.x < x) in = !in;
    }
  }
  return in;
}
float dseg(vec2 p, vec2 a, vec2 b) {
  vec2 w = b - a, v = p - a;
  float t = std::fmin(std::fmax((v.x * w.x + v.y * w.y) / (w.x * w.x + w.y * w.y), 0.f), 1.f);
  return std::hypot(v.x - w.x * t, v.y - w.y * t);
}
float len(vec2 p) { return std::hypot(p.x, p.y); }
// Regular n-gon of apothem r with an edge normal along +y (rotated by rot radians).
bool in_ngon(vec2 p, int n, float r, float rot = 0.f) {
  for (int k = 0; k < n; ++k) {
    float an = 0.5f * kPi + rot + kTau * k / n;
    if (p.x * std::cos(an) + p.y * std::sin(an) > r) return false;
  }
  return true;
}
// Star polygon: n tips at radius r (first on +y), inner vertices at radius ri.
Pts star_pts(int n, float r, float ri) {
  Pts v;
  for (int k = 0; k < 2 * n; ++k) {
    float an = 0.5f * kPi + kPi * k / n, rr = (k % 2) ? ri : r;
    v.push_back({rr * std::cos(an), rr * std::sin(an)});
  }
  return v;
}
// Angle of p from the +y axis, in [0, pi].
float from_y(vec2 p) { return std::atan2(std::fabs(p.x), p.y); }
vec2 V(vec3 p) { return {p.x, p.y}; }
CatalogCase mk(std::string e, std::function<bool(vec2)> in, float hx, float hy, float cx = 0, float cy = 0) {
  return {std::move(e), [in](vec3 p) { return in(V(p)); }, {cx - hx, cy - hy, 0}, {cx + hx, cy + hy, 0}, nullptr};
}

}  // namespace

std::vector<CatalogCase> catalog_cases_2d() {
  std::vector<CatalogCase> c;
  // The thesis set.
  c.push_back(mk("circle(1)", [](vec2 p) { return len(p) < 1; }, 1.5f, 1.5f));
  c.push_back(mk("box([1, 0.5])", [](vec2 p) { return std::fabs(p.x) < 1 && std::fabs(p.y) < 0.5f; }, 1.5f, 1.f));
  c.push_back(mk("segment([-1, -0.5], [1, 0.5])", [](vec2) { return false; }, 1.5f, 1.f));
  // Catalog.
  c.push_back(mk("rounded_box([1, 0.6], [0.1, 0.2, 0.3, 0.5])", [](vec2 p) {
    float r = p.x > 0 ? (p.y > 0 ? 0.1f : 0.2f) : (p.y > 0 ? 0.3f : 0.5f);
    vec2 q{std::fabs(p.x), std::fabs(p.y)};
    if (q.x > 1 || q.y > 0.6f) return false;
    if (q.x > 1 - r && q.y > 0.6f - r) return len(q - vec2{1 - r, 0.6f - r}) < r;
    return true;
  }, 1.4f, 1.f));
  c.push_back(mk("chamfer_box([1, 0.6], 0.2)", [](vec2 p) {
    vec2 q{std::fabs(p.x), std::fabs(p.y)};
    return q.x < 1 && q.y < 0.6f && q.x + q.y < 1.6f - 0.2f;
  }, 1.4f, 1.f));
  c.push_back(mk("oriented_box([-0.8, -0.4], [0.7, 0.5], 0.4)", [](vec2 p) {
    vec2 a{-0.8f, -0.4f}, b{0.7f, 0.5f}, d = b - a;
    float l = len(d);
    vec2 u = d * (1 / l), n{-u.y, u.x}, w = p - (a + b) * 0.5f;
    return std::fabs(w.x * u.x + w.y * u.y) < 0.5f * l && std::fabs(w.x * n.x + w.y * n.y) < 0.2f;
  }, 1.4f, 1.f));
  c.push_back(mk("rhombus([1, 0.6])", [](vec2 p) { return std::fabs(p.x) / 1 + std::fabs(p.y) / 0.6f < 1; }, 1.4f, 1.f));
  c.push_back(mk("trapezoid(1, 0.4, 0.6)", [](vec2 p) { return in_poly({{-1, -0.6f}, {1, -0.6f}, {0.4f, 0.6f}, {-0.4f, 0.6f}}, p); }, 1.4f, 1.f));
  c.push_back(mk("parallelogram(0.7, 0.5, 0.3)", [](vec2 p) { return in_poly({{-1, -0.5f}, {0.4f, -0.5f}, {1, 0.5f}, {-0.4f, 0.5f}}, p); }, 1.4f, 1.f));
  c.push_back(mk("equilateral_triangle(1)", [](vec2 p) {
    float s = std::sqrt(3.f);
    return in_poly({{-1, -1 / s}, {1, -1 / s}, {0, 2 / s}}, p);
  }, 1.4f, 1.5f));
  c.push_back(mk("isosceles_triangle([0.6, 1.2])", [](vec2 p) { return in_poly({{0, 0}, {0.6f, 1.2f}, {-0.6f, 1.2f}}, p); }, 1.f, 1.f, 0, 0.6f));
  c.push_back(mk("triangle([-0.9, -0.6], [0.8, -0.3], [0.1, 0.9])", [](vec2 p) { return in_poly({{-0.9f, -0.6f}, {0.8f, -0.3f}, {0.1f, 0.9f}}, p); }, 1.3f, 1.3f));
  c.push_back(mk("uneven_capsule(0.5, 0.25, 1)", [](vec2 p) {
    if (len(p) < 0.5f || len(p - vec2{0, 1}) < 0.25f) return true;
    // the hull: tangent lines; convex hull of the two discs
    float b = 0.25f, a = std::sqrt(1 - b * b);  // (r1 - r2) / h
    vec2 q{std::fabs(p.x), p.y};
    float k = -b * q.x + a * q.y;  // position along the tangent
    return k >= 0 && k <= a * 1 && a * q.x + b * q.y < 0.5f;
  }, 0.9f, 1.f, 0, 0.4f));
  c.push_back(mk("pentagon(0.8)", [](vec2 p) { return in_ngon(p, 5, 0.8f); }, 1.3f, 1.3f));
  c.push_back(mk("hexagon(0.8)", [](vec2 p) { return in_ngon(p, 6, 0.8f); }, 1.3f, 1.3f));
  c.push_back(mk("octagon(0.8)", [](vec2 p) { return in_ngon(p, 8, 0.8f); }, 1.3f, 1.3f));
  c.push_back(mk("hexagram(0.5)", [](vec2 p) { return in_ngon(p, 3, 0.5f) || in_ngon(p, 3, 0.5f, kPi); }, 1.2f, 1.2f));
  c.push_back(mk("star5(1, 0.45)", [](vec2 p) { return in_poly(star_pts(5, 1, 0.45f), p); }, 1.3f, 1.3f));
  c.push_back(mk("star(1, 6, 3)", [](vec2 p) {
    float an = kPi / 6, en = kPi / 3, ri = std::sin(en - an) / std::sin(en);
    return in_poly(star_pts(6, 1, ri), p);
  }, 1.3f, 1.3f));
  c.push_back(mk("pie(1, 1)", [](vec2 p) { return len(p) < 1 && from_y(p) < 1; }, 1.3f, 1.3f));
  c.push_back(mk("cut_disk(1, 0.3)", [](vec2 p) { return len(p) < 1 && p.y > 0.3f; }, 1.3f, 1.3f));
  c.push_back(mk("arc(2, 0.8, 0.15)", [](vec2 p) {
    vec2 e{0.8f * std::sin(2.f), 0.8f * std::cos(2.f)};
    return (from_y(p) < 2 && std::fabs(len(p) - 0.8f) < 0.15f) || len(vec2{std::fabs(p.x), p.y} - e) < 0.15f;
  }, 1.2f, 1.2f));
  c.push_back(mk("ring(2, 0.8, 0.3)", [](vec2 p) { return from_y(p) < 2 && std::fabs(len(p) - 0.8f) < 0.15f; }, 1.2f, 1.2f));
  c.push_back(mk("vesica(1, 0.6)", [](vec2 p) { return len(p - vec2{0.6f, 0}) < 1 && len(p + vec2{0.6f, 0}) < 1; }, 0.8f, 1.2f));
  c.push_back(mk("oriented_vesica([-0.6, -0.5], [0.7, 0.6], 0.3)", [](vec2 p) {
    vec2 a{-0.6f, -0.5f}, b{0.7f, 0.6f};
    float r = 0.5f * len(b - a), w = 0.3f, d = 0.5f * (r * r - w * w) / w;
    vec2 u = (b - a) * (1 / (2 * r)), n{-u.y, u.x}, m = (a + b) * 0.5f;
    // the two discs of radius d + w centred at +-d along the normal
    return len(p - (m + n * d)) < d + w && len(p - (m - n * d)) < d + w;
  }, 1.2f, 1.2f));
  c.push_back(mk("moon(0.5, 1, 0.8)", [](vec2 p) { return len(p) < 1 && len(p - vec2{0.5f, 0}) > 0.8f; }, 1.3f, 1.3f));
  c.push_back(mk("rounded_cross(0.7)", [](vec2 p) {
    float h = 0.7f, k = 0.5f * (h + 1 / h), x = std::fabs(p.x), y = std::fabs(p.y);
    return x < 1 && y < k - std::sqrt(k * k - (1 - x) * (1 - x));
  }, 1.3f, 1.f));
  c.push_back(mk("egg(0.8, 0.1)", [](vec2 p) {
    // the rounding by rb of: the lower half-disc r, and the lens cut by circles of radius 2r
    // centred at (-+r, 0); inside within rb of that set.
    const float r = 0.7f, rb = 0.1f, k = std::sqrt(3.f);
    vec2 q{std::fabs(p.x), p.y};
    if (q.y < 0) return len(q) < r + rb;
    if (q.y > k * (q.x + r)) return len(q - vec2{0, k * r}) < rb;
    return len(q + vec2{r, 0}) < 2 * r + rb;
  }, 1.1f, 1.3f, 0, 0.4f));
  c.push_back(mk("heart()", [](vec2 p) {
    float x = std::fabs(p.x), y = p.y;
    if (x + y > 1) return len(vec2{x - 0.25f, y - 0.75f}) < std::sqrt(2.f) / 4;
    return x < y;
  }, 0.9f, 0.8f, 0, 0.5f));
  c.push_back(mk("cross_2d([1, 0.3], 0)", [](vec2 p) {
    float x = std::fabs(p.x), y = std::fabs(p.y);
    return (x < 1 && y < 0.3f) || (x < 0.3f && y < 1);
  }, 1.3f, 1.3f));
  c.push_back(mk("rounded_x(1.2, 0.15)", [](vec2 p) {
    return dseg(p, {-0.6f, -0.6f}, {0.6f, 0.6f}) < 0.15f || dseg(p, {-0.6f, 0.6f}, {0.6f, -0.6f}) < 0.15f;
  }, 1.f, 1.f));
  c.push_back(mk("polygon([[-1, -0.8], [1, -0.6], [0.2, 0], [0.9, 0.8], [-0.7, 0.5]])", [](vec2 p) {
    return in_poly({{-1, -0.8f}, {1, -0.6f}, {0.2f, 0}, {0.9f, 0.8f}, {-0.7f, 0.5f}}, p);
  }, 1.3f, 1.2f));
  c.push_back(mk("ellipse([1, 0.5])", [](vec2 p) { return p.x * p.x + 4 * p.y * p.y < 1; }, 1.3f, 0.9f));
  c.push_back(mk("parabola(1)", [](vec2 p) { return p.y > p.x * p.x; }, 1.f, 1.f, 0, 0.5f));
  c.back().surface = [] {  // the curve well beyond the sampling region
    std::vector<vec3> s;
    for (int i = -30000; i <= 30000; ++i) s.push_back({i * 1e-4f, i * 1e-4f * i * 1e-4f, 0});
    return s;
  };
  c.push_back(mk("parabola_segment(1, 0.8)", [](vec2 p) { return p.y > 0 && p.y < 0.8f * (1 - p.x * p.x); }, 1.3f, 0.7f, 0, 0.4f));
  c.push_back(mk("bezier([-1, -0.5], [0.2, 1.5], [1, -0.3])", [](vec2) { return false; }, 1.3f, 1.2f, 0, 0.3f));
  c.push_back(mk("blobby_cross(0.2)", [](vec2 p) {
    float x = std::fabs(p.x), y = std::fabs(p.y), u = std::fabs(x - y) / std::sqrt(2.f), v = (1 - x - y) / std::sqrt(2.f);
    return u < 1 / std::sqrt(2.f) && v > 0.2f * (1 - 2 * u * u);
  }, 1.3f, 1.3f));
  c.push_back(mk("tunnel([0.5, 0.8])", [](vec2 p) {
    return p.y > 0 ? len(p) < 0.5f : (std::fabs(p.x) < 0.5f && p.y > -0.8f);
  }, 0.9f, 1.f, 0, -0.15f));
  c.push_back(mk("circle_wave(0.5, 0.5)", [](vec2) { return false; }, 2.f, 1.f));
  c.back().surface = [] {  // arcs up about (4n cx + 2cx, 0) and down about (4n cx, 2cy), |angle| <= tb'
    const float tb = 5 * kPi / 12, ra = 0.5f, cx = ra * std::sin(tb), cy = ra * std::cos(tb);
    std::vector<vec3> s;
    for (int n = -3; n <= 3; ++n)
      for (int i = -2000; i <= 2000; ++i) {
        float t = tb * i / 2000.f;
        s.push_back({4 * n * cx + 2 * cx + ra * std::sin(t), ra * std::cos(t), 0});
        s.push_back({4 * n * cx + ra * std::sin(t), 2 * cy - ra * std::cos(t), 0});
      }
    return s;
  };
  c.push_back(mk("horseshoe(1.2, 0.6, [0.5, 0.12])", [](vec2 p) {
    const float a = 1.2f, r = 0.6f, wx = 0.5f, wy = 0.12f;
    vec2 q{std::fabs(p.x), p.y};
    if (from_y(q) <= a && std::fabs(len(q) - r) < wy) return true;
    vec2 e{std::sin(a), std::cos(a)}, t{std::cos(a), -std::sin(a)};  // end direction, tangent
    float s = q.x * t.x + q.y * t.y, n = q.x * e.x + q.y * e.y;
    return s >= 0 && s < wx && std::fabs(n - r) < wy;
  }, 1.2f, 1.1f));
  c.push_back(mk("quadratic_circle()", [](vec2 p) {
    // Each quadrant's arc: |x| + |y| + (|x| - |y|)^2 / 2 = 1.5.
    float x = std::fabs(p.x), y = std::fabs(p.y);
    return x + y + 0.5f * (x - y) * (x - y) < 1.5f;
  }, 1.3f, 1.3f));
  c.push_back(mk("hyperbola(0.5, 0.8)", [](vec2 p) { return p.x * p.x - p.y * p.y > 1 && std::fabs(p.y) < 0.8f; }, 2.f, 1.2f));
  c.push_back(mk("cool_s()", [](vec2 p) {
    // The silhouette: a hexagon 0.8 wide with peaks at (0, +-1), notched at (+-0.2, 0).
    return in_poly({{0, 1}, {-0.4f, 0.6f}, {-0.4f, 0.2f}, {-0.2f, 0}, {-0.4f, -0.2f}, {-0.4f, -0.6f}, {0, -1},
                    {0.4f, -0.6f}, {0.4f, -0.2f}, {0.2f, 0}, {0.4f, 0.2f}, {0.4f, 0.6f}}, p);
  }, 0.8f, 1.3f));
  c.push_back(mk("stairs([0.4, 0.3], 4)", [](vec2 p) {
    // under the step profile: 0 < y < 0.3 * (floor(x / 0.4) + 1) for 0 < x < 1.6
    return p.x > 0 && p.x < 1.6f && p.y > 0 && p.y < 0.3f * (std::floor(p.x / 0.4f) + 1);
  }, 1.1f, 0.9f, 0.8f, 0.6f));
  return c;
}

}  // namespace sdfray::test
