// The tape passes of lowering (translation cancellation, constant folding, common
// subexpressions, dead code) and the material ids followed through min/max and smooth blends.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdio>
#include <vector>
#include <string>

#include <algorithm>
#include <random>

#include "sdfray/eval/batch.hpp"
#include "sdfray/eval/point.hpp"
#include "sdfray/ir/builder.hpp"
#include "sdfray/ir/tape.hpp"
#include "sdfray/lang/evaluate.hpp"
#include "sdfray/scene/scene.hpp"
#include "sdfray/scene/shape.hpp"
#include "test_util.hpp"

namespace {

using namespace sdfray;

Tape tape_of(const std::string& src) {
  LoadResult r = load_shape_expression(src);
  if (!r.scene) {
    ADD_FAILURE() << "`" << src << "` did not load: " << (r.error ? r.error->format() : "?");
    return Tape{};
  }
  return lower(*r.scene->shape);
}

// True if the tape adds (or subtracts) a nonzero constant directly to a coordinate.
bool adds_constant_to_var(const Tape& t) {
  auto is_var = [&](uint32_t i) {
    Op o = t.code[i].op;
    return o == Op::VarX || o == Op::VarY || o == Op::VarZ;
  };
  auto is_nonzero_const = [&](uint32_t i) {
    return t.code[i].op == Op::Const && t.code[i].imm != 0.f;
  };
  for (const Instr& in : t.code) {
    if (in.op == Op::AddImm && is_var(in.a) && in.imm != 0.f) return true;  // x + c, fused
    if (in.op == Op::Dist3 && (offset_of(in, 0) != 0.f || offset_of(in, 1) != 0.f || offset_of(in, 2) != 0.f))
      return true;  // |p + o| + r, fused
    if (in.op != Op::Add && in.op != Op::Sub) continue;
    if ((is_var(in.a) && is_nonzero_const(in.b)) || (is_var(in.b) && is_nonzero_const(in.a)))
      return true;
  }
  return false;
}

// The tape's text with constants written in place of their references and their own lines
// dropped: two tapes that compute the same instructions in the same order, but intern their
// constants at different places, have the same canonical text.
std::string canonical(const Tape& t) {
  std::vector<std::string> name(t.code.size());
  std::string out;
  int n = 0;
  for (size_t i = 0; i < t.code.size(); ++i) {
    const Instr& in = t.code[i];
    if (in.op == Op::Const) {
      char buf[32];
      std::snprintf(buf, sizeof buf, "%.9g", in.imm);
      name[i] = buf;
      continue;
    }
    name[i] = std::string("v");
    name[i] += std::to_string(n++);
    const OpInfo& info = op_info(in.op);
    out += name[i] + " = " + std::string(info.text);
    if (info.arity >= 1) out += " " + name[in.a];
    if (info.arity >= 2) out += " " + name[in.b];
    if (info.arity >= 3) out += " " + name[in.c];
    if (in.op == Op::Material) out += " #" + std::to_string(static_cast<int>(in.imm));
    if (in.op == Op::AddImm || in.op == Op::Dist3) {
      char buf[96];  // (four %.9g: up to 69 bytes)
      std::snprintf(buf, sizeof buf, " %.9g", in.imm);
      if (in.op == Op::Dist3)
        std::snprintf(buf, sizeof buf, " %.9g %.9g %.9g %.9g", offset_of(in, 0), offset_of(in, 1), offset_of(in, 2), in.imm);
      out += buf;
    }
    out += "\n";
  }
  return out + "out " + name.back() + "\n";
}

// ---- 5. tape passes ---------------------------------------------------------------------------

TEST(UnitTapePasses, OppositeTranslationsCancel) {
  const Tape plain = tape_of("sphere(1)");
  const Tape moved = tape_of("sphere(1).translate([1, 0, 0]).translate([-1, 0, 0])");
  EXPECT_FALSE(adds_constant_to_var(moved)) << moved.to_text();
  EXPECT_EQ(canonical(moved), canonical(plain)) << moved.to_text();
  EXPECT_EQ(moved.size(), plain.size());
  const Tape moved3 = tape_of("sphere(1).translate([1, 2, 3]).translate([-1, -2, -3])");
  EXPECT_FALSE(adds_constant_to_var(moved3)) << moved3.to_text();
  EXPECT_EQ(canonical(moved3), canonical(plain)) << moved3.to_text();
  // A single translation does add its offset.
  EXPECT_TRUE(adds_constant_to_var(tape_of("sphere(1).translate([1, 0, 0])")));
}

TEST(UnitTapePasses, TranslationsMergeIntoOneOffset) {
  const Tape two = tape_of("sphere(1).translate([1, 0, 0]).translate([0.5, 0, 0])");
  const Tape one = tape_of("sphere(1).translate([1.5, 0, 0])");
  EXPECT_EQ(canonical(two), canonical(one)) << two.to_text();
  EXPECT_EQ(two.count(Op::Add), one.count(Op::Add));
  EXPECT_EQ(two.size(), one.size());
}

TEST(UnitTapePasses, ConstantArgumentsAreFolded) {
  const Tape t = tape_of("box([2 * 0.25, 1, 1])");
  EXPECT_EQ(t.count(Op::Mul), 0u) << t.to_text();
  const std::string text = t.to_text();
  // |p| - 0.5 * size: the folded half-size, added as an immediate.
  EXPECT_NE(text.find(" -0.5\n"), std::string::npos) << text;
  EXPECT_EQ(text.find(" 0.25\n"), std::string::npos) << text;
  EXPECT_EQ(text.find("const 2\n"), std::string::npos) << text;
  EXPECT_EQ(t.to_text(), tape_of("box([0.5, 1, 1])").to_text());
}

TEST(UnitTapePasses, BuilderFoldsConstantInstructions) {
  // A field's expression built by hand: p.x + (2 + 3) * 4 folds to p.x + 20.
  auto k = [](float v) {
    auto e = std::make_shared<Expr>();
    e->op = Op::Const;
    e->imm = v;
    return ExprPtr(e);
  };
  auto op2 = [](Op op, ExprPtr a, ExprPtr b) {
    auto e = std::make_shared<Expr>();
    e->op = op;
    e->a = std::move(a);
    e->b = std::move(b);
    return ExprPtr(e);
  };
  auto x = std::make_shared<Expr>();
  x->op = Op::VarX;
  ExprPtr e = op2(Op::Add, x, op2(Op::Mul, op2(Op::Add, k(2), k(3)), k(4)));
  ShapePtr s = make_field(3, e, 1.f, true);
  const Tape t = lower(*s);
  EXPECT_EQ(t.to_text(), "_0 var-x\n_1 add-imm _0 20\n");
  PointEvaluator pe(t);
  EXPECT_FLOAT_EQ(pe.eval({1.5f, 0, 0}), 21.5f);

  // Fully constant: the tape is one constant.
  ShapePtr c = make_field(3, op2(Op::Mul, op2(Op::Add, k(2), k(3)), k(4)), 1.f, true);
  const Tape tc = lower(*c);
  EXPECT_EQ(tc.to_text(), "_0 const 20\n");

  // The builder directly: folding, identities, and hash-consing.
  TapeBuilder b;
  const uint32_t vx = b.var(0);
  float v = 0;
  EXPECT_TRUE(b.is_const(b.emit(Op::Sqrt, b.constant(16.f)), &v));
  EXPECT_EQ(v, 4.f);
  EXPECT_TRUE(b.is_const(b.emit(Op::Max, b.constant(-1.f), b.constant(2.f)), &v));
  EXPECT_EQ(v, 2.f);
  EXPECT_EQ(b.emit(Op::Add, vx, b.constant(0.f)), vx);  // x + 0
  EXPECT_EQ(b.emit(Op::Mul, vx, b.constant(1.f)), vx);  // x * 1
  EXPECT_EQ(b.emit(Op::Min, vx, vx), vx);               // min(x, x)
  const uint32_t s1 = b.emit(Op::Sin, vx), s2 = b.emit(Op::Sin, vx);
  EXPECT_EQ(s1, s2);  // computed once
  EXPECT_EQ(b.emit(Op::Add, vx, s1), b.emit(Op::Add, s1, vx));  // commutative: one form
}

TEST(UnitTapePasses, ZeroTimesXIsNotFolded) {
  // 0 * x is NaN for x = inf or NaN, so it must stay (NaN-safety).
  TapeBuilder b;
  const uint32_t vx = b.var(0);
  float v;
  EXPECT_FALSE(b.is_const(b.emit(Op::Mul, vx, b.constant(0.f)), &v));
}

TEST(UnitTapePasses, RepeatedSubexpressionComputedOnce) {
  const Tape t = tape_of("sphere(1).translate([1, 0, 0]) | sphere(1).translate([1, 0, 0]).round(0.1)");
  EXPECT_EQ(t.count(Op::Length3), 1u) << t.to_text();
  EXPECT_EQ(t.count(Op::Min), 1u) << t.to_text();
  PointEvaluator pe(t);
  EXPECT_NEAR(pe.eval({1, 0, 0}), -1.1f, 1e-6f);
  EXPECT_NEAR(pe.eval({3, 0, 0}), 0.9f, 1e-6f);
  // A union of a shape with itself is the shape.
  EXPECT_EQ(tape_of("sphere(1) | sphere(1)").to_text(), tape_of("sphere(1)").to_text());
}

TEST(UnitTapePasses, LetBoundShapeComputedOnce) {
  LoadResult r = load_scene_text("<test>", "let b = torus(1, 0.25);\nscene = b.round(0.1) | b.onion(0.05) | b;\n");
  ASSERT_TRUE(r.scene) << (r.error ? r.error->format() : "?");
  const Tape t = compile(*r.scene);
  EXPECT_EQ(t.count(Op::Sqrt), 2u) << t.to_text();  // length(p.xz) and length(q), once each
}

TEST(UnitTapePasses, DeadCodeIsRemoved) {
  // Nested scales cancel: every instruction of p * 2 then * 0.5 (and of d * 2 * 0.5) is dead.
  const Tape plain = tape_of("sphere(1)");
  const Tape scaled = tape_of("sphere(1).scale(2).scale(0.5)");
  EXPECT_EQ(scaled.count(Op::Mul), 0u) << scaled.to_text();
  EXPECT_EQ(scaled.to_text(), plain.to_text());
  // scale(1) and translate([0, 0, 0]) leave nothing behind.
  EXPECT_EQ(tape_of("sphere(1).scale(1).translate([0, 0, 0])").to_text(), plain.to_text());

  // The builder: instructions the output does not use are dropped, the rest renumbered.
  TapeBuilder b;
  const uint32_t vx = b.var(0), vy = b.var(1);
  b.emit(Op::Sin, vy);                                  // dead
  b.emit(Op::Mul, vy, b.constant(3.f));                 // dead
  const uint32_t out = b.emit(Op::Add, vx, b.constant(1.f));
  const Tape t = b.finish(out, 3);
  EXPECT_EQ(t.to_text(), "_0 var-x\n_1 add-imm _0 1\n");
  EXPECT_EQ(t.count(Op::VarY), 0u);
  EXPECT_EQ(t.count(Op::Sin), 0u);
  EXPECT_EQ(t.output(), 1u);
}

// finish() fuses x + constant (the constant becomes the immediate), the length of a 3-vector
// (sqrt(fma(a, a, fma(b, b, square(c))))), and the length of the point plus an offset, plus a
// constant (dist3: a moved sphere), where the parts have no other user: the same floats,
// fewer instructions. A part used elsewhere stays, and so does the pattern.
TEST(UnitTapePasses, FusedFormsComputeTheSameFloats) {
  const Tape sphere = tape_of("sphere(0.5).translate([0.25, -1, 3])");
  EXPECT_EQ(sphere.to_text(), "_0 dist3 -0.25 1 -3 -0.5\n");
  // The same field unfused, by hand: the floats are the fused tape's, bit for bit.
  Tape plain;
  plain.dim = 3;
  plain.code = {{Op::VarX},          {Op::Const, 0, 0, 0, -0.25f}, {Op::Add, 0, 1},  {Op::VarY},
                {Op::Const, 0, 0, 0, 1.f}, {Op::Add, 3, 4},        {Op::VarZ},       {Op::Const, 0, 0, 0, -3.f},
                {Op::Add, 6, 7},     {Op::Square, 8},              {Op::MulAdd, 5, 5, 9}, {Op::MulAdd, 2, 2, 10},
                {Op::Sqrt, 11},      {Op::Const, 0, 0, 0, -0.5f},  {Op::Add, 12, 13}};
  PointEvaluator fused(sphere), unfused(plain);
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-4.f, 4.f);
  for (int i = 0; i < 2000; ++i) {
    const vec3 p{u(rng), u(rng), u(rng)};
    const float a = fused.eval(p), b = unfused.eval(p);
    ASSERT_EQ(std::bit_cast<uint32_t>(a), std::bit_cast<uint32_t>(b)) << p.x << " " << p.y << " " << p.z;
  }
  // The squared length is also used on its own: no fusion (it would be computed twice).
  TapeBuilder b;
  const uint32_t x = b.var(0), y = b.var(1), z = b.var(2);
  const uint32_t sq = b.emit(Op::MulAdd, x, x, b.emit(Op::MulAdd, y, y, b.emit(Op::Square, z)));
  const Tape kept = b.finish(b.emit(Op::Add, b.emit(Op::Sqrt, sq), sq), 3);
  EXPECT_EQ(kept.count(Op::Length3), 0u) << kept.to_text();
  EXPECT_EQ(kept.count(Op::Sqrt), 1u) << kept.to_text();
  // A moved coordinate also used elsewhere: the distance is fused (it adds the offset itself)
  // and the coordinate stays for its other user; a length used elsewhere is not.
  TapeBuilder b2;
  const uint32_t mx = b2.emit(Op::Add, b2.var(0), b2.constant(0.5f));
  const uint32_t len = b2.emit(Op::Sqrt, b2.emit(Op::MulAdd, mx, mx, b2.emit(Op::MulAdd, b2.var(1), b2.var(1),
                                                                           b2.emit(Op::Square, b2.var(2)))));
  const Tape shared = b2.finish(b2.emit(Op::Mul, b2.emit(Op::Add, len, b2.constant(-1.f)), mx), 3);
  EXPECT_EQ(shared.to_text(), "_0 var-x\n_1 add-imm _0 0.5\n_2 dist3 0.5 0 0 -1\n_3 mul _1 _2\n");
  const Tape twice = b2.finish(b2.emit(Op::Mul, b2.emit(Op::Add, len, b2.constant(-1.f)), len), 3);
  EXPECT_EQ(twice.count(Op::Dist3), 0u) << twice.to_text();
  EXPECT_EQ(twice.count(Op::Length3), 1u) << twice.to_text();
  PointEvaluator s1(shared);
  Tape shared_plain;
  shared_plain.code = {{Op::VarX}, {Op::Const, 0, 0, 0, 0.5f}, {Op::Add, 0, 1}, {Op::VarY}, {Op::VarZ}, {Op::Square, 4},
                       {Op::MulAdd, 3, 3, 5}, {Op::MulAdd, 2, 2, 6}, {Op::Sqrt, 7}, {Op::Const, 0, 0, 0, -1.f},
                       {Op::Add, 8, 9}, {Op::Mul, 10, 2}};
  PointEvaluator s2(shared_plain);
  for (int i = 0; i < 200; ++i) {
    const vec3 p{u(rng), u(rng), u(rng)};
    ASSERT_EQ(std::bit_cast<uint32_t>(s1.eval(p)), std::bit_cast<uint32_t>(s2.eval(p)));
  }
  // A sphere at the origin: zero offsets (x + 0 would be x, but for the sign of a zero,
  // which its square loses), the same floats as the plain tape at signed zeros too.
  const Tape centred = tape_of("sphere(2)");
  ASSERT_EQ(centred.to_text(), "_0 dist3 0 0 0 -2\n");
  Tape by_hand;
  by_hand.code = {{Op::VarX}, {Op::VarY}, {Op::VarZ}, {Op::Square, 2}, {Op::MulAdd, 1, 1, 3}, {Op::MulAdd, 0, 0, 4},
                  {Op::Sqrt, 5},  {Op::Const, 0, 0, 0, -2.f}, {Op::Add, 6, 7}};
  PointEvaluator c1(centred), c2(by_hand);
  for (float v : {0.f, -0.f, 1e-30f, -3.f, 1e30f, std::numeric_limits<float>::infinity()})
    for (const vec3 p : {vec3{v, 0.f, -0.f}, vec3{-0.f, v, 0.f}, vec3{v, v, v}})
      EXPECT_EQ(std::bit_cast<uint32_t>(c1.eval(p)), std::bit_cast<uint32_t>(c2.eval(p))) << v;
}

TEST(UnitTapePasses, TapeDimension) {
  EXPECT_EQ(tape_of("circle(1)").dim, 2);
  EXPECT_EQ(tape_of("circle(1).extrude(1)").dim, 3);
  EXPECT_EQ(tape_of("sphere(1)").dim, 3);
}

// ---- 6. materials -----------------------------------------------------------------------------

const char* kMaterials =
    "material a { color: [1, 0, 0] }\n"
    "material b { color: [0, 0, 1] }\n";

Scene scene_of(const std::string& shape) {
  LoadResult r = load_scene_text("<test>", std::string(kMaterials) + "scene = " + shape + ";\n");
  if (!r.scene) {
    ADD_FAILURE() << shape << ": " << (r.error ? r.error->format() : "?");
    return Scene{};
  }
  return *r.scene;
}

TEST(UnitMaterials, IdsThroughUnion) {
  Scene sc = scene_of("sphere(1).material(a) | box([1, 1, 1]).translate([3, 0, 0]).material(b)");
  ASSERT_TRUE(sc.shape);
  ASSERT_EQ(sc.materials.size(), 4u);
  EXPECT_EQ(sc.materials[2].name, "a");
  EXPECT_EQ(sc.materials[3].name, "b");
  const Tape t = compile(sc);
  PointEvaluator pe(t);
  MaterialSample m;
  EXPECT_NEAR(pe.eval_material({0, 0, 0}, &m), -1.f, 1e-6f);
  EXPECT_EQ(m.id, 2);
  EXPECT_EQ(m.weight, 0.f);
  EXPECT_NEAR(pe.eval_material({3, 0, 0}, &m), -1.f, 1e-6f);
  EXPECT_EQ(m.id, 3);
  EXPECT_EQ(m.weight, 0.f);
  pe.eval_material({-5, 0, 0}, &m);
  EXPECT_EQ(m.id, 2);
  pe.eval_material({8, 0, 0}, &m);
  EXPECT_EQ(m.id, 3);
  // eval_material returns the same distance as eval.
  EXPECT_EQ(pe.eval_material({1.7f, 0.2f, 0}, &m), pe.eval({1.7f, 0.2f, 0}));
}

TEST(UnitMaterials, IdsThroughIntersectionAndDifference) {
  // max picks the larger: in an intersection the surface belongs to the farther shape.
  Scene sc = scene_of("sphere(1).material(a) & box([1, 1, 1]).translate([1, 0, 0]).material(b)");
  const Tape t = compile(sc);
  PointEvaluator pe(t);
  MaterialSample m;
  pe.eval_material({-0.9f, 0, 0}, &m);  // sphere -0.1, box 0.9: the box's side wins
  EXPECT_EQ(m.id, 3);
  pe.eval_material({0.9f, 0, 0}, &m);   // sphere -0.1, box -0.9: the sphere's
  EXPECT_EQ(m.id, 2);
  pe.eval_material({0.2f, 0, 0}, &m);   // sphere -0.8, box -0.2: the box's
  EXPECT_EQ(m.id, 3);
  pe.eval_material({0.5f, 0.8f, 0}, &m);  // sphere ~-0.057, box -0.2: the sphere's
  EXPECT_EQ(m.id, 2);
  // In a difference, the carved surface takes the carving shape's material.
  Scene sd = scene_of("box([1, 1, 1]).material(a) - sphere(0.5).translate([1, 0, 0]).material(b)");
  const Tape td = compile(sd);
  PointEvaluator pd(td);
  pd.eval_material({0.6f, 0, 0}, &m);  // box -0.4, -sphere = 0.1: in the cut, the sphere's
  EXPECT_EQ(m.id, 3);
  pd.eval_material({-0.9f, 0, 0}, &m);  // box -0.1, -sphere = -1.4: the box
  EXPECT_EQ(m.id, 2);
}

TEST(UnitMaterials, OuterMaterialOverridesInner) {
  Scene sc = scene_of("(sphere(1).material(a) | sphere(1).translate([3, 0, 0])).material(b)");
  const Tape t = compile(sc);
  PointEvaluator pe(t);
  MaterialSample m;
  pe.eval_material({0, 0, 0}, &m);
  EXPECT_EQ(m.id, 3);
  pe.eval_material({3, 0, 0}, &m);
  EXPECT_EQ(m.id, 3);
}

TEST(UnitMaterials, SmoothKernelsBlendMaterials) {
  // The exponential and root kernels blend materials by the same factor as the polynomial one.
  for (const char* kernel : {"exp", "root"}) {
    SCOPED_TRACE(kernel);
    Scene sc = scene_of(std::string("smooth_union(sphere(1).material(a), sphere(1).translate([2.5, "
                                    "0, 0]).material(b), 1, kernel: \"") +
                        kernel + "\")");
    const Tape t = compile(sc);
    PointEvaluator pe(t);
    MaterialSample m;
    EXPECT_NEAR(pe.eval_material({1.25f, 0, 0}, &m), 0.f, 1e-6f);  // a = b = 0.25: lowered by k / 4
    EXPECT_NEAR(m.weight, 0.5f, 1e-6f);
    EXPECT_EQ(m.other, m.id == 2 ? 3 : 2);
    pe.eval_material({1.f, 0, 0}, &m);  // a = 0, b = 0.5
    EXPECT_EQ(m.id, 2);
    EXPECT_EQ(m.other, 3);
    EXPECT_NEAR(m.weight, 0.25f, 1e-6f);
    pe.eval_material({0, 0, 0}, &m);
    EXPECT_EQ(m.id, 2);
    EXPECT_EQ(m.weight, 0.f);
  }
}

TEST(UnitMaterials, SmoothUnionBlendWeight) {
  // a = sphere(1), b = sphere(1) at x = 2.5, k = 1: the blend region is |a - b| < 1,
  // i.e. 0.75 < x < 1.75 on the x axis.
  Scene sc = scene_of("smooth_union(sphere(1).material(a), sphere(1).translate([2.5, 0, 0]).material(b), 1)");
  const Tape t = compile(sc);
  PointEvaluator pe(t);
  MaterialSample m;

  // Outside the blend region: one material, no weight.
  pe.eval_material({0, 0, 0}, &m);
  EXPECT_EQ(m.id, 2);
  EXPECT_EQ(m.weight, 0.f);
  pe.eval_material({2.5f, 0, 0}, &m);
  EXPECT_EQ(m.id, 3);
  EXPECT_EQ(m.weight, 0.f);
  pe.eval_material({0.7f, 0, 0}, &m);  // |a - b| = 1.1
  EXPECT_EQ(m.id, 2);
  EXPECT_EQ(m.weight, 0.f);

  // Inside it: the dominant (smaller) side, the other one, and weight h / 2 in (0, 0.5].
  EXPECT_NEAR(pe.eval_material({1.f, 0, 0}, &m), -0.0625f, 1e-6f);  // a = 0, b = 0.5, h = 0.5
  EXPECT_EQ(m.id, 2);
  EXPECT_EQ(m.other, 3);
  EXPECT_NEAR(m.weight, 0.25f, 1e-6f);
  pe.eval_material({1.5f, 0, 0}, &m);  // a = 0.5, b = 0: b dominates, h = 0.5
  EXPECT_EQ(m.id, 3);
  EXPECT_EQ(m.other, 2);
  EXPECT_NEAR(m.weight, 0.25f, 1e-6f);
  pe.eval_material({1.25f, 0, 0}, &m);  // equidistant: h = 1, the largest weight
  EXPECT_TRUE(m.id == 2 || m.id == 3);
  EXPECT_EQ(m.other, m.id == 2 ? 3 : 2);
  EXPECT_NEAR(m.weight, 0.5f, 1e-6f);
  for (int i = 0; i < 18; ++i) {
    if (i == 9) continue;  // x = 1.25: the tie
    const float x = 0.8f + 0.05f * static_cast<float>(i);
    pe.eval_material({x, 0.1f, 0}, &m);
    EXPECT_GT(m.weight, 0.f) << x;
    EXPECT_LE(m.weight, 0.5f) << x;
    EXPECT_EQ(m.id, x < 1.25f ? 2 : 3) << x;
  }
}

TEST(UnitMaterials, SmoothUnionOfOneMaterialHasNoBlend) {
  Scene sc = scene_of("smooth_union(sphere(1), sphere(1).translate([2.5, 0, 0]), 1).material(a)");
  const Tape t = compile(sc);
  PointEvaluator pe(t);
  MaterialSample m;
  pe.eval_material({1.25f, 0, 0}, &m);
  EXPECT_EQ(m.id, 2);
  EXPECT_EQ(m.weight, 0.f);
}

TEST(UnitMaterials, SmoothIntersectionAndDifferenceReportADominantSide) {
  Scene si = scene_of("smooth_intersection(sphere(1).material(a), sphere(1).translate([1, 0, 0]).material(b), 0.5)");
  const Tape ti = compile(si);
  PointEvaluator pi(ti);
  MaterialSample m;
  pi.eval_material({-0.9f, 0, 0}, &m);  // a = -0.1, b = 0.9: b is the farther, it dominates
  EXPECT_EQ(m.id, 3);
  EXPECT_EQ(m.weight, 0.f);
  pi.eval_material({0.5f, 0, 0}, &m);  // equidistant: fully in the blend
  EXPECT_TRUE(m.id == 2 || m.id == 3);
  EXPECT_NEAR(m.weight, 0.5f, 1e-6f);

  Scene sd = scene_of("smooth_difference(sphere(1).material(a), sphere(1).translate([1.5, 0, 0]).material(b), 1)");
  const Tape td = compile(sd);
  PointEvaluator pd(td);
  pd.eval_material({-0.5f, 0, 0}, &m);  // -a = 0.5, b = 1: h = 0.5, a dominates
  EXPECT_EQ(m.id, 2);
  EXPECT_EQ(m.other, 3);
  EXPECT_NEAR(m.weight, 0.25f, 1e-6f);
  pd.eval_material({-2.f, 0, 0}, &m);
  EXPECT_EQ(m.id, 2);
  EXPECT_EQ(m.weight, 0.f);
}

}  // namespace

namespace sdfray {
namespace {

TEST(UnitMaterials, AConstantFieldKeepsItsMaterial) {
  // field(p => 1) folds to a constant; its material must still reach the tape.
  Scene sc = scene_of("field(p => 1).material(a) & sphere(5)");
  ASSERT_TRUE(sc.shape);
  const Tape t = compile(sc);
  PointEvaluator pe(t);
  MaterialSample m;
  EXPECT_EQ(pe.eval_material({0, 0, 0}, &m), 1.f);
  EXPECT_EQ(m.id, 2);
}

}  // namespace
}  // namespace sdfray

namespace sdfray {
namespace {

// The batch evaluator's materials equal the point evaluator's at random points of a scene with
// tags under unions, a smooth blend, an intersection and a subtraction.
TEST(BatchMaterial, AgreesWithThePointEvaluator) {
  Scene s = test::must_load(R"(
    material a { color: [1, 0, 0] }
    material b { color: [0, 1, 0] }
    material c { color: [0, 0, 1] }
    scene = plane([0, 1, 0], 0).material(a)
          | smooth_union(sphere(0.5).material(b), box([0.4, 0.4, 0.4]).translate([0.6, 0.2, 0]).material(c), 0.3)
          | (box([0.3, 0.3, 0.3]) - sphere(0.35)).translate([-1, 0.3, 0]).material(c)
          | (sphere(0.4) & box([0.3, 0.5, 0.3])).translate([0, 0.3, 1]);)");
  Tape tape = compile(s);
  PointEvaluator pe(tape);
  BatchEvaluator be(tape);
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1.5f, 1.5f);
  int blended = 0, tagged[4] = {0, 0, 0, 0};
  for (int round = 0; round < 40; ++round) {
    constexpr int L = BatchEvaluator::kLanes;
    alignas(64) float x[L], y[L], z[L], f[L];
    MaterialSample m[L];
    const int n = 1 + round % L;
    for (int i = 0; i < n; ++i) x[i] = u(rng), y[i] = u(rng) * 0.5f + 0.3f, z[i] = u(rng);
    be.eval_material(x, y, z, n, f, m);
    for (int i = 0; i < n; ++i) {
      MaterialSample ref;
      const float d = pe.eval_material(vec3{x[i], y[i], z[i]}, &ref);
      ASSERT_EQ(f[i], d);
      ASSERT_EQ(m[i].id, ref.id) << x[i] << " " << y[i] << " " << z[i];
      ASSERT_EQ(m[i].other, ref.other);
      ASSERT_EQ(m[i].weight, ref.weight);
      blended += ref.weight > 0.f;
      tagged[std::clamp(ref.id, 0, 3)]++;
    }
  }
  // The points reach every branch: blends, each tag and the untagged intersection.
  EXPECT_GT(blended, 5);
  EXPECT_GT(tagged[0], 5);
  EXPECT_GT(tagged[2], 5);
  EXPECT_GT(tagged[3], 5);
}

// Values alone (values_only): the tape without its material tags computes the same floats
// with fewer instructions, and the batch evaluator's value runs (which use it) interleaved with
// its material runs (which do not) give the same values.
TEST(BatchMaterial, TaglessTapesComputeTheSameValues) {
  Scene s = test::must_load(R"(
    material a { color: [1, 0, 0] }
    material b { color: [0, 1, 0] }
    scene = smooth_union(sphere(0.5).material(a), box([0.4, 0.4, 0.4]).translate([0.6, 0.2, 0]).material(b), 0.3)
          | sphere(0.3).translate([-1, 0, 0]).material(b);)");
  const Tape tape = compile(s);
  const Tape values = values_only(tape);
  ASSERT_GT(tape.count(Op::Material), 0u);
  EXPECT_EQ(values.count(Op::Material), 0u);
  EXPECT_EQ(values.size(), tape.size() - tape.count(Op::Material));
  PointEvaluator pe(tape), pv(values);
  BatchEvaluator be(tape);
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1.5f, 1.5f);
  constexpr int L = BatchEvaluator::kLanes;
  for (int round = 0; round < 20; ++round) {
    alignas(64) float x[L], y[L], z[L], f[L], g[L];
    MaterialSample m[L];
    const int n = 1 + (round * 37) % L;
    for (int i = 0; i < n; ++i) x[i] = u(rng), y[i] = u(rng), z[i] = u(rng);
    be.eval(x, y, z, n, f);
    be.eval_material(x, y, z, n, g, m);
    for (int i = 0; i < n; ++i) {
      const float ref = pe.eval(vec3{x[i], y[i], z[i]});
      ASSERT_EQ(std::bit_cast<uint32_t>(pv.eval(vec3{x[i], y[i], z[i]})), std::bit_cast<uint32_t>(ref));
      ASSERT_EQ(std::bit_cast<uint32_t>(f[i]), std::bit_cast<uint32_t>(ref));
      ASSERT_EQ(std::bit_cast<uint32_t>(g[i]), std::bit_cast<uint32_t>(ref));
    }
  }
  // A tag as the result: its argument becomes the last instruction. A tape whose result would
  // not come last is kept as it is.
  Tape tagged_last;
  tagged_last.code = {Instr{Op::VarX}, Instr{Op::Material, 0, 0, 0, 2.f}};
  const Tape v1 = values_only(tagged_last);
  ASSERT_EQ(v1.size(), 1u);
  EXPECT_EQ(v1.code[0].op, Op::VarX);
  Tape unused;
  unused.code = {Instr{Op::VarX}, Instr{Op::VarY}, Instr{Op::Material, 0, 0, 0, 2.f}};
  EXPECT_TRUE(values_only(unused).same_as(unused));
}

}  // namespace
}  // namespace sdfray

namespace {

// uniform_material's answer, and whether the point evaluator agrees at 2,000 points of
// [-1.5, 1.5]^3: every point {id, 0, 0} where it says one id.
int uniform_checked(const std::string& src) {
  Scene s = test::must_load(src);
  Tape tape = compile(s);
  const int id = uniform_material(tape);
  if (id < 0) return id;
  PointEvaluator pe(tape);
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-1.5f, 1.5f);
  for (int i = 0; i < 2000; ++i) {
    MaterialSample m;
    pe.eval_material(vec3{u(rng), u(rng), u(rng)}, &m);
    EXPECT_EQ(m.id, id) << src;
    EXPECT_EQ(m.other, 0) << src;
    EXPECT_EQ(m.weight, 0.f) << src;
    if (m.id != id) break;
  }
  return id;
}

}  // namespace

// One material everywhere, however the shapes of that material are combined; none where
// two differ, or where a shape has none beside one that has.
TEST(UnitMaterials, UniformMaterialOfAField) {
  const std::string mats = "material a { color: [1, 0, 0] }\nmaterial b { color: [0, 1, 0] }\n";
  EXPECT_EQ(uniform_checked("scene = sphere(0.5) | box([0.3, 0.3, 0.3]).translate([0.6, 0, 0]);"), 0);
  const int a = uniform_checked(mats + "scene = sphere(0.5).material(a);");
  EXPECT_GT(a, 0);
  EXPECT_EQ(uniform_checked(mats + R"(scene = smooth_union(sphere(0.5).material(a),
      box([0.4, 0.4, 0.4]).translate([0.6, 0.2, 0]).material(a), 0.3)
      | (box([0.3, 0.3, 0.3]) - sphere(0.35)).translate([-1, 0.3, 0]).material(a)
      | (sphere(0.4) & box([0.3, 0.5, 0.3]).material(a)).translate([0, 0.3, 1]).material(a);)"), a);
  // The outer tag decides, whatever is inside it.
  EXPECT_EQ(uniform_checked(mats + "scene = (sphere(0.5).material(b) | box([0.3, 0.3, 0.3]).material(a)).material(a);"), a);
  EXPECT_EQ(uniform_checked(mats + "scene = sphere(0.5).material(a) | box([0.3, 0.3, 0.3]).translate([0.6, 0, 0]).material(b);"), -1);
  EXPECT_EQ(uniform_checked(mats + "scene = smooth_union(sphere(0.5).material(a), box([0.3, 0.3, 0.3]).translate([0.6, 0, 0]), 0.2);"), -1);
  EXPECT_EQ(uniform_checked(mats + "scene = sphere(0.5).material(a) - box([0.3, 0.3, 0.3]).material(b);"), -1);
}
