// Known bugs and spec mismatches found while writing the unit suite. These tests FAIL on the
// current source and are deliberately NOT listed in tests/unit.cmake; the owner adds this file
// to the sdfray_unit_tests sources once the fix lands (see the report).
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "sdfray/eval/point.hpp"
#include "sdfray/lang/evaluate.hpp"
#include "sdfray/scene/scene.hpp"
#include "sdfray/scene/shape.hpp"

namespace {

using namespace sdfray;

ShapePtr shape_of(const std::string& src) {
  LoadResult r = load_shape_expression(src);
  if (!r.scene) {
    ADD_FAILURE() << src << ": " << (r.error ? r.error->format() : "?");
    return nullptr;
  }
  return r.scene->shape;
}

// LANGUAGE.md: "`bend(k)` bends in the xy plane by `k * x` (opCheapBend)", and unlike twist no
// departure from Quilez is listed. opCheapBend is
//   float c = cos(k*p.x), s = sin(k*p.x); mat2 m = mat2(c,-s,s,c); vec3 q = vec3(m*p.xy, p.z);
// GLSL's mat2 is column-major, so m*p.xy = (c*x + s*y, -s*x + c*y). shape.cpp's Bend computes
// (c*x - s*y, s*x + c*y): the bend goes the other way (bend(k) is opCheapBend's bend(-k)).
TEST(UnitKnownBugs, KnownBug_BendDirectionIsOppositeToOpCheapBend) {
  ShapePtr bent = shape_of("box([2, 0.05, 0.1]).bend(0.5)");
  ShapePtr bar = shape_of("box([2, 0.05, 0.1])");
  ASSERT_TRUE(bent && bar);
  for (float x : {-1.5f, -0.7f, 0.4f, 1.f, 1.8f}) {
    for (float y : {-0.5f, -0.1f, 0.f, 0.3f, 0.6f}) {
      const float c = std::cos(0.5f * x), s = std::sin(0.5f * x);
      const vec3 q{c * x + s * y, -s * x + c * y, 0.02f};  // opCheapBend's point
      EXPECT_NEAR(eval_shape<float>(*bent, {x, y, 0.02f}), eval_shape<float>(*bar, q), 1e-5f)
          << "at (" << x << ", " << y << ")";
    }
  }
  // The bar's middle line under opCheapBend rises at both ends: y = x tan(k x) > 0.
  EXPECT_LT(eval_shape<float>(*bent, {1.f, std::tan(0.5f), 0.f}), 0.f);
}

// The brief for the tape passes: lower(sphere(1).translate([1,0,0]).translate([-1,0,0]))
// "equals that of sphere(1): compare to_text()". The instructions are the same, but the
// constant -1 is interned while the translations are lowered, so it comes out early and the
// texts differ (_3 const -1 ... vs ... _7 const -1).
TEST(UnitKnownBugs, KnownBug_CancelledTranslationTapeTextDiffers) {
  LoadResult a = load_shape_expression("sphere(1).translate([1, 0, 0]).translate([-1, 0, 0])");
  LoadResult b = load_shape_expression("sphere(1)");
  ASSERT_TRUE(a.scene && b.scene);
  EXPECT_EQ(lower(*a.scene->shape).to_text(), lower(*b.scene->shape).to_text());
}

// shape.cpp's tag_material<Sym> returns a constant distance untagged ("v.is_const() ? v : ..."),
// so a shape whose distance is a constant loses its material in the tape: here the max picks
// the constant field (1 > sphere's -5) and eval_material reports id 0 instead of 2 (`a`).
TEST(UnitKnownBugs, KnownBug_MaterialOfConstantFieldIsDropped) {
  LoadResult r = load_scene_text(
      "<t>", "material a { color: [1, 0, 0] }\nscene = field(p => 1).material(a) & sphere(5);\n");
  ASSERT_TRUE(r.scene) << (r.error ? r.error->format() : "?");
  const Tape t = compile(*r.scene);
  PointEvaluator pe(t);
  MaterialSample m;
  EXPECT_FLOAT_EQ(pe.eval_material({0, 0, 0}, &m), 1.f);
  EXPECT_EQ(m.id, 2);
}

}  // namespace
