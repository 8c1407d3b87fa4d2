// Property tests (rapidcheck, fixed seeds) over the registry's primitives and the operators:
//  - exact primitives satisfy the eikonal equation |grad f| = 1 away from the medial axis;
//  - rigid transforms (translate, rotate, reflect) preserve distances;
//  - the tape evaluator agrees with the direct evaluation of the shape graph;
// and a seeded comparison of the gradient evaluator with central differences.
#include <gtest/gtest.h>
#include <rapidcheck.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "sdfray/eval/gradient.hpp"
#include "sdfray/eval/point.hpp"
#include "sdfray/lang/evaluate.hpp"
#include "sdfray/scene/scene.hpp"
#include "sdfray/scene/shape.hpp"
#include "sdfray/shapes/registry.hpp"

namespace {

using namespace sdfray;

// ---- harness ----------------------------------------------------------------------------------

// Runs a rapidcheck property with a fixed seed (deterministic runs) and reports a failure,
// with rapidcheck's counterexample, through gtest.
template <class F>
void check_property(F&& property, uint64_t seed, int successes = 150) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  rc::detail::TestMetadata metadata;
  metadata.id = std::string(info->test_suite_name()) + "/" + info->name();
  metadata.description = info->name();
  rc::detail::TestParams params;
  params.seed = seed;
  params.maxSuccess = successes;
  params.maxSize = 100;
  params.maxDiscardRatio = 20;
  const auto result = rc::detail::checkTestable(std::forward<F>(property), metadata, params);
  if (!result.template is<rc::detail::SuccessResult>()) {
    std::ostringstream ss;
    rc::detail::printResultMessage(result, ss);
    ADD_FAILURE() << ss.str();
  }
}

// A float in [lo, hi] at fine (2^-32) resolution, so that generated points do not fall on
// the medial planes of generated shapes by coincidence of a coarse grid.
// Uniform regardless of rapidcheck's size parameter (gen::resize pins it at the nominal 100).
int gen_int(int lo, int hi) { return *rc::gen::resize(100, rc::gen::inRange(lo, hi + 1)); }
float gen_float(float lo, float hi) {
  const uint32_t u = *rc::gen::resize(100, rc::gen::inRange<uint32_t>(0u, 4294967295u));
  return static_cast<float>(lo + (double(hi) - lo) * (double(u) / 4294967295.0));
}
vec3 gen_point(float r) { return {gen_float(-r, r), gen_float(-r, r), gen_float(-r, r)}; }

// Parameters suited to each parameter's meaning (the registry's ParamSpec::meaning).
std::vector<float> gen_params(const PrimitiveDef& def) {
  std::vector<float> out;
  for (const ParamSpec& p : def.params) {
    if (p.type == ParamType::Vec2List) {
      // A simple star-shaped polygon: 3 to 9 vertices at increasing angles (each in its own
      // sector of the turn, so no two coincide) and random radii about the origin.
      const int n = gen_int(3, 9);
      out.push_back(static_cast<float>(n));
      for (int i = 0; i < n; ++i) {
        const float an = kTau * (i + gen_float(0.1f, 0.9f)) / n, r = gen_float(0.3f, 1.2f);
        out.push_back(r * std::cos(an));
        out.push_back(r * std::sin(an));
      }
      continue;
    }
    // star(r, n, m): a whole number of tips and m in [2, n].
    if (p.meaning == "number of tips") {
      out.push_back(static_cast<float>(gen_int(3, 8)));
      continue;
    }
    if (p.meaning == "inner angle, 2..n") {
      out.push_back(gen_float(2.f, out.back()));
      continue;
    }
    // cross_2d(b, r): its formula holds for b.x >= 2 b.y (registry summary).
    if (p.meaning == "arm half-length, half-width") {
      const float u = gen_float(0.4f, 1.2f);
      out.push_back(u);
      out.push_back(gen_float(0.1f, 0.5f * u));
      continue;
    }
    // oriented_vesica(a, b, w): narrower than long (w below half the tip distance).
    if (def.name == "oriented_vesica" && p.name == "w") {
      const float r = 0.5f * std::hypot(out[2] - out[0], out[3] - out[1]);
      out.push_back(gen_float(0.05f, 0.9f) * r);
      continue;
    }
    const int w = param_width(p.type);
    float lo = 0.2f, hi = 1.2f;  // sizes by default: half-sizes, radii, lengths
    if (p.meaning == "end point") lo = -1.5f, hi = 1.5f;
    else if (p.meaning == "offset") lo = -1.f, hi = 1.f;
    else if (p.meaning == "major radius") lo = 0.6f, hi = 1.5f;
    else if (p.meaning == "minor radius") lo = 0.1f, hi = 0.5f;
    if (p.meaning == "normal") {
      vec3 n;
      do {
        n = gen_point(1.f);
      } while (length(n) < 0.2f);
      for (int k = 0; k < w; ++k) out.push_back(n[k]);
      continue;
    }
    for (int k = 0; k < w; ++k) out.push_back(gen_float(lo, hi));
  }
  return out;
}

std::string num(float v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", v);  // round-trips a float exactly
  return buf;
}
std::string vec_text(const float* v, int n) {
  std::string s = "[";
  for (int i = 0; i < n; ++i) s += (i ? ", " : "") + num(v[i]);
  return s + "]";
}

// The language expression of a primitive with the given parameters.
std::string prim_text(const PrimitiveDef& def, const std::vector<float>& params) {
  std::string s(def.name);
  s += "(";
  int k = 0;
  for (size_t i = 0; i < def.params.size(); ++i) {
    if (i) s += ", ";
    if (def.params[i].type == ParamType::Vec2List) {
      const int n = static_cast<int>(params[k]);
      s += "[";
      for (int j = 0; j < n; ++j) s += (j ? ", " : "") + vec_text(&params[k + 1 + 2 * j], 2);
      s += "]";
      k += 1 + 2 * n;
      continue;
    }
    const int w = param_width(def.params[i].type);
    s += w == 1 ? num(params[k]) : vec_text(&params[k], w);
    k += w;
  }
  return s + ")";
}

ShapePtr load(const std::string& src) {
  LoadResult r = load_shape_expression(src);
  if (!r.scene) {
    std::string msg = "`" + src + "` did not load: " + (r.error ? r.error->format() : "?");
    RC_FAIL(msg);
  }
  RC_ASSERT(r.scene->shape != nullptr);
  return r.scene->shape;
}

const PrimitiveDef& gen_primitive(int dim) {
  std::vector<const PrimitiveDef*> defs;
  for (const PrimitiveDef& d : primitives())
    if (d.dim == dim) defs.push_back(&d);
  return *defs[gen_int(0, static_cast<int>(defs.size()) - 1)];
}

std::string gen_prim_text(int dim) {
  const PrimitiveDef& def = gen_primitive(dim);
  return prim_text(def, gen_params(def));
}

// ---- 2. eikonal property of the exact primitives ---------------------------------------------

vec3 fd_gradient(const PrimitiveDef& def, const float* a, vec3 p, float h) {
  vec3 g;
  for (int i = 0; i < 3; ++i) {
    vec3 hi = p, lo = p;
    hi[i] += h;
    lo[i] -= h;
    g[i] = (def.eval<float>(hi, a) - def.eval<float>(lo, a)) / (2.f * h);
  }
  return g;
}

// Medial-axis filter: a point is used only when |f| >= 1e-3 (a segment's own points are its
// medial axis) and the gradient is continuous around it: the central differences with steps
// 1e-2 and 2e-3 agree within 1e-3, and the 2e-3 one agrees with the automatic derivative within
// 1e-2 (this last one catches a point lying within ~1e-5 of a kink, where both steps straddle
// it alike). |grad f| is measured with the automatic derivative (Dual: no step error) and, as a
// cross-check, with the 2e-3 central difference (float rounding allows 3e-3 there).
TEST(UnitProperties, ExactPrimitivesHaveUnitGradient) {
  int n_exact = 0;
  for (const PrimitiveDef& def : primitives()) {
    if (!def.exact) continue;
    ++n_exact;
    SCOPED_TRACE(def.signature());
    check_property(
        [&def] {
          const std::vector<float> a = gen_params(def);
          const vec3 p = gen_point(3.f);
          const float f = def.eval<float>(p, a.data());
          RC_PRE(std::fabs(f) >= 1e-3f);
          const vec3 g1 = fd_gradient(def, a.data(), p, 1e-2f);
          const vec3 g2 = fd_gradient(def, a.data(), p, 2e-3f);
          RC_PRE(length(g1 - g2) <= 1e-3f);
          const vec<3, Dual> pd{Dual::variable(p.x, 0), Dual::variable(p.y, 1),
                                Dual::variable(p.z, 2)};
          const Dual fd = def.eval<Dual>(pd, a.data());
          RC_PRE(length(fd.d - g2) <= 1e-2f);
          RC_LOG() << prim_text(def, a) << " at " << p.x << " " << p.y << " " << p.z
                   << ": f " << f << " AD |grad| " << length(fd.d) << " FD |grad| "
                   << length(g2);
          RC_ASSERT(std::fabs(fd.v - f) <= 1e-6f);
          RC_ASSERT(std::fabs(length(fd.d) - 1.f) <= 1e-3f);
          RC_ASSERT(std::fabs(length(g2) - 1.f) <= 3e-3f);
        },
        /*seed=*/0x5DF001 + n_exact, 150);
  }
  EXPECT_GE(n_exact, 10) << "the thesis set has 10 exact primitives";
}

// ---- 2. rigid transforms preserve distances ---------------------------------------------------

struct Rigid {
  std::string method;                 // the language's method call, appended to the shape
  std::function<vec3(vec3)> apply;    // the transform T, in double precision
};

vec3 to_f(double x, double y, double z) {
  return {static_cast<float>(x), static_cast<float>(y), static_cast<float>(z)};
}

// Rotation by `angle` about the unit `axis`, right-handed (Rodrigues), in double.
vec3 rotate_point(vec3 p, double kx, double ky, double kz, double angle) {
  const double len = std::sqrt(kx * kx + ky * ky + kz * kz);
  kx /= len, ky /= len, kz /= len;
  const double c = std::cos(angle), s = std::sin(angle), t = 1 - c;
  const double x = p.x, y = p.y, z = p.z;
  const double kd = kx * x + ky * y + kz * z;
  // p c + (k x p) s + k (k.p) t
  return to_f(x * c + (ky * z - kz * y) * s + kx * kd * t,
              y * c + (kz * x - kx * z) * s + ky * kd * t,
              z * c + (kx * y - ky * x) * s + kz * kd * t);
}

Rigid gen_rigid(int dim) {
  const int which = gen_int(0, dim == 3 ? 5 : 2);
  if (which == 0) {  // translate
    const float t[3] = {gen_float(-2, 2), gen_float(-2, 2), dim == 3 ? gen_float(-2, 2) : 0.f};
    return {".translate(" + vec_text(t, dim) + ")",
            [=](vec3 p) { return to_f(double(p.x) + t[0], double(p.y) + t[1], double(p.z) + t[2]); }};
  }
  if (dim == 2 && which == 1) {  // rotate(angle), counter-clockwise about z
    const float a = gen_float(-7, 7);
    return {".rotate(" + num(a) + ")", [=](vec3 p) { return rotate_point(p, 0, 0, 1, a); }};
  }
  if (dim == 2) {  // reflect(a, b): across the line through a and b
    vec2 pa{gen_float(-1, 1), gen_float(-1, 1)}, pb;
    do {
      pb = {gen_float(-1, 1), gen_float(-1, 1)};
    } while (length(pb - pa) < 0.1f);
    const float av[2] = {pa.x, pa.y}, bv[2] = {pb.x, pb.y};
    return {".reflect(" + vec_text(av, 2) + ", " + vec_text(bv, 2) + ")", [=](vec3 p) {
              const double dx = double(pb.x) - pa.x, dy = double(pb.y) - pa.y;
              const double d2 = dx * dx + dy * dy;
              const double vx = double(p.x) - pa.x, vy = double(p.y) - pa.y;
              const double t = (vx * dx + vy * dy) / d2;
              const double fx = pa.x + t * dx, fy = pa.y + t * dy;  // the foot on the line
              return to_f(2 * fx - p.x, 2 * fy - p.y, p.z);
            }};
  }
  if (which == 1) {  // rotate(axis, angle)
    vec3 k;
    do {
      k = gen_point(1.f);
    } while (length(k) < 0.2f);
    const float a = gen_float(-7, 7);
    const float kv[3] = {k.x, k.y, k.z};
    return {".rotate(" + vec_text(kv, 3) + ", " + num(a) + ")",
            [=](vec3 p) { return rotate_point(p, k.x, k.y, k.z, a); }};
  }
  if (which <= 4) {  // rotate_x / rotate_y / rotate_z
    const float a = gen_float(-7, 7);
    const int axis = which - 2;
    const char* names[3] = {"rotate_x", "rotate_y", "rotate_z"};
    return {std::string(".") + names[axis] + "(" + num(a) + ")", [=](vec3 p) {
              return rotate_point(p, axis == 0, axis == 1, axis == 2, a);
            }};
  }
  // reflect(n, h): across the plane dot(p, n) + h = 0 (n need not be unit)
  vec3 n;
  do {
    n = gen_point(1.f);
  } while (length(n) < 0.2f);
  const float h = gen_float(-1, 1);
  const float nv[3] = {n.x, n.y, n.z};
  return {".reflect(" + vec_text(nv, 3) + ", " + num(h) + ")", [=](vec3 p) {
            const double nn = double(n.x) * n.x + double(n.y) * n.y + double(n.z) * n.z;
            const double s = (double(p.x) * n.x + double(p.y) * n.y + double(p.z) * n.z + h) / nn;
            return to_f(p.x - 2 * s * n.x, p.y - 2 * s * n.y, p.z - 2 * s * n.z);
          }};
}

// f_T(T(p)) == f(p) for T a translation, rotation or reflection, within 1e-5.
TEST(UnitProperties, RigidTransformsPreserveDistances) {
  for (int dim : {2, 3}) {
    SCOPED_TRACE(dim);
    check_property(
        [dim] {
          const std::string base = gen_prim_text(dim);
          const Rigid t = gen_rigid(dim);
          const std::string moved = base + t.method;
          ShapePtr f = load(base), g = load(moved);
          const vec3 p = gen_point(2.f);
          const vec3 tp = t.apply(p);
          const float fp = eval_shape<float>(*f, p), gtp = eval_shape<float>(*g, tp);
          RC_LOG() << moved << " at T(" << p.x << ", " << p.y << ", " << p.z << "): " << gtp
                   << " vs " << fp;
          RC_ASSERT(std::fabs(gtp - fp) <= 1e-5f);
          // Twice: T(T^-1 (p)) for the reflections (their own inverse) is covered by symmetry.
          Tape tape = lower(*g);
          PointEvaluator pe(tape);
          RC_ASSERT(std::fabs(pe.eval(tp) - fp) <= 1e-5f);
        },
        /*seed=*/0xB16D + dim, 250);
  }
}

// Composition: a rotation followed by its inverse is the identity (language level).
TEST(UnitProperties, RotationThenInverseIsIdentity) {
  check_property(
      [] {
        const std::string base = gen_prim_text(3);
        vec3 k;
        do {
          k = gen_point(1.f);
        } while (length(k) < 0.2f);
        const float kv[3] = {k.x, k.y, k.z};
        const float a = gen_float(-4, 4);
        const std::string s = base + ".rotate(" + vec_text(kv, 3) + ", " + num(a) + ").rotate(" +
                              vec_text(kv, 3) + ", " + num(-a) + ")";
        ShapePtr f = load(base), g = load(s);
        const vec3 p = gen_point(2.f);
        RC_ASSERT(std::fabs(eval_shape<float>(*g, p) - eval_shape<float>(*f, p)) <= 1e-5f);
      },
      0xC0FFEE, 200);
}

// ---- 3. the tape evaluator agrees with the direct evaluation ---------------------------------

// Tolerance: |tape - direct| <= 1e-6 * max(1, |direct|) (absolute below 1, relative above).
// The two may differ by rounding only where the tape builder reassociates constants
// ((x + c1) + c2 -> x + (c1 + c2), (x * c1) * c2 -> x * (c1 * c2)).
void expect_tape_matches(const std::string& src, int points, float r = 3.f) {
  ShapePtr s = load(src);
  Tape tape = lower(*s);
  RC_ASSERT(tape.dim == s->dim);
  PointEvaluator pe(tape);
  for (int i = 0; i < points; ++i) {
    const vec3 p = gen_point(r);
    const float direct = eval_shape<float>(*s, p);
    const float taped = pe.eval(p);
    RC_LOG() << src << " at " << p.x << " " << p.y << " " << p.z << ": tape " << taped
             << " direct " << direct;
    if (std::isnan(direct)) {
      RC_ASSERT(std::isnan(taped));
      continue;
    }
    RC_ASSERT(std::fabs(taped - direct) <= 1e-6f * std::max(1.f, std::fabs(direct)));
  }
}

TEST(UnitTapeAgreement, EveryPrimitive) {
  int i = 0;
  for (const PrimitiveDef& def : primitives()) {
    SCOPED_TRACE(def.signature());
    check_property([&def] { expect_tape_matches(prim_text(def, gen_params(def)), 10); },
                   0x7A9E + i++, 40);
  }
}

// Each operator as a generator of a shape expression around generated children.
struct OpCase {
  const char* name;
  int dim;  // the dimension of the children it takes
  std::function<std::string()> make;
};

std::string g3() { return gen_prim_text(3); }
std::string g2() { return gen_prim_text(2); }
std::string v3(float lo, float hi) {
  const float v[3] = {gen_float(lo, hi), gen_float(lo, hi), gen_float(lo, hi)};
  return vec_text(v, 3);
}
std::string v2(float lo, float hi) {
  const float v[2] = {gen_float(lo, hi), gen_float(lo, hi)};
  return vec_text(v, 2);
}
std::string n(float lo, float hi) { return num(gen_float(lo, hi)); }
std::string whole(int lo, int hi) { return std::to_string(gen_int(lo, hi)); }

const std::vector<OpCase>& op_cases() {
  static const std::vector<OpCase> cases = {
      {"translate", 3, [] { return g3() + ".translate(" + v3(-2, 2) + ")"; }},
      {"translate2d", 2, [] { return g2() + ".translate(" + v2(-2, 2) + ")"; }},
      {"translate_chain", 3,
       [] { return g3() + ".translate(" + v3(-2, 2) + ").translate(" + v3(-2, 2) + ")"; }},
      {"rotate2d", 2, [] { return g2() + ".rotate(" + n(-7, 7) + ")"; }},
      {"rotate_axis", 3, [] { return g3() + ".rotate(" + v3(0.2f, 1) + ", " + n(-7, 7) + ")"; }},
      {"rotate_x", 3, [] { return g3() + ".rotate_x(" + n(-7, 7) + ")"; }},
      {"rotate_y", 3, [] { return g3() + ".rotate_y(" + n(-7, 7) + ")"; }},
      {"rotate_z", 3, [] { return g3() + ".rotate_z(" + n(-7, 7) + ")"; }},
      {"scale", 3, [] { return g3() + ".scale(" + n(0.3f, 3) + ")"; }},
      {"scale_chain", 3, [] { return g3() + ".scale(" + n(0.3f, 3) + ").scale(" + n(0.3f, 3) + ")"; }},
      {"scale_axes", 3, [] { return g3() + ".scale(" + v3(0.3f, 3) + ")"; }},
      {"scale_axes2d", 2, [] { return g2() + ".scale(" + v2(0.3f, 3) + ")"; }},
      {"mirror", 3, [] { return g3() + ".mirror(" + v3(0.1f, 1) + ")"; }},
      {"mirror2d", 2, [] { return g2() + ".mirror(" + v2(0.1f, 1) + ")"; }},
      {"reflect2d", 2, [] { return g2() + ".reflect([0, 0.5], " + v2(1, 2) + ")"; }},
      {"reflect3d", 3, [] { return g3() + ".reflect(" + v3(0.1f, 1) + ", " + n(-1, 1) + ")"; }},
      {"twist", 3, [] { return g3() + ".twist(" + n(-3, 3) + ")"; }},
      {"bend", 3, [] { return g3() + ".bend(" + n(-2, 2) + ")"; }},
      {"round", 3, [] { return g3() + ".round(" + n(0, 0.5f) + ")"; }},
      {"onion", 3, [] { return g3() + ".onion(" + n(0.01f, 0.3f) + ")"; }},
      {"onion2d", 2, [] { return g2() + ".onion(" + n(0.01f, 0.3f) + ")"; }},
      {"elongate", 3, [] { return g3() + ".elongate(" + v3(0, 1) + ")"; }},
      {"elongate2d", 2, [] { return g2() + ".elongate(" + v2(0, 1) + ")"; }},
      {"repeat", 3, [] { return g3() + ".repeat(" + v3(0.5f, 3) + ")"; }},
      {"repeat2d", 2, [] { return g2() + ".repeat(" + n(0.5f, 3) + ")"; }},
      {"repeat_limited", 3,
       [] {
         const std::string c = "[" + whole(0, 3) + ", " + whole(0, 3) + ", " + whole(0, 3) + "]";
         return g3() + ".repeat(" + v3(0.5f, 3) + ", " + c + ")";
       }},
      {"repeat_polar", 3, [] { return g3() + ".repeat_polar(" + whole(1, 12) + ")"; }},
      {"repeat_polar2d", 2, [] { return g2() + ".repeat_polar(" + whole(1, 12) + ")"; }},
      {"extrude", 2, [] { return g2() + ".extrude(" + n(0, 1.5f) + ")"; }},
      {"revolve", 2, [] { return g2() + ".revolve(" + n(-1, 1.5f) + ")"; }},
      {"union", 3, [] { return g3() + " | " + g3() + ".translate(" + v3(-1, 1) + ")"; }},
      {"union3", 3, [] { return "union(" + g3() + ", " + g3() + ", " + g3() + ")"; }},
      {"intersection", 3, [] { return g3() + " & " + g3() + ".translate(" + v3(-1, 1) + ")"; }},
      {"difference", 3, [] { return g3() + " - " + g3() + ".translate(" + v3(-1, 1) + ")"; }},
      {"difference2d", 2, [] { return g2() + " - " + g2(); }},
      {"xor", 3, [] { return "xor(" + g3() + ", " + g3() + ".translate(" + v3(-1, 1) + "))"; }},
      {"smooth_union", 3,
       [] { return "smooth_union(" + g3() + ", " + g3() + ".translate(" + v3(-1, 1) + "), " + n(0, 1) + ")"; }},
      {"smooth_intersection", 3,
       [] { return "smooth_intersection(" + g3() + ", " + g3() + ", " + n(0, 1) + ")"; }},
      {"smooth_difference", 3,
       [] { return "smooth_difference(" + g3() + ", " + g3() + ", " + n(0, 1) + ")"; }},
      {"smooth_union2d", 2, [] { return "smooth_union(" + g2() + ", " + g2() + ", " + n(0, 1) + ")"; }},
      {"displace", 3,
       [] { return g3() + ".displace(p => " + n(0, 0.3f) + " * sin(" + n(1, 6) + " * p.x) * cos(p.y))"; }},
      {"warp", 3,
       [] { return g3() + ".warp(p => [p.x, p.y + " + n(0, 0.5f) + " * sin(2 * p.x), p.z])"; }},
      {"field", 3,
       [] { return "field(p => length(p) - " + n(0.5f, 1.5f) + " + " + n(0, 0.2f) + " * sin(3 * p.x))"; }},
      {"nested", 3,
       [] {
         return "(" + g3() + ".twist(" + n(-2, 2) + ") | " + g3() + ".rotate_x(" + n(-3, 3) +
                ")).round(" + n(0, 0.2f) + ").repeat(" + v3(1, 3) + ").translate(" + v3(-1, 1) +
                ")";
       }},
  };
  return cases;
}

TEST(UnitTapeAgreement, EveryOperator) {
  int i = 0;
  for (const OpCase& c : op_cases()) {
    SCOPED_TRACE(c.name);
    check_property([&c] { expect_tape_matches(c.make(), 8); }, 0x0BE7 + i++, 25);
  }
}

// The Lipschitz bound a node declares (Shape::lipschitz, when known) holds between random
// pairs of nearby points: |f(p) - f(q)| <= L |p - q| (plus 2e-6 of float noise). Repetitions
// are left out: they keep the child's bound only when the child fits in its cell.
TEST(UnitProperties, DeclaredLipschitzBoundHolds) {
  int i = 0;
  for (const OpCase& c : op_cases()) {
    if (std::string(c.name).rfind("repeat", 0) == 0) continue;
    SCOPED_TRACE(c.name);
    check_property(
        [&c] {
          const std::string src = c.make();
          ShapePtr s = load(src);
          if (s->lipschitz < 0.f) return;  // unknown: nothing is claimed
          if (src.find(".repeat") != std::string::npos) return;
          // A twist's or bend's bound is claimed within kAxisMargin times its shape's radius
          // about the axis (the twisted field's slope grows without bound away from it).
          float axis_r = INFINITY;
          if (s->kind == NodeKind::Twist) axis_r = kAxisMargin * s->children[0]->bounds.radius_about_y();
          if (s->kind == NodeKind::Bend) axis_r = kAxisMargin * s->children[0]->bounds.radius_about_z();
          auto radius = [&](vec3 v) { return s->kind == NodeKind::Bend ? std::hypot(v.x, v.y) : std::hypot(v.x, v.z); };
          for (int k = 0; k < 10; ++k) {
            const vec3 p = gen_point(3.f);
            const vec3 q = p + gen_point(0.3f);
            if (radius(p) > axis_r || radius(q) > axis_r) continue;
            const float fp = eval_shape<float>(*s, p), fq = eval_shape<float>(*s, q);
            RC_LOG() << src << " L=" << s->lipschitz << " p=(" << p.x << ", " << p.y << ", "
                     << p.z << ") q=(" << q.x << ", " << q.y << ", " << q.z << "): " << fp
                     << ", " << fq;
            RC_ASSERT(std::fabs(fp - fq) <= s->lipschitz * length(p - q) * 1.0001f + 2e-6f);
          }
        },
        0x11F5 + i++, 25);
  }
}

// ---- 4. the gradient evaluator agrees with central differences -------------------------------

// Central differences of the point evaluator with step h = 1e-3, on seeded random points in
// [-2, 2]^3. Points near a kink are skipped: where the central differences with steps 1e-3 and
// 4e-3 disagree by more than 5e-3. The automatic gradient must then agree with the 1e-3 one
// within 1e-2 per component, and at least half of the points must be usable.
TEST(UnitGradient, AgreesWithCentralDifferences) {
  const std::vector<std::string> shapes = {
      "sphere(1)",
      "box([1, 0.5, 0.7])",
      "torus(1, 0.3)",
      "capsule([0, 0, 0], [1, 1, 0], 0.3)",
      "segment([0, -1, 0], [1, 0.5, 0.2])",
      "plane([1, 2, 3], 0.5)",
      "cylinder(0.5)",
      "circle(1)",
      "box([1, 0.5]).rotate(30deg)",
      "segment([0, 0], [1, 1])",
      "box([1, 0.5, 0.3]).rotate([1, 2, 3], 40deg)",
      "sphere(1).scale(2)",
      "sphere(1).scale([2, 1, 0.5])",
      "box([1, 0.2, 0.3]).twist(2)",
      "box([2, 0.2, 0.3]).bend(0.5)",
      "smooth_union(sphere(1), box([0.5, 0.5, 0.5]).translate([1, 0, 0]), 0.5)",
      "smooth_intersection(sphere(1), box([0.5, 0.5, 0.5]).translate([0.5, 0, 0]), 0.5)",
      "smooth_difference(sphere(1), box([0.5, 0.5, 0.5]).translate([0.8, 0, 0]), 0.5)",
      "sphere(1) - box([0.5, 0.5, 0.5]).translate([1, 0, 0])",
      "xor(sphere(1), sphere(0.7).translate([0.5, 0, 0]))",
      "sphere(0.3).translate([1, 0, 0]).repeat_polar(5)",
      "sphere(0.3).repeat([1, 1, 1])",
      "sphere(0.3).repeat([1, 1, 1], [1, 2, 1])",
      "box([1, 1, 1]).round(0.2)",
      "sphere(1).onion(0.1)",
      "sphere(0.5).elongate([0.5, 0.2, 0])",
      "sphere(0.5).translate([1, 0, 0]).mirror([1, 1, 0])",
      "sphere(0.5).translate([1, 0, 0]).reflect([1, 1, 0], 0.3)",
      "box([1, 0.5]).extrude(0.3)",
      "circle(0.3).revolve(1)",
      "sphere(1).displace(p => 0.1 * sin(5 * p.x))",
      "sphere(1).warp(p => [p.x, p.y + 0.3 * sin(2 * p.x), p.z])",
      "field(p => sin(3 * p.x) * cos(2 * p.y) + p.z * p.z - 0.5)",
      "field(p => exp(0.3 * p.x) + log(p.y * p.y + 1) - 1)",
      "field(p => pow(p.x * p.x + 1, 1.5) - atan(p.y, p.z + 3))",
      "field(p => tan(0.3 * p.x) + asin(0.5 * sin(p.y)) + acos(0.5 * cos(p.z)))",
      "field(p => atan(p.x) + sqrt(p.y * p.y + 0.5) / (p.z * p.z + 1))",
      "field(p => mod(p.x, 0.7) + fract(p.y) + abs(p.z) + floor(p.x) * 0.1 + sign(p.y))",
      "field(p => p.x > 0 ? p.x * p.y : p.z)",
      "field(p => min(p.x, p.y) + max(p.y * p.z, p.x) + clamp(p.z, -0.5, 0.5))",
      "field(p => length(p) - 1 + smoothstep(0, 1, p.x) + mix(p.y, p.z, 0.3))",
      "field(p => dot(normalize(p + [0, 0, 3]), [1, 2, 3]) + distance(p, [1, 1, 1]))",
  };
  std::mt19937 rng(20240611);
  std::uniform_real_distribution<float> u(-2.f, 2.f);
  for (const std::string& src : shapes) {
    SCOPED_TRACE(src);
    LoadResult r = load_shape_expression(src);
    ASSERT_TRUE(r.scene) << (r.error ? r.error->format() : "?");
    Tape tape = compile(*r.scene);
    PointEvaluator pe(tape);
    GradientEvaluator ge(tape);
    auto fd = [&](vec3 p, float h) {
      vec3 g;
      for (int i = 0; i < 3; ++i) {
        vec3 a = p, b = p;
        a[i] += h;
        b[i] -= h;
        g[i] = (pe.eval(a) - pe.eval(b)) / (2.f * h);
      }
      return g;
    };
    int used = 0, failures = 0;
    const int kPoints = 200;
    for (int k = 0; k < kPoints; ++k) {
      const vec3 p{u(rng), u(rng), u(rng)};
      const vec3 g1 = fd(p, 1e-3f), g4 = fd(p, 4e-3f);
      if (!(max_component(abs(g1 - g4)) <= 5e-3f)) continue;
      ++used;
      const Dual d = ge.eval(p);
      EXPECT_FLOAT_EQ(d.v, pe.eval(p)) << "value at " << p.x << " " << p.y << " " << p.z;
      const float err = max_component(abs(d.d - g1));
      if (!(err <= 1e-2f) && failures++ < 3)
        ADD_FAILURE() << "at (" << p.x << ", " << p.y << ", " << p.z << "): AD (" << d.d.x << ", "
                      << d.d.y << ", " << d.d.z << ") vs central differences (" << g1.x << ", "
                      << g1.y << ", " << g1.z << ")";
      if (tape.dim == 2) {
        EXPECT_EQ(d.d.z, 0.f);
      }
    }
    EXPECT_EQ(failures, 0);
    EXPECT_GE(used, kPoints / 2) << "too few points away from kinks";
  }
}

}  // namespace
