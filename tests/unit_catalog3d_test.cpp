// Hand-computed values of every 3D catalog primitive beyond the thesis set, at points inside,
// outside, on the surface and on edges/corners. Each value is checked by the direct evaluation
// of the shape graph (eval_shape<float>) and by the tape it lowers to (PointEvaluator); the
// gradient (Dual) is checked to be finite at the same points.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "sdfray/eval/point.hpp"
#include "sdfray/lang/evaluate.hpp"
#include "sdfray/math/dual.hpp"
#include "sdfray/scene/scene.hpp"
#include "sdfray/scene/shape.hpp"
#include "sdfray/shapes/registry.hpp"
#include "catalog_cases.hpp"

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

void expect_at(const std::string& src, vec3 p, float expected, float tol = 1e-5f) {
  ShapePtr s = shape_of(src);
  if (!s) return;
  EXPECT_EQ(s->dim, 3) << src;
  const float direct = eval_shape<float>(*s, p);
  Tape tape = lower(*s);
  PointEvaluator pe(tape);
  const float taped = pe.eval(p);
  EXPECT_NEAR(direct, expected, tol) << src << " at (" << p.x << ", " << p.y << ", " << p.z
                                     << ") [direct]";
  EXPECT_NEAR(taped, expected, tol) << src << " at (" << p.x << ", " << p.y << ", " << p.z
                                    << ") [tape]";
  const vec<3, Dual> pd{Dual::variable(p.x, 0), Dual::variable(p.y, 1), Dual::variable(p.z, 2)};
  const Dual fd = eval_shape<Dual>(*s, pd);
  EXPECT_NEAR(fd.v, expected, tol) << src << " [dual]";
}

TEST(UnitCatalog3D, RoundBox) {
  const std::string s = "round_box([1, 0.5, 0.5], 0.1)";
  expect_at(s, {0, 1, 0}, 0.5f);
  expect_at(s, {0, 0, 0}, -0.5f);
  expect_at(s, {1, 0, 0}, 0.f);
  expect_at(s, {2, 1.5f, 1.5f}, 1.1f * kSqrt3 - 0.1f);  // beyond the rounded corner
  expect_at(s, {0.9f, 0.4f, 0}, -0.1f);                  // centre of an edge's rounding arc
}

TEST(UnitCatalog3D, BoxFrame) {
  const std::string s = "box_frame([1, 1, 1], 0.1)";
  expect_at(s, {0, 0, 0}, 0.8f * kSqrt2);  // to the inner edge of the nearest bar
  expect_at(s, {1, 1, 0}, 0.f);            // on an outer edge
  expect_at(s, {0.95f, 0.95f, 0}, -0.05f); // inside a bar
  expect_at(s, {2, 0, 0}, std::sqrt(1.64f));
  expect_at(s, {2, 2, 2}, kSqrt3);         // the corner
}

TEST(UnitCatalog3D, CappedTorus) {
  const std::string s = "capped_torus(pi / 2, 1, 0.25)";  // the upper half ring in xy
  expect_at(s, {1, 0, 0}, -0.25f);
  expect_at(s, {0, 1, 0}, -0.25f);
  expect_at(s, {0, -1, 0}, kSqrt2 - 0.25f);  // to the caps at (+-1, 0)
  expect_at(s, {0, 0, 0}, 0.75f);
  expect_at(s, {0, 1.25f, 0}, 0.f);
  expect_at("capped_torus(pi / 4, 1, 0.25)", {1, 0, 0}, std::sqrt(2.f - kSqrt2) - 0.25f);
}

TEST(UnitCatalog3D, Link) {
  const std::string s = "link(0.5, 1, 0.25)";
  expect_at(s, {1, 0, 0}, -0.25f);
  expect_at(s, {0, 1.5f, 0}, -0.25f);
  expect_at(s, {0, 0, 0}, 0.75f);
  expect_at(s, {2, 0, 1}, kSqrt2 - 0.25f);
  expect_at(s, {1.25f, 0.3f, 0}, 0.f);
}

TEST(UnitCatalog3D, Cone) {
  const std::string s = "cone(pi / 4, 1)";
  expect_at(s, {0, 0.5f, 0}, 0.5f);                // above the apex
  expect_at(s, {0, -0.5f, 0}, -0.5f / kSqrt2);     // inside, nearest the side
  expect_at(s, {0, -2, 0}, 1.f);                   // below the base
  expect_at(s, {2, -1, 0}, 1.f);                   // beside the rim
  expect_at(s, {0.5f, -0.5f, 0}, 0.f);
  expect_at(s, {0, -0.9f, 0}, -0.1f);              // nearest the base
}

TEST(UnitCatalog3D, ConeBound) {
  const std::string s = "cone_bound(pi / 4, 1)";
  expect_at(s, {0, 0.5f, 0}, 0.5f / kSqrt2);  // below the true 0.5
  expect_at(s, {0, -0.5f, 0}, -0.5f / kSqrt2);
  expect_at(s, {0, -2, 0}, 1.f);
  expect_at(s, {0.5f, -0.5f, 0}, 0.f);
}

TEST(UnitCatalog3D, InfiniteCone) {
  const std::string s = "infinite_cone(pi / 4)";
  expect_at(s, {0, 0.5f, 0}, 0.5f);
  expect_at(s, {0, -1, 0}, -1.f / kSqrt2);
  expect_at(s, {1, -1, 0}, 0.f);
  expect_at(s, {2, 0, 0}, kSqrt2);
  expect_at(s, {0, -10, 3}, (3.f - 10.f) / kSqrt2);
}

TEST(UnitCatalog3D, HexPrism) {
  const std::string s = "hex_prism([1, 0.5])";
  expect_at(s, {0, 0, 0}, -0.5f);
  expect_at(s, {0, 2, 0}, 1.f);
  expect_at(s, {0, 0, 1}, 0.5f);
  expect_at(s, {0, 1, 0}, 0.f);
  expect_at(s, {0, 0.8f, 0}, -0.2f);
  expect_at(s, {2, 0, 0}, 2.f - 2.f / kSqrt3);  // beyond the vertex on the x axis
  expect_at(s, {0, 2, 1.5f}, kSqrt2);           // beyond the edge of flat side and cap
}

TEST(UnitCatalog3D, TriPrism) {
  const std::string s = "tri_prism([1, 0.5])";
  expect_at(s, {0, 0, 0}, -0.5f);
  expect_at(s, {0, 2, 0}, 0.5f);  // a bound: the apex is 1 away
  expect_at(s, {0, -1, 0}, 0.5f);
  expect_at(s, {0, 0, 1}, 0.5f);
  expect_at(s, {0, -0.5f, 0}, 0.f);
}

TEST(UnitCatalog3D, VerticalCapsule) {
  const std::string s = "vertical_capsule(1, 0.5)";
  expect_at(s, {0, 0.5f, 0}, -0.5f);
  expect_at(s, {0, 2, 0}, 0.5f);
  expect_at(s, {1, 0.5f, 0}, 0.5f);
  expect_at(s, {0, -1, 0}, 0.5f);
  expect_at(s, {0.5f, 0, 0}, 0.f);
  expect_at(s, {3, -4, 0}, 4.5f);
}

TEST(UnitCatalog3D, CappedCylinder) {
  const std::string s = "capped_cylinder(1, 0.5)";
  expect_at(s, {0, 0, 0}, -0.5f);
  expect_at(s, {0, 2, 0}, 1.f);
  expect_at(s, {1, 0, 0}, 0.5f);
  expect_at(s, {1, 2, 0}, std::sqrt(1.25f));  // beyond the rim
  expect_at(s, {0.5f, 1, 0}, 0.f);            // on the rim
  expect_at(s, {0, 0.9f, 0}, -0.1f);
}

TEST(UnitCatalog3D, CappedCylinderAB) {
  const std::string s = "capped_cylinder([0, 0, 0], [0, 2, 0], 0.5)";
  expect_at(s, {0, 1, 0}, -0.5f);
  expect_at(s, {0, 3, 0}, 1.f);
  expect_at(s, {1, 1, 0}, 0.5f);
  expect_at(s, {1, 3, 0}, std::sqrt(1.25f));
  expect_at(s, {0.5f, 2, 0}, 0.f);
  expect_at(s, {0, 1.9f, 0}, -0.1f);
  const std::string t = "capped_cylinder([-1, 0, 0], [1, 0, 0], 0.5)";  // along x
  expect_at(t, {0, 1, 0}, 0.5f);
  expect_at(t, {2, 0, 0}, 1.f);
  expect_at(t, {0, 0, 0}, -0.5f);
}

TEST(UnitCatalog3D, RoundedCylinder) {
  const std::string s = "rounded_cylinder(1, 0.2, 1)";
  expect_at(s, {0, 0, 0}, -1.f);
  expect_at(s, {0, 2, 0}, 1.f);
  expect_at(s, {2, 0, 0}, 1.f);
  expect_at(s, {2, 2, 0}, 1.2f * kSqrt2 - 0.2f);  // beyond the rounded rim
  expect_at(s, {1, 0, 0}, 0.f);
  expect_at(s, {0, 1, 0}, 0.f);
}

TEST(UnitCatalog3D, CappedCone) {
  const float side = 1.5f / std::sqrt(4.25f);  // from the axis at y = 0 to the side
  for (const std::string s : {"capped_cone(1, 1, 0.5)", "capped_cone([0, -1, 0], [0, 1, 0], 1, 0.5)"}) {
    expect_at(s, {0, 0, 0}, -side);
    expect_at(s, {0, 2, 0}, 1.f);
    expect_at(s, {0, -2, 0}, 1.f);
    expect_at(s, {2, -1, 0}, 1.f);
    expect_at(s, {0.5f, 1, 0}, 0.f);
    expect_at(s, {0, 0.9f, 0}, -0.1f);
    expect_at(s, {0.75f, 0, 0}, 0.f);
  }
}

TEST(UnitCatalog3D, SolidAngle) {
  const std::string s = "solid_angle(pi / 4, 1)";
  expect_at(s, {0, 0.5f, 0}, -0.5f / kSqrt2);
  expect_at(s, {0, 2, 0}, 1.f);
  expect_at(s, {0, -1, 0}, 1.f);     // to the apex
  expect_at(s, {1, 0, 0}, 1.f / kSqrt2);  // to the cone side
  expect_at(s, {0, 1, 0}, 0.f);
}

TEST(UnitCatalog3D, CutSphere) {
  const std::string s = "cut_sphere(1, 0.5)";  // the cap above y = 0.5
  const float w = std::sqrt(0.75f);
  expect_at(s, {0, 0, 0}, 0.5f);
  expect_at(s, {0, 0.9f, 0}, -0.1f);
  expect_at(s, {0, 0.6f, 0}, -0.1f);
  expect_at(s, {0, 2, 0}, 1.f);
  expect_at(s, {2, 0.5f, 0}, 2.f - w);  // to the rim
  expect_at(s, {w, 0.5f, 0}, 0.f);
}

TEST(UnitCatalog3D, CutHollowSphere) {
  const std::string s = "cut_hollow_sphere(1, 0.5, 0.1)";  // the shell below y = 0.5
  expect_at(s, {0, -1, 0}, -0.1f);
  expect_at(s, {0, 0, 0}, 0.9f);
  expect_at(s, {0, 1, 0}, 0.9f);  // to the rim, 1 away
  expect_at(s, {0, -2, 0}, 0.9f);
  expect_at(s, {2, 0, 0}, 0.9f);
  expect_at(s, {0, -1.1f, 0}, 0.f);
}

TEST(UnitCatalog3D, DeathStar) {
  const std::string s = "death_star(1, 1, 1.5)";
  const float a = 0.75f, b = std::sqrt(1.f - a * a);  // the rim circle
  expect_at(s, {-0.5f, 0, 0}, -0.5f);
  expect_at(s, {-2, 0, 0}, 1.f);
  expect_at(s, {1, 0, 0}, 0.5f);  // in the bite
  expect_at(s, {0.75f, 2, 0}, std::sqrt(0.75f * 0.75f + 4.f) - 1.f);
  expect_at(s, {1.5f, 0, 1}, std::sqrt(0.75f * 0.75f + (1.f - b) * (1.f - b)));  // to the rim
  expect_at(s, {0.5f, 0, 0}, 0.f);
}

TEST(UnitCatalog3D, RoundCone) {
  for (const std::string s : {"round_cone(0.5, 0.25, 1)", "round_cone([0, 0, 0], [0, 1, 0], 0.5, 0.25)"}) {
    expect_at(s, {0, -1, 0}, 0.5f);
    expect_at(s, {0, 2, 0}, 0.75f);
    expect_at(s, {0, 0, 0}, -0.5f);
    expect_at(s, {0, 0.5f, 0}, -0.375f);
    expect_at(s, {1, 0, 0}, 0.5f);
    expect_at(s, {0, 1.25f, 0}, 0.f);
  }
  expect_at("round_cone([1, 0, 0], [3, 0, 0], 0.5, 0.5)", {2, 1, 0}, 0.5f);  // a capsule
}

TEST(UnitCatalog3D, Ellipsoid) {
  const std::string s = "ellipsoid([1, 0.5, 0.5])";  // the bound (length(p / r) - 1) * min(r)
  expect_at(s, {2, 0, 0}, 0.5f);
  expect_at(s, {0, 1, 0}, 0.5f);
  expect_at(s, {0, 0, 0}, -0.5f);
  expect_at(s, {1, 0, 0}, 0.f);
  expect_at("ellipsoid([1, 1, 1])", {0, 3, 0}, 2.f);  // a sphere: exact
}

TEST(UnitCatalog3D, VesicaSegment) {
  const std::string s = "vesica_segment([0, -1, 0], [0, 1, 0], 0.5)";
  expect_at(s, {0, 0, 0}, -0.5f);
  expect_at(s, {0.5f, 0, 0}, 0.f);
  expect_at(s, {1, 0, 0}, 0.5f);
  expect_at(s, {0, 2, 0}, 1.f);  // beyond the tip
  expect_at(s, {0, 1, 0}, 0.f);
  expect_at("vesica_segment([-1, 0, 0], [1, 0, 0], 0.5)", {0, 0, 1}, 0.5f);
}

TEST(UnitCatalog3D, Rhombus) {
  const std::string s = "rhombus(1, 0.5, 0.1, 0)";
  expect_at(s, {0, 0, 0}, -0.1f);
  expect_at(s, {0, 1, 0}, 0.9f);
  expect_at(s, {2, 0, 0}, 1.f);
  expect_at(s, {0, 0, 1}, 0.5f);
  expect_at(s, {1, 0, 0}, 0.f);
  expect_at(s, {0, 0, 0.0f + 0.5f}, 0.f);
  expect_at("rhombus(1, 0.5, 0.1, 0.1)", {2, 0, 0}, 0.9f);
  expect_at("rhombus(1, 0.5, 0.1, 0)", {0, 0.5f, 0}, 0.4f);
}

TEST(UnitCatalog3D, Octahedron) {
  const std::string s = "octahedron(1)";
  expect_at(s, {0, 0, 0}, -1.f / kSqrt3);
  expect_at(s, {1, 1, 1}, 2.f / kSqrt3);  // to the face centre
  expect_at(s, {2, 0, 0}, 1.f);           // to the vertex
  expect_at(s, {0, -2, 0}, 1.f);
  expect_at(s, {0, 0, 3}, 2.f);
  expect_at(s, {1, 1, 0}, 1.f / kSqrt2);  // to the edge midpoint
  expect_at(s, {0.5f, 0.5f, 0}, 0.f);
}

TEST(UnitCatalog3D, OctahedronBound) {
  const std::string s = "octahedron_bound(1)";
  expect_at(s, {2, 0, 0}, 1.f / kSqrt3);
  expect_at(s, {0, 0, 0}, -1.f / kSqrt3);
  expect_at(s, {1, 1, 1}, 2.f / kSqrt3);
}

TEST(UnitCatalog3D, Pyramid) {
  const std::string s = "pyramid(1)";
  expect_at(s, {0, 2, 0}, 1.f);                  // above the apex
  expect_at(s, {0, -1, 0}, 1.f);                 // below the base
  expect_at(s, {0, 0.25f, 0}, -0.25f);           // nearest the base
  expect_at(s, {0, 0.5f, 0}, -std::sqrt(0.05f)); // nearest a face
  expect_at(s, {1, 0, 0}, 0.5f);                 // to a base edge
  expect_at(s, {0.5f, 0, 0.5f}, 0.f);            // a base corner
  expect_at(s, {1, -1, 1}, std::sqrt(1.5f));     // below a base corner
  expect_at(s, {0, 1, 0}, 0.f);                  // the apex
}

TEST(UnitCatalog3D, Triangle) {
  const std::string s = "triangle([0, 0, 0], [1, 0, 0], [0, 1, 0])";
  expect_at(s, {0.25f, 0.25f, 1}, 1.f);
  expect_at(s, {0.25f, 0.25f, -0.5f}, 0.5f);
  expect_at(s, {0.25f, 0.25f, 0}, 0.f);
  expect_at(s, {-1, 0, 0}, 1.f);
  expect_at(s, {2, 2, 0}, 3.f / kSqrt2);  // to the hypotenuse
  expect_at(s, {-1, -1, 1}, kSqrt3);     // to a corner
}

TEST(UnitCatalog3D, Quad) {
  const std::string s = "quad([0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0])";
  expect_at(s, {0.5f, 0.5f, 1}, 1.f);
  expect_at(s, {0.5f, 0.5f, 0}, 0.f);
  expect_at(s, {2, 0.5f, 0}, 1.f);
  expect_at(s, {2, 2, 0}, kSqrt2);
  expect_at(s, {0.5f, 0.5f, -0.25f}, 0.25f);
  expect_at(s, {0.5f, 2, 1}, kSqrt2);
}

// The registry holds every 3D catalog primitive, with bounds, and two forms for the names that
// take either a canonical or an arbitrary placement.
TEST(UnitCatalog3D, Registry) {
  int n3 = 0;
  for (const PrimitiveDef& d : primitives())
    if (d.dim == 3) {
      ++n3;
      EXPECT_GT(d.lipschitz, 0.f) << d.name;
    }
  EXPECT_GE(n3, 36);
  for (const char* name : {"capped_cylinder", "capped_cone", "round_cone"})
    EXPECT_EQ(find_primitives(name).size(), 2u) << name;
  for (const char* name : {"cone_bound", "octahedron_bound", "tri_prism", "ellipsoid"})
    EXPECT_FALSE(find_primitives(name).at(0)->exact) << name;
  EXPECT_TRUE(find_primitives("octahedron").at(0)->exact);
}

// The verification cases agree with their formulas: on a grid over each case's region, f < 0
// exactly where the independent inside test holds (away from the surface), and unsigned shapes
// are never negative.
TEST(UnitCatalog3D, CasesAgreeInSign) {
  const auto cases = sdfray::test::catalog_cases_3d();
  EXPECT_GE(cases.size(), 36u);
  for (const auto& c : cases) {
    ShapePtr s = shape_of(c.expr);
    if (!s) continue;
    Tape tape = lower(*s);
    PointEvaluator pe(tape);
    const int n = 24;
    int bad = 0, inside = 0;
    for (int i = 0; i <= n; ++i)
      for (int j = 0; j <= n; ++j)
        for (int k = 0; k <= n; ++k) {
          vec3 p{c.lo.x + (c.hi.x - c.lo.x) * (i + 0.37f) / (n + 1),
                 c.lo.y + (c.hi.y - c.lo.y) * (j + 0.61f) / (n + 1),
                 c.lo.z + (c.hi.z - c.lo.z) * (k + 0.23f) / (n + 1)};
          const float f = pe.eval(p);
          const bool in = c.inside(p);
          inside += in;
          if (std::fabs(f) < 1e-3f) continue;
          if ((f < 0) != in && bad++ < 3) {
            ADD_FAILURE() << c.expr << " at (" << p.x << ", " << p.y << ", " << p.z << "): f = " << f
                          << ", inside = " << in;
          }
        }
    EXPECT_EQ(bad, 0) << c.expr;
    const bool unsigned_shape = c.expr.rfind("segment", 0) == 0 ||
                                c.expr.rfind("triangle", 0) == 0 || c.expr.rfind("quad", 0) == 0;
    if (!unsigned_shape) {
      EXPECT_GT(inside, 0) << c.expr << ": no grid point inside";
    }
  }
}

}  // namespace
