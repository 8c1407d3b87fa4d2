// The AOV layers on a scene whose answers are known (a sphere: depth, normal, reason, f and
// material per pixel against the analytic ray-sphere intersection), their independence of the
// thread count and of supersampling, and the files: EXR channels read back, false-colour
// pictures with their legend band, and the CLI's errors.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "sdfray/render/aov_output.hpp"
#include "sdfray/render/render.hpp"
#include "sdfray/scene/vm_import.hpp"
#include "test_util.hpp"

namespace sdfray {
namespace {

using test::must_load;

const char* kSphere = R"(
  render { width: 33, height: 33, max_distance: 20 }
  camera { eye: [0, 0, -3], target: [0, 0, 0], fov: 45deg }
  material shiny { color: [0.9, 0.3, 0.2] }
  scene = sphere(1).material(shiny);)";

constexpr unsigned kAll = (1u << kAovCount) - 1;

TEST(Aov, SphereDepthNormalReasonFAndMaterialAreAnalytic) {
  Scene s = must_load(kSphere);
  RenderOptions ro;
  ro.aovs = kAll;
  RenderResult r = render(s, ro);
  const AovImages& a = r.aov;
  ASSERT_EQ(a.width, 33);
  ASSERT_EQ(a.height, 33);
  ASSERT_EQ(a.layers, kAll);
  CameraRays cam(s.camera, 33, 33);
  int hits = 0, misses = 0;
  for (int y = 0; y < 33; ++y)
    for (int x = 0; x < 33; ++x) {
      const size_t i = static_cast<size_t>(y) * 33 + x;
      vec3 d = cam.direction(x + 0.5f, y + 0.5f);
      // |e + t d|^2 = 1: t = -b - sqrt(b^2 - c), b = e.d, c = |e|^2 - 1.
      const double b = dot(cam.eye, d), c = dot(cam.eye, cam.eye) - 1.0, disc = b * b - c;
      if (disc > 0.05) {
        const double t = -b - std::sqrt(disc);
        vec3 p = cam.eye + d * static_cast<float>(t);
        const double cosine = -dot(d, p);  // the normal is p itself
        ASSERT_EQ(a.reason[i], 0.f) << x << "," << y;
        // |f| < epsilon stops the ray within epsilon / cos of the surface along it.
        EXPECT_NEAR(a.depth[i], t, s.render.epsilon / cosine + 1e-5) << x << "," << y;
        // The normal at the point where marching stopped: the sphere's gradient q / |q| there.
        vec3 q = normalize(cam.eye + d * a.depth[i]);
        EXPECT_NEAR(a.normal[3 * i], q.x, 2e-3) << x << "," << y;
        EXPECT_NEAR(a.normal[3 * i + 1], q.y, 2e-3) << x << "," << y;
        EXPECT_NEAR(a.normal[3 * i + 2], q.z, 2e-3) << x << "," << y;
        EXPECT_LT(std::fabs(a.f[i]), s.render.epsilon);
        EXPECT_EQ(a.material[i], 2.f);  // materials: 0 none, 1 default, 2 shiny
        EXPECT_GE(a.steps[i], 2.f);
        ++hits;
      } else if (disc < -0.05) {
        EXPECT_EQ(a.reason[i], 1.f) << x << "," << y;
        EXPECT_EQ(a.depth[i], s.render.max_distance);
        EXPECT_EQ(a.normal[3 * i] * a.normal[3 * i] + a.normal[3 * i + 1] * a.normal[3 * i + 1], 0.f);
        EXPECT_EQ(a.material[i], 0.f);
        EXPECT_GE(a.f[i], s.render.epsilon);
        ++misses;
      }
      EXPECT_LE(a.steps[i], static_cast<float>(s.render.max_steps));
    }
  EXPECT_GT(hits, 300);
  EXPECT_GT(misses, 300);
  // The head-on pixel: depth 2, normal (0, 0, -1).
  const size_t centre = 16 * 33 + 16;
  EXPECT_NEAR(a.depth[centre], 2.f, s.render.epsilon);
  EXPECT_NEAR(a.normal[3 * centre + 2], -1.f, 1e-4f);
  // The colour layer is the image before encoding.
  for (size_t i = 0; i < 33 * 33; ++i)
    for (int ch = 0; ch < 3; ++ch)
      ASSERT_EQ(encode_channel(a.color[3 * i + ch], s.render.gamma), r.image.rgb[3 * i + ch]);
  // The statistics count the same reasons as the layer.
  uint64_t layer_hits = 0;
  for (float v : a.reason) layer_hits += v == 0.f;
  EXPECT_EQ(layer_hits, r.stats.reasons[0]);
}

TEST(Aov, SameValuesForAnyThreadCountAndTheCentreSubSample) {
  Scene s = must_load(kSphere);
  RenderOptions one, two;
  one.threads = 1, two.threads = 2;
  one.aovs = two.aovs = kAll & ~aov_bit(Aov::Color);
  RenderResult a = render(s, one), b = render(s, two);
  EXPECT_EQ(a.aov.depth, b.aov.depth);
  EXPECT_EQ(a.aov.normal, b.aov.normal);
  EXPECT_EQ(a.aov.f, b.aov.f);
  EXPECT_EQ(a.aov.steps, b.aov.steps);
  // With a 3 x 3 grid of sub-samples the layers come from the middle one: the pixel centre.
  Scene s9 = s;
  s9.render.samples = 9;
  RenderResult c = render(s9, one);
  EXPECT_EQ(a.aov.depth, c.aov.depth);
  EXPECT_EQ(a.aov.normal, c.aov.normal);
  EXPECT_EQ(a.aov.reason, c.aov.reason);
}

TEST(Aov, TwoDimensionalFieldLayer) {
  Scene s = must_load(R"(
    render { width: 21, height: 21 }
    view { center: [0, 0], size: 4 }
    scene = circle(1);)");
  RenderOptions ro;
  ro.aovs = aov_bit(Aov::F) | aov_bit(Aov::Material);
  RenderResult r = render(s, ro);
  // The middle pixel is the origin: f = -1; a pixel at x = -2 + (0.5 / 21) * 4 on the row
  // through the centre: f = |x| - 1.
  EXPECT_NEAR(r.aov.f[10 * 21 + 10], -1.f, 1e-6f);
  const float x0 = -2.f + 0.5f / 21.f * 4.f;
  EXPECT_NEAR(r.aov.f[10 * 21 + 0], std::fabs(x0) - 1.f, 1e-5f);
  EXPECT_EQ(r.aov.material[10 * 21 + 10], 1.f);
}

// A 3D .vm field is seen inside its cube: f = z (everything below z = 0 solid) shows the
// square z = 0, |x|, |y| <= 1, at the right depth, and rays that miss the cube see nothing.
TEST(Aov, ThreeDimensionalVmModelsAreClippedToTheirCube) {
  LoadResult r = load_vm_text("plane.vm", "_0 var-z\n_1 var-x\n_2 mul _1 _0\n_3 sub _0 _2\n_4 add _3 _2\n");
  ASSERT_TRUE(r) << r.error->format();
  Scene s = *r.scene;
  ASSERT_EQ(s.dim, 3);
  ASSERT_TRUE(s.clip.has_value());
  s.render.width = 48;
  s.render.height = 36;
  RenderOptions ro;
  ro.aovs = aov_bit(Aov::Depth) | aov_bit(Aov::Reason);
  RenderResult out = render(s, ro);
  CameraRays cam(s.camera, 48, 36);
  int hits = 0, misses = 0;
  for (int y = 0; y < 36; ++y)
    for (int x = 0; x < 48; ++x) {
      const size_t i = static_cast<size_t>(y) * 48 + x;
      const vec3 d = cam.direction(x + 0.5f, y + 0.5f);
      // Where the ray meets z = 0, and whether that is inside the cube.
      const float t = -cam.eye.z / d.z;
      const vec3 p = cam.eye + d * t;
      const bool inside = d.z < 0.f && std::fabs(p.x) < 0.98f && std::fabs(p.y) < 0.98f;
      // Rays that miss the cube (by a margin) see nothing.
      float lo = -1e30f, hi = 1e30f;
      for (int k = 0; k < 3; ++k) {
        float t1 = (-1.f - cam.eye[k]) / d[k], t2 = (1.f - cam.eye[k]) / d[k];
        lo = std::max(lo, std::min(t1, t2));
        hi = std::min(hi, std::max(t1, t2));
      }
      const bool outside = lo > hi + 0.05f;
      if (inside) {
        ASSERT_EQ(out.aov.reason[i], 0.f) << x << "," << y;
        EXPECT_NEAR(out.aov.depth[i], t, 4 * s.render.epsilon / -d.z) << x << "," << y;
        ++hits;
      } else if (outside) {
        EXPECT_EQ(out.aov.reason[i], 1.f) << x << "," << y;
        ++misses;
      }
    }
  EXPECT_GT(hits, 200);
  EXPECT_GT(misses, 200);
}

// ---- files ---------------------------------------------------------------------------------

std::string cli() { return SDFRAY_BINARY; }

// One directory per test: ctest runs the tests of this file in parallel, and a scene file
// shared between them could be read while another test rewrites it.
std::filesystem::path scratch() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  auto dir = std::filesystem::temp_directory_path() / "sdfray_aov" / (info ? info->name() : "any");
  std::filesystem::create_directories(dir);
  return dir;
}

std::string write_scene(const char* text) {
  auto path = scratch() / "sphere.sdfr";
  FILE* f = std::fopen(path.string().c_str(), "w");
  std::fputs(text, f);
  std::fclose(f);
  return path.string();
}

TEST(AovFiles, ExrLayersReadBackAsRendered) {
  const std::string scene = write_scene(kSphere);
  auto out = scratch() / "s.exr";
  std::filesystem::remove(out);
  auto r = test::run(cli() + " render " + scene + " --quiet --aov depth,normal,reason -o " + out.string());
  ASSERT_EQ(r.status, 0) << r.out;
  std::string err;
  auto exr = read_exr(out.string(), &err);
  ASSERT_TRUE(exr) << err;
  EXPECT_EQ(exr->width, 33);
  EXPECT_EQ(exr->height, 33);
  const std::vector<std::string> names{"B", "G", "R", "Z", "normal.X", "normal.Y", "normal.Z", "reason.Y"};
  EXPECT_EQ(exr->names, names);
  Scene s = must_load(kSphere);
  RenderOptions ro;
  ro.aovs = kAll;
  RenderResult ref = render(s, ro);
  EXPECT_EQ(*exr->find("Z"), ref.aov.depth);
  EXPECT_EQ(*exr->find("reason.Y"), ref.aov.reason);
  const auto& nz = *exr->find("normal.Z");
  for (size_t i = 0; i < nz.size(); ++i) ASSERT_EQ(nz[i], ref.aov.normal[3 * i + 2]);
  const auto& red = *exr->find("R");
  for (size_t i = 0; i < red.size(); ++i) ASSERT_EQ(red[i], ref.aov.color[3 * i]);
}

TEST(AovFiles, FalseColourPicturesBesideThePng) {
  const std::string scene = write_scene(kSphere);
  auto out = scratch() / "p.png";
  for (const char* name : {"p.png", "p-reason.png", "p-f.png", "p-steps.png"}) std::filesystem::remove(scratch() / name);
  auto r = test::run(cli() + " render " + scene + " --quiet --aov reason,f --aov steps -o " + out.string());
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(std::filesystem::exists(scratch() / "p-steps.png"));
  std::string err;
  auto reason = read_png8((scratch() / "p-reason.png").string(), &err);
  ASSERT_TRUE(reason) << err;
  EXPECT_EQ(reason->width, 33);
  EXPECT_GT(reason->height, 33);  // the legend band below the image
  auto px = [&](const Image8& img, int x, int y, int c) { return img.rgb[(size_t(y) * img.width + x) * 3 + c]; };
  for (int c = 0; c < 3; ++c) {
    EXPECT_EQ(px(*reason, 16, 16, c), kReasonColors[0][c]);  // hit
    EXPECT_EQ(px(*reason, 0, 0, c), kReasonColors[1][c]);    // max distance
  }
  // The legend's first swatch is the hit colour.
  const int scale = 1, band_top = 33 + 3 * scale;
  for (int c = 0; c < 3; ++c) EXPECT_EQ(px(*reason, 4, band_top + 2, c), kReasonColors[0][c]);
  auto f = read_png8((scratch() / "p-f.png").string(), &err);
  ASSERT_TRUE(f) << err;
  EXPECT_GT(px(*f, 16, 16, 1), 150);  // converged: green
  EXPECT_LT(px(*f, 16, 16, 0), 80);
  EXPECT_GT(px(*f, 0, 0, 2), 80);  // missed, |f| >= epsilon: blue
}

TEST(AovFiles, MaxStepsPixelsOfAGrazingRayAreRed) {
  auto out = scratch() / "g.png";
  auto r = test::run(cli() + " render " SDFRAY_SOURCE_DIR "/examples/artifacts/grazing.sdfr --quiet --width 64 --height 36 "
                     "--aov reason -o " + out.string());
  ASSERT_EQ(r.status, 0) << r.out;
  std::string err;
  auto img = read_png8((scratch() / "g-reason.png").string(), &err);
  ASSERT_TRUE(img) << err;
  int red = 0;
  for (int y = 0; y < 36; ++y)
    for (int x = 0; x < 64; ++x) {
      const uint8_t* p = &img->rgb[(size_t(y) * 64 + x) * 3];
      red += p[0] == kReasonColors[2][0] && p[1] == kReasonColors[2][1] && p[2] == kReasonColors[2][2];
    }
  EXPECT_GT(red, 0);
}

TEST(AovFiles, Errors) {
  const std::string scene = write_scene(kSphere);
  auto bad = test::run(cli() + " render " + scene + " --aov depth,dpth -o " + (scratch() / "e.png").string());
  EXPECT_EQ(bad.status, 64);
  EXPECT_NE(bad.out.find("sdfray: error: --aov: unknown layer `dpth` (expected depth, normal, steps, reason, material, "
                         "f, color or all)"),
            std::string::npos)
      << bad.out;
  auto flat = test::run(cli() + " render " SDFRAY_SOURCE_DIR "/examples/thesis/union_2d.sdfr --aov depth -o " +
                        (scratch() / "e2.png").string());
  EXPECT_EQ(flat.status, 64) << flat.out;
  EXPECT_NE(flat.out.find("--aov depth: the layer needs a 3D scene"), std::string::npos) << flat.out;
  // "all" on a 2D scene is the layers it has.
  std::filesystem::remove(scratch() / "all2d-f.png");
  auto all = test::run(cli() + " render " SDFRAY_SOURCE_DIR "/examples/thesis/union_2d.sdfr --width 32 --height 18 "
                       "--aov all -o " + (scratch() / "all2d.png").string());
  EXPECT_EQ(all.status, 0) << all.out;
  EXPECT_TRUE(std::filesystem::exists(scratch() / "all2d-f.png"));
  EXPECT_TRUE(std::filesystem::exists(scratch() / "all2d-material.png"));
  EXPECT_FALSE(std::filesystem::exists(scratch() / "all2d-depth.png"));
  auto ext = test::run(cli() + " render " + scene + " -o " + (scratch() / "e.jpg").string());
  EXPECT_EQ(ext.status, 64);
  EXPECT_NE(ext.out.find("the output must end in .png, .ppm or .exr"), std::string::npos) << ext.out;
  EXPECT_FALSE(std::filesystem::exists(scratch() / "e.png"));
  EXPECT_FALSE(std::filesystem::exists(scratch() / "e2.png"));
}

}  // namespace
}  // namespace sdfray
