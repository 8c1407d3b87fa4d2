// CSG-JSON import: hand-written documents with distances computed by hand, a 1,000-level tree,
// molecule.json and trees.json (shared/bench-models) against an independent recursive evaluator
// written here in double precision, and the error messages.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "sdfray/eval/point.hpp"
#include "sdfray/scene/csg_import.hpp"
#include "sdfray/scene/scene.hpp"
#include "sdfray/util/bigstack.hpp"
#include "test_util.hpp"

namespace {

using namespace sdfray;
using json = nlohmann::json;

const std::string kModels = SDFRAY_SHARED_DIR "/bench-models";
const char* const kIdentity = "[1,0,0,0, 0,1,0,0, 0,0,1,0]";

std::string translate(double x, double y, double z) {
  // local = world + t: the shape moves by -t.
  std::ostringstream s;
  s << "[1,0,0," << x << ", 0,1,0," << y << ", 0,0,1," << z << "]";
  return s.str();
}

std::string sphere(double r, const std::string& matrix = kIdentity) {
  std::ostringstream s;
  s << R"({"nodeType":"primitive","primitiveType":"sphere","radius":)" << r
    << R"(,"color":[1,0,0],"matrix":)" << matrix << "}";
  return s.str();
}

std::string binary(const std::string& mode, double k, const std::string& left, const std::string& right,
                   const std::string& matrix = kIdentity) {
  std::ostringstream s;
  s << R"({"nodeType":"binaryOperator","blendMode":")" << mode << R"(","blendRadius":)" << k
    << R"(,"matrix":)" << matrix << R"(,"leftChild":)" << left << R"(,"rightChild":)" << right << "}";
  return s.str();
}

// A loaded document, evaluated through its tape (as the renderer does) and directly.
struct Loaded {
  Scene scene;
  Tape tape;
  CsgImportInfo info;

  explicit Loaded(const std::string& text, const std::string& name = "test.json") {
    LoadResult r = load_csg_json_text(name, text, &info);
    if (!r) {
      ADD_FAILURE() << r.error->format();
      return;
    }
    scene = *r.scene;
    tape = compile(scene);
  }
  float at(float x, float y, float z) {
    PointEvaluator pe(tape);
    float t = pe.eval(x, y, z);
    float direct = 0.f;
    run_with_big_stack([&] { direct = eval_shape<float>(*scene.shape, vec3{x, y, z}); });
    EXPECT_NEAR(t, direct, 1e-5f) << "tape and direct evaluation differ at (" << x << ", " << y << ", " << z << ")";
    return t;
  }
};

TEST(UnitCsgImport, TranslatedSphere) {
  // The matrix maps world to local: local = p + (-2, 0, 0), so the sphere is centred at x = 2.
  Loaded m(sphere(1, translate(-2, 0, 0)));
  EXPECT_NEAR(m.at(5, 0, 0), 2.f, 1e-6f);
  EXPECT_NEAR(m.at(2, 0, 0), -1.f, 1e-6f);
  EXPECT_NEAR(m.at(2, 0, -4), 3.f, 1e-6f);
  EXPECT_NEAR(m.at(0, 0, 0), 1.f, 1e-6f);
  EXPECT_TRUE(m.scene.shape->exact);
  ASSERT_EQ(m.scene.materials.size(), 3u);
  EXPECT_FLOAT_EQ(m.scene.materials[2].color.x, 1.f);
  EXPECT_FLOAT_EQ(m.scene.materials[2].color.y, 0.f);
}

TEST(UnitCsgImport, MatricesComposeFromTheRoot) {
  // Root: local = 2 p; primitive: local' = local + (-1, 0, 0). p_local = M_prim M_root p = 2 p - 1:
  // a sphere of radius 0.5 at x = 0.5 (the other order would put it at x = 1).
  Loaded m(binary("union", 0, sphere(1, translate(-1, 0, 0)), sphere(1, translate(-100, 0, 0)),
                  "[2,0,0,0, 0,2,0,0, 0,0,2,0]"));
  EXPECT_NEAR(m.at(2, 0, 0), 1.f, 1e-6f);
  EXPECT_NEAR(m.at(0.5f, 0, 0), -0.5f, 1e-6f);
  EXPECT_NEAR(m.at(0.5f, 3, 0), 2.5f, 1e-6f);
}

TEST(UnitCsgImport, SharpSubtraction) {
  Loaded m(binary("sub", 0, sphere(1), sphere(1, translate(-1, 0, 0))));
  EXPECT_NEAR(m.at(-2, 0, 0), 1.f, 1e-6f);     // max(1, -2)
  EXPECT_NEAR(m.at(0.5f, 0, 0), 0.5f, 1e-6f);  // max(-0.5, 0.5)
  EXPECT_NEAR(m.at(-0.5f, 0, 0), -0.5f, 1e-6f);
}

TEST(UnitCsgImport, SmoothBooleans) {
  // Spheres of radius 1 at x = -1.1 and x = 1.1, k = 0.5: at the origin both are 0.1 away, so
  // h = 1 and the union is 0.1 - k / 4.
  Loaded u(binary("union", 0.5, sphere(1, translate(1.1, 0, 0)), sphere(1, translate(-1.1, 0, 0))));
  EXPECT_NEAR(u.at(0, 0, 0), 0.1f - 0.125f, 1e-6f);
  EXPECT_NEAR(u.at(0, 1, 0), std::sqrt(2.21f) - 1.f - 0.125f, 1e-6f);
  EXPECT_NEAR(u.at(3, 0, 0), 0.9f, 1e-6f);  // |a - b| = 2.2 > k: the plain minimum
  // Spheres at 0 and x = 1, k = 0.4. Subtraction at x = -0.5: -smin(0.5, 0.5) = -(0.5 - 0.1).
  Loaded s(binary("sub", 0.4, sphere(1), sphere(1, translate(-1, 0, 0))));
  EXPECT_NEAR(s.at(-0.5f, 0, 0), -0.4f, 1e-6f);
  EXPECT_NEAR(s.at(0.5f, 0, 0), 0.5f, 1e-6f);
  // Intersection at x = 0.5: both are -0.5, so -smin(0.5, 0.5) = -0.4.
  Loaded i(binary("inter", 0.4, sphere(1), sphere(1, translate(-1, 0, 0))));
  EXPECT_NEAR(i.at(0.5f, 0, 0), -0.4f, 1e-6f);
  EXPECT_NEAR(i.at(3, 0, 0), 2.f, 1e-6f);  // max(2, 1)
}

TEST(UnitCsgImport, ScaledNodesAreBounds) {
  // local = 2 p on the operator: a sphere of radius 0.5, still exact.
  Loaded uni(binary("union", 0, sphere(1), sphere(1, translate(-100, 0, 0)), "[2,0,0,0, 0,2,0,0, 0,0,2,0]"));
  EXPECT_NEAR(uni.at(3, 0, 0), 2.5f, 1e-6f);
  EXPECT_NEAR(uni.at(0, 0, 0), -0.5f, 1e-6f);
  // local = (2x, y, z): an ellipsoid with semi-axes 0.5, 1, 1. The field is (|local| - 1) / 2,
  // divided by sigma_max = 2: exact on the x axis, a bound (1 < 2) on the y axis.
  Loaded e(sphere(1, "[2,0,0,0, 0,1,0,0, 0,0,1,0]"));
  EXPECT_NEAR(e.at(1, 0, 0), 0.5f, 1e-6f);
  EXPECT_NEAR(e.at(0, 3, 0), 1.f, 1e-6f);
  EXPECT_FALSE(e.scene.shape->exact);
  EXPECT_FLOAT_EQ(e.scene.shape->lipschitz, 1.f);
  // Its bounds hold the ellipsoid.
  EXPECT_LE(e.scene.shape->bounds.lo.x, -0.5f);
  EXPECT_GE(e.scene.shape->bounds.hi.x, 0.5f);
  EXPECT_LT(e.scene.shape->bounds.hi.x, 0.51f);
  EXPECT_GE(e.scene.shape->bounds.hi.y, 1.f);
}

TEST(UnitCsgImport, SingularValues) {
  // diag(3, 2, 1) turned by 90 degrees about z on the left: the same singular values.
  const double a[9] = {0, -2, 0, 3, 0, 0, 0, 0, 1};
  double sv[3];
  singular_values3(a, sv);
  EXPECT_NEAR(sv[0], 3.0, 1e-12);
  EXPECT_NEAR(sv[1], 2.0, 1e-12);
  EXPECT_NEAR(sv[2], 1.0, 1e-12);
  // A shear [[1, 1], [0, 1]] (and 1 on z): sigma = (sqrt 5 +- 1) / 2.
  const double sh[9] = {1, 1, 0, 0, 1, 0, 0, 0, 1};
  singular_values3(sh, sv);
  EXPECT_NEAR(sv[0], (std::sqrt(5.0) + 1) / 2, 1e-12);
  EXPECT_NEAR(sv[1], 1.0, 1e-12);
  EXPECT_NEAR(sv[2], (std::sqrt(5.0) - 1) / 2, 1e-12);
}

TEST(UnitCsgImport, GeneralMatricesKeepTheLipschitzBound) {
  // Random affine maps of a box: the field, divided by sigma_max, never changes faster than
  // the distance between the points (without the division it would, by up to sigma_max).
  std::mt19937_64 rng(0xAFF1AE);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  double steepest = 0;
  for (int trial = 0; trial < 20; ++trial) {
    std::ostringstream m;
    m << "[";
    for (int k = 0; k < 12; ++k) m << (k ? "," : "") << u(rng);
    m << "]";
    LoadResult r = load_csg_json_text(
        "affine.json", R"({"nodeType":"primitive","primitiveType":"box","sides":[1,0.6,0.8],)"
                       R"("bevel":[0.1,0.1,0.1,0.1],"round_x":0.1,"round_y":0.1,"matrix":)" + m.str() + "}");
    if (!r) continue;  // a singular draw
    const Tape tape = compile(*r.scene);
    PointEvaluator pe(tape);
    for (int i = 0; i < 200; ++i) {
      vec3 p{float(u(rng)), float(u(rng)), float(u(rng))};
      vec3 q = p + vec3{float(u(rng)), float(u(rng)), float(u(rng))} * 0.05f;
      const float dist = length(p - q);
      if (dist < 1e-3f) continue;
      const double ratio = std::fabs(pe.eval(p) - pe.eval(q)) / dist;
      steepest = std::max(steepest, ratio);
    }
  }
  EXPECT_LE(steepest, 1.0 + 1e-3);
  EXPECT_GT(steepest, 0.5);  // the maps do stretch: the test can see a slope
}

TEST(UnitCsgImport, RotatedCylinderIsExact) {
  // local = (-y, x, z): the cylinder's axis (local y) is the world x axis.
  Loaded m(R"({"nodeType":"primitive","primitiveType":"cylinder","height":2,"radius":0.5,)"
           R"("matrix":[0,-1,0,0, 1,0,0,0, 0,0,1,0]})");
  EXPECT_NEAR(m.at(3, 0, 0), 2.f, 1e-6f);
  EXPECT_NEAR(m.at(0, 2, 0), 1.5f, 1e-6f);
  EXPECT_NEAR(m.at(0, 0, 0), -0.5f, 1e-6f);
  EXPECT_TRUE(m.scene.shape->exact);
}

TEST(UnitCsgImport, Cylinder) {
  Loaded m(R"({"nodeType":"primitive","primitiveType":"cylinder","height":2,"radius":0.5,"matrix":[1,0,0,0, 0,1,0,0, 0,0,1,0]})");
  EXPECT_NEAR(m.at(0, 3, 0), 2.f, 1e-6f);
  EXPECT_NEAR(m.at(2, 0, 0), 1.5f, 1e-6f);
  EXPECT_NEAR(m.at(1.5f, 2, 0), std::sqrt(2.f), 1e-6f);  // off the rim: (1, 1) away
  EXPECT_NEAR(m.at(0, 0, 0), -0.5f, 1e-6f);
}

TEST(UnitCsgImport, Cone) {
  // Radius 1 at the base y = -1, apex at y = 1.
  Loaded m(R"({"nodeType":"primitive","primitiveType":"cone","radius":1,"height":2,"matrix":[1,0,0,0, 0,1,0,0, 0,0,1,0]})");
  EXPECT_NEAR(m.at(0, 3, 0), 2.f, 1e-5f);   // above the apex
  EXPECT_NEAR(m.at(0, -2, 0), 1.f, 1e-5f);  // below the base
  EXPECT_NEAR(m.at(3, -1, 0), 2.f, 1e-5f);  // off the rim
  // The centre: the side (normal (2, 1) / sqrt 5 through the apex) is 1 / sqrt 5 away, nearer
  // than the base.
  EXPECT_NEAR(m.at(0, 0, 0), -1.f / std::sqrt(5.f), 1e-5f);
  // On the side's normal through its midpoint (0.5, 0), 0.3 out.
  EXPECT_NEAR(m.at(0.5f + 0.6f / std::sqrt(5.f), 0.3f / std::sqrt(5.f), 0), 0.3f, 1e-5f);
}

TEST(UnitCsgImport, BevelledRoundedBox) {
  // Half-size (1, 0.5, 2); corner radii 0.2 (x > 0, z > 0), 0.3 (x > 0, z <= 0), 0.4 (x <= 0,
  // z > 0), 0.5 (x <= 0, z <= 0); the top edges rounded by 0.1, the bottom ones sharp.
  Loaded m(R"({"nodeType":"primitive","primitiveType":"box","sides":[2,1,4],"bevel":[0.2,0.3,0.4,0.5],)"
           R"("round_x":0.1,"round_y":0,"color":[0.5,0.5,0.5],"matrix":[1,0,0,0, 0,1,0,0, 0,0,1,0]})");
  EXPECT_NEAR(m.at(3, 0, 0), 2.f, 1e-6f);  // off the +x face
  // Off the corner circle of radius 0.2 centred at (0.8, 1.8), 1 from the centre.
  EXPECT_NEAR(m.at(0.8f + 0.6f, -0.2f, 1.8f + 0.8f), 0.8f, 1e-6f);
  // Off the corner circle of radius 0.5 centred at (-0.5, -1.5), 1 from the centre.
  EXPECT_NEAR(m.at(-0.5f - 0.6f, -0.1f, -1.5f - 0.8f), 0.5f, 1e-6f);
  EXPECT_NEAR(m.at(0, 2, 0), 1.5f, 1e-6f);  // above the top face
  // Beyond the top edge at x = 1 by (0.2, 0.2): the edge circle of radius 0.1 centred
  // 0.1 inside both faces, so sqrt(0.3^2 + 0.3^2) - 0.1; below, the sharp edge: |(0.2, 0.2)|.
  EXPECT_NEAR(m.at(1.2f, 0.7f, 0), std::sqrt(0.18f) - 0.1f, 1e-6f);
  EXPECT_NEAR(m.at(1.2f, -0.7f, 0), std::sqrt(0.08f), 1e-6f);
  EXPECT_NEAR(m.at(0, 0, 0), -0.5f, 1e-6f);
  EXPECT_FALSE(m.scene.shape->exact);
}

TEST(UnitCsgImport, ThousandLevelsDeep) {
  // union(union(...union(s0, s1)..., s999), s1000): sphere i of radius 0.1 at x = 0.5 i.
  std::string text = sphere(0.1);
  for (int i = 1; i <= 1000; ++i) text = binary("union", 0, text, sphere(0.1, translate(-0.5 * i, 0, 0)));
  Loaded m(text);
  EXPECT_EQ(m.info.nodes, 2001u);
  EXPECT_EQ(m.info.primitives, 1001u);
  EXPECT_EQ(m.info.depth, 1000);
  EXPECT_NEAR(m.at(250.25f, 0, 0), 0.15f, 1e-4f);  // between spheres 500 and 501
  EXPECT_NEAR(m.at(0, 1, 0), 0.9f, 1e-6f);
  EXPECT_NEAR(m.at(500, 0, 0), -0.1f, 1e-4f);
  EXPECT_NEAR(m.at(501, 0, 0), 0.9f, 1e-4f);
}

// The independent evaluator: the format read straight from the json, recursively, in double.
struct RefEval {
  static void apply(const json& m, double p[3]) {
    double q[3];
    for (int r = 0; r < 3; ++r)
      q[r] = m[4 * r].get<double>() * p[0] + m[4 * r + 1].get<double>() * p[1] + m[4 * r + 2].get<double>() * p[2] +
             m[4 * r + 3].get<double>();
    for (int r = 0; r < 3; ++r) p[r] = q[r];
  }
  static double box2(double x, double y, double bx, double by, double r) {
    double qx = std::fabs(x) - bx + r, qy = std::fabs(y) - by + r;
    return std::min(std::max(qx, qy), 0.0) + std::hypot(std::max(qx, 0.0), std::max(qy, 0.0)) - r;
  }
  static double prim(const json& n, const double p[3]) {
    const std::string type = n["primitiveType"];
    if (type == "sphere") return std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]) - n["radius"].get<double>();
    if (type == "box") {
      const json& s = n["sides"];
      const json& b = n["bevel"];
      int corner = p[0] > 0 ? (p[2] > 0 ? 0 : 1) : (p[2] > 0 ? 2 : 3);
      double d2 = box2(p[0], p[2], 0.5 * s[0].get<double>(), 0.5 * s[2].get<double>(), b[corner].get<double>());
      double er = p[1] > 0 ? n["round_x"].get<double>() : n["round_y"].get<double>();
      double wx = d2 + er, wy = std::fabs(p[1]) - (0.5 * s[1].get<double>() - er);
      return std::min(std::max(wx, wy), 0.0) + std::hypot(std::max(wx, 0.0), std::max(wy, 0.0)) - er;
    }
    if (type == "cylinder") {
      double r = std::hypot(p[0], p[2]);
      return box2(r, p[1], n["radius"].get<double>(), 0.5 * n["height"].get<double>(), 0.0);
    }
    ADD_FAILURE() << "the reference has no " << type;
    return 0;
  }
  static double kernel(double x, double k) {
    if (k <= 0) return 0;
    double m = std::max(k - x, 0.0);
    return m * m * 0.25 / k;
  }
  static double eval(const json& n, const double p0[3]) {
    double p[3] = {p0[0], p0[1], p0[2]};
    apply(n["matrix"], p);
    if (n["nodeType"] == "primitive") return prim(n, p);
    double a = eval(n["leftChild"], p), b = eval(n["rightChild"], p);
    double k = n["blendRadius"];
    const std::string mode = n["blendMode"];
    if (mode == "union") return std::min(a, b) - kernel(std::fabs(a - b), k);
    if (mode == "inter") return std::max(a, b) + kernel(std::fabs(a - b), k);
    return std::max(a, -b) + kernel(std::fabs(a + b), k);
  }
};

void compare_model(const std::string& file, size_t nodes, size_t primitives, int depth) {
  const std::string path = kModels + "/" + file;
  std::ifstream in(path);
  ASSERT_TRUE(in.good()) << "the benchmark model is missing: " << path
                         << " (SDFRAY_SHARED_DIR must hold bench-models/)";
  json doc = json::parse(in);
  CsgImportInfo info;
  LoadResult r = load_csg_json_file(path, &info);
  ASSERT_TRUE(r.scene) << (r.error ? r.error->format() : "?");
  EXPECT_EQ(info.nodes, nodes);
  EXPECT_EQ(info.primitives, primitives);
  EXPECT_EQ(info.depth, depth);
  size_t prims = 0;
  std::vector<const Shape*> stack{r.scene->shape.get()};
  while (!stack.empty()) {
    const Shape* s = stack.back();
    stack.pop_back();
    prims += s->kind == NodeKind::Primitive;
    for (const ShapePtr& c : s->children) stack.push_back(c.get());
  }
  EXPECT_EQ(prims, primitives);
  const Tape tape = compile(*r.scene);
  PointEvaluator pe(tape);
  std::vector<double> lo, hi;
  for (int i = 0; i < 3; ++i) lo.push_back(doc["aabb_min"][i]), hi.push_back(doc["aabb_max"][i]);
  std::mt19937_64 rng(0xC56F00D);
  int inside = 0, near = 0;
  double worst = 0;
  run_with_big_stack([&] {
    for (int i = 0; i < 300; ++i) {
      double p[3];
      for (int k = 0; k < 3; ++k) p[k] = std::uniform_real_distribution<double>(lo[k], hi[k])(rng);
      const double ref = RefEval::eval(doc, p);
      const float got = pe.eval(static_cast<float>(p[0]), static_cast<float>(p[1]), static_cast<float>(p[2]));
      const float direct = eval_shape<float>(*r.scene->shape, vec3{float(p[0]), float(p[1]), float(p[2])});
      worst = std::max({worst, std::fabs(got - ref), std::fabs(direct - ref)});
      inside += ref < 0;
      near += std::fabs(ref) < 0.05;
    }
  });
  EXPECT_LT(worst, 1e-4) << file << ": the largest difference from the double-precision reference";
  EXPECT_GT(inside, 3) << file << ": the sample should reach inside the model";
  EXPECT_GT(near, 3) << file << ": the sample should come near the surface";
}

TEST(UnitCsgImport, MoleculeMatchesIndependentEvaluator) { compare_model("molecule.json", 2001, 1001, 1000); }

TEST(UnitCsgImport, TreesMatchesIndependentEvaluator) { compare_model("trees.json", 371, 186, 41); }

TEST(UnitCsgImport, MoleculeHasOneMaterialAndAFramingCamera) {
  CsgImportInfo info;
  LoadResult r = load_csg_json_file(kModels + "/molecule.json", &info);
  ASSERT_TRUE(r.scene) << (r.error ? r.error->format() : "?");
  EXPECT_EQ(info.materials, 1u);
  EXPECT_LT(length(r.scene->camera.target), 1e-6f);  // the aabb's centre
  EXPECT_GT(length(r.scene->camera.eye), 2.f);
}

struct ErrorCase {
  const char* name;
  std::string text;
  const char* expected;
};

TEST(UnitCsgImport, ErrorMessages) {
  const std::string I = kIdentity;
  const ErrorCase cases[] = {
      {"empty", "", "bad.json:1:1: error: malformed JSON: the file is empty\n"},
      {"syntax", "{\"nodeType\": \"primitive\",\n  \"radius\": 1,,\n}",
       "bad.json:2:15: error: malformed JSON: syntax error while parsing object key - unexpected ','; expected string literal\n"
       "    2 |   \"radius\": 1,,\n"
       "      |               ^\n"},
      {"not_object", "[1, 2]", "bad.json:1:1: error: root: a node must be an object, got an array of 2\n"
       "    1 | [1, 2]\n"
       "      | ^\n"},
      {"no_matrix", R"({"nodeType":"primitive","primitiveType":"sphere","radius":1})",
       "bad.json:1:1: error: root: missing key `matrix`\n"
       "    1 | {\"nodeType\":\"primitive\",\"primitiveType\":\"sphere\",\"radius\":1}\n"
       "      | ^\n"},
      {"short_matrix", R"({"nodeType":"primitive","primitiveType":"sphere","radius":1,"matrix":[1,0,0,0,0,1,0,0,0,0,1]})",
       "bad.json:1:70: error: root.matrix: expected an array of 12 numbers, got an array of 11\n"
       "    1 | {\"nodeType\":\"primitive\",\"primitiveType\":\"sphere\",\"radius\":1,\"matrix\":[1,0,0,0,0,1,0,0,0,0,1]}\n"
       "      |                                                                      ^\n"},
      {"matrix_string", R"({"nodeType":"primitive","primitiveType":"sphere","radius":1,"matrix":[1,0,0,"x",0,1,0,0,0,0,1,0]})",
       "bad.json:1:77: error: root.matrix[3]: expected a number, got the string \"x\"\n"
       "    1 | {\"nodeType\":\"primitive\",\"primitiveType\":\"sphere\",\"radius\":1,\"matrix\":[1,0,0,\"x\",0,1,0,0,0,0,1,0]}\n"
       "      |                                                                             ^~~\n"},
      {"matrix_huge", R"({"nodeType":"primitive","primitiveType":"sphere","radius":1,"matrix":[1,0,0,1e300,0,1,0,0,0,0,1,0]})",
       "bad.json:1:77: error: root.matrix[3]: 1e+300 is not a finite number\n"
       "    1 | {\"nodeType\":\"primitive\",\"primitiveType\":\"sphere\",\"radius\":1,\"matrix\":[1,0,0,1e300,0,1,0,0,0,0,1,0]}\n"
       "      |                                                                             ^~~~~\n"},
      {"singular", R"({"nodeType":"primitive","primitiveType":"sphere","radius":1,"matrix":[1,0,0,0,0,0,0,0,0,0,1,0]})",
       "bad.json:1:70: error: root.matrix: the linear part of the matrix is singular\n"
       "    1 | {\"nodeType\":\"primitive\",\"primitiveType\":\"sphere\",\"radius\":1,\"matrix\":[1,0,0,0,0,0,0,0,0,0,1,0]}\n"
       "      |                                                                      ^\n"},
      {"no_radius", "{\"nodeType\":\"primitive\",\"primitiveType\":\"sphere\",\"matrix\":" + I + "}",
       "bad.json:1:1: error: root: missing key `radius`\n"
       "    1 | {\"nodeType\":\"primitive\",\"primitiveType\":\"sphere\",\"matrix\":[1,0,0,0, 0,1,0,0, 0,0,1,0]}\n"
       "      | ^\n"},
      {"radius_string", "{\"nodeType\":\"primitive\",\"primitiveType\":\"sphere\",\"radius\":\"1\",\"matrix\":" + I + "}",
       "bad.json:1:59: error: root.radius: expected a number, got the string \"1\"\n"
       "    1 | {\"nodeType\":\"primitive\",\"primitiveType\":\"sphere\",\"radius\":\"1\",\"matrix\":[1,0,0,0, 0,1,0,0, 0,0,1,0]}\n"
       "      |                                                           ^~~\n"},
      {"negative_radius", "{\"nodeType\":\"primitive\",\"primitiveType\":\"sphere\",\"radius\":-1,\"matrix\":" + I + "}",
       "bad.json:1:59: error: root.radius: must be >= 0, got -1\n"
       "    1 | {\"nodeType\":\"primitive\",\"primitiveType\":\"sphere\",\"radius\":-1,\"matrix\":[1,0,0,0, 0,1,0,0, 0,0,1,0]}\n"
       "      |                                                           ^~\n"},
      {"unknown_primitive", "{\"nodeType\":\"primitive\",\"primitiveType\":\"spher\",\"radius\":1,\"matrix\":" + I + "}",
       "bad.json:1:41: error: root.primitiveType: unknown primitive \"spher\" (sphere, box, cylinder or cone); did you mean `sphere`?\n"
       "    1 | {\"nodeType\":\"primitive\",\"primitiveType\":\"spher\",\"radius\":1,\"matrix\":[1,0,0,0, 0,1,0,0, 0,0,1,0]}\n"
       "      |                                         ^~~~~~~\n"},
      {"unknown_node", "{\"nodeType\":\"group\",\"matrix\":" + I + "}",
       "bad.json:1:13: error: root.nodeType: unknown node type \"group\" (primitive or binaryOperator)\n"
       "    1 | {\"nodeType\":\"group\",\"matrix\":[1,0,0,0, 0,1,0,0, 0,0,1,0]}\n"
       "      |             ^~~~~~~\n"},
      {"unknown_blend", binary("xor", 0, sphere(1), sphere(1)),
       "bad.json:1:42: error: root.blendMode: unknown blend mode \"xor\" (union, sub or inter)\n"
       "    1 | {\"nodeType\":\"binaryOperator\",\"blendMode\":\"xor\",\"blendRadius\":0,\"matrix\":[1,0,0,0, 0,1,0,0, 0,0,1,0],...\n"
       "      |                                          ^~~~~\n"},
      {"negative_blend", binary("union", -0.1, sphere(1), sphere(1)),
       "bad.json:1:64: error: root.blendRadius: must be >= 0, got -0.1\n"
       "    1 | ...binaryOperator\",\"blendMode\":\"union\",\"blendRadius\":-0.1,\"matrix\":[1,0,0,0, 0,1,0,0, 0,0,1,0],\"leftChi...\n"
       "      |                                                      ^~~~\n"},
      {"no_child", "{\"nodeType\":\"binaryOperator\",\"blendMode\":\"union\",\"blendRadius\":0,\"matrix\":" + I +
                       ",\"leftChild\":" + sphere(1) + "}",
       "bad.json:1:1: error: root: missing key `rightChild`\n"
       "    1 | {\"nodeType\":\"binaryOperator\",\"blendMode\":\"union\",\"blendRadius\":0,\"matrix\":[1,0,0,0, 0,1,0,0, 0,0,1,0...\n"
       "      | ^\n"},
      {"nested", binary("union", 0, binary("sub", 0, sphere(1), "{\"nodeType\":\"primitive\",\"matrix\":" + I + "}"),
                        sphere(1)),
       "bad.json:1:354: error: root.leftChild.rightChild: missing key `primitiveType`\n"
       "    1 | ...matrix\":[1,0,0,0, 0,1,0,0, 0,0,1,0]},\"rightChild\":{\"nodeType\":\"primitive\",\"matrix\":[1,0,0,0, 0,1,0,0...\n"
       "      |                                                      ^\n"},
      {"box_sides", "{\"nodeType\":\"primitive\",\"primitiveType\":\"box\",\"sides\":[1,1],\"matrix\":" + I + "}",
       "bad.json:1:55: error: root.sides: expected an array of 3 numbers, got an array of 2\n"
       "    1 | {\"nodeType\":\"primitive\",\"primitiveType\":\"box\",\"sides\":[1,1],\"matrix\":[1,0,0,0, 0,1,0,0, 0,0,1,0]}\n"
       "      |                                                       ^\n"},
      {"box_round", "{\"nodeType\":\"primitive\",\"primitiveType\":\"box\",\"sides\":[1,1,1],\"bevel\":[0,0,0,0],"
                    "\"round_x\":0.6,\"round_y\":0,\"matrix\":" + I + "}",
       "bad.json:1:91: error: root.round_x: must be at most half of sides[1] (0.5), got 0.6\n"
       "    1 | ...\"box\",\"sides\":[1,1,1],\"bevel\":[0,0,0,0],\"round_x\":0.6,\"round_y\":0,\"matrix\":[1,0,0,0, 0,1,0,0, 0,0,1,...\n"
       "      |                                                      ^~~\n"},
      // A key given twice in one object (the parser would keep the second), at the root and
      // in a child (the same keys in different objects are no error: every file above).
      {"duplicate_key", "{\"nodeType\":\"primitive\",\"primitiveType\":\"sphere\",\"radius\":1,\n \"radius\":2,\"matrix\":" + I + "}",
       "bad.json:2:2: error: malformed JSON: the key \"radius\" is given twice in one object (first at 1:50)\n"
       "    2 |  \"radius\":2,\"matrix\":[1,0,0,0, 0,1,0,0, 0,0,1,0]}\n"
       "      |  ^~~~~~~~\n"},
      {"duplicate_child_key", binary("union", 0, sphere(1), "{\"nodeType\":\"primitive\",\"primitiveType\":\"sphere\",\"radius\":1,\"matrix\":" + I + ",\"matrix\":" + I + "}"),
       "bad.json:1:339: error: malformed JSON: the key \"matrix\" is given twice in one object (first at 1:302)\n"
       "    1 | ...ype\":\"sphere\",\"radius\":1,\"matrix\":[1,0,0,0, 0,1,0,0, 0,0,1,0],\"matrix\":[1,0,0,0, 0,1,0,0, 0,0,1,0]}}\n"
       "      |                                                                  ^~~~~~~~\n"},
      // A number past a double's range (the parser's own message had no place).
      {"number_overflow", "{\"nodeType\":\"primitive\",\"primitiveType\":\"sphere\",\n  \"radius\":1e400,\"matrix\":" + I + "}",
       "bad.json:2:12: error: malformed JSON: the number 1e400 is too large\n"
       "    2 |   \"radius\":1e400,\"matrix\":[1,0,0,0, 0,1,0,0, 0,0,1,0]}\n"
       "      |            ^~~~~\n"},
      {"color", "{\"nodeType\":\"primitive\",\"primitiveType\":\"sphere\",\"radius\":1,\"color\":\"red\",\"matrix\":" + I + "}",
       "bad.json:1:69: error: root.color: expected an array of 3 numbers, got the string \"red\"\n"
       "    1 | ...:\"primitive\",\"primitiveType\":\"sphere\",\"radius\":1,\"color\":\"red\",\"matrix\":[1,0,0,0, 0,1,0,0, 0,0,1,0]}\n"
       "      |                                                             ^~~~~\n"},
  };
  for (const ErrorCase& c : cases) {
    LoadResult r = load_csg_json_text("bad.json", c.text);
    ASSERT_FALSE(r.scene) << c.name << " loaded";
    EXPECT_EQ(r.error->format(), c.expected) << c.name;
    EXPECT_EQ(r.error->exit_code, kExitData) << c.name;
  }
}

TEST(UnitCsgImport, DeepPathsAreShortened) {
  std::string text = "{\"nodeType\":\"primitive\",\"primitiveType\":\"sphere\",\"matrix\":" + std::string(kIdentity) + "}";
  for (int i = 0; i < 20; ++i) text = binary("union", 0, text, sphere(1));
  LoadResult r = load_csg_json_text("deep.json", text);
  ASSERT_FALSE(r.scene);
  const size_t at = text.find("{\"nodeType\":\"primitive\",\"primitiveType\":\"sphere\",\"matrix\"");
  const std::string first = r.error->format().substr(0, r.error->format().find('\n') + 1);
  EXPECT_EQ(first, "deep.json:1:" + std::to_string(at + 1) +
                       ": error: root.leftChild.leftChild.leftChild...(14 more)...leftChild.leftChild.leftChild: "
                       "missing key `radius`\n");
}

TEST(UnitCsgImport, CliExitCodes) {
  const std::string bin = SDFRAY_BINARY;
  const std::string dir = ::testing::TempDir();
  const std::string bad = dir + "/csg_bad.json", good = dir + "/csg_good.json";
  std::ofstream(bad) << "{\"nodeType\": 3}";
  std::ofstream(good) << sphere(1, translate(-2, 0, 0));
  test::RunResult r = test::run("echo 2 0 0 | " + bin + " eval " + bad);
  EXPECT_EQ(r.status, 65) << r.out;
  EXPECT_EQ(r.out, bad + ":1:1: error: root: missing key `matrix`\n    1 | {\"nodeType\": 3}\n      | ^\n");
  r = test::run("echo 0 0 0 | " + bin + " eval " + dir + "/csg_missing.json");
  EXPECT_EQ(r.status, 66) << r.out;
  EXPECT_NE(r.out.find("cannot open the file"), std::string::npos) << r.out;
  r = test::run("echo 5 0 0 | " + bin + " eval " + good);
  EXPECT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("2"), std::string::npos) << r.out;
}

}  // namespace
