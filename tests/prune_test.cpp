// Pruning: the spatial index's cell tapes compute the whole tape's floats and materials at
// every point of their cells, decided signs are right; pruned renders are the unpruned ones
// byte for byte in 2D (prospero.vm) and, in 3D where empty cells are crossed in one step,
// within a fraction of a level with the same hits (a union of a few hundred spheres).
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <filesystem>
#include <random>
#include <string>

#include "sdfray/eval/interval.hpp"
#include "sdfray/eval/point.hpp"
#include "sdfray/eval/spatial.hpp"
#include "sdfray/lang/evaluate.hpp"
#include "sdfray/render/render.hpp"
#include "sdfray/scene/vm_import.hpp"
#include "test_util.hpp"

namespace sdfray {
namespace {

// A union of n random spheres in [-1, 1]^3 with three materials (or all of material a), and
// a smooth blend.
std::string sphere_scene(int n, int width, int height, bool one_material = false) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-1.f, 1.f), r(0.03f, 0.09f);
  std::string s = "render { width: " + std::to_string(width) + ", height: " + std::to_string(height) +
                  " }\ncamera { eye: [0.5, 1.2, -3.2], target: [0, 0, 0], fov: 45deg }\n"
                  "material a { color: [1, 0.2, 0.2] }\nmaterial b { color: [0.2, 1, 0.2] }\n"
                  "material c { color: [0.2, 0.2, 1] }\nscene = smooth_union(sphere(0.2).material(a), "
                  "box([0.15, 0.15, 0.15]).translate([0.2, 0, 0]).material(" +
                  std::string(one_material ? "a" : "b") + "), 0.1)";
  const char* mats[3] = {"a", "b", "c"};
  for (int i = 0; i < n; ++i) {
    char buf[200];
    std::snprintf(buf, sizeof buf, "\n  | sphere(%.4f).translate([%.4f, %.4f, %.4f]).material(%s)", r(rng), u(rng),
                  u(rng), u(rng), one_material ? "a" : mats[i % 3]);
    s += buf;
  }
  return s + ";\n";
}

// The index tests' field: 300 of those spheres, and the region they index.
Tape spheres_tape() { return compile(test::must_load(sphere_scene(300, 64, 36))); }
Bounds spheres_region() { return Bounds::box(vec3(-1.3f), vec3(1.3f)); }

TEST(Prune, IntervalOfASquareIsNeverNegative) {
  Tape t;
  t.code = {{Op::VarX, 0, 0, 0, 0.f}, {Op::Mul, 0, 0, 0, 0.f}, {Op::Const, 0, 0, 0, 0.5f},
            {Op::MulAdd, 0, 0, 2, 0.f}, {Op::Sqrt, 3, 0, 0, 0.f}};
  IntervalEvaluator iv(t);
  const Interval r = iv.eval({-1.f, 2.f, false}, {0.f, 0.f, false}, {0.f, 0.f, false});
  EXPECT_EQ(iv.values()[1].lo, 0.f);
  EXPECT_EQ(iv.values()[1].hi, 4.f);
  EXPECT_EQ(iv.values()[3].lo, 0.5f);
  EXPECT_EQ(iv.values()[3].hi, 4.5f);
  EXPECT_FALSE(r.maybe_nan);  // sqrt of a sum of squares
  EXPECT_EQ(r.lo, std::sqrt(0.5f));
}

TEST(Prune, CellTapesComputeTheWholeTapesFloats) {
  const Tape tape = spheres_tape();
  ASSERT_GT(tape.code.size(), 900u);  // three instructions a sphere (dist3, min, material)
  const Bounds region = spheres_region();
  SpatialField field(tape, region, 3, SpatialOptions::for_dim(3));
  EXPECT_GT(field.tape_count(), 50u);
  EXPECT_LT(field.stats().mean_leaf_size, tape.code.size() / 10.0);
  PointEvaluator whole(tape), cell(tape);
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-1.4f, 1.4f);
  size_t short_tapes = 0;
  for (int i = 0; i < 20000; ++i) {
    const vec3 p{u(rng), u(rng), u(rng)};
    const uint32_t id = field.tape_at(p.x, p.y, p.z);
    const Tape& t = field.tape(id);
    short_tapes += t.code.size() < tape.code.size() / 4;
    PointEvaluator pe(t);
    MaterialSample a, b;
    const float fa = whole.eval_material(p, &a), fb = pe.eval_material(p, &b);
    ASSERT_EQ(fa, fb) << p.x << " " << p.y << " " << p.z << " in tape " << id;
    ASSERT_EQ(a.id, b.id);
    ASSERT_EQ(a.other, b.other);
    ASSERT_EQ(a.weight, b.weight);
    // Outside the region: the whole tape.
    if (std::fabs(p.x) > 1.3f || std::fabs(p.y) > 1.3f || std::fabs(p.z) > 1.3f) {
      ASSERT_EQ(id, 0u);
    }
  }
  EXPECT_GT(short_tapes, 5000u);
  // Built on three threads (the subtrees below depth 2 in parallel, merged in order): the
  // same index, cell for cell and tape for tape.
  SpatialOptions three = SpatialOptions::for_dim(3);
  three.threads = 3;
  SpatialField parallel(tape, region, 3, three);
  ASSERT_EQ(parallel.tape_count(), field.tape_count());
  EXPECT_EQ(parallel.stats().cells, field.stats().cells);
  EXPECT_EQ(parallel.stats().leaves, field.stats().leaves);
  EXPECT_EQ(parallel.stats().empty, field.stats().empty);
  for (size_t t = 0; t < field.tape_count(); ++t) ASSERT_EQ(parallel.tape(t).to_text(), field.tape(t).to_text()) << t;
  for (int i = 0; i < 20000; ++i) {
    const vec3 p{u(rng), u(rng), u(rng)};
    ASSERT_EQ(parallel.tape_at(p.x, p.y, p.z), field.tape_at(p.x, p.y, p.z));
    ASSERT_EQ(parallel.lower_bound(p.x, p.y, p.z), field.lower_bound(p.x, p.y, p.z));
    const vec3 d = normalize(vec3{u(rng), u(rng), u(rng)});
    ASSERT_EQ(parallel.empty_exit(p, d), field.empty_exit(p, d));
  }
}

// The spheres' index with empty cells marked (skip_above 0.01), as a marcher builds it.
SpatialOptions empty_cell_options() {
  SpatialOptions o = SpatialOptions::for_dim(3);
  o.skip_above = 0.01f;
  o.skip_nudge = 0.0025f;
  return o;
}

// Crossing an empty cell (its box from the grid entry's depth, no leaf read): the exit is
// ahead, and nowhere between the point and it does the whole tape's field come down to the
// threshold; the landing point is past the cell (a further crossing from there, or a tape).
TEST(Prune, EmptyCellCrossingsStepOverNoSurface) {
  const Tape tape = spheres_tape();
  const Bounds region = spheres_region();
  const SpatialOptions o = empty_cell_options();
  SpatialField field(tape, region, 3, o);
  ASSERT_GT(field.stats().empty, 100u);
  PointEvaluator whole(tape);
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-1.25f, 1.25f);
  int crossed = 0, beyond = 0;
  for (int i = 0; i < 20000; ++i) {
    const vec3 p{u(rng), u(rng), u(rng)};
    const vec3 d = normalize(vec3{u(rng), u(rng), u(rng)});
    const float exit = field.empty_exit(p, d);
    if (exit < 0.f) continue;
    ++crossed;
    ASSERT_GT(exit, 0.f);
    ASSERT_LT(exit, 2.6f * std::sqrt(3.f));
    for (int k = 0; k <= 16; ++k) {
      const vec3 q = p + d * (exit * static_cast<float>(k) / 16.f);
      ASSERT_GT(whole.eval(q), o.skip_above) << "step " << k << " of a crossing of " << exit;
    }
    // Landing past the cell: from there the exit (if empty) is not the rest of the same one.
    const vec3 q = p + d * exit;
    const float next = field.empty_exit(q, d);
    beyond += next < 0.f || next > 0.1f * exit || next > 1e-3f;
  }
  EXPECT_GT(crossed, 2000);
  EXPECT_GT(beyond, crossed * 9 / 10);
}

// The clearance the camera rays' cones step by (SpatialField::clearance): no point of the
// ball around p comes down to the threshold, inside the region or out of it (with the
// outside known free), and where p's cell is not empty, the tape named computes the whole
// tape's float at p. Without the outside known free, points out of the region have none.
TEST(Prune, ClearanceBallsHoldNoSurface) {
  const Tape tape = spheres_tape();
  SpatialOptions o = empty_cell_options();
  o.outside_free = true;  // (the spheres lie within [-1.15, 1.15]^3)
  SpatialField field(tape, spheres_region(), 3, o);
  ASSERT_TRUE(field.has_clearance());
  PointEvaluator whole(tape);
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-2.5f, 2.5f), unit(-1.f, 1.f), share(0.f, 1.f);
  int balls = 0, wide = 0, outside = 0, evaluated = 0;
  for (int i = 0; i < 4000; ++i) {
    const vec3 p{u(rng), u(rng), u(rng)};
    uint32_t id = 0;
    const float r = field.clearance(p, &id);
    if (r < 0.f) {
      ASSERT_EQ(r, -1.f);
      ASSERT_LT(id, field.tape_count());
      PointEvaluator cell(field.tape(id));
      ASSERT_EQ(cell.eval(p), whole.eval(p));
      ++evaluated;
      continue;
    }
    ++balls;
    wide += r > 0.1f;
    outside += std::fabs(p.x) > 1.3f || std::fabs(p.y) > 1.3f || std::fabs(p.z) > 1.3f;
    for (int k = 0; k < 24; ++k) {
      // On the ball's boundary (a thousandth in), and inside it.
      const vec3 d = normalize(vec3{unit(rng), unit(rng), unit(rng)});
      const float at = k % 2 ? 0.999f * r : r * share(rng);
      ASSERT_GT(whole.eval(p + d * at), o.skip_above) << "p " << p.x << " " << p.y << " " << p.z << " r " << r;
    }
  }
  EXPECT_GT(balls, 2000);
  EXPECT_GT(wide, 1000);  // (measured 2,400: most balls are wider than the finest cells)
  EXPECT_GT(outside, 1000);
  EXPECT_GT(evaluated, 50);
  o.outside_free = false;
  SpatialField closed(tape, spheres_region(), 3, o);
  uint32_t id;
  EXPECT_EQ(closed.clearance(vec3{2.f, 0.f, 0.f}, &id), 0.f);
  EXPECT_GT(closed.clearance(vec3{1.2f, 1.2f, 1.2f}, &id), 0.f);  // inside, by its cell
  EXPECT_LT(closed.clearance(vec3{1.2f, 1.2f, 1.2f}, &id), 0.1f);  // (0.1 from the region's corner)
}

// The batch probe the packet marcher uses (probe_inner_many) is probe_inner lane for lane:
// the same exit floats, the same tape, and kNotServed exactly for the points outside the inner
// grid (drawn past the region's faces, on them, and with directions along the axes).
TEST(Prune, BatchProbeIsTheSingleProbe) {
  const Tape tape = spheres_tape();
  const Bounds region = spheres_region();
  const SpatialOptions o = empty_cell_options();
  SpatialField field(tape, region, 3, o);
  ASSERT_GT(field.stats().empty, 100u);
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-1.4f, 1.4f);
  constexpr int n = 200;  // not a multiple of the probe's chunks
  int empty = 0, cells = 0, outside = 0;
  for (int round = 0; round < 100; ++round) {
    float x[n], y[n], z[n], ix[n], iy[n], iz[n], exit[n];
    uint32_t cell[n];
    vec3 d[n];
    for (int k = 0; k < n; ++k) {
      x[k] = u(rng), y[k] = u(rng), z[k] = u(rng);
      if (k % 17 == 0) x[k] = region.hi.x;  // on the far face: outside the finest cells
      if (k % 19 == 0) y[k] = region.lo.y;  // on the near face: inside
      d[k] = normalize(vec3{u(rng), u(rng), u(rng)});
      if (k % 7 == 0) d[k] = vec3{0.f, k % 2 ? 1.f : -1.f, 0.f};
      const vec3 inv = field.inverse(d[k]);
      ix[k] = inv.x, iy[k] = inv.y, iz[k] = inv.z;
    }
    field.probe_inner_many(n, x, y, z, ix, iy, iz, exit, cell);
    for (int k = 0; k < n; ++k) {
      uint32_t t1 = 12345;
      float e1 = 12345.f;
      const bool served = field.probe_inner(vec3{x[k], y[k], z[k]}, field.inverse(d[k]), &t1, &e1);
      if (!served) {
        ASSERT_EQ(exit[k], SpatialField::kNotServed) << k;
        ++outside;
        continue;
      }
      ASSERT_EQ(std::bit_cast<uint32_t>(exit[k]), std::bit_cast<uint32_t>(e1)) << k << ": " << exit[k] << " vs " << e1;
      if (e1 < 0.f) {
        ASSERT_EQ(field.cell_tape(cell[k]), t1) << k;
        ++cells;
      } else {
        ++empty;
      }
    }
  }
  EXPECT_GT(empty, 2000);
  EXPECT_GT(cells, 2000);
  EXPECT_GT(outside, 1000);
}

// Capped cells (SpatialOptions::cap_per_side): each cell's tape computes min(f, cap) for its
// cell's cap, so at every point it is at most the whole tape's f, and exactly f (bit for bit,
// with its material) wherever f is below the least cap; built on any number of threads, the
// same index. The caps drop what can only matter far from the surface: shorter tapes.
// The index built on three threads (the subtrees in parallel, merged in order) is `field`,
// built with `options` on one: cell for cell and tape for tape.
void expect_same_index_on_three_threads(const Tape& tape, const Bounds& region, SpatialOptions options,
                                        const SpatialField& field) {
  options.threads = 3;
  SpatialField parallel(tape, region, 3, options);
  ASSERT_EQ(parallel.tape_count(), field.tape_count());
  EXPECT_EQ(parallel.stats().cells, field.stats().cells);
  for (size_t t = 0; t < field.tape_count(); ++t) ASSERT_EQ(parallel.tape(t).to_text(), field.tape(t).to_text()) << t;
}

TEST(Prune, CappedCellTapesAreExactNearTheSurfaceAndBelowElsewhere) {
  const Tape tape = spheres_tape();
  const Bounds region = spheres_region();
  SpatialOptions capped = SpatialOptions::for_dim(3);
  capped.cap_per_side = 0.25f;
  capped.cap_floor = 0.01f;
  SpatialField exact(tape, region, 3, SpatialOptions::for_dim(3));
  SpatialField field(tape, region, 3, capped);
  EXPECT_EQ(field.stats().cap_per_side, 0.25f);
  EXPECT_EQ(exact.stats().cap_per_side, 0.f);
  PointEvaluator whole(tape);
  std::mt19937 rng(6);
  std::uniform_real_distribution<float> u(-1.3f, 1.3f);
  size_t near = 0, lowered = 0;
  for (int i = 0; i < 40000; ++i) {
    const vec3 p{u(rng), u(rng), u(rng)};
    PointEvaluator pe(field.tape(field.tape_at(p.x, p.y, p.z)));
    MaterialSample a, b;
    const float fa = whole.eval_material(p, &a), fb = pe.eval_material(p, &b);
    ASSERT_LE(fb, fa) << p.x << " " << p.y << " " << p.z;
    if (fa < capped.cap_floor) {
      ++near;
      ASSERT_EQ(fa, fb) << p.x << " " << p.y << " " << p.z;
      ASSERT_EQ(a.id, b.id);
      ASSERT_EQ(a.other, b.other);
      ASSERT_EQ(a.weight, b.weight);
    }
    lowered += fb < fa;
  }
  EXPECT_GT(near, 800u);      // inside the spheres and near them (measured 1,280)
  EXPECT_GT(lowered, 2000u);  // the caps are at work
  // Shorter tapes than the exact cells' (measured: 44 against 71 instructions a leaf).
  EXPECT_LT(field.stats().mean_leaf_size * 4, exact.stats().mean_leaf_size * 3);
  expect_same_index_on_three_threads(tape, region, capped, field);
}

TEST(Prune, DecidedSignsAreRight) {
  Scene s = test::must_load("scene = circle(0.5) | box([0.3, 0.2]).translate([0.6, 0.1]) | circle(0.2).translate([-0.7, -0.5]);");
  Tape tape = compile(s);
  SpatialOptions o = SpatialOptions::for_dim(2);
  o.leaf_size = 1;
  SpatialField field(tape, Bounds::box(vec3{-1, -1, 0}, vec3{1, 1, 0}), 2, o);
  PointEvaluator pe(tape);
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  int decided = 0;
  for (int i = 0; i < 20000; ++i) {
    const float x = u(rng), y = u(rng);
    const int sign = field.decided_sign(x, y);
    const float f = pe.eval(x, y, 0.f);
    if (sign != 0) {
      ++decided;
      ASSERT_EQ(sign < 0, f < 0.f) << x << " " << y << " f = " << f;
    }
  }
  EXPECT_GT(decided, 12000);
}

RenderResult render_with(const Scene& s, RenderOptions::Prune p) {
  RenderOptions o;
  o.prune = p;
  o.aovs = aov_bit(Aov::Reason) | aov_bit(Aov::Depth);
  return render(s, o);
}

// The same picture within a small fraction of a level, hits within epsilon of each other,
// the same way of ending for (nearly) every ray, and the shapes in the picture.
void expect_same_picture(const RenderResult& pruned, const RenderResult& whole, float epsilon) {
  double sum = 0;
  for (size_t i = 0; i < pruned.image.rgb.size(); ++i) sum += std::abs(pruned.image.rgb[i] - whole.image.rgb[i]);
  EXPECT_LT(sum / pruned.image.rgb.size(), 0.1) << "mean difference in levels";
  int reason_changed = 0;
  for (size_t i = 0; i < pruned.aov.reason.size(); ++i) {
    if (pruned.aov.reason[i] != whole.aov.reason[i]) {
      ++reason_changed;
      continue;
    }
    if (whole.aov.reason[i] == 0.f) {
      ASSERT_NEAR(pruned.aov.depth[i], whole.aov.depth[i], 4 * epsilon) << i;
    }
  }
  EXPECT_LE(reason_changed, 3);
  EXPECT_GT(pruned.stats.reasons[0], 500u);  // the shapes are in the picture
}

TEST(Prune, PrunedRenderIsTheUnprunedOne3D) {
  Scene s = test::must_load(sphere_scene(300, 96, 54));
  RenderResult pruned = render_with(s, RenderOptions::Prune::On);
  RenderResult whole = render_with(s, RenderOptions::Prune::Off);
  ASSERT_TRUE(pruned.stats.pruned);
  ASSERT_FALSE(whole.stats.pruned);
  EXPECT_EQ(pruned.stats.prune.cap_per_side, 0.25f);  // hard shadows: capped cells
  EXPECT_GT(pruned.stats.prune.empty, 20u);  // cells crossed without evaluating (measured 47)
  // Crossing empty cells changes where the steps fall, not what they find: the same image
  // within a small fraction of a level, hits within epsilon of each other, and the same way
  // of ending for (nearly) every ray.
  expect_same_picture(pruned, whole, s.render.epsilon);
  // Far fewer instructions per evaluation than the whole tape (rays leaving the shape's box
  // end there, instead of evaluating the whole tape outside the index).
  const double per_eval = static_cast<double>(pruned.stats.tape_instructions) / pruned.stats.tape_groups;
  EXPECT_LT(per_eval, 0.08 * compile(s).code.size());
  // Auto indexes 3D fields of 512 instructions or more, and leaves smaller ones whole.
  RenderOptions automatic;
  ASSERT_GE(compile(s).code.size(), 512u);
  EXPECT_TRUE(render(s, automatic).stats.pruned);
  Scene small = test::must_load(sphere_scene(4, 32, 18));
  ASSERT_LT(compile(small).code.size(), 512u);
  EXPECT_FALSE(render(small, automatic).stats.pruned);
}

// A field of one material is indexed over its values alone (uniform_material): the cells
// hold no tags, the hits take the material unevaluated, and the picture is the unpruned one
// as for three materials above.
TEST(Prune, OneMaterialIsIndexedWithoutTags) {
  Scene s = test::must_load(sphere_scene(300, 96, 54, true));
  const Tape tape = compile(s);
  // Material a, as the point evaluator finds it inside the first sphere.
  MaterialSample inside;
  PointEvaluator(tape).eval_material(vec3{0, 0, 0}, &inside);
  const int id = inside.id;
  ASSERT_GT(id, 1);  // (1: the default material)
  ASSERT_EQ(uniform_material(tape), id);
  RenderOptions o;
  o.aovs = aov_bit(Aov::Reason) | aov_bit(Aov::Material);
  o.prune = RenderOptions::Prune::On;
  RenderResult pruned = render(s, o);
  o.prune = RenderOptions::Prune::Off;
  RenderResult whole = render(s, o);
  ASSERT_TRUE(pruned.stats.pruned);
  EXPECT_EQ(pruned.stats.prune.full_size, values_only(tape).code.size());
  EXPECT_LT(pruned.stats.prune.full_size, tape.code.size());
  // Away from the box the cells are chains of unions of spheres (run_chain): most of them.
  EXPECT_GT(pruned.stats.prune.chains * 2, pruned.stats.prune.tapes);
  EXPECT_LT(pruned.stats.prune.chains, pruned.stats.prune.tapes);
  double sum = 0;
  for (size_t i = 0; i < pruned.image.rgb.size(); ++i) sum += std::abs(pruned.image.rgb[i] - whole.image.rgb[i]);
  EXPECT_LT(sum / pruned.image.rgb.size(), 0.1) << "mean difference in levels";
  int hits = 0;
  for (size_t i = 0; i < pruned.aov.reason.size(); ++i)
    if (pruned.aov.reason[i] == 0.f) {
      ++hits;
      ASSERT_EQ(pruned.aov.material[i], static_cast<float>(id)) << i;
      ASSERT_EQ(whole.aov.material[i], static_cast<float>(id)) << i;
    }
  EXPECT_GT(hits, 500);
  // Three materials: the tags stay in the cells.
  RenderResult three = render_with(test::must_load(sphere_scene(300, 96, 54)), RenderOptions::Prune::On);
  EXPECT_EQ(three.stats.prune.full_size, compile(test::must_load(sphere_scene(300, 96, 54))).code.size());
}

// Camera rays start where their packets' cones stop (Worker::cone_starts): the same picture
// as rays marched from the eye (free_space off), hits where they were, most rays started
// past the eye; no cones without free space.
TEST(Prune, ConeStartsChangeNoHit) {
  Scene s = test::must_load(sphere_scene(300, 128, 72, true));
  RenderOptions o;
  o.prune = RenderOptions::Prune::On;
  o.aovs = aov_bit(Aov::Reason) | aov_bit(Aov::Depth);
  RenderResult cones = render(s, o);
  o.free_space = false;
  RenderResult plain = render(s, o);
  ASSERT_TRUE(cones.stats.pruned);
  EXPECT_GT(cones.stats.cone_rays, cones.stats.primary_rays / 2);
  EXPECT_EQ(plain.stats.cone_rays, 0u);
  double sum = 0;
  for (size_t i = 0; i < cones.image.rgb.size(); ++i) sum += std::abs(cones.image.rgb[i] - plain.image.rgb[i]);
  EXPECT_LT(sum / cones.image.rgb.size(), 0.05) << "mean difference in levels";
  int changed = 0, hits = 0;
  for (size_t i = 0; i < cones.aov.reason.size(); ++i) {
    if (cones.aov.reason[i] != plain.aov.reason[i]) {
      ++changed;
      continue;
    }
    if (plain.aov.reason[i] == 0.f) {
      ++hits;
      ASSERT_NEAR(cones.aov.depth[i], plain.aov.depth[i], 4 * s.render.epsilon) << i;
    }
  }
  EXPECT_LE(changed, 2);
  EXPECT_GT(hits, 1000);
  // The same bytes for any number of threads.
  o.free_space = true;
  o.threads = 1;
  const RenderResult one = render(s, o);
  o.threads = 3;
  EXPECT_EQ(one.image.rgb, render(s, o).image.rgb);
  EXPECT_EQ(one.image.rgb, cones.image.rgb);
}

// A tile whose own cone (around its corner pixels' rays) reaches the max distance is the
// background without generating its rays (Worker::tile_misses): the image is the same bytes
// as when every ray is generated and its packet's cones take it to its end (as they do with
// a layer asked for), and so are the rays' endings, for 1 and 9 samples per pixel (whose
// sums of the background round).
TEST(Prune, TilesWhoseConesMissAreTheBackground) {
  std::string text =
      "render { width: 160, height: 96, background: [0.3, 0.52, 0.71] }\ncamera { eye: [0.3, 1.0, -5.0], target: [0, 0, 0], fov: 50deg }\n"
      "scene = sphere(0.3)";
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-0.6f, 0.6f);
  for (int i = 0; i < 80; ++i) {  // (a tape of 128 instructions or more: the index is built)
    char buf[160];
    std::snprintf(buf, sizeof buf, "\n  | sphere(0.06).translate([%.4f, %.4f, %.4f])", u(rng), u(rng), u(rng));
    text += buf;
  }
  Scene s = test::must_load(text + ";\n");
  for (int samples : {1, 9}) {
    s.render.samples = samples;
    RenderOptions o;
    o.prune = RenderOptions::Prune::On;
    o.threads = 2;
    const RenderResult fast = render(s, o);
    o.aovs = aov_bit(Aov::Depth);
    const RenderResult each = render(s, o);
    ASSERT_TRUE(fast.stats.pruned);
    const uint64_t tiles = ((160 + 15) / 16) * ((96 + 15) / 16);
    EXPECT_GT(fast.stats.tiles_missed, tiles / 4) << samples;
    EXPECT_LT(fast.stats.tiles_missed, tiles) << samples;
    EXPECT_EQ(each.stats.tiles_missed, 0u);
    EXPECT_EQ(fast.image.rgb, each.image.rgb) << samples;
    EXPECT_EQ(fast.stats.primary_rays, each.stats.primary_rays);
    EXPECT_EQ(fast.stats.primary_rays, static_cast<uint64_t>(160 * 96 * samples));
    for (int r = 0; r < 3; ++r) EXPECT_EQ(fast.stats.reasons[r], each.stats.reasons[r]) << r;
    EXPECT_GT(fast.stats.reasons[0], 0u);  // (something is hit)
  }
  // Spheres seen at corners where four tiles meet (pixels 64 and 96 across, 32 and 64 down):
  // the tiles around each hold a quarter of it in their corner pixels alone, which a cone
  // narrower than the tile's would miss (the rest of the field lies at the picture's centre,
  // and before and behind it: a box about as deep as it is wide).
  std::string corners =
      "render { width: 160, height: 96, background: [0.3, 0.52, 0.71] }\n"
      "camera { eye: [0, 0, -5], target: [0, 0, 0], fov: 50deg }\nscene = sphere(0.08).translate([0.777, 0.777, 0])"
      " | sphere(0.08).translate([-0.777, 0.777, 0]) | sphere(0.08).translate([0.777, -0.777, 0])"
      " | sphere(0.08).translate([-0.777, -0.777, 0]) | sphere(0.1).translate([0, 0, 0.8])"
      " | sphere(0.1).translate([0, 0, -0.8])";
  for (int i = 0; i < 70; ++i) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "\n  | sphere(0.03).translate([%.4f, %.4f, %.4f])", 0.25f * u(rng), 0.25f * u(rng),
                  0.25f * u(rng));
    corners += buf;
  }
  Scene c = test::must_load(corners + ";\n");
  RenderOptions o;
  o.prune = RenderOptions::Prune::On;
  const RenderResult fast = render(c, o);
  o.aovs = aov_bit(Aov::Reason);
  const RenderResult each = render(c, o);
  ASSERT_TRUE(fast.stats.pruned);
  EXPECT_GT(fast.stats.tiles_missed, 30u);
  EXPECT_LT(fast.stats.tiles_missed, 50u);
  EXPECT_EQ(fast.image.rgb, each.image.rgb);
  for (int y : {31, 32, 63, 64})  // the corner pixels hit
    for (int x : {63, 64, 95, 96}) EXPECT_EQ(each.aov.reason[static_cast<size_t>(y) * 160 + x], 0.f) << x << "," << y;
}

// 200 spheres of radius 0.09 (or r) along a random walk of steps of 0.05, joined by smooth
// unions of k = 0.04 (or k; as molecules are drawn), and a camera on them.
std::string blended_walk_scene(const char* r = "0.09", const char* k = "0.04") {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  float c[3] = {-0.6f, 0.f, 0.f}, h[3] = {1.f, 0.f, 0.f};
  std::string acc;
  for (int i = 0; i < 200; ++i) {
    float n = 0.f;
    for (int a = 0; a < 3; ++a) h[a] = h[a] * 3.f + u(rng), n += h[a] * h[a];
    n = std::sqrt(n);
    for (int a = 0; a < 3; ++a) h[a] /= n, c[a] = std::clamp(c[a] + 0.05f * h[a], -0.8f, 0.8f);
    char buf[160];
    std::snprintf(buf, sizeof buf, "sphere(%s).translate([%.4f, %.4f, %.4f])", r, c[0], c[1], c[2]);
    acc = i == 0 ? std::string(buf) : "smooth_union(" + acc + ", " + buf + ", " + k + ")";
  }
  return "render { width: 128, height: 72 }\ncamera { eye: [0.4, 0.9, -2.2], target: [0, 0, 0], fov: 45deg }\n"
         "scene = " + acc + ";\n";
}

// Cells of a field of smooth unions, capped as a marcher's are, with their chains trimmed
// (SpatialOptions::trim): each cell's tape computes min(f, its cap) of the whole tape's f, bit
// for bit, at random points; the trimmed cells are fewer and shorter near the surface than the
// untrimmed ones; and the index is the same on three threads.
TEST(Prune, TrimmedChainCellsComputeTheCappedField) {
  const Tape tape = values_only(compile(test::must_load(blended_walk_scene("0.05", "0.02"))));
  ASSERT_EQ(tape.code.size(), 400u);  // a dist3 and a join a sphere, and the blend
  const Bounds region = Bounds::box(vec3(-1.f), vec3(1.f));
  SpatialOptions o = SpatialOptions::for_dim(3);
  o.top = 5;
  o.block = 2;
  o.cap_per_side = 0.5f;
  o.cap_floor = 0.01f;
  o.leaf_size = 96;
  SpatialOptions plain = o;
  plain.trim = false;
  SpatialField field(tape, region, 3, o), untrimmed(tape, region, 3, plain);
  PointEvaluator whole(tape);
  std::mt19937 rng(8);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  size_t capped = 0, near = 0, work = 0, work_untrimmed = 0;
  for (int i = 0; i < 20000; ++i) {
    const vec3 p{u(rng), u(rng), u(rng)};
    const uint32_t id = field.tape_at(p.x, p.y, p.z);
    if (std::fabs(whole.eval(p)) < 0.05f) {
      work += field.tape(id).code.size();
      work_untrimmed += untrimmed.tape(untrimmed.tape_at(p.x, p.y, p.z)).code.size();
    }
    PointEvaluator pe(field.tape(id));
    const float f = whole.eval(p), cap = field.tape_cap(id), g = pe.eval(p);
    ASSERT_EQ(std::bit_cast<uint32_t>(g), std::bit_cast<uint32_t>(std::min(f, cap)))
        << p.x << " " << p.y << " " << p.z << ": " << g << " against " << f << " capped at " << cap;
    capped += f > cap;
    near += f < o.cap_floor;
  }
  std::fprintf(stderr, "near the surface: %zu instructions trimmed, %zu not; cells %zu and %zu\n", work,
               work_untrimmed, field.stats().cells, untrimmed.stats().cells);
  // Measured: 25,941 instructions against 29,452 in 3,169 cells against 10,705 (the trimmed
  // tapes reach the leaves' size sooner).
  EXPECT_LT(work, work_untrimmed);
  EXPECT_LT(field.stats().cells * 2, untrimmed.stats().cells);
  EXPECT_GT(capped, 1000u);
  EXPECT_GT(near, 100u);
  expect_same_index_on_three_threads(tape, region, o, field);
}

// A field of smooth unions (blended_walk_scene): cells capped at half their side, their tapes
// chains of smooth unions that the batch evaluator runs two groups at a time
// (run_chain_pair), and the image the unpruned one.
TEST(Prune, BlendedRenderIsTheUnprunedOne3D) {
  const Scene s = test::must_load(blended_walk_scene());
  RenderResult pruned = render_with(s, RenderOptions::Prune::On);
  RenderResult whole = render_with(s, RenderOptions::Prune::Off);
  ASSERT_TRUE(pruned.stats.pruned);
  EXPECT_EQ(pruned.stats.prune.cap_per_side, 0.5f);
  EXPECT_GT(pruned.stats.prune.chains, 100u);  // the cells' tapes are chains
  expect_same_picture(pruned, whole, s.render.epsilon);
}

// The packet marcher's bookkeeping and its grouping of lanes by cell in 512-bit registers
// (where the build has AVX-512) and in their plain loops (RenderOptions::portable_marching):
// the same image, the same layers of every ray's end (steps, reasons, depths) and the same
// counts, on a blended field with cones and shadows, on the same field marched from the eye
// (the steps layer turns the cones off), and on a tight budget of steps, where rays run out.
TEST(Prune, VectorBookkeepingIsThePlainLoops) {
  auto same = [](const Scene& s, unsigned aovs, const char* what) -> RenderStats {
    RenderOptions o;
    o.prune = RenderOptions::Prune::On;
    o.aovs = aovs;
    const RenderResult vec = render(s, o);
    o.portable_marching = true;
    const RenderResult plain = render(s, o);
    EXPECT_TRUE(vec.stats.pruned) << what;
    EXPECT_EQ(vec.image.rgb, plain.image.rgb) << what;
    EXPECT_EQ(vec.aov.reason, plain.aov.reason) << what;
    EXPECT_EQ(vec.aov.depth, plain.aov.depth) << what;
    EXPECT_EQ(vec.aov.steps, plain.aov.steps) << what;
    EXPECT_EQ(vec.stats.primary_steps, plain.stats.primary_steps) << what;
    EXPECT_EQ(vec.stats.shadow_steps, plain.stats.shadow_steps) << what;
    for (int r = 0; r < 3; ++r) EXPECT_EQ(vec.stats.reasons[r], plain.stats.reasons[r]) << what << " reason " << r;
    return vec.stats;
  };
  const Scene blended = test::must_load(blended_walk_scene());
  const RenderStats cones = same(blended, aov_bit(Aov::Reason) | aov_bit(Aov::Depth), "cones");
  EXPECT_GT(cones.cone_rays, 0u);
  EXPECT_GT(cones.shadow_rays, 500u);
  same(blended, aov_bit(Aov::Steps) | aov_bit(Aov::Reason), "from the eye");
  Scene tight = test::must_load(sphere_scene(300, 96, 54));
  tight.render.max_steps = 24;
  const RenderStats spent = same(tight, aov_bit(Aov::Steps) | aov_bit(Aov::Reason), "tight");
  EXPECT_GT(spent.reasons[static_cast<int>(Termination::MaxSteps)], 50u);
}

// A capped cell's steps are shorter than the field's, so they do not spend a ray's budget of
// evaluations (nor do crossings of empty cells): on a tight budget the pruned render runs out
// of steps less often than the unpruned one.
TEST(Prune, CappedStepsDoNotSpendTheStepBudget) {
  Scene s = test::must_load(sphere_scene(300, 96, 54));
  s.render.max_steps = 24;
  RenderOptions o;
  o.prune = RenderOptions::Prune::On;
  const RenderResult pruned = render(s, o);
  o.prune = RenderOptions::Prune::Off;
  const RenderResult whole = render(s, o);
  ASSERT_EQ(pruned.stats.prune.cap_per_side, 0.25f);
  const size_t spent = pruned.stats.reasons[static_cast<int>(Termination::MaxSteps)];
  const size_t spent_whole = whole.stats.reasons[static_cast<int>(Termination::MaxSteps)];
  EXPECT_GT(spent_whole, 50u);  // the budget is tight
  // Measured 246 against 807 rays out of steps; 680 when capped steps counted.
  EXPECT_LT(spent * 2, spent_whole);
}

// Cells are capped only where nothing reads the field away from the surface: not for soft
// shadows (their penumbra), ambient occlusion, or the f picture.
TEST(Prune, CellsAreCappedOnlyWhereTheFieldIsReadNearTheSurfaceAlone) {
  Scene s = test::must_load(sphere_scene(120, 32, 18));
  RenderOptions o;
  o.prune = RenderOptions::Prune::On;
  auto cap = [&](const Scene& sc, const RenderOptions& ro) {
    const RenderResult r = render(sc, ro);
    EXPECT_TRUE(r.stats.pruned);
    return r.stats.prune.cap_per_side;
  };
  EXPECT_EQ(cap(s, o), 0.25f);
  Scene none = s;
  none.render.shadows = ShadowMode::None;
  EXPECT_EQ(cap(none, o), 0.25f);
  Scene soft = s;
  soft.render.shadows = ShadowMode::Soft;
  EXPECT_EQ(cap(soft, o), 0.f);
  Scene ao = s;
  ao.render.ao = 0.5f;
  EXPECT_EQ(cap(ao, o), 0.f);
  RenderOptions f = o;
  f.aovs = aov_bit(Aov::F);
  EXPECT_EQ(cap(s, f), 0.f);
  f.aovs = aov_bit(Aov::Depth) | aov_bit(Aov::Normal);
  EXPECT_EQ(cap(s, f), 0.25f);
  // A field whose unions are mostly smooth (a chain of 80 spheres, k = 0.05) has cells capped
  // at half their side; one smooth union among sharp ones (the scene above) does not.
  std::string chain = "render { width: 32, height: 18 }\ncamera { eye: [0.5, 1.2, -3.2], target: [0, 0, 0] }\nscene = ";
  std::string acc = "sphere(0.1)";
  for (int i = 1; i < 80; ++i)
    acc = "smooth_union(" + acc + ", sphere(0.1).translate([" + std::to_string(0.02 * i - 0.8) + ", 0, 0]), 0.05)";
  const Scene blended = test::must_load(chain + acc + ";\n");
  EXPECT_EQ(cap(blended, o), 0.5f);
}

// free_boxes on a ground plane under a sphere of radius 0.5 at height 1 and a box up to 0.8:
// a box above the sphere's top (1.5) by less than a bisection's worth of the region, and one
// just off the plane beside the shapes (x beyond the box's side at 2.3); at every point
// sampled in each box the field is above the level; none below the plane (where the field is
// negative). entry(): the points from the distance it gives on lie in a box; a ray whose end
// lies in no box, or has no end, gets none.
TEST(Prune, FreeBoxesLieAboveTheShapes) {
  Scene s = test::must_load(R"(
    scene = plane([0, 1, 0], 0) | sphere(0.5).translate([0, 1, 0]) | box([0.3, 0.8, 0.3]).translate([2, 0, 1]);)");
  const Tape t = compile(s);
  const Bounds region = Bounds::box(vec3{-10.f, -5.f, -10.f}, vec3{10.f, 20.f, 10.f});
  const float level = 1e-3f;
  const FreeBoxes fb = free_boxes(t, region, level);
  ASSERT_GE(fb.count, 2);
  ASSERT_LE(fb.count, FreeBoxes::kMax);
  bool above_all = false, beside = false;
  for (int h = 0; h < fb.count; ++h) {
    EXPECT_GT(fb.lo[h].y, level) << h;  // never below the plane
    EXPECT_NEAR(fb.hi[h].y, 20.f, 1e-3f) << h;
    above_all = above_all || (fb.lo[h].y > 1.5f + level && fb.lo[h].y < 1.6f && fb.lo[h].x < -9.99f &&
                              fb.hi[h].x > 9.99f && fb.lo[h].z < -9.99f && fb.hi[h].z > 9.99f);
    beside = beside || (fb.lo[h].y < 0.01f && fb.lo[h].x > 2.3f && fb.lo[h].x < 2.4f);
  }
  EXPECT_TRUE(above_all);
  EXPECT_TRUE(beside);
  PointEvaluator pe(t);
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  auto in_a_box = [&](vec3 p) {
    for (int h = 0; h < fb.count; ++h)
      if (fb.inside(h, p)) return true;
    return false;
  };
  for (int h = 0; h < fb.count; ++h)
    for (int i = 0; i < 5000; ++i) {
      const vec3 p = fb.lo[h] + (fb.hi[h] - fb.lo[h]) * vec3{u(rng), u(rng), u(rng)};
      ASSERT_GT(pe.eval(p), level) << h << ": " << p.x << " " << p.y << " " << p.z;
    }
  int entered = 0;
  for (int i = 0; i < 2000; ++i) {
    const vec3 o{u(rng) * 16.f - 8.f, u(rng) * 4.f - 1.f, u(rng) * 16.f - 8.f};
    const vec3 d = normalize(vec3{u(rng) - 0.5f, u(rng), u(rng) - 0.5f});
    const float tmax = u(rng) * 30.f;
    const float te = fb.entry(o, d, tmax);
    const vec3 end{std::fma(d.x, tmax, o.x), std::fma(d.y, tmax, o.y), std::fma(d.z, tmax, o.z)};
    if (!in_a_box(end)) {
      EXPECT_EQ(te, std::numeric_limits<float>::infinity());
      continue;
    }
    ASSERT_LE(te, tmax);
    ++entered;
    for (float f : {0.f, 0.25f, 0.5f, 1.f}) {
      const float tt = te + f * (tmax - te);
      const vec3 p{std::fma(d.x, tt, o.x), std::fma(d.y, tt, o.y), std::fma(d.z, tt, o.z)};
      EXPECT_GT(pe.eval(p), level) << tt;
    }
  }
  EXPECT_GT(entered, 200);
  EXPECT_EQ(fb.entry(vec3{0.f, 3.f, 0.f}, vec3{0.f, 1.f, 0.f}, std::numeric_limits<float>::infinity()),
            std::numeric_limits<float>::infinity());
  EXPECT_EQ(fb.entry(vec3{0.f, 3.f, 0.f}, vec3{0.f, 1.f, 0.f}, 5.f), 0.f);  // starts inside
  // A ray from just off the plane beside the shapes, rising to a point beside them: free at once.
  EXPECT_EQ(fb.entry(vec3{5.f, 0.02f, 0.f}, normalize(vec3{1.f, 1.f, 0.f}), 4.f), 0.f);
  // A field negative or NaN everywhere has no free box.
  Scene neg = test::must_load("scene = sphere(100);");
  EXPECT_EQ(free_boxes(compile(neg), region, level).count, 0);
}

TEST(Prune, ProsperoSignPictureIsTheUnprunedOne) {
  const std::string path = SDFRAY_SHARED_DIR "/bench-models/prospero.vm";
  ASSERT_TRUE(std::filesystem::exists(path)) << "the benchmark model is missing: " << path
                                              << " (the tests read ../shared/bench-models)";
  LoadResult r = load_vm_file(path);
  ASSERT_TRUE(r) << r.error->format();
  Scene s = *r.scene;
  s.render.width = s.render.height = 256;
  RenderOptions on, off;
  off.prune = RenderOptions::Prune::Off;
  RenderResult a = render(s, on), b = render(s, off);
  ASSERT_TRUE(a.stats.pruned);
  EXPECT_EQ(a.image.rgb, b.image.rgb);
  // At 1024 x 1024 (cell-centre samples of [-1, 1]^2) the text covers 132,816 pixels.
  s.render.width = s.render.height = 1024;
  RenderResult big = render(s, on);
  size_t inside = 0;
  for (size_t i = 0; i < big.image.rgb.size(); i += 3) inside += big.image.rgb[i] == 0;
  EXPECT_EQ(inside, 132816u);
}

// Sign pictures pruned per screen tile (render/sign_picture.hpp): random unions, intersections
// and smooth blends of circles and boxes, seen off-centre in pictures of awkward sizes, and a
// field that is NaN on half the plane (white there), give the unpruned bytes on 1 and 3
// threads; tiles are decided by their intervals and the rest evaluated with shorter tapes.
TEST(Prune, SignPictureTilesAreTheWholeTapesPixels) {
  std::mt19937 rng(23);
  std::uniform_real_distribution<float> u(-1.f, 1.f), r(0.02f, 0.2f);
  const int sizes[5][2] = {{203, 117}, {64, 300}, {1, 1}, {257, 129}, {300, 200}};
  for (int trial = 0; trial < 5; ++trial) {
    std::string text = "render { style: \"sign\", width: " + std::to_string(sizes[trial][0]) +
                       ", height: " + std::to_string(sizes[trial][1]) + " }\nview { center: [0.13, -0.07], size: 1.9 }\n";
    // Trial 4: the edges of huge circles, nearly straight, where the intervals are tight.
    std::string shape = trial == 3   ? "circle(0.4).warp(p => [sqrt(p.x), p.y])"
                        : trial == 4 ? "(circle(20).translate([20.52, 0]) & circle(30).translate([0, -30.31]))"
                                     : "circle(0.3)";
    const char* ops[3] = {" | ", " & ", " - "};
    for (int i = 0; i < 120; ++i) {
      char buf[200];
      if (i % 2) std::snprintf(buf, sizeof buf, "circle(%.4f).translate([%.4f, %.4f])", r(rng), u(rng), u(rng));
      else std::snprintf(buf, sizeof buf, "box([%.4f, %.4f]).rotate(%.3f).translate([%.4f, %.4f])", r(rng), r(rng),
                         u(rng) * 3.f, u(rng), u(rng));
      if (i % 7 == 3) shape = "smooth_union(" + shape + ", " + buf + ", 0.05)";
      else shape = "(" + shape + ops[i % 5 == 4 ? (i % 2 ? 1 : 2) : 0] + buf + ")";
    }
    text += "scene = " + shape + ";\n";
    LoadResult l = load_scene_text("random.sdfr", text);
    ASSERT_TRUE(l) << l.error->format();
    RenderOptions on, off, three;
    on.prune = three.prune = RenderOptions::Prune::On;
    off.prune = RenderOptions::Prune::Off;
    on.threads = 1;
    three.threads = 3;
    RenderResult a = render(*l.scene, on), b = render(*l.scene, off), c = render(*l.scene, three);
    ASSERT_TRUE(a.stats.pruned);
    EXPECT_TRUE(a.stats.prune.screen_tiles);
    EXPECT_EQ(a.image.rgb, b.image.rgb) << "trial " << trial;
    EXPECT_EQ(c.image.rgb, b.image.rgb) << "trial " << trial;
    if (trial == 0) {
      EXPECT_GT(a.stats.prune.empty, 0u);  // tiles decided by their interval
      EXPECT_LT(a.stats.primary_steps, a.stats.primary_rays);
      EXPECT_LT(static_cast<double>(a.stats.tape_instructions) / a.stats.tape_groups, 0.5 * a.stats.prune.full_size);
    }
    if (trial == 3) {
      size_t white = 0;
      for (size_t i = 0; i < b.image.rgb.size(); i += 3) white += b.image.rgb[i] == 255;
      EXPECT_GT(white, b.image.rgb.size() / 3 / 3);  // x < 0: NaN, drawn white
    }
  }
  // Supersampled pictures keep the spatial index.
  LoadResult l = load_scene_text("s.sdfr", "render { style: \"sign\", width: 40, height: 30, samples: 4 }\n"
                                           "scene = circle(0.5) | box([0.2, 0.3]).translate([0.5, 0]);\n");
  ASSERT_TRUE(l) << l.error->format();
  RenderOptions on;
  on.prune = RenderOptions::Prune::On;
  RenderResult ss = render(*l.scene, on);
  EXPECT_FALSE(ss.stats.prune.screen_tiles);
}

// A sign picture's image is allocated unwritten, and a large one (a megabyte or more) reuses
// the buffer of the last picture of its size: every pixel must still be written. A picture
// that is black everywhere, then one that is mostly white at the same size: the second must
// be the unpruned bytes, with no black left over from the first.
TEST(Prune, SignPicturesWriteEveryPixelOfAReusedBuffer) {
  auto picture = [](const std::string& shape) {
    LoadResult l = load_scene_text("p.sdfr", "render { style: \"sign\", width: 700, height: 520 }\nscene = " + shape + ";\n");
    EXPECT_TRUE(l) << l.error->format();
    return *l.scene;
  };
  std::string blobs = "circle(0.05)";
  for (int i = 0; i < 40; ++i)
    blobs = "(" + blobs + " | circle(0.04).translate([" + std::to_string(-0.9 + 0.045 * i) + ", " +
            std::to_string(0.5 * std::sin(i)) + "]))";
  const Scene black = picture("circle(50) | " + blobs), mostly_white = picture(blobs);
  RenderOptions on, off;
  on.prune = RenderOptions::Prune::On;
  off.prune = RenderOptions::Prune::Off;
  {
    RenderResult a = render(black, on);
    ASSERT_TRUE(a.stats.prune.screen_tiles);
    ASSERT_GE(a.image.rgb.size(), size_t(1) << 20);
    for (size_t i = 0; i < a.image.rgb.size(); i += 3) ASSERT_EQ(a.image.rgb[i], 0) << i / 3;
  }
  RenderResult b = render(mostly_white, on), ref = render(mostly_white, off);
  ASSERT_TRUE(b.stats.prune.screen_tiles);
  size_t white = 0;
  for (size_t i = 0; i < ref.image.rgb.size(); i += 3) white += ref.image.rgb[i] == 255;
  EXPECT_GT(white, ref.image.rgb.size() / 3 / 2);
  EXPECT_EQ(b.image.rgb, ref.image.rgb);
}

}  // namespace
}  // namespace sdfray
