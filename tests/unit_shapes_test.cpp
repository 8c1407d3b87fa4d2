// Hand-computed values of every thesis primitive and every operator, at points inside, outside,
// on the surface and on edges/corners. Each value is checked twice: by the direct evaluation of
// the shape graph (eval_shape<float>) and by the tape the shape lowers to (PointEvaluator).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <vector>
#include <string>

#include "sdfray/eval/point.hpp"
#include "sdfray/lang/evaluate.hpp"
#include "sdfray/scene/scene.hpp"
#include "sdfray/scene/shape.hpp"

namespace {

using namespace sdfray;

const float kSqrt2 = std::sqrt(2.f);
const float kSqrt3 = std::sqrt(3.f);

ShapePtr shape_of(const std::string& src) {
  LoadResult r = load_shape_expression(src);
  if (!r.scene) {
    ADD_FAILURE() << "`" << src << "` did not load: " << (r.error ? r.error->format() : "?");
    return nullptr;
  }
  return r.scene->shape;
}

// Checks f(p) == expected for the shape `src`, directly and through its tape.
void expect_at(const std::string& src, vec3 p, float expected, float tol = 2e-5f) {
  ShapePtr s = shape_of(src);
  if (!s) return;
  const float direct = eval_shape<float>(*s, p);
  Tape tape = lower(*s);
  PointEvaluator pe(tape);
  const float taped = pe.eval(p);
  EXPECT_NEAR(direct, expected, tol) << src << " at (" << p.x << ", " << p.y << ", " << p.z
                                     << ") [direct]";
  EXPECT_NEAR(taped, expected, tol) << src << " at (" << p.x << ", " << p.y << ", " << p.z
                                    << ") [tape]";
}

// ---- primitives ------------------------------------------------------------------------------

// A tree far deeper than a stack has frames (a CSG-JSON chain of unions of any depth) is freed
// without recursion: a chain of 1,000,000 unions goes, and its deepest leaf, held here too, is
// then held by nothing else.
TEST(UnitShapes, DeepTreesAreFreedWithoutRecursion) {
  const ShapePtr leaf = std::make_shared<Shape>();
  ShapePtr tree = leaf;
  for (int i = 0; i < 1000000; ++i) {
    auto u = std::make_shared<Shape>();
    u->kind = NodeKind::Union;
    u->children = {tree, std::make_shared<Shape>()};
    tree = std::move(u);
  }
  EXPECT_EQ(leaf.use_count(), 2);
  tree.reset();
  EXPECT_EQ(leaf.use_count(), 1);
}

TEST(UnitShapes, Circle) {
  const std::string s = "circle(1)";
  EXPECT_EQ(shape_of(s)->dim, 2);
  expect_at(s, {0, 0, 0}, -1.f);
  expect_at(s, {2, 0, 0}, 1.f);
  expect_at(s, {0.6f, 0.8f, 0}, 0.f);
  expect_at(s, {3, 4, 0}, 4.f);
  expect_at(s, {3, 4, 9}, 4.f);  // 2D: z is ignored
  expect_at("circle(0.5)", {0, -0.25f, 0}, -0.25f);
}

TEST(UnitShapes, Box2D) {
  const std::string s = "box([1, 0.5])";
  EXPECT_EQ(shape_of(s)->dim, 2);
  expect_at(s, {0, 0, 0}, -0.5f);
  expect_at(s, {0.5f, 0.25f, 0}, -0.25f);   // inside, nearest the long side
  expect_at(s, {0.9f, 0, 0}, -0.1f);        // inside, nearest the short side
  expect_at(s, {2, 0, 0}, 1.f);             // outside, facing a side
  expect_at(s, {0, 1, 0}, 0.5f);
  expect_at(s, {1, 0, 0}, 0.f);             // on an edge
  expect_at(s, {1, 0.5f, 0}, 0.f);          // on a corner
  expect_at(s, {2, 1.5f, 0}, kSqrt2);       // outside a corner
  expect_at(s, {-4, -4.5f, 0}, 5.f);        // 3-4-5 from the corner (-1, -0.5)
  expect_at(s, {2, 1.5f, 5}, kSqrt2);       // z is ignored
}

TEST(UnitShapes, Segment2D) {
  const std::string s = "segment([0, 0], [2, 0])";
  EXPECT_EQ(shape_of(s)->dim, 2);
  expect_at(s, {1, 1, 0}, 1.f);
  expect_at(s, {1, -0.5f, 0}, 0.5f);
  expect_at(s, {1, 0, 0}, 0.f);
  expect_at(s, {-1, 0, 0}, 1.f);
  expect_at(s, {5, 4, 0}, 5.f);             // beyond b: distance to (2, 0)
  expect_at(s, {-3, -4, 0}, 5.f);           // beyond a
  expect_at("segment([1, 1], [3, 3])", {3, 1, 0}, kSqrt2);
  expect_at("segment([1, 1], [1, 1])", {4, 5, 0}, 5.f);  // degenerate: a point
}

TEST(UnitShapes, Sphere) {
  const std::string s = "sphere(1)";
  EXPECT_EQ(shape_of(s)->dim, 3);
  expect_at(s, {0, 0, 0}, -1.f);
  expect_at(s, {0.5f, 0, 0}, -0.5f);
  expect_at(s, {2, 0, 0}, 1.f);
  expect_at(s, {0, 0.6f, 0.8f}, 0.f);
  expect_at(s, {1, 2, 2}, 2.f);
  expect_at(s, {-1, -2, -2}, 2.f);
}

TEST(UnitShapes, Box3D) {
  const std::string s = "box([1, 2, 3])";
  EXPECT_EQ(shape_of(s)->dim, 3);
  expect_at(s, {0, 0, 0}, -1.f);
  expect_at(s, {0.5f, 1.9f, 0}, -0.1f);
  expect_at(s, {0, 0, -2.5f}, -0.5f);
  expect_at(s, {2, 0, 0}, 1.f);
  expect_at(s, {0, 0, 4}, 1.f);
  expect_at(s, {1, 0, 0}, 0.f);             // face
  expect_at(s, {1, 2, 0}, 0.f);             // edge
  expect_at(s, {1, 2, 3}, 0.f);             // corner
  expect_at(s, {2, 3, 0}, kSqrt2);          // outside an edge
  expect_at(s, {2, 3, 4}, kSqrt3);          // outside a corner
  expect_at(s, {-2, -3, -4}, kSqrt3);
  expect_at(s, {1, -6, 0}, 4.f);
}

TEST(UnitShapes, Plane) {
  // n is normalised: plane([0, 2, 0], 1) is y + 1.
  expect_at("plane([0, 2, 0], 1)", {0, 1, 0}, 2.f);
  expect_at("plane([0, 2, 0], 1)", {5, -1, 7}, 0.f);
  expect_at("plane([0, 2, 0], 1)", {0, -3, 0}, -2.f);
  expect_at("plane([3, 4, 0], 0)", {3, 4, 100}, 5.f);
  expect_at("plane([3, 4, 0], -5)", {3, 4, 0}, 0.f);
  expect_at("plane([0, 0, 1])", {1, 1, 2}, 2.f);  // h defaults to 0
  expect_at("plane([0, 0, -1], 0.5)", {0, 0, 2}, -1.5f);
}

TEST(UnitShapes, Segment3D) {
  const std::string s = "segment([0, 0, 0], [0, 2, 0])";
  EXPECT_EQ(shape_of(s)->dim, 3);
  expect_at(s, {1, 1, 0}, 1.f);
  expect_at(s, {0, 1, -0.5f}, 0.5f);
  expect_at(s, {0, 1, 0}, 0.f);
  expect_at(s, {0, 3, 0}, 1.f);
  expect_at(s, {3, -4, 0}, 5.f);
  expect_at(s, {0, 6, 3}, 5.f);
  expect_at("segment([1, 1, 1], [1, 1, 1])", {1, 4, 5}, 5.f);  // degenerate
}

TEST(UnitShapes, Capsule) {
  const std::string s = "capsule([0, 0, 0], [0, 2, 0], 0.5)";
  expect_at(s, {0, 1, 0}, -0.5f);
  expect_at(s, {0, 0, 0}, -0.5f);
  expect_at(s, {0.25f, 1, 0}, -0.25f);
  expect_at(s, {0.5f, 1, 0}, 0.f);
  expect_at(s, {0, 2.5f, 0}, 0.f);
  expect_at(s, {1, 1, 0}, 0.5f);
  expect_at(s, {0, 3, 0}, 0.5f);
  expect_at(s, {3, -4, 0}, 4.5f);
}

TEST(UnitShapes, Torus) {
  const std::string s = "torus(1, 0.25)";
  expect_at(s, {1, 0, 0}, -0.25f);
  expect_at(s, {0, 0, -1}, -0.25f);
  expect_at(s, {0, 0, 0}, 0.75f);            // the hole's centre
  expect_at(s, {2, 0, 0}, 0.75f);
  expect_at(s, {1, 1, 0}, 0.75f);
  expect_at(s, {0, 0, 1.25f}, 0.f);
  expect_at(s, {0, 1, 0}, kSqrt2 - 0.25f);
  expect_at(s, {std::sqrt(0.5f), 0.1f, std::sqrt(0.5f)}, -0.15f);
}

TEST(UnitShapes, CylinderInfiniteAlongY) {
  const std::string s = "cylinder(1)";
  expect_at(s, {0, 0, 0}, -1.f);
  expect_at(s, {0, 5, 0}, -1.f);
  expect_at(s, {0, -1000, 0}, -1.f);
  expect_at(s, {3, 100, 4}, 4.f);
  expect_at(s, {1, -7, 0}, 0.f);
  expect_at(s, {0, 3, 0.5f}, -0.5f);
  expect_at(s, {2, 0, 0}, 1.f);
}

// ---- transforms ------------------------------------------------------------------------------

TEST(UnitOperators, Translate) {
  expect_at("sphere(1).translate([1, 2, 3])", {1, 2, 3}, -1.f);
  expect_at("sphere(1).translate([1, 2, 3])", {1, 2, 5}, 1.f);
  expect_at("sphere(1).translate([1, 2, 3])", {0, 0, 0}, std::sqrt(14.f) - 1.f);
  expect_at("circle(1).translate([1, 0])", {3, 0, 0}, 1.f);
  expect_at("circle(1).translate([1, 0])", {1, 0, 0}, -1.f);
  expect_at("box([1, 1, 1]).translate([0, -2, 0])", {0, 0, 0}, 1.f);
}

TEST(UnitOperators, Rotate2DCounterClockwise) {
  // A disc at (1, 0) turned by 90 degrees counter-clockwise sits at (0, 1).
  const std::string s = "circle(0.5).translate([1, 0]).rotate(90deg)";
  expect_at(s, {0, 1, 0}, -0.5f);
  expect_at(s, {0, -1, 0}, 1.5f);
  expect_at(s, {1, 0, 0}, kSqrt2 - 0.5f);
  expect_at("box([1, 0.1]).rotate(90deg)", {0, 1, 0}, 0.f);
  expect_at("box([1, 0.1]).rotate(90deg)", {0, 0.5f, 0}, -0.1f);
  expect_at("box([1, 0.1]).rotate(90deg)", {0.5f, 0, 0}, 0.4f);
  expect_at("circle(0.5).translate([1, 0]).rotate(45deg)",
            {std::sqrt(0.5f), std::sqrt(0.5f), 0}, -0.5f);
}

TEST(UnitOperators, RotateY_RightHandRule) {
  // box([1, 0.1, 0.1]).rotate_y(90deg) extends along z.
  const std::string bar = "box([1, 0.1, 0.1]).rotate_y(90deg)";
  expect_at(bar, {0, 0, 1}, 0.f);
  expect_at(bar, {0, 0, -0.5f}, -0.1f);
  expect_at(bar, {0.5f, 0, 0}, 0.4f);
  expect_at(bar, {0, 0, 2}, 1.f);
  // Right-hand rule about +y: +x turns to -z.
  const std::string ball = "sphere(0.5).translate([1, 0, 0]).rotate_y(90deg)";
  expect_at(ball, {0, 0, -1}, -0.5f);
  expect_at(ball, {0, 0, 1}, 1.5f);
  expect_at(ball, {1, 0, 0}, kSqrt2 - 0.5f);
}

TEST(UnitOperators, RotateXZAndAxis) {
  // rotate_x: +y turns to +z; rotate_z: +x turns to +y; rotate(axis, a) normalises the axis.
  expect_at("sphere(0.5).translate([0, 1, 0]).rotate_x(90deg)", {0, 0, 1}, -0.5f);
  expect_at("sphere(0.5).translate([0, 1, 0]).rotate_x(90deg)", {0, 1, 0}, kSqrt2 - 0.5f);
  expect_at("sphere(0.5).translate([1, 0, 0]).rotate_z(90deg)", {0, 1, 0}, -0.5f);
  expect_at("sphere(0.5).translate([1, 0, 0]).rotate([0, 0, 2], 90deg)", {0, 1, 0}, -0.5f);
  expect_at("sphere(0.5).translate([1, 0, 0]).rotate([0, 1, 0], 180deg)", {-1, 0, 0}, -0.5f);
  // About the diagonal by 120 degrees: x -> y -> z -> x.
  expect_at("sphere(0.25).translate([1, 0, 0]).rotate([1, 1, 1], 120deg)", {0, 1, 0}, -0.25f);
  expect_at("sphere(0.25).translate([0, 0, 1]).rotate([1, 1, 1], 120deg)", {1, 0, 0}, -0.25f);
  // Distances are preserved by rotation.
  expect_at("box([1, 2, 3]).rotate_x(37deg)", {0, 0, 0}, -1.f);
}

TEST(UnitOperators, ScaleUniformIsExact) {
  expect_at("sphere(1).scale(2)", {3, 0, 0}, 1.f);
  expect_at("sphere(1).scale(2)", {0, 0, 0}, -2.f);
  expect_at("sphere(1).scale(2)", {0, 2, 0}, 0.f);
  expect_at("box([1, 1, 1]).scale(0.5)", {1, 1, 0}, std::sqrt(0.5f));
  expect_at("sphere(1).scale([2, 2, 2])", {3, 0, 0}, 1.f);  // a uniform vector is uniform
  expect_at("circle(1).scale(3)", {0, 4, 0}, 1.f);
  EXPECT_EQ(shape_of("sphere(1).scale([2, 2, 2])")->kind, NodeKind::Scale);
  EXPECT_TRUE(shape_of("sphere(1).scale(2)")->exact);
}

TEST(UnitOperators, ScaleNonUniformIsABound) {
  // f(p / s) * min(s).
  const std::string s = "sphere(1).scale([2, 1, 1])";
  EXPECT_EQ(shape_of(s)->kind, NodeKind::ScaleAxes);
  EXPECT_FALSE(shape_of(s)->exact);
  expect_at(s, {4, 0, 0}, 1.f);   // the true distance is 2: a bound
  expect_at(s, {0, 3, 0}, 2.f);
  expect_at(s, {0, 0, 0}, -1.f);
  expect_at(s, {2, 0, 0}, 0.f);
  expect_at("sphere(1).scale([2, 3, 4])", {0, 6, 0}, 2.f);
  expect_at("sphere(1).scale([2, 3, 4])", {0, 0, 8}, 2.f);
  expect_at("circle(1).scale([2, 1])", {4, 0, 0}, 1.f);
  expect_at("circle(1).scale([2, 1])", {0, 3, 0}, 2.f);
}

TEST(UnitOperators, Mirror) {
  // A fold: keeps the half-space the normal points to, plus its image.
  const std::string s = "sphere(0.5).translate([1, 0, 0]).mirror([1, 0, 0])";
  expect_at(s, {1, 0, 0}, -0.5f);
  expect_at(s, {-1, 0, 0}, -0.5f);
  expect_at(s, {0, 0, 0}, 0.5f);
  expect_at(s, {-3, 0, 0}, 1.5f);
  // The other half-space: the sphere lies on the discarded side.
  const std::string t = "sphere(0.5).translate([1, 0, 0]).mirror([-1, 0, 0])";
  expect_at(t, {1, 0, 0}, 1.5f);
  expect_at(t, {-1, 0, 0}, 1.5f);
  // A diagonal, unnormalised normal.
  const std::string u = "sphere(0.5).translate([1, 1, 0]).mirror([2, 2, 0])";
  expect_at(u, {-1, -1, 0}, -0.5f);
  expect_at(u, {1, 1, 0}, -0.5f);
  expect_at("circle(0.5).translate([0, 2]).mirror([0, 1])", {0, -2, 0}, -0.5f);
}

TEST(UnitOperators, Reflect2DThroughTwoPoints) {
  // Across the line y = x: the disc at (2, 0) goes to (0, 2).
  const std::string s = "circle(0.5).translate([2, 0]).reflect([0, 0], [1, 1])";
  expect_at(s, {0, 2, 0}, -0.5f);
  expect_at(s, {2, 0, 0}, std::sqrt(8.f) - 0.5f);
  // Across the line y = 1 (not through the origin).
  const std::string t = "circle(0.5).translate([2, 0]).reflect([0, 1], [1, 1])";
  expect_at(t, {2, 2, 0}, -0.5f);
  expect_at(t, {2, 0, 0}, 1.5f);
  // The order of the points does not matter.
  expect_at("circle(0.5).translate([2, 0]).reflect([1, 1], [0, 1])", {2, 2, 0}, -0.5f);
}

TEST(UnitOperators, Reflect3DPlane) {
  // Across the plane x - 1 = 0: the sphere at (2, 0, 0) goes to the origin.
  expect_at("sphere(0.5).translate([2, 0, 0]).reflect([1, 0, 0], -1)", {0, 0, 0}, -0.5f);
  expect_at("sphere(0.5).translate([2, 0, 0]).reflect([1, 0, 0], -1)", {2, 0, 0}, 1.5f);
  // An unnormalised normal: 2x - 2 = 0 is the same plane.
  expect_at("sphere(0.5).translate([2, 0, 0]).reflect([2, 0, 0], -2)", {0, 0, 0}, -0.5f);
  // Through the origin by default.
  expect_at("sphere(0.5).translate([0, 0, 3]).reflect([0, 0, 1])", {0, 0, -3}, -0.5f);
}

TEST(UnitOperators, TwistTurnsCrossSectionByPlusKY) {
  // A thin vertical rod at x = 1 twisted by k = 90deg per unit height: at y = 1 its
  // cross-section is turned by +90 degrees about y (right-hand rule: +x -> -z).
  const std::string s = "cylinder(0.1).translate([1, 0, 0]).twist(90deg)";
  expect_at(s, {1, 0, 0}, -0.1f);
  expect_at(s, {0, 1, -1}, -0.1f);
  expect_at(s, {0, 1, 1}, 1.9f);
  expect_at(s, {-1, 2, 0}, -0.1f);
  expect_at(s, {0, -1, 1}, -0.1f);
  // The axis is untouched.
  expect_at("box([0.5, 1, 0.5]).twist(3)", {0, 0.3f, 0}, -0.5f);
}

TEST(UnitOperators, BendIsIdentityOnTheYZPlaneAndPreservesRadius) {
  // bend(k) rotates the xy-plane point by an angle proportional to x: at x = 0 nothing turns,
  // and the distance from the z axis is kept. (The direction is checked in the known-bug
  // file, see the report.)
  const std::string s = "box([2, 0.2, 0.3]).bend(0.5)";
  expect_at(s, {0, 0, 0}, -0.2f);
  expect_at(s, {0, 0.1f, 0}, -0.1f);
  expect_at(s, {0, 0, 1}, 0.7f);
  expect_at("sphere(1).bend(0.7)", {1.5f, 0.3f, 0.2f},
            std::sqrt(1.5f * 1.5f + 0.3f * 0.3f + 0.2f * 0.2f) - 1.f);
  // With k = 0 it is the identity.
  expect_at("box([1, 0.2, 0.3]).bend(0)", {1.5f, 0, 0}, 0.5f);
}

TEST(UnitOperators, Round) {
  expect_at("box([1, 1, 1]).round(0.1)", {1.2f, 0, 0}, 0.1f);
  expect_at("box([1, 1, 1]).round(0.1)", {0, 0, 0}, -1.1f);
  expect_at("box([1, 1, 1]).round(0.1)", {2, 2, 2}, kSqrt3 - 0.1f);
  expect_at("box([1, 1, 1]).round(0.1)", {1.1f, 0, 0}, 0.f);
  expect_at("box([1, 0.5]).round(0.25)", {2, 1.5f, 0}, kSqrt2 - 0.25f);
}

TEST(UnitOperators, Onion) {
  const std::string s = "sphere(1).onion(0.1)";
  expect_at(s, {0, 0, 0}, 0.9f);    // the hollow centre is outside
  expect_at(s, {1, 0, 0}, -0.1f);
  expect_at(s, {1.05f, 0, 0}, -0.05f);
  expect_at(s, {0.9f, 0, 0}, 0.f);
  expect_at(s, {2, 0, 0}, 0.9f);
  expect_at("circle(1).onion(0.2)", {0, 0.5f, 0}, 0.3f);
}

TEST(UnitOperators, Elongate) {
  const std::string s = "sphere(1).elongate([1, 0, 0])";
  expect_at(s, {0, 0, 0}, -1.f);
  expect_at(s, {0.7f, 0, 0}, -1.f);
  expect_at(s, {2, 0, 0}, 0.f);
  expect_at(s, {3, 0, 0}, 1.f);
  expect_at(s, {-3, 0, 0}, 1.f);
  expect_at(s, {0.5f, 2, 0}, 1.f);
  expect_at(s, {1.5f, 1, 0}, std::sqrt(1.25f) - 1.f);
  expect_at("circle(1).elongate([0, 1])", {0, 3, 0}, 1.f);
  expect_at("box([1, 1, 1]).elongate([1, 2, 3])", {0, 0, 5}, 1.f);
}

TEST(UnitOperators, ElongateExactKeepsTheInterior) {
  const std::string s = "sphere(1).elongate([1, 1, 1], form: \"exact\")";
  expect_at(s, {0, 0, 0}, -2.f);  // the core's depth 1 plus the radius
  expect_at(s, {0.5f, 0, 0}, -1.5f);
  expect_at(s, {0.5f, 0.8f, 0.2f}, -1.2f);
  expect_at(s, {2, 0, 0}, 0.f);
  expect_at(s, {3, 2, 1}, std::sqrt(5.f) - 1.f);
  // The clamp form is constant over the core.
  expect_at("sphere(1).elongate([1, 1, 1])", {0.5f, 0.8f, 0.2f}, -1.f);
  expect_at("sphere(1).elongate([1, 1, 1], form: \"clamp\")", {0, 0, 0}, -1.f);
  // 2D: the depth over x and y only.
  expect_at("circle(1).elongate([1, 0.5], form: \"exact\")", {0, 0, 0}, -1.5f);
  expect_at("circle(1).elongate([1, 0.5], form: \"exact\")", {0.2f, 0.1f, 0}, -1.4f);
  expect_at("circle(1).elongate([1, 0.5], form: \"exact\")", {2.5f, 0, 0}, 0.5f);
  // One axis elongated: the two forms agree (the core is flat).
  expect_at("sphere(1).elongate([1, 0, 0], form: \"exact\")", {0.5f, 0, 0}, -1.f);
}

TEST(UnitOperators, RepeatMirrored) {
  // Copies at every whole x, the odd ones mirrored: centres 0.15, 0.85, 2.15, -1.15, ...
  const std::string s = "circle(0.2).translate([0.15, 0]).repeat_mirrored([1, 0])";
  expect_at(s, {0.15f, 0, 0}, -0.2f);
  expect_at(s, {0.85f, 0, 0}, -0.2f);
  expect_at(s, {1.15f, 0, 0}, 0.1f);
  expect_at(s, {2.15f, 0, 0}, -0.2f);
  expect_at(s, {-0.85f, 0, 0}, 0.1f);
  expect_at(s, {-1.15f, 0, 0}, -0.2f);
  expect_at(s, {0.15f, 1, 0}, 0.8f);  // a 0 period leaves y alone
}

TEST(UnitOperators, RepeatInfinite) {
  const std::string s = "sphere(0.5).repeat([2, 0, 0])";
  expect_at(s, {0, 0, 0}, -0.5f);
  expect_at(s, {4, 0, 0}, -0.5f);
  expect_at(s, {-200, 0, 0}, -0.5f);
  expect_at(s, {1, 0, 0}, 0.5f);     // half way between copies
  expect_at(s, {5.2f, 0, 0}, 0.3f);
  expect_at(s, {0, 3, 0}, 2.5f);     // a 0 period leaves y alone
  expect_at(s, {4, 0, 3}, 2.5f);
  const std::string all = "sphere(0.5).repeat(2)";
  expect_at(all, {4, -4, 6}, -0.5f);
  expect_at(all, {0, 3, 0}, 0.5f);
  expect_at("circle(0.25).repeat([1, 1])", {3, -2, 0}, -0.25f);
  expect_at("circle(0.25).repeat([1, 1])", {3.5f, -2, 0}, 0.25f);
}

TEST(UnitOperators, RepeatLimited) {
  // Copies at x = -2, 0, 2 only.
  const std::string s = "sphere(0.5).repeat([2, 0, 0], [1, 0, 0])";
  expect_at(s, {2, 0, 0}, -0.5f);
  expect_at(s, {-2, 0, 0}, -0.5f);
  expect_at(s, {4, 0, 0}, 1.5f);
  expect_at(s, {-6, 0, 0}, 3.5f);
  expect_at(s, {1, 0, 0}, 0.5f);
  expect_at("circle(0.25).repeat([1, 1], [2, 0])", {2, 0, 0}, -0.25f);
  expect_at("circle(0.25).repeat([1, 1], [2, 0])", {3, 0, 0}, 0.75f);
  expect_at("circle(0.25).repeat([1, 1], [2, 0])", {0, 1, 0}, 0.75f);
}

TEST(UnitOperators, RepeatPolar) {
  // 3D: four copies about y, in the xz plane.
  const std::string s = "sphere(0.25).translate([1, 0, 0]).repeat_polar(4)";
  expect_at(s, {1, 0, 0}, -0.25f);
  expect_at(s, {0, 0, 1}, -0.25f);
  expect_at(s, {-1, 0, 0}, -0.25f);
  expect_at(s, {0, 0, -1}, -0.25f);
  expect_at(s, {0, 0, 0}, 0.75f);
  expect_at(s, {std::sqrt(0.5f), 0, std::sqrt(0.5f)},
            std::sqrt(2.f - 2.f * std::sqrt(0.5f)) - 0.25f);  // on a sector boundary
  expect_at(s, {2, 0, 0}, 0.75f);
  // 2D: three copies about the origin.
  const std::string t = "circle(0.25).translate([1, 0]).repeat_polar(3)";
  const float c = std::cos(2.f * kPi / 3.f), sn = std::sin(2.f * kPi / 3.f);
  expect_at(t, {c, sn, 0}, -0.25f);
  expect_at(t, {c, -sn, 0}, -0.25f);
  expect_at(t, {1, 0, 0}, -0.25f);
  expect_at(t, {-1, 0, 0}, 1.f - 0.25f);  // half way between two copies at +-120deg
}

TEST(UnitOperators, Extrude) {
  const std::string s = "box([1, 0.5]).extrude(0.2)";
  EXPECT_EQ(shape_of(s)->dim, 3);
  expect_at(s, {0, 0, 0}, -0.2f);
  expect_at(s, {0, 0.45f, 0}, -0.05f);
  expect_at(s, {0, 0, 1}, 0.8f);
  expect_at(s, {0, 0, -1}, 0.8f);
  expect_at(s, {2, 0, 0}, 1.f);
  expect_at(s, {2, 0, 1}, std::sqrt(1.64f));
  expect_at(s, {0, 0.5f, 0.2f}, 0.f);
  expect_at("circle(1).extrude(1)", {0, 0, 0}, -1.f);
  expect_at("circle(1).extrude(1)", {4, 0, 5}, 5.f);
}

TEST(UnitOperators, Revolve) {
  const std::string s = "circle(0.25).revolve(1)";  // a torus(1, 0.25)
  EXPECT_EQ(shape_of(s)->dim, 3);
  expect_at(s, {1, 0, 0}, -0.25f);
  expect_at(s, {0, 0, -1}, -0.25f);
  expect_at(s, {0, 0, 0}, 0.75f);
  expect_at(s, {0, 1, 0}, kSqrt2 - 0.25f);
  expect_at("box([0.5, 1]).revolve(2)", {2, 0, 0}, -0.5f);
  expect_at("box([0.5, 1]).revolve(2)", {0, 0, 0}, 1.5f);
  expect_at("box([0.5, 1]).revolve(2)", {0, 0, 2.5f}, 0.f);
  expect_at("circle(1).revolve()", {0, 2, 0}, 1.f);  // offset 0: a sphere
  expect_at("circle(1).revolve()", {0.6f, 0, 0.8f}, 0.f);
}

// ---- booleans -------------------------------------------------------------------------------

const std::string kA = "sphere(1)";
const std::string kB = "sphere(1).translate([1.5, 0, 0])";

TEST(UnitBooleans, Union) {
  expect_at(kA + " | " + kB, {0, 0, 0}, -1.f);
  expect_at(kA + " | " + kB, {3, 0, 0}, 0.5f);
  expect_at(kA + " | " + kB, {0.75f, 0, 0}, -0.25f);
  expect_at("union(" + kA + ", " + kB + ")", {3, 0, 0}, 0.5f);
  expect_at("union(" + kA + ", " + kB + ", sphere(1).translate([0, 5, 0]))", {0, 4, 0}, -0.f);
  expect_at("union(" + kA + ", " + kB + ", sphere(1).translate([0, 5, 0]))", {0, 3, 0}, 1.f);
}

TEST(UnitBooleans, Intersection) {
  expect_at(kA + " & " + kB, {0.75f, 0, 0}, -0.25f);
  expect_at(kA + " & " + kB, {0, 0, 0}, 0.5f);
  expect_at(kA + " & " + kB, {3, 0, 0}, 2.f);
  expect_at("intersection(" + kA + ", " + kB + ", box([0.1, 5, 5]).translate([0.75, 0, 0]))",
            {0.75f, 0, 0}, -0.1f);
}

TEST(UnitBooleans, Difference) {
  expect_at(kA + " - " + kB, {0, 0, 0}, -0.5f);
  expect_at(kA + " - " + kB, {1.5f, 0, 0}, 1.f);
  expect_at(kA + " - " + kB, {-0.5f, 0, 0}, -0.5f);
  expect_at(kA + " - " + kB, {-2, 0, 0}, 1.f);
  expect_at("difference(" + kA + ", " + kB + ")", {0, 0, 0}, -0.5f);
  expect_at("box([1, 1, 1]) - sphere(0.6)", {0, 0, 0}, 0.6f);
  expect_at("box([1, 1, 1]) - sphere(0.6)", {0.8f, 0, 0}, -0.2f);
}

TEST(UnitBooleans, Xor) {
  expect_at("xor(" + kA + ", " + kB + ")", {0, 0, 0}, -0.5f);
  expect_at("xor(" + kA + ", " + kB + ")", {0.75f, 0, 0}, 0.25f);  // in both: outside
  expect_at("xor(" + kA + ", " + kB + ")", {3, 0, 0}, 0.5f);
  expect_at("xor(" + kA + ", " + kB + ")", {2, 0, 0}, -0.5f);
}

// Classic quadratic smooth minimum: h = max(k - |a - b|, 0) / k; min(a, b) - h^2 k / 4.
float smin(float a, float b, float k) {
  float h = std::max(k - std::fabs(a - b), 0.f) / k;
  return std::min(a, b) - h * h * k / 4.f;
}

TEST(UnitBooleans, SmoothUnion) {
  const std::string b = "sphere(1).translate([2.5, 0, 0])";
  const std::string s = "smooth_union(sphere(1), " + b + ", 1)";
  expect_at(s, {1.25f, 0, 0}, 0.f);        // a = b = 0.25, h = 1
  expect_at(s, {1, 0, 0}, -0.0625f);       // a = 0, b = 0.5, h = 0.5
  expect_at(s, {-1, 0, 0}, 0.f);           // outside the blend: the plain minimum
  expect_at(s, {0, 0, 0}, -1.f);
  expect_at(s, {1.25f, 1, 0}, smin(std::sqrt(1.5625f + 1) - 1, std::sqrt(1.5625f + 1) - 1, 1));
  expect_at("smooth_union(sphere(1), " + b + ", 0.5)", {1.25f, 0, 0}, 0.125f);
  expect_at("smooth_union(sphere(1), " + b + ", 0)", {1.25f, 0, 0}, 0.25f);  // k = 0: min
  // Never above the plain union.
  expect_at(s, {0.9f, 0.3f, 0}, smin(std::sqrt(0.9f) - 1, std::sqrt(1.6f * 1.6f + 0.09f) - 1, 1));
}

TEST(UnitBooleans, SmoothIntersection) {
  const std::string b = "sphere(1).translate([1, 0, 0])";
  // -smin(-a, -b, k).
  expect_at("smooth_intersection(sphere(1), " + b + ", 0.5)", {0.5f, 0, 0}, -0.375f);
  expect_at("smooth_intersection(sphere(1), " + b + ", 0.5)", {0, 0, 0}, 0.f);
  expect_at("smooth_intersection(sphere(1), " + b + ", 1)", {0.25f, 0, 0}, -0.1875f);
  expect_at("smooth_intersection(sphere(1), " + b + ", 1)", {3, 0, 0}, 2.f);
}

TEST(UnitBooleans, SmoothKernels) {
  const std::string a = "sphere(1)", b = "sphere(1).translate([2, 0, 0])";
  auto su = [&](const std::string& kernel) {
    return "smooth_union(" + a + ", " + b + ", 0.5" +
           (kernel.empty() ? "" : ", kernel: \"" + kernel + "\"") + ")";
  };
  // Where a = b = 0 every kernel lowers the minimum by k / 4.
  for (const char* k : {"", "poly", "exp", "root"}) expect_at(su(k), {1, 0, 0}, -0.125f);
  // a = -1, b = 1: the polynomial is the plain minimum there; the others have tails.
  const double w_exp = 0.5 / (4 * std::log(2.0)), w_root = 0.25;
  expect_at(su("poly"), {0, 0, 0}, -1.f);
  expect_at(su("exp"), {0, 0, 0}, float(-1 - w_exp * std::log(1 + std::exp(-2 / w_exp))));
  expect_at(su("root"), {0, 0, 0}, float(-1 + (2 - std::sqrt(4 + w_root * w_root)) / 2));
  expect_at(su("root"), {0, 0, 0}, -1.0077822f);
  // The mirror images.
  expect_at("smooth_intersection(" + a + ", " + b + ", 0.5, kernel: \"exp\")", {1, 0, 0}, 0.125f);
  expect_at("smooth_difference(" + a + ", sphere(1).translate([-2, 0, 0]), 0.5, kernel: \"root\")",
            {-1, 0, 0}, 0.125f);
}

TEST(UnitBooleans, SmoothDifference) {
  const std::string b = "sphere(1).translate([1.5, 0, 0])";
  // -smin(-a, b, k).
  const std::string s = "smooth_difference(sphere(1), " + b + ", 1)";
  expect_at(s, {0.5f, 0, 0}, 0.0625f);
  expect_at(s, {-0.5f, 0, 0}, -0.4375f);
  expect_at(s, {-2, 0, 0}, 1.f);
  expect_at(s, {0, 0, 0}, -smin(1.f, 0.5f, 1.f));
}

// A chain of smooth unions adding one sphere at a time (as molecule.json's atoms): its box is
// the spheres' widened by k, not by k / 4 per union (89 unions would have widened it by 22 k),
// and it holds every point where the field is <= 0; the field is never more than k under the
// nearest sphere's.
TEST(Bounds, SmoothUnionChainsWidenByTheirBlendOnce) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  constexpr float k = 0.04f, r = 0.05f;
  std::string src = "sphere(0.05)";
  std::vector<vec3> c{{0, 0, 0}};
  vec3 at{0, 0, 0};
  for (int i = 1; i < 90; ++i) {  // the language nests calls 100 deep at most
    at = at + normalize(vec3{u(rng), u(rng), u(rng)}) * 0.03f;
    c.push_back(at);
    char buf[160];
    std::snprintf(buf, sizeof buf, "smooth_union(%s, sphere(0.05).translate([%.6f, %.6f, %.6f]), 0.04)", "X", at.x,
                  at.y, at.z);
    std::string next = buf;
    src = next.replace(next.find('X'), 1, src);
  }
  ShapePtr s = shape_of(src);
  ASSERT_TRUE(s);
  Bounds prims = Bounds::box(vec3(Bounds::kInf), vec3(-Bounds::kInf));
  for (vec3 p : c) prims = prims.hull(Bounds::box(p - vec3(r), p + vec3(r)));
  for (int a = 0; a < 3; ++a) {
    EXPECT_LE(s->bounds.lo[a], prims.lo[a] - k + 1e-5f);
    EXPECT_GE(s->bounds.lo[a], prims.lo[a] - k - 1e-4f);
    EXPECT_GE(s->bounds.hi[a], prims.hi[a] + k - 1e-5f);
    EXPECT_LE(s->bounds.hi[a], prims.hi[a] + k + 1e-4f);
  }
  Scene sc;
  sc.shape = s;
  const Tape t = compile(sc);
  PointEvaluator pe(t);
  const Bounds around = prims.expanded(0.2f);
  int inside = 0;
  for (int i = 0; i < 20000; ++i) {
    const vec3 p{around.lo.x + (u(rng) + 1.f) * 0.5f * (around.hi.x - around.lo.x),
                 around.lo.y + (u(rng) + 1.f) * 0.5f * (around.hi.y - around.lo.y),
                 around.lo.z + (u(rng) + 1.f) * 0.5f * (around.hi.z - around.lo.z)};
    const float f = pe.eval(p);
    float nearest = 1e30f;
    for (vec3 q : c) nearest = std::min(nearest, length(p - q) - r);
    ASSERT_GE(f, nearest - k - 1e-5f) << p.x << " " << p.y << " " << p.z;
    if (f <= 0.f) {
      ++inside;
      ASSERT_TRUE(p.x >= s->bounds.lo.x && p.x <= s->bounds.hi.x && p.y >= s->bounds.lo.y &&
                  p.y <= s->bounds.hi.y && p.z >= s->bounds.lo.z && p.z <= s->bounds.hi.z);
    }
  }
  EXPECT_GT(inside, 100);
}

}  // namespace
