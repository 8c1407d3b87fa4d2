// The renderer on scenes whose answers are known: depth, normal and Phong value of a sphere
// seen head-on; shadows on a floor; the cylindrical projection; normal methods against the
// exact gradient; thread-count determinism; the CLI's errors and exit codes.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>

#include "sdfray/check/lipschitz.hpp"
#include "sdfray/eval/gradient.hpp"
#include "sdfray/eval/jit.hpp"
#include "sdfray/io/image.hpp"
#include "sdfray/render/render.hpp"
#include "test_util.hpp"

namespace sdfray {
namespace {

using test::must_load;

uint8_t pixel(const Image8& img, int x, int y, int c) { return img.rgb[(size_t(y) * img.width + x) * 3 + c]; }

TEST(Render, HeadOnSphereDepthNormalAndPhong) {
  Scene s = must_load(R"(
    render { width: 65, height: 65, gamma: 1 }
    camera { eye: [0, 0, -3], target: [0, 0, 0], fov: 45deg }
    ambient 0.1
    light { position: [0, 0, -3] }
    material m { color: [0.5, 0.5, 0.5], diffuse: 0.5, specular: 0.5, shininess: 3 }
    scene = sphere(1).material(m);)");
  Tape tape = compile(s);
  PointEvaluator pe(tape);
  CameraRays cam(s.camera, 65, 65);
  vec3 d = cam.direction(32.5f, 32.5f);
  EXPECT_NEAR(d.z, 1.f, 1e-6f);
  MarchResult m = march(pe, cam.eye, d, s.render.max_distance, s.render);
  ASSERT_EQ(m.reason, Termination::Hit);
  EXPECT_NEAR(m.t, 2.f, s.render.epsilon);
  vec3 p = cam.eye + d * m.t;
  vec3 n = surface_normal(pe, tape, p, m.f, s.render);
  EXPECT_NEAR(n.x, 0.f, 1e-3f);
  EXPECT_NEAR(n.y, 0.f, 1e-3f);
  EXPECT_NEAR(n.z, -1.f, 1e-3f);
  // Light at the eye: n.l = 1, r.v = 1, so colour = 0.5 * (0.1 * 1 + 0.5 * 1 + 0.5 * 1^(2^3)).
  RenderResult r = render(s, {});
  const float expected = 0.5f * (0.1f + 0.5f + 0.5f);
  const int byte = static_cast<int>(expected * 255.f + 0.5f);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(pixel(r.image, 32, 32, c), byte, 1) << "channel " << c;
  // A corner pixel misses: the background.
  EXPECT_EQ(pixel(r.image, 0, 0, 0), 0);
  EXPECT_EQ(r.stats.primary_rays, 65u * 65u);
  EXPECT_GT(r.stats.reasons[0], 0u);
  EXPECT_GT(r.stats.reasons[1], 0u);
}

TEST(Render, MarchStopsForEachReason) {
  Scene s = must_load("render { max_steps: 8 } scene = sphere(1);");
  Tape tape = compile(s);
  PointEvaluator pe(tape);
  MarchResult hit = march(pe, {0, 0, -3}, {0, 0, 1}, 100.f, s.render);
  EXPECT_EQ(hit.reason, Termination::Hit);
  EXPECT_LT(std::fabs(hit.f), s.render.epsilon);
  MarchResult away = march(pe, {0, 0, -3}, {0, 0, -1}, 100.f, s.render);
  EXPECT_EQ(away.reason, Termination::MaxDistance);
  EXPECT_EQ(away.t, 100.f);  // a miss reports the maximum distance (thesis ch. 3)
  // Grazing the sphere: tiny steps exhaust the 8 allowed.
  MarchResult graze = march(pe, {-3, 1.0005f, 0}, {1, 0, 0}, 100.f, s.render);
  EXPECT_EQ(graze.reason, Termination::MaxSteps);
  EXPECT_EQ(graze.steps, 8);
  // relaxation k scales each step: k = 0.5 needs more steps to reach the same surface.
  Scene half = must_load("render { relaxation: 0.5 } scene = sphere(1);");
  MarchResult slow = march(pe, {0, 0, -3}, {0, 0, 1}, 100.f, half.render);
  EXPECT_EQ(slow.reason, Termination::Hit);
  EXPECT_GT(slow.steps, hit.steps);
  // hit: "positive" accepts a point inside the surface; "abs" walks back out.
  Scene pos = must_load(R"(render { hit: "positive" } scene = sphere(1);)");
  MarchResult inside = march(pe, {0, 0, 0}, {0, 0, 1}, 100.f, pos.render);
  EXPECT_EQ(inside.reason, Termination::Hit);
  EXPECT_EQ(inside.steps, 1);
}

// The pixel through which a world point is seen.
std::pair<int, int> project(const CameraRays& cam, vec3 q) {
  vec3 v = q - cam.eye;
  float z = dot(v, cam.forward);
  float u = dot(v, cam.right) / z / (cam.tan_half_fov * cam.aspect);
  float w = dot(v, cam.up) / z / cam.tan_half_fov;
  return {static_cast<int>((u + 1.f) * 0.5f * cam.width), static_cast<int>((1.f - w) * 0.5f * cam.height)};
}

TEST(Render, HardShadowUnderASphere) {
  const char* text = R"(
    render { width: 160, height: 120, gamma: 1, shadows: "hard" }
    camera { eye: [0, 3, -5], target: [0, 0, 0], fov: 45deg }
    ambient 0.1
    light { position: [0, 6, 0] }
    material floor { color: [1, 1, 1], specular: 0 }
    scene = plane([0, 1, 0], 0).material(floor) | sphere(0.5).translate([0, 1.5, 0]);)";
  Scene s = must_load(text);
  Tape tape = compile(s);
  RenderResult r = render(s, {});
  CameraRays cam(s.camera, 160, 120);
  // Directly under the sphere (seen past it) the floor gets only the ambient term.
  auto [ux, uy] = project(cam, {0.f, 0.f, 0.2f});
  auto [bx, by] = project(cam, {1.5f, 0.f, 0.2f});
  PointEvaluator pe(tape);
  // Check the geometry the test relies on: both floor points are seen directly.
  for (vec3 q : {vec3{0.f, 0.f, 0.2f}, vec3{1.5f, 0.f, 0.2f}}) {
    vec3 d = normalize(q - cam.eye);
    MarchResult m = march(pe, cam.eye, d, 100.f, s.render);
    ASSERT_EQ(m.reason, Termination::Hit);
    ASSERT_NEAR(m.t, length(q - cam.eye), 0.05f);
  }
  EXPECT_NEAR(pixel(r.image, ux, uy, 0), static_cast<int>(0.1f * 255 + 0.5f), 1);
  // Beside it the light reaches: 0.1 + n.l, n.l = 6 / |(1.5, 6, 0.2)|.
  float ndotl = 6.f / length(vec3{1.5f, 6.f, 0.2f});
  EXPECT_NEAR(pixel(r.image, bx, by, 0), std::min(255, static_cast<int>((0.1f + ndotl) * 255 + 0.5f)), 3);
  // With shadows off, the point under the sphere is lit.
  Scene lit = must_load(std::string(text).replace(std::string(text).find("\"hard\""), 6, "\"none\""));
  RenderResult r2 = render(lit, {});
  EXPECT_GT(pixel(r2.image, ux, uy, 0), 200);
}

TEST(Render, CylindricalProjectionIsTheThesisFormulaWithAtan2) {
  // (u, v) = 0.5 (atan2(p.x, p.z) / pi + 1, p.y + 1).
  struct Case {
    vec3 p;
    float u, v;
  } cases[] = {
      {{0, 0, 1}, 0.5f, 0.5f},     {{1, 0, 0}, 0.75f, 0.5f},   {{-1, 0, 0}, 0.25f, 0.5f},
      {{0, 1, -1}, 1.f, 1.f},      {{1, -1, 1}, 0.625f, 0.f},  {{-2, 0.5f, -2}, 0.125f, 0.75f},
  };
  for (const Case& c : cases) {
    vec2 uv = project_uv(Projection::Cylindrical, c.p);
    EXPECT_NEAR(uv.x, c.u, 1e-6f) << c.p.x << "," << c.p.y << "," << c.p.z;
    EXPECT_NEAR(uv.y, c.v, 1e-6f);
  }
  // Random points: against the formula written out here.
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> U(-3.f, 3.f);
  for (int i = 0; i < 200; ++i) {
    vec3 p{U(rng), U(rng), U(rng)};
    vec2 uv = project_uv(Projection::Cylindrical, p);
    EXPECT_NEAR(uv.x, 0.5f * (std::atan2(p.x, p.z) / 3.14159265f + 1.f), 1e-5f);
    EXPECT_NEAR(uv.y, 0.5f * (p.y + 1.f), 1e-5f);
  }
  // checker(4) alternates between cells of 1/4 in u and v.
  Texture t;
  t.kind = TextureKind::Checker;
  t.scale = 4;
  EXPECT_EQ(texture_lookup(t, nullptr, {0.1f, 0.1f}).x, 1.f);
  EXPECT_EQ(texture_lookup(t, nullptr, {0.3f, 0.1f}).x, 0.3f);
  EXPECT_EQ(texture_lookup(t, nullptr, {0.3f, 0.3f}).x, 1.f);
  EXPECT_EQ(texture_lookup(t, nullptr, {-0.1f, 0.1f}).x, 0.3f);
}

TEST(Render, NormalMethodsAgreeWithTheExactNormal) {
  const char* shapes[] = {"sphere(1)", "box([0.6, 0.4, 0.5]).round(0.1)", "torus(0.8, 0.3)"};
  // Worst error for h = 1e-3 on these shapes, whose curvature radius is >= 0.1: first order
  // for forward differences; the second-order methods lose an order only where the curvature
  // jumps (the rounded box's flat-to-round seams); the exact normal has only float error.
  struct Method {
    const char* name;
    float tol;
  } methods[] = {{"forward", 2e-2f}, {"central", 5e-3f}, {"tetrahedron", 1e-2f}, {"exact", 1e-5f}};
  double mean_error[4] = {0, 0, 0, 0};
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> U(-1.f, 1.f);
  for (const char* shape : shapes) {
    for (int mi = 0; mi < 4; ++mi) {
      const Method& m = methods[mi];
      Scene s = must_load(std::string("render { normals: \"") + m.name + "\" } scene = " + shape + ";");
      Tape tape = compile(s);
      PointEvaluator pe(tape);
      GradientEvaluator ge(tape);
      float worst = 0.f;
      for (int i = 0; i < 100; ++i) {
        // Project a random point onto the surface along the gradient.
        vec3 p{U(rng), U(rng), U(rng)};
        for (int k = 0; k < 20; ++k) {
          Dual g = ge.eval(p);
          p = p - normalize(g.d) * g.v;
        }
        float f0 = pe.eval(p);
        vec3 exact = normalize(ge.eval(p).d);
        vec3 n = surface_normal(pe, tape, p, f0, s.render);
        worst = std::max(worst, length(n - exact));
        mean_error[mi] += length(n - exact);
      }
      EXPECT_LT(worst, m.tol) << shape << " with " << m.name;
    }
  }
  // On average the methods rank as their orders say.
  EXPECT_LT(mean_error[3], mean_error[1]);
  EXPECT_LT(mean_error[1], mean_error[0]);
  EXPECT_LT(mean_error[2], mean_error[0]);
}

// The thesis's kind of scene: a ground plane, a sphere, a twisted box, two lights (after a
// `render` block).
const char* const kGroundScene = R"(
    camera { eye: [0, 1.5, -4], target: [0, 0.4, 0], fov: 50deg }
    light { position: [3, 5, -2] }
    light { position: [-4, 3, -1], intensity: 0.4 }
    material red { color: [0.9, 0.2, 0.2], specular: 0.6 }
    scene = plane([0, 1, 0], 0) | sphere(0.5).translate([0, 0.5, 0]).material(red)
          | box([0.15, 0.5, 0.15]).twist(4).translate([-1.2, 0.5, 0]);)";

TEST(Render, SameBytesForAnyThreadCount) {
  Scene s = must_load(std::string("render { width: 97, height: 55, samples: 4 }") + kGroundScene);
  Tape tape = compile(s);
  std::vector<uint8_t> ref;
  for (int threads : {1, 2, 7}) {
    RenderOptions o;
    o.threads = threads;
    RenderResult r = render(s, o);
    std::vector<uint8_t> png = encode_png(r.image, s.render.gamma);
    ASSERT_FALSE(png.empty());
    if (ref.empty()) ref = png;
    else EXPECT_EQ(png, ref) << threads << " threads";
  }
}

// Free boxes (RenderOptions::free_space): rays that rise above the shapes on a ground plane,
// towards the sky or a light, end without stepping on. The same bytes as marching every ray
// to its end, on 1 and 3 threads, compiled or not, plain or over-relaxed; fewer steps of both
// kinds (but soft shadows', whose penumbra reads every step); none with a layer asked for
// (whose steps and depth would tell).
TEST(Render, FreeBoxesEndRaysWithTheSameBytes) {
  for (const char* mode : {R"(shadows: "hard")", R"(shadows: "soft")", R"(march: "overrelaxed")"}) {
    Scene s = must_load(std::string("render { width: 96, height: 64, ") + mode + " }" + kGroundScene);
    const bool soft = std::string(mode).find("soft") != std::string::npos;
    RenderOptions off;
    off.free_space = false;
    const RenderResult ref = render(s, off);
    ASSERT_FALSE(ref.image.rgb.empty());
    EXPECT_EQ(ref.stats.free_boxes, 0);
    for (RenderOptions::Jit jit : {RenderOptions::Jit::Off, RenderOptions::Jit::On})
      for (int threads : {1, 3}) {
        RenderOptions o;
        o.threads = threads;
        o.jit = jit;
        const RenderResult r = render(s, o);
        EXPECT_EQ(r.image.rgb, ref.image.rgb) << mode << ", " << threads << " threads";
        // Above the twisted box's top (y = 1), where the plane and the sphere are farther
        // than epsilon too (beside the shapes the twist's interval spreads its box over
        // every direction below that, so no other box lies outside this one).
        EXPECT_EQ(r.stats.free_boxes, 1) << mode;
        EXPECT_EQ(r.stats.reasons[0], ref.stats.reasons[0]);  // the same hits
        EXPECT_LT(r.stats.primary_steps * 10, ref.stats.primary_steps * 9) << mode;
        if (soft) EXPECT_EQ(r.stats.shadow_steps, ref.stats.shadow_steps);  // the penumbra reads every step
        else EXPECT_LT(r.stats.shadow_steps * 10, ref.stats.shadow_steps * 9) << mode;
      }
    RenderOptions layers;
    layers.aovs = aov_bit(Aov::Steps);
    const RenderResult with_layer = render(s, layers);
    EXPECT_EQ(with_layer.stats.free_boxes, 0);
    EXPECT_EQ(with_layer.stats.primary_steps, ref.stats.primary_steps);
    // --no-prune is the brute-force path: no free boxes either.
    RenderOptions brute;
    brute.prune = RenderOptions::Prune::Off;
    const RenderResult whole = render(s, brute);
    EXPECT_EQ(whole.stats.free_boxes, 0);
    EXPECT_EQ(whole.stats.primary_steps, ref.stats.primary_steps);
  }
}

// The compiled tape (eval/jit.hpp) renders the interpreter's bytes: hard and soft shadows,
// over-relaxed and plain marching, a twist (sin and cos), materials, 1 and 2 threads.
TEST(Render, CompiledTapeRendersTheSameBytes) {
  bool compiled_before = false;
  for (const char* mode : {R"(shadows: "hard")", R"(shadows: "soft", march: "overrelaxed", hit: "positive")"}) {
    Scene s = must_load(std::string("render { width: 96, height: 64, ") + mode + R"( }
      camera { eye: [0, 1.5, -4], target: [0, 0.4, 0], fov: 50deg }
      light { position: [3, 5, -2] }
      light { position: [-4, 3, -1], intensity: 0.4 }
      material red { color: [0.9, 0.2, 0.2], specular: 0.6 }
      material blue { color: [0.2, 0.3, 0.9] }
      scene = plane([0, 1, 0], 0) | sphere(0.5).translate([0, 0.5, 0]).material(red)
            | smooth_union(box([0.15, 0.5, 0.15]).twist(4), torus(0.4, 0.1).material(blue), 0.2)
                .translate([-1.2, 0.5, 0]);)");
    Bytes ref;
    for (RenderOptions::Jit jit : {RenderOptions::Jit::Off, RenderOptions::Jit::On})
      for (int threads : {1, 2}) {
        RenderOptions o;
        o.threads = threads;
        o.jit = jit;
        RenderResult r = render(s, o);
        EXPECT_EQ(r.stats.jit, jit == RenderOptions::Jit::On && jit_built()) << r.stats.jit_missing;
        // Every compiled render after the first takes up its code (the modes differ in their
        // settings, not in their tapes).
        EXPECT_EQ(r.stats.jit_reused, r.stats.jit && compiled_before) << mode;
        compiled_before = compiled_before || r.stats.jit;
        ASSERT_FALSE(r.image.rgb.empty());
        EXPECT_GT(r.stats.reasons[0], 1000u);  // rays hit something
        if (ref.empty()) ref = r.image.rgb;
        else EXPECT_EQ(r.image.rgb, ref) << mode << ", jit " << (jit == RenderOptions::Jit::On) << ", " << threads;
      }
  }
}

// A camera inside the solid with the default `abs` hit test: the rays step backwards, far
// away, into points where the field is NaN. The compiled render is the interpreter's, bytes
// and ends.
TEST(Render, CompiledRaysSteppingBackwardsMatchTheInterpreter) {
  Scene s = must_load(R"(render { width: 64, height: 48, epsilon: 0.001, max_distance: 10, max_steps: 64, relaxation: 1 }
    camera { eye: [0, 0, 0], target: [1, 0, 0], fov: 90deg }
    light { direction: [0, -1, 0] }
    scene = sphere(1000) | field(p => sqrt(250000 - p.x * p.x) + 10, lipschitz: 1);)");
  RenderOptions off, on;
  off.jit = RenderOptions::Jit::Off;
  on.jit = RenderOptions::Jit::On;
  on.threads = off.threads = 1;
  RenderResult a = render(s, off), b = render(s, on);
  EXPECT_EQ(b.stats.jit, jit_built());
  EXPECT_EQ(a.stats.reasons[2], 64u * 48u);  // every ray runs out of steps, NaN from the sqrt
  EXPECT_EQ(a.stats.reasons[2], b.stats.reasons[2]);
  EXPECT_EQ(a.image.rgb, b.image.rgb);
}

// A render large enough to be compiled but under 4 Mi samples compiles the evaluating entry
// alone; the materials at hits are followed through the interpreter: the same bytes.
TEST(Render, CompiledWithoutTheMaterialsEntryRendersTheSameBytes) {
  Scene s = must_load(R"(render { width: 512, height: 512 }
    camera { eye: [0, 1.5, -4], target: [0, 0.4, 0], fov: 50deg }
    light { position: [3, 5, -2] }
    material red { color: [0.9, 0.2, 0.2], specular: 0.6 }
    material blue { color: [0.2, 0.3, 0.9] }
    scene = plane([0, 1, 0], 0).material(blue) | sphere(0.5).translate([0.3, 0.5, 0]).material(red)
          | smooth_union(box([0.3, 0.3, 0.3]), sphere(0.35).translate([0, 0.3, 0]).material(red), 0.2)
              .translate([-1, 0.3, 0.5]);)");
  RenderOptions off;
  off.jit = RenderOptions::Jit::Off;
  RenderResult ref = render(s, off);
  RenderResult r = render(s, {});  // Auto: 262,144 samples, the threshold for compiling
  EXPECT_EQ(r.stats.jit, jit_built()) << r.stats.jit_missing;
  EXPECT_GT(r.stats.reasons[0], 50000u);
  EXPECT_EQ(r.image.rgb, ref.image.rgb);
}

TEST(Render, AntiAliasingAveragesAStratifiedGrid) {
  // A 2D half-plane edge through the middle of a pixel column: with 4 samples the edge pixels
  // are the average of their sub-samples (grey), with 1 sample they are black or white.
  const char* base = R"(render { width: 8, height: 8, style: "sign", gamma: 1, samples: %d }
                        view { center: [0, 0], size: 8 }
                        scene = field2d(p => p.x - 0.5);)";
  char text[512];
  std::snprintf(text, sizeof text, base, 4);
  Scene s4 = must_load(text);
  RenderResult r4 = render(s4, {});
  // Pixel x = 4 spans world x in [0, 1]: two sub-sample columns at 0.25 (inside) and 0.75.
  EXPECT_EQ(pixel(r4.image, 4, 3, 0), 128);
  EXPECT_EQ(pixel(r4.image, 3, 3, 0), 0);
  EXPECT_EQ(pixel(r4.image, 5, 3, 0), 255);
  std::snprintf(text, sizeof text, base, 1);
  Scene s1 = must_load(text);
  RenderResult r1 = render(s1, {});
  EXPECT_EQ(pixel(r1.image, 4, 3, 0), 255);  // the centre (0.5, y) is on the edge: f = 0, outside
}

TEST(Render, GammaEncoding) {
  EXPECT_EQ(encode_channel(0.5f, 1.f), 128);
  EXPECT_EQ(encode_channel(0.5f, 2.2f), static_cast<int>(std::pow(0.5f, 1.f / 2.2f) * 255.f + 0.5f));
  EXPECT_EQ(encode_channel(2.f, 2.2f), 255);
  EXPECT_EQ(encode_channel(-1.f, 2.2f), 0);
  EXPECT_EQ(encode_channel(std::nanf(""), 1.f), 0);
}

// ---- the command line ----------------------------------------------------------------------

std::string cli() { return SDFRAY_BINARY; }

TEST(RenderCli, WritesAPngWithItsGamma) {
  auto dir = std::filesystem::temp_directory_path() / "sdfray_render_cli" / ::testing::UnitTest::GetInstance()->current_test_info()->name();
  std::filesystem::create_directories(dir);
  auto out = dir / "a.png";
  std::filesystem::remove(out);
  auto r = test::run(cli() + " render " + SDFRAY_SOURCE_DIR "/examples/thesis.sdfr --width 64 --height 36 -o " +
                     out.string() + " --stats --quiet");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("rays      2304 primary"), std::string::npos) << r.out;
  std::string err;
  auto img = read_png8(out.string(), &err);
  ASSERT_TRUE(img) << err;
  EXPECT_EQ(img->width, 64);
  EXPECT_EQ(img->height, 36);
}

// Inputs that cannot be rendered are errors with their codes, before any output is written:
// a field too steep for relaxation "auto" (its steps would reach nothing), a camera that looks
// nowhere, a folder given as a file, and a folder in the way of a layer's picture (which would
// have left the image written and the layers not).
// Output files written all or none (OutputFiles, which render uses for an image and its
// layers): a failure, before or at the commit, leaves the files that were there as they
// were and no temporary files; a commit puts every file in place.
TEST(RenderCli, OutputFilesAreWrittenAllOrNone) {
  auto dir = std::filesystem::temp_directory_path() / "sdfray_render_cli" / ::testing::UnitTest::GetInstance()->current_test_info()->name();
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  auto text_of = [](const std::filesystem::path& p) {
    std::ifstream in(p);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  auto no_temporaries = [&] {
    for (const auto& entry : std::filesystem::directory_iterator(dir))
      EXPECT_EQ(entry.path().filename().string().find(".tmp-"), std::string::npos) << entry.path();
  };
  const std::string a = (dir / "a.png").string(), c = (dir / "c.png").string(), d = (dir / "d.png").string();
  std::ofstream(a) << "old a";
  {
    // The second file cannot be written (its folder is missing): the first stays as it was.
    OutputFiles files;
    EXPECT_FALSE(files.add(a, "new a", 5));
    const auto err = files.add((dir / "missing" / "b.png").string(), "b", 1);
    ASSERT_TRUE(err);
    EXPECT_NE(err->find("No such file or directory"), std::string::npos) << *err;
  }
  EXPECT_EQ(text_of(a), "old a");
  no_temporaries();
  {
    // A folder where a file would go: refused at the commit, before any file is renamed.
    std::filesystem::create_directories(d);
    OutputFiles files;
    EXPECT_FALSE(files.add(a, "new a", 5));
    EXPECT_FALSE(files.add(d, "d", 1));
    const auto err = files.commit();
    ASSERT_TRUE(err);
    EXPECT_EQ(*err, "cannot write \"" + d + "\": Is a directory");
  }
  EXPECT_EQ(text_of(a), "old a");
  no_temporaries();
  {
    OutputFiles files;
    EXPECT_FALSE(files.add(a, "new a", 5));
    EXPECT_FALSE(files.add(c, "c", 1));
    EXPECT_FALSE(files.commit());
  }
  EXPECT_EQ(text_of(a), "new a");
  EXPECT_EQ(text_of(c), "c");
  no_temporaries();
}

TEST(RenderCli, UnrenderableInputsAreErrors) {
  auto dir = std::filesystem::temp_directory_path() / "sdfray_render_cli" / ::testing::UnitTest::GetInstance()->current_test_info()->name();
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string scene = SDFRAY_SOURCE_DIR "/examples/thesis.sdfr";
  {
    std::ofstream f(dir / "steep.sdfr");
    f << "render { width: 16, height: 9 }\nscene = sphere(1).twist(1e38);\n";
  }
  for (const std::string& command : {" render " + (dir / "steep.sdfr").string() + " -o " + (dir / "s.png").string(),
                                      " check " + (dir / "steep.sdfr").string()}) {
    auto steep = test::run(cli() + command);
    EXPECT_EQ(steep.status, 65) << steep.out;
    EXPECT_NE(steep.out.find("steep.sdfr:2:19: error: the field's Lipschitz bound is inf (from `twist`): relaxation "
                             "\"auto\" would step f / L"),
              std::string::npos)
        << steep.out;
  }
  EXPECT_FALSE(std::filesystem::exists(dir / "s.png"));
  // A fixed step factor renders it (wrongly, as the user asked).
  auto fixed = test::run(cli() + " render " + (dir / "steep.sdfr").string() + " --set relaxation=1 -o " + (dir / "f.png").string());
  EXPECT_EQ(fixed.status, 0) << fixed.out;
  auto nowhere = test::run(cli() + " render " + scene + " --set eye=[0,1,0] --set target=[0,1,0] -o " + (dir / "n.png").string());
  EXPECT_EQ(nowhere.status, 65) << nowhere.out;
  EXPECT_NE(nowhere.out.find("--set: error: the camera's `eye` and `target` are the same point: it looks nowhere "
                             "(as the overrides leave it)"),
            std::string::npos)
      << nowhere.out;
  auto upright = test::run(cli() + " render " + scene + " --set eye=[0,3,0] --set target=[0,0,0] -o " + (dir / "u.png").string());
  EXPECT_EQ(upright.status, 65) << upright.out;
  EXPECT_NE(upright.out.find("the camera's `up` is zero or along its view direction"), std::string::npos) << upright.out;
  EXPECT_FALSE(std::filesystem::exists(dir / "n.png") || std::filesystem::exists(dir / "u.png"));
  for (const char* name : {"folder.sdfr", "folder.json", "folder.vm"}) {
    std::filesystem::create_directories(dir / name);
    auto folder = test::run(cli() + " render " + (dir / name).string() + " -o " + (dir / "d.png").string());
    EXPECT_EQ(folder.status, 66) << folder.out;
    EXPECT_NE(folder.out.find(std::string(name) + ": error: is a folder, not a file"), std::string::npos) << folder.out;
  }
  auto points = test::run(cli() + " eval -e \"sphere(1)\" --points " + dir.string() + " < /dev/null");
  EXPECT_EQ(points.status, 66) << points.out;
  EXPECT_NE(points.out.find("error: the points file is a folder"), std::string::npos) << points.out;
  std::filesystem::create_directories(dir / "z-steps.png");
  auto layer = test::run(cli() + " render " + scene + " --width 16 --height 9 --aov depth,steps -o " + (dir / "z.png").string());
  EXPECT_EQ(layer.status, 73) << layer.out;
  EXPECT_NE(layer.out.find("sdfray: error: cannot write \"" + (dir / "z-steps.png").string() + "\": Is a directory"),
            std::string::npos)
      << layer.out;
  EXPECT_FALSE(std::filesystem::exists(dir / "z.png") || std::filesystem::exists(dir / "z-depth.png"));
  // A setting of the other dimension's block would change nothing.
  auto view = test::run(cli() + " render " + scene + " --set center=[1,1] -o " + (dir / "v.png").string());
  EXPECT_EQ(view.status, 64) << view.out;
  EXPECT_NE(view.out.find("--set: error: `center` is a setting of the view block, for 2D scenes; "), std::string::npos)
      << view.out;
  auto eye = test::run(cli() + " render " SDFRAY_SOURCE_DIR "/examples/thesis/union_2d.sdfr --set eye=[1,1,1] -o " +
                       (dir / "e.png").string());
  EXPECT_EQ(eye.status, 64) << eye.out;
  EXPECT_NE(eye.out.find("`eye` is a setting of the camera block, for 3D scenes; "), std::string::npos) << eye.out;
  // An extension in capitals is the same format.
  auto upper = test::run(cli() + " render " + scene + " --width 16 --height 9 -o " + (dir / "c.PNG").string());
  EXPECT_EQ(upper.status, 0) << upper.out;
  std::string err;
  EXPECT_TRUE(read_png8((dir / "c.PNG").string(), &err)) << err;
}

TEST(RenderCli, ErrorsHaveTheirExitCodes) {
  auto dir = std::filesystem::temp_directory_path() / "sdfray_render_cli" / ::testing::UnitTest::GetInstance()->current_test_info()->name();
  std::filesystem::create_directories(dir);
  const std::string scene = SDFRAY_SOURCE_DIR "/examples/thesis.sdfr";
  auto missing = test::run(cli() + " render /nonexistent/x.sdfr -o " + (dir / "m.png").string());
  EXPECT_EQ(missing.status, 66) << missing.out;
  EXPECT_NE(missing.out.find("/nonexistent/x.sdfr: error: cannot open the file"), std::string::npos) << missing.out;
  // (Said before rendering: no statistics of a render.)
  auto unwritable = test::run(cli() + " render " + scene + " --width 16 --height 9 --stats -o /nonexistent/dir/out.png");
  EXPECT_EQ(unwritable.status, 73) << unwritable.out;
  EXPECT_NE(unwritable.out.find("cannot write \"/nonexistent/dir/out.png\": No such file or directory"), std::string::npos)
      << unwritable.out;
  EXPECT_EQ(unwritable.out.find("rays "), std::string::npos) << unwritable.out;
  std::filesystem::create_directories(dir / "folder.png");
  auto folder = test::run(cli() + " render " + scene + " --width 16 --height 9 -o " + (dir / "folder.png").string());
  EXPECT_EQ(folder.status, 73) << folder.out;
  EXPECT_NE(folder.out.find("folder.png\": Is a directory"), std::string::npos) << folder.out;
  auto bad_key = test::run(cli() + " render " + scene + " --set epsilom=1e-4 -o " + (dir / "k.png").string());
  EXPECT_EQ(bad_key.status, 64) << bad_key.out;
  EXPECT_NE(bad_key.out.find("unknown setting `epsilom`; did you mean `epsilon`?"), std::string::npos) << bad_key.out;
  auto bad_value = test::run(cli() + " render " + scene + " --set max_steps=-3 -o " + (dir / "v.png").string());
  EXPECT_EQ(bad_value.status, 65) << bad_value.out;
  EXPECT_NE(bad_value.out.find("`max_steps` must be in [1, 1000000], got -3"), std::string::npos) << bad_value.out;
  auto huge = test::run(cli() + " render " + scene + " --width 100000 -o " + (dir / "h.png").string());
  EXPECT_EQ(huge.status, 65) << huge.out;
  EXPECT_EQ(huge.out, "--width: error: `width` must be in [1, 16384], got 100000\n");
  auto no_samples = test::run(cli() + " render " + scene + " --samples 0 -o " + (dir / "h.png").string());
  EXPECT_EQ(no_samples.status, 65) << no_samples.out;
  EXPECT_EQ(no_samples.out.find("--samples: error: `samples` must be in "), 0u) << no_samples.out;
  auto bad_flag = test::run(cli() + " render " + scene + " --frobnicate");
  EXPECT_EQ(bad_flag.status, 64) << bad_flag.out;
  EXPECT_EQ(bad_flag.out.find("sdfray: error: The following argument was not expected: --frobnicate\n"), 0u)
      << bad_flag.out;
  auto not_a_number = test::run(cli() + " render " + scene + " --width abc");
  EXPECT_EQ(not_a_number.status, 64) << not_a_number.out;
  EXPECT_EQ(not_a_number.out.find("sdfray: error: Could not convert: --width = abc\n"), 0u) << not_a_number.out;
  auto both_jit = test::run(cli() + " render " + scene + " --jit --no-jit -o " + (dir / "j.png").string());
  EXPECT_EQ(both_jit.status, 64) << both_jit.out;
  EXPECT_NE(both_jit.out.find("--jit and --no-jit contradict each other"), std::string::npos) << both_jit.out;
  EXPECT_FALSE(std::filesystem::exists(dir / "j.png"));
  // No output is left behind by a failed render.
  EXPECT_FALSE(std::filesystem::exists(dir / "k.png"));
  EXPECT_FALSE(std::filesystem::exists(dir / "v.png"));
  EXPECT_FALSE(std::filesystem::exists(dir / "h.png"));
  for (auto& e : std::filesystem::directory_iterator(dir))
    EXPECT_EQ(e.path().string().find(".tmp-"), std::string::npos) << e.path();
}

// --frames N renders N times in one process: the same bytes as one render, the frames' times
// in the JSON, and a range check.
TEST(RenderCli, FramesRepeatTheRender) {
  auto dir = std::filesystem::temp_directory_path() / "sdfray_render_cli" / ::testing::UnitTest::GetInstance()->current_test_info()->name();
  std::filesystem::create_directories(dir);
  auto bytes = [](const std::filesystem::path& p) {
    std::ifstream f(p, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(f), {});
  };
  const std::string scene = SDFRAY_SOURCE_DIR "/examples/thesis.sdfr";
  const std::string base = cli() + " render " + scene + " --width 48 --height 27 --quiet --jit ";
  auto one = test::run(base + "-o " + (dir / "f1.ppm").string());
  ASSERT_EQ(one.status, 0) << one.out;
  auto three = test::run(base + "--frames 3 --json -o " + (dir / "f3.ppm").string());
  ASSERT_EQ(three.status, 0) << three.out;
  EXPECT_NE(three.out.find("\"frames\": 3"), std::string::npos) << three.out;
  EXPECT_NE(three.out.find("\"median_frame_seconds\""), std::string::npos) << three.out;
  const size_t at = three.out.find("\"frame_seconds\": [");
  ASSERT_NE(at, std::string::npos) << three.out;
  const std::string list = three.out.substr(at, three.out.find(']', at) - at);
  EXPECT_EQ(std::count(list.begin(), list.end(), ','), 2) << list;
  const std::string b1 = bytes(dir / "f1.ppm");
  EXPECT_GT(b1.size(), 48u * 27u * 3u);
  EXPECT_EQ(b1, bytes(dir / "f3.ppm"));
  auto stats = test::run(base + "--frames 2 --stats -o " + (dir / "f2.ppm").string());
  ASSERT_EQ(stats.status, 0) << stats.out;
  EXPECT_NE(stats.out.find("frames    2: the first "), std::string::npos) << stats.out;
  auto zero = test::run(base + "--frames 0 -o " + (dir / "f0.ppm").string());
  EXPECT_EQ(zero.status, 64) << zero.out;
  EXPECT_NE(zero.out.find("sdfray: error: --frames: Value 0 not in range 1 to 1000"), std::string::npos) << zero.out;
  EXPECT_FALSE(std::filesystem::exists(dir / "f0.ppm"));
}

// --stats says whether the tape ran compiled, and why not.
TEST(RenderCli, StatsSayWhetherTheTapeWasCompiled) {
  auto dir = std::filesystem::temp_directory_path() / "sdfray_render_cli" / ::testing::UnitTest::GetInstance()->current_test_info()->name();
  std::filesystem::create_directories(dir);
  const std::string scene = SDFRAY_SOURCE_DIR "/examples/thesis.sdfr";
  const std::string base = cli() + " render " + scene + " --width 32 --height 18 --quiet --stats -o " +
                           (dir / "s.png").string();
  auto forced = test::run(base + " --jit");
  EXPECT_EQ(forced.status, 0) << forced.out;
  if (jit_built())
    EXPECT_NE(forced.out.find("compiled  the whole tape to machine code in "), std::string::npos) << forced.out;
  else
    EXPECT_NE(forced.out.find("compiled  no: interpreted (this build has no compiled evaluator"), std::string::npos)
        << forced.out;
  auto off = test::run(base + " --no-jit");
  EXPECT_EQ(off.status, 0) << off.out;
  EXPECT_NE(off.out.find("compiled  no: interpreted (--no-jit)"), std::string::npos) << off.out;
  auto small = test::run(base);
  EXPECT_EQ(small.status, 0) << small.out;
  if (jit_built()) {
    EXPECT_NE(small.out.find("compiled  no: interpreted (the render is too small to pay for compiling; --jit "
                             "compiles)"),
              std::string::npos)
        << small.out;
  }
}

// The compiler is a module of its own (eval/jit_module.hpp), loaded on first use: a process
// that renders without compiling never maps it.
bool mapped(const std::string& name) {
  std::ifstream maps("/proc/self/maps");
  std::string line;
  while (std::getline(maps, line))
    if (line.find(name) != std::string::npos) return true;
  return false;
}

std::string spheres_scene(int n, int width, int height) {
  std::string text = "render { width: " + std::to_string(width) + ", height: " + std::to_string(height) +
                     " }\ncamera { eye: [0, 1, -5], target: [0, 0, 0] }\nlight { direction: [-1, -2, 1] }\nscene = ";
  for (int i = 0; i < n; ++i) {
    const float a = 0.7f * static_cast<float>(i);
    text += (i ? " | " : "") + std::string("sphere(0.2).translate([") + std::to_string(std::cos(a) * 1.5f) + ", " +
            std::to_string(0.03f * static_cast<float>(i) - 1.f) + ", " + std::to_string(std::sin(a) * 1.5f) + "])";
  }
  return text + ";";
}

// Run in a process of its own (the death test's "threadsafe" style starts the test binary
// again for it), so that no earlier test has loaded the module: the child checks and says
// what failed on stderr.
TEST(Jit, TheCompilerLoadsOnFirstUse) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(
      {
        std::string failed;
        auto check = [&](bool ok, const char* what) {
          if (!ok) failed += std::string(what) + "; ";
        };
        check(!mapped("libLLVM") && !mapped("libsdfray_jit.so"), "mapped before any render");
        // 70 spheres at 512 x 512: a render the spatial index prunes, so the whole tape is
        // not compiled.
        Scene s = must_load(spheres_scene(70, 512, 512));
        const MarchingField f = prepare_marching(s);
        RenderOptions o;
        o.threads = 2;
        check(!render_would_compile(s, f.tape, o), "render_would_compile");
        RenderResult r = render_tape(s, f.tape, f.relaxation, o);
        check(r.stats.pruned && !r.stats.jit && r.stats.reasons[0] > 10000u, "the pruned render");
        check(!mapped("libLLVM") && !mapped("libsdfray_jit.so"), "mapped after a pruned render");
        // A build with the compiler finds its module (beside the program, or where the build
        // put it), which holds LLVM's parts or maps its shared library.
        check(jit_built() == jit_configured(), "jit_built() differs from jit_configured()");
        check(mapped("libsdfray_jit.so") == jit_configured(), "the module's mapping");
        std::fputs(failed.c_str(), stderr);
        std::exit(failed.empty() ? 0 : 1);
      },
      ::testing::ExitedWithCode(0), "");
}

TEST(Jit, RendersSayWhetherTheyWillCompile) {
  Scene small_tape = must_load(spheres_scene(3, 512, 512));
  Scene big_tape = must_load(spheres_scene(70, 512, 512));
  Scene few_pixels = must_load(spheres_scene(3, 511, 512));
  const Tape a = prepare_marching(small_tape).tape, b = prepare_marching(big_tape).tape,
             c = prepare_marching(few_pixels).tape;
  RenderOptions o;
  EXPECT_TRUE(render_would_compile(small_tape, a, o));   // 262,144 samples, a short tape
  EXPECT_FALSE(render_would_compile(big_tape, b, o));    // pruned
  EXPECT_FALSE(render_would_compile(few_pixels, c, o));  // 261,632 samples
  o.prune = RenderOptions::Prune::Off;
  EXPECT_TRUE(render_would_compile(big_tape, b, o));
  o.jit = RenderOptions::Jit::On;
  EXPECT_TRUE(render_would_compile(few_pixels, c, o));
  o.jit = RenderOptions::Jit::Off;
  EXPECT_FALSE(render_would_compile(small_tape, a, o));
  // Pruning asked for, on a tape too short to index: it still compiles, as the render does.
  o.jit = RenderOptions::Jit::Auto;
  o.prune = RenderOptions::Prune::On;
  EXPECT_TRUE(render_would_compile(small_tape, a, o));
  o.threads = 2;
  const MarchingField f = prepare_marching(small_tape);
  RenderResult r = render_tape(small_tape, f.tape, f.relaxation, o);
  EXPECT_FALSE(r.stats.pruned);
  EXPECT_EQ(r.stats.jit, jit_built()) << r.stats.jit_missing;
  EXPECT_FALSE(render_would_compile(big_tape, b, o));
  // A sign picture pruned per tile never compiles, even with --jit.
  Scene sign = must_load(R"(render { width: 512, height: 512, style: "sign" }
                            view { center: [0, 0], size: 4 }
                            scene = field2d(p => p.x - 0.5);)");
  const Tape st = prepare_marching(sign).tape;
  o.jit = RenderOptions::Jit::On;
  EXPECT_FALSE(render_would_compile(sign, st, o));
  RenderResult sr = render_tape(sign, st, 1.f, o);
  EXPECT_FALSE(sr.stats.jit);
  o.prune = RenderOptions::Prune::Off;
  EXPECT_TRUE(render_would_compile(sign, st, o));
}

TEST(RenderCli, SetOverridesCameraAndRenderSettings) {
  auto dir = std::filesystem::temp_directory_path() / "sdfray_render_cli" / ::testing::UnitTest::GetInstance()->current_test_info()->name();
  std::filesystem::create_directories(dir);
  auto r = test::run(cli() + " render " SDFRAY_SOURCE_DIR "/examples/thesis.sdfr --width 32 --height 18 " +
                     "--set eye=[0,20,-4] --set max_steps=4 --set relaxation=1 --json --quiet -o " + (dir / "s.png").string());
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("\"step_budget\": 4"), std::string::npos) << r.out;  // the setting
  EXPECT_NE(r.out.find("\"max_steps\": 4"), std::string::npos) << r.out;    // the most taken: some ray runs out
}

// `--time` is the scene's `t`, a float: NaN, an infinity or a number past a float's range is a
// usage error (exit 64) for render and eval alike, not a field of NaN.
TEST(RenderCli, TimeMustBeAFiniteFloat) {
  for (const char* t : {"nan", "inf", "-inf", "1e39", "2x"}) {
    auto r = test::run(cli() + " render " SDFRAY_SOURCE_DIR "/examples/thesis.sdfr --width 16 --height 9 --quiet --time " +
                       std::string(t) + " -o /dev/null.png");
    EXPECT_EQ(r.status, 64) << t << ": " << r.out;
    EXPECT_NE(r.out.find("sdfray: error: --time: expected a finite number, got `" + std::string(t) + "`"),
              std::string::npos)
        << r.out;
    auto e = test::run("echo 1 0 0 | " + cli() + " eval -e 'sphere(1)' --time " + std::string(t));
    EXPECT_EQ(e.status, 64) << t << ": " << e.out;
  }
  auto ok = test::run("echo 1 0 0 | " + cli() + " eval -e 'field(p => length(p) - t)' --time 0.25");
  EXPECT_EQ(ok.status, 0) << ok.out;
  EXPECT_NE(ok.out.find("0.75"), std::string::npos) << ok.out;
}

// Input that never ends (a device, or a pipe) is an error once past the limits, not read on
// until memory runs out: a scene on standard input past 16 MiB, a file past 256 MiB.
TEST(RenderCli, EndlessInputIsAnError) {
  auto piped = test::run("head -c 17000000 /dev/zero | tr '\\0' ' ' | " + cli() + " eval - --points /dev/null");
  EXPECT_EQ(piped.status, 65) << piped.out;
  EXPECT_NE(piped.out.find("<stdin>: error: the scene on standard input is larger than 16 MiB"), std::string::npos)
      << piped.out;
  auto device = test::run("echo 0 0 0 | " + cli() + " eval /dev/zero");
  EXPECT_EQ(device.status, 65) << device.out;
  EXPECT_NE(device.out.find("/dev/zero: error: the file is larger than 256 MiB"), std::string::npos) << device.out;
}

TEST(RenderCli, PixelTracePrintsEveryStep) {
  auto r = test::run(cli() + " render " SDFRAY_SOURCE_DIR "/examples/thesis.sdfr --width 64 --height 36 --pixel 32,30");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("step    1  p = (0, 1.5, -4)  t = 0"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("hit after"), std::string::npos) << r.out;
  // A trace writes no image, so an output or layers beside it are an error, not left unwritten.
  const auto out = std::filesystem::temp_directory_path() / "sdfray_pixel_trace_output.png";
  std::filesystem::remove(out);
  for (const std::string& extra : {" -o " + out.string(), std::string(" --aov depth")}) {
    auto both = test::run(cli() + " render " SDFRAY_SOURCE_DIR "/examples/thesis.sdfr --width 64 --height 36 --pixel 32,30" + extra);
    EXPECT_EQ(both.status, 64) << both.out;
    EXPECT_NE(both.out.find("sdfray: error: --pixel traces one ray and writes no image: drop -o and --aov, or --pixel"),
              std::string::npos)
        << both.out;
    EXPECT_EQ(both.out.find("step    1"), std::string::npos) << both.out;
  }
  EXPECT_FALSE(std::filesystem::exists(out));
}

}  // namespace
}  // namespace sdfray

namespace sdfray {
namespace {

TEST(Render, ImageTextureThroughThePlanarProjection) {
  // A 2 x 2 texture, written with gamma 1 so its bytes are its linear values.
  Image8 tex;
  tex.width = tex.height = 2;
  tex.rgb = {200, 0, 0, /**/ 0, 200, 0, /**/ 0, 0, 200, /**/ 100, 100, 100};
  auto dir = std::filesystem::temp_directory_path() / "sdfray_texture";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "tex.png").string();
  ASSERT_FALSE(write_image(path, tex, 1.f));
  Scene s = test::must_load(std::string(R"(
    render { width: 64, height: 64, gamma: 1 }
    camera { eye: [0.5, 5, 0.5], target: [0.5, 0, 0.5], up: [0, 0, 1], fov: 12deg }
    ambient 1
    material tx { color: [1, 1, 1], diffuse: 0, specular: 0, texture: image(")") + path + R"("), projection: planar }
    scene = plane([0, 1, 0], 0).material(tx);)");
  RenderResult r = render(s, {});
  ASSERT_TRUE(r.error.empty()) << r.error;
  CameraRays cam(s.camera, 64, 64);
  // (u, v) = (x, z); v = 0 is the image's bottom row. Texel centres sit at u, v = 0.25, 0.75.
  struct Probe {
    vec3 p;
    uint8_t rgb[3];
  } probes[] = {{{0.25f, 0, 0.75f}, {200, 0, 0}}, {{0.75f, 0, 0.75f}, {0, 200, 0}},
                {{0.25f, 0, 0.25f}, {0, 0, 200}}, {{0.75f, 0, 0.25f}, {100, 100, 100}}};
  for (const Probe& pr : probes) {
    auto [x, y] = project(cam, pr.p);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(pixel(r.image, x, y, c), pr.rgb[c], 12) << pr.p.x << "," << pr.p.z << " c" << c;
  }
}

TEST(Render, SoftShadowsHaveAPenumbra) {
  const char* text = R"(
    render { width: 120, height: 90, gamma: 1, shadows: "soft", shadow_softness: 4 }
    camera { eye: [1.2, 1, -5], target: [1.2, 0, 1], fov: 40deg }
    ambient 0.0
    light { position: [0, 4, 0] }
    material floor { color: [1, 1, 1], specular: 0 }
    scene = plane([0, 1, 0], 0).material(floor) | box([0.3, 0.02, 3]).translate([0, 2, 0]);)";
  Scene s = test::must_load(text);
  RenderResult r = render(s, {});
  CameraRays cam(s.camera, 120, 90);
  // Under the plank: dark; far from it: lit; between: some values strictly in between.
  auto [ux, uy] = project(cam, {0.f, 0.f, 1.f});
  auto [lx, ly] = project(cam, {2.5f, 0.f, 1.f});
  EXPECT_LT(pixel(r.image, ux, uy, 0), 30);
  EXPECT_GT(pixel(r.image, lx, ly, 0), 150);
  int between = 0;
  for (int x = ux; x < lx; ++x) {
    int v = pixel(r.image, x, uy, 0);
    between += v > 40 && v < 140;
  }
  EXPECT_GE(between, 3) << "no penumbra between the umbra and the lit floor";
}

}  // namespace
}  // namespace sdfray

namespace sdfray {
namespace {

TEST(Render, FilteredCheckerAveragesOverItsFootprint) {
  Texture t;
  t.kind = TextureKind::Checker;
  t.scale = 8;
  // Point sampled: the cells.
  EXPECT_FLOAT_EQ(texture_lookup(t, nullptr, {0.01f, 0.01f}, 0.f).x, 1.f);
  EXPECT_FLOAT_EQ(texture_lookup(t, nullptr, {0.14f, 0.01f}, 0.f).x, 0.3f);
  // A footprint of many cells: the average, half dark (0.65).
  EXPECT_NEAR(texture_lookup(t, nullptr, {0.37f, 0.21f}, 4.f).x, 0.65f, 0.01f);
  // A footprint of one cell centred on a cell edge: halfway too.
  EXPECT_NEAR(texture_lookup(t, nullptr, {0.125f, 0.0625f}, 0.125f).x, 0.65f, 1e-4f);
  // A small footprint inside a cell changes nothing.
  EXPECT_FLOAT_EQ(texture_lookup(t, nullptr, {0.06f, 0.06f}, 0.01f).x, 1.f);
}

TEST(Render, OverrelaxedMarchingTakesFewerStepsForTheSameImage) {
  const char* base = R"(render { width: 96, height: 54, march: "%s" }
    camera { eye: [0, 1.5, -4], target: [0, 0.4, 0], fov: 50deg }
    scene = plane([0, 1, 0], 0) | sphere(0.5).translate([0, 0.5, 0]) | box([0.3, 0.3, 0.3]).translate([1, 0.3, 0]);)";
  char text[1024];
  std::snprintf(text, sizeof text, base, "sphere");
  Scene plain = test::must_load(text);
  std::snprintf(text, sizeof text, base, "overrelaxed");
  Scene over = test::must_load(text);
  EXPECT_EQ(over.render.march, MarchMethod::Overrelaxed);
  // (Each marching to its rays' ends: the free boxes would take as many steps off both.)
  RenderOptions whole;
  whole.free_space = false;
  RenderResult a = render(plain, whole), b = render(over, whole);
  EXPECT_LT(b.stats.primary_steps, a.stats.primary_steps * 0.95);
  // The images differ only where hits land at another point within epsilon (a level or two) and
  // on grazing rays near the horizon, which over-relaxation brings home in fewer steps.
  size_t off = 0;
  for (size_t i = 0; i < a.image.rgb.size(); ++i) off += std::abs(int(a.image.rgb[i]) - int(b.image.rgb[i])) > 8;
  EXPECT_LT(off, a.image.rgb.size() / 30);
  EXPECT_LE(b.stats.reasons[2], a.stats.reasons[2]);
  // The reference marcher agrees with the packet marcher on one ray.
  Tape tape = compile(over);
  PointEvaluator pe(tape);
  MarchResult m = march(pe, over.camera.eye, normalize(vec3{0, -0.3f, 1}), 100.f, over.render);
  EXPECT_EQ(m.reason, Termination::Hit);
  EXPECT_LT(std::fabs(m.f), over.render.epsilon);
}

TEST(Render, FogAndAmbientOcclusion) {
  // Fog: a hit at distance t keeps exp(-density t) of its colour and takes the rest from the
  // background. The sphere's centre pixel is at t = 2 with colour 0.5 * 1.1 (see HeadOnSphere).
  const char* text = R"(
    render { width: 33, height: 33, gamma: 1, fog: 0.3, background: [1, 1, 1] }
    camera { eye: [0, 0, -3], target: [0, 0, 0], fov: 45deg }
    ambient 0.1
    light { position: [0, 0, -3] }
    material m { color: [0.5, 0.5, 0.5], diffuse: 0.5, specular: 0.5, shininess: 3 }
    scene = sphere(1).material(m);)";
  Scene s = test::must_load(text);
  RenderResult r = render(s, {});
  float keep = std::exp(-0.3f * 2.f);
  float expected = 0.55f * keep + 1.f * (1.f - keep);
  EXPECT_NEAR(pixel(r.image, 16, 16, 0), static_cast<int>(expected * 255 + 0.5f), 1);
  // AO: the floor in the corner against a wall is darker than the open floor, with lights off.
  Scene ao = test::must_load(R"(
    render { width: 64, height: 64, gamma: 1, ao: 2, shadows: "none" }
    camera { eye: [0, 2, -3], target: [0, 0, 0], fov: 60deg }
    ambient 1
    light { position: [0, 5, 0], intensity: 0 }
    material f { color: [1, 1, 1], specular: 0 }
    scene = (plane([0, 1, 0], 0) | box([3, 1, 0.1]).translate([0, 1, 1])).material(f);)");
  RenderResult ra = render(ao, {});
  CameraRays cam(ao.camera, 64, 64);
  auto [cx, cy] = project(cam, {0.f, 0.f, 0.85f});
  auto [ox, oy] = project(cam, {0.f, 0.f, -1.f});
  EXPECT_LT(pixel(ra.image, cx, cy, 0) + 20, pixel(ra.image, ox, oy, 0));
  EXPECT_EQ(pixel(ra.image, ox, oy, 0), 255);
}

}  // namespace
}  // namespace sdfray
