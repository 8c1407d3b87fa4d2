// The catalog's verification harness: every case of catalog_cases_{2d,3d}.cpp, checked at
// thousands of points:
//  (a) sign: f < 0 exactly where the case's independent `inside` test says so (points within
//      `band` of the surface are skipped: there the float result may go either way);
//  (b) exact shapes: |f| agrees with the brute-force distance to a densely sampled surface within
//      1.5 grid steps, and |grad f| is within 1e-3 of 1 at smooth points (off the medial axis);
//  (c) other shapes: |f| / L never exceeds the brute-force distance beyond that tolerance, L the
//      Lipschitz bound (for L = 1 the field is a bound; above 1 it may over-estimate by L at most,
//      which is what relaxation "auto" relies on);
//  (d) Lipschitz: |f(p) - f(q)| <= L |p - q| on sampled pairs, L the registry's constant.
// The summary is printed; SDFRAY_SHAPES_REPORT=FILE also writes it as JSON for docs/shapes.md.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <random>

#include "catalog_cases.hpp"
#include "sdfray/eval/gradient.hpp"
#include "sdfray/eval/point.hpp"
#include "sdfray/math/bounds.hpp"
#include "sdfray/render/render.hpp"

#include <filesystem>
#include <fmt/format.h>
#include "sdfray/lang/evaluate.hpp"

namespace sdfray {
namespace {

using test::CatalogCase;

struct CaseResult {
  std::string name, expr, signature, summary, picture;
  bool primitive = false;
  vec3 lo, hi;
  int dim = 3;
  bool exact = false, signed_field = true;
  float lipschitz = 1;
  int sign_points = 0, sign_errors = 0;
  int distance_points = 0;
  double max_distance_error = 0;  // exact: max | |f| - d |; bound: max (|f| - d)
  double tolerance = 0;
  int gradient_points = 0;
  double max_gradient_error = 0;  // max | |grad f| - 1 | over smooth points
  double max_ratio = 0;           // max |f(p) - f(q)| / |p - q|
};

std::vector<CaseResult>& results() {
  static std::vector<CaseResult> r;
  return r;
}

// The shape's picture for docs/shapes.md, rendered at 160 x 120 and compared with the stored
// one (the pictures double as golden images: mean difference <= 0.5 levels, at most 0.5 % of
// the channels off by more than 16). SDFRAY_UPDATE_GOLDEN=1 writes them instead.
// The name: the expression's letters and digits, cut at 48 characters; a cut name ends in
// the expression's FNV-1a hash, so that long expressions differing late (a kernel) stay apart.
std::string picture_name(const CatalogCase& c) {
  std::string s;
  bool cut = false;
  for (char ch : c.expr) {
    if (std::isalnum(static_cast<unsigned char>(ch))) s += ch;
    else if (!s.empty() && s.back() != '_') s += '_';
    if (s.size() > 48) {
      cut = true;
      break;
    }
  }
  while (!s.empty() && s.back() == '_') s.pop_back();
  if (cut) {
    uint32_t h = 2166136261u;
    for (char ch : c.expr) h = (h ^ static_cast<unsigned char>(ch)) * 16777619u;
    s += fmt::format("_{:08x}", h);
  }
  return s;
}

std::string picture_scene(const CatalogCase& c, int dim, bool signed_field, const Bounds& shape_bounds) {
  // Frame the shape: its bounds where finite, within the case's region.
  Bounds b = shape_bounds.expanded(0.05f).intersect({c.lo, c.hi});
  for (int k = 0; k < 3; ++k)
    if (!(b.lo[k] <= b.hi[k])) b = {c.lo, c.hi};
  {
    // Leave room around the shape, and never frame less than a third of the region.
    vec3 m = (b.lo + b.hi) * 0.5f, e = max((b.hi - b.lo) * 0.65f, (c.hi - c.lo) * (1.f / 6.f));
    b = {m - e, m + e};
  }
  vec3 lo = b.lo, hi = b.hi, mid = (lo + hi) * 0.5f, ext = hi - lo;
  std::string expr = c.expr;
  float size = std::max({ext.x, ext.y, ext.z});
  if (!signed_field) expr = "(" + expr + ").round(" + std::to_string(0.015f * size) + ")";
  if (dim == 2) {
    float view = std::max(ext.y, ext.x * 0.75f);
    return fmt::format("render {{ width: 160, height: 120 }}\nview {{ center: [{}, {}], size: {} }}\nscene = {};\n",
                       mid.x, mid.y, view, expr);
  }
  vec3 dir = normalize(vec3{0.55f, 0.45f, -1.f});
  float r = 0.5f * length(ext);
  vec3 eye = mid + dir * (r / std::tan(20.f * 3.14159265f / 180.f));
  return fmt::format(
      "render {{ width: 160, height: 120, background: [0.12, 0.12, 0.16] }}\n"
      "camera {{ eye: [{}, {}, {}], target: [{}, {}, {}], fov: 40deg }}\n"
      "light {{ position: [{}, {}, {}] }}\nlight {{ position: [{}, {}, {}], intensity: 0.3 }}\n"
      "scene = {};\n",
      eye.x, eye.y, eye.z, mid.x, mid.y, mid.z, mid.x + 3 * r, mid.y + 6 * r, mid.z - 4 * r, mid.x - 5 * r,
      mid.y + 2 * r, mid.z - 2 * r, expr);
}

void check_picture(const CatalogCase& c, const CaseResult& res, const Bounds& bounds) {
  LoadResult lr = load_scene_text(c.expr, picture_scene(c, res.dim, res.signed_field, bounds));
  ASSERT_TRUE(lr) << lr.error->format();
  RenderOptions opts;
  opts.threads = 2;
  RenderResult rr = render(*lr.scene, opts);
  const std::filesystem::path path =
      std::filesystem::path(SDFRAY_SOURCE_DIR) / "docs" / "shapes" / (picture_name(c) + ".png");
  if (std::getenv("SDFRAY_UPDATE_GOLDEN")) {
    std::filesystem::create_directories(path.parent_path());
    ASSERT_FALSE(write_image(path.string(), rr.image, lr.scene->render.gamma));
    return;
  }
  std::string err;
  auto ref = read_png8(path.string(), &err);
  ASSERT_TRUE(ref) << err << " (regenerate with docs/make_shapes.sh)";
  ASSERT_EQ(ref->rgb.size(), rr.image.rgb.size());
  double sum = 0;
  size_t big = 0;
  for (size_t i = 0; i < ref->rgb.size(); ++i) {
    int d = std::abs(int(ref->rgb[i]) - int(rr.image.rgb[i]));
    sum += d;
    big += d > 16;
  }
  EXPECT_LE(sum / ref->rgb.size(), 0.5) << c.expr;
  EXPECT_LE(big, ref->rgb.size() / 200) << c.expr;
}

class Catalog : public ::testing::TestWithParam<CatalogCase> {};

TEST_P(Catalog, ClaimsHold) {
  const CatalogCase& c = GetParam();
  LoadResult lr = load_shape_expression(c.expr);
  ASSERT_TRUE(lr) << lr.error->format();
  const Shape& shape = *lr.scene->shape;
  Tape tape = lower(shape);
  PointEvaluator pe(tape);
  GradientEvaluator ge(tape);
  // The claims under test: the registry's for a primitive, the composed ones for an operator.
  const int dim = shape.dim;
  CaseResult res;
  res.name = shape.kind == NodeKind::Primitive ? std::string(shape.prim->name) : std::string(node_kind_name(shape.kind));
  res.signature = shape.kind == NodeKind::Primitive ? shape.prim->signature() : c.expr;
  res.summary = shape.kind == NodeKind::Primitive ? std::string(shape.prim->summary) : "";
  res.expr = c.expr;
  res.primitive = shape.kind == NodeKind::Primitive;
  res.dim = dim;
  res.exact = shape.exact;
  res.lipschitz = shape.lipschitz;
  res.lo = c.lo;
  res.hi = c.hi;
  res.picture = picture_name(c);
  ASSERT_GT(res.lipschitz, 0.f) << c.expr << ": no Lipschitz bound is known";
  vec3 lo = c.lo, hi = c.hi;
  if (dim == 2) lo.z = hi.z = 0.f;
  const float size = std::max({hi.x - lo.x, hi.y - lo.y, dim == 3 ? hi.z - lo.z : 0.f});
  std::mt19937 rng(std::hash<std::string>{}(c.expr) & 0xffffffffu);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  auto random_point = [&] {
    vec3 p;
    for (int k = 0; k < 3; ++k) p[k] = lo[k] + (hi[k] - lo[k]) * u(rng);
    return p;
  };
  auto f = [&](vec3 p) { return pe.eval(p); };

  // The surface, sampled: bisection on every grid edge whose ends differ in sign, plus grid
  // points within half a step of the zero set (for unsigned shapes, which never change sign).
  const int n = dim == 2 ? 320 : 48;
  const vec3 step{(hi.x - lo.x) / n, (hi.y - lo.y) / n, dim == 3 ? (hi.z - lo.z) / n : 0.f};
  const float h = std::max({step.x, step.y, step.z});
  std::vector<vec3> surface;
  if (c.surface) surface = c.surface();
  auto grid = [&](int i, int j, int k) { return lo + vec3{i * step.x, j * step.y, k * step.z}; };
  const int nz = dim == 3 ? n : 0;
  std::vector<float> values(size_t(n + 1) * (n + 1) * (nz + 1));
  auto at = [&](int i, int j, int k) -> float& { return values[(size_t(k) * (n + 1) + j) * (n + 1) + i]; };
  for (int k = 0; k <= nz; ++k)
    for (int j = 0; j <= n; ++j)
      for (int i = 0; i <= n; ++i) at(i, j, k) = f(grid(i, j, k));
  bool any_negative = false;
  for (float v : values) any_negative = any_negative || v < 0.f;
  res.signed_field = any_negative;
  for (int k = 0; k <= nz; ++k)
    for (int j = 0; j <= n; ++j)
      for (int i = 0; i <= n; ++i) {
        float v = at(i, j, k);
        if (std::fabs(v) < 0.5f * h) surface.push_back(grid(i, j, k));
        const int di[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
        for (int e = 0; e < dim; ++e) {
          int i2 = i + di[e][0], j2 = j + di[e][1], k2 = k + di[e][2];
          if (i2 > n || j2 > n || k2 > nz) continue;
          float w = at(i2, j2, k2);
          if ((v < 0.f) == (w < 0.f)) continue;
          vec3 a = grid(i, j, k), b = grid(i2, j2, k2);
          float fa = v;
          for (int it = 0; it < 24; ++it) {
            vec3 m = (a + b) * 0.5f;
            float fm = f(m);
            if ((fm < 0.f) == (fa < 0.f)) a = m, fa = fm;
            else b = m;
          }
          surface.push_back((a + b) * 0.5f);
        }
      }
  ASSERT_FALSE(surface.empty()) << c.expr << ": no surface found in the sampling region";

  // (a) Sign.
  const float band = 1e-4f * size;
  for (int i = 0; i < 4000; ++i) {
    vec3 p = random_point();
    float v = f(p);
    if (std::fabs(v) < band) continue;
    ++res.sign_points;
    bool inside = c.inside(p);
    if (!res.signed_field) {
      res.sign_errors += v < 0.f || inside;
    } else {
      res.sign_errors += (v < 0.f) != inside;
    }
  }
  EXPECT_EQ(res.sign_errors, 0) << c.expr << ": sign disagrees with the inside test";

  // (b), (c) Distance against brute force, at points not too far from the surface.
  res.tolerance = 1.5 * h;
  for (int i = 0; i < 300; ++i) {
    vec3 p = random_point();
    float v = f(p);
    double d = 1e30;
    for (const vec3& s : surface) d = std::min(d, double(length(p - s)));
    ++res.distance_points;
    double err = res.exact ? std::fabs(std::fabs(v) - d) : std::fabs(v) / res.lipschitz - d;
    res.max_distance_error = std::max(res.max_distance_error, err);
    if (res.exact)
      EXPECT_LE(err, res.tolerance) << c.expr << " at (" << p.x << ", " << p.y << ", " << p.z << "): f = " << v << ", brute force " << d;
    else
      EXPECT_LE(err, res.tolerance) << c.expr << " over-estimates at (" << p.x << ", " << p.y << ", " << p.z << "): f = " << v << ", brute force " << d;
  }
  if (res.exact) {
    // |grad f| = 1 where the field is smooth: the gradient agrees with central differences at
    // two step sizes (which fails on the medial axis and on creases).
    for (int i = 0; i < 2000; ++i) {
      vec3 p = random_point();
      Dual g = ge.eval(p);
      bool smooth = std::fabs(g.v) > 4e-3f * size;
      for (float e : {1e-3f * size, 2e-3f * size}) {
        for (int k = 0; k < dim && smooth; ++k) {
          vec3 a = p, b = p;
          a[k] += e;
          b[k] -= e;
          smooth = std::fabs((f(a) - f(b)) / (2 * e) - g.d[k]) < 2e-3f;
        }
      }
      if (!smooth) continue;
      ++res.gradient_points;
      res.max_gradient_error = std::max(res.max_gradient_error, std::fabs(double(length(g.d)) - 1.0));
    }
    EXPECT_LE(res.max_gradient_error, 1e-3) << c.expr << ": |grad f| is not 1 off the medial axis";
  }
  // (d) Lipschitz on pairs, near and far, within the shape's bounds (where a twist's or a bend's
  // bound is claimed: it grows with the distance from the axis).
  Bounds pair_region = shape.bounds.expanded(0.05f * size).intersect({lo, hi});
  if (dim == 2) pair_region.lo.z = pair_region.hi.z = 0.f;
  // A twist's or bend's bound is claimed within the radius of its shape about its axis.
  float axis_radius = Bounds::kInf;
  if (shape.kind == NodeKind::Twist) axis_radius = shape.children[0]->bounds.radius_about_y();
  if (shape.kind == NodeKind::Bend) axis_radius = shape.children[0]->bounds.radius_about_z();
  auto random_pair_point = [&] {
    for (;;) {
      vec3 p;
      for (int k = 0; k < 3; ++k) p[k] = pair_region.lo[k] + (pair_region.hi[k] - pair_region.lo[k]) * u(rng);
      float r = shape.kind == NodeKind::Bend ? std::hypot(p.x, p.y) : std::hypot(p.x, p.z);
      if (r <= axis_radius) return p;
    }
  };
  for (int i = 0; i < 4000; ++i) {
    vec3 p = random_pair_point(), q;
    if (i % 2) {
      q = random_pair_point();
    } else {
      vec3 d{u(rng) - 0.5f, u(rng) - 0.5f, dim == 3 ? u(rng) - 0.5f : 0.f};
      q = p + d * (0.02f * size);
      if (shape.kind == NodeKind::Twist && std::hypot(q.x, q.z) > axis_radius) continue;
      if (shape.kind == NodeKind::Bend && std::hypot(q.x, q.y) > axis_radius) continue;
    }
    float dist = length(p - q);
    if (dist < 1e-4f * size) continue;
    double ratio = std::fabs(double(f(p)) - f(q)) / dist;
    res.max_ratio = std::max(res.max_ratio, ratio);
  }
  EXPECT_LE(res.max_ratio, res.lipschitz * (1 + 1e-3) + 1e-3) << c.expr << ": the Lipschitz constant is exceeded";
  results().push_back(res);
  check_picture(c, res, shape.bounds);
}

std::vector<CatalogCase> all_cases() {
  std::vector<CatalogCase> v = test::catalog_cases_3d();
  std::vector<CatalogCase> w = test::catalog_cases_2d();
  v.insert(v.end(), w.begin(), w.end());
  std::vector<CatalogCase> o = test::catalog_cases_operators();
  v.insert(v.end(), o.begin(), o.end());
  return v;
}

std::string case_name(const ::testing::TestParamInfo<CatalogCase>& info) {
  std::string s;
  for (char ch : info.param.expr) {
    if (std::isalnum(static_cast<unsigned char>(ch))) s += ch;
    else if (!s.empty() && s.back() != '_') s += '_';
  }
  return s + "_" + std::to_string(info.index);
}

INSTANTIATE_TEST_SUITE_P(Shapes, Catalog, ::testing::ValuesIn(all_cases()), case_name);

// Prints the summary after the cases, and writes it when asked.
class Summary : public ::testing::Environment {
 public:
  void TearDown() override {
    const auto& r = results();
    if (r.empty()) return;
    int points = 0;
    double worst_exact = 0, worst_bound = 0, worst_grad = 0;
    int n3 = 0, n2 = 0;
    for (const CaseResult& c : r) {
      points += c.sign_points + c.distance_points;
      (c.exact ? worst_exact : worst_bound) = std::max(c.exact ? worst_exact : worst_bound, c.max_distance_error);
      worst_grad = std::max(worst_grad, c.max_gradient_error);
      (c.dim == 3 ? n3 : n2)++;
    }
    std::printf("catalog: %zu shapes checked (%d 3D, %d 2D), %d points; worst |f| error of exact shapes %.3g, "
                "worst over-estimate of bounds %.3g, worst | |grad f| - 1 | %.3g\n",
                r.size(), n3, n2, points, worst_exact, worst_bound, worst_grad);
    if (const char* path = std::getenv("SDFRAY_SHAPES_REPORT")) {
      nlohmann::json j = nlohmann::json::array();
      for (const CaseResult& c : r)
        j.push_back({{"name", c.name}, {"primitive", c.primitive}, {"expr", c.expr}, {"picture", c.picture}, {"signature", c.signature}, {"summary", c.summary},
                     {"lo", {c.lo.x, c.lo.y, c.lo.z}}, {"hi", {c.hi.x, c.hi.y, c.hi.z}}, {"dim", c.dim}, {"exact", c.exact},
                     {"lipschitz", c.lipschitz}, {"sign_points", c.sign_points}, {"sign_errors", c.sign_errors},
                     {"distance_points", c.distance_points}, {"max_distance_error", c.max_distance_error},
                     {"tolerance", c.tolerance}, {"gradient_points", c.gradient_points},
                     {"max_gradient_error", c.max_gradient_error}, {"max_ratio", c.max_ratio},
                     {"signed", c.signed_field}});
      std::ofstream(path) << j.dump(1) << "\n";
    }
  }
};

const auto* const kSummary = ::testing::AddGlobalTestEnvironment(new Summary);

}  // namespace
}  // namespace sdfray
