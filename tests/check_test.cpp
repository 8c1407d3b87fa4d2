// Artifacts as a feature: relaxation "auto" removes the over-estimation artifacts of a twisted
// box; `sdfray check` names the culprit and recommends settings that fix the trace.
#include <gtest/gtest.h>

#include <cmath>

#include "sdfray/check/check.hpp"
#include "sdfray/eval/point.hpp"
#include "sdfray/lang/evaluate.hpp"
#include "sdfray/render/render.hpp"
#include "test_util.hpp"

namespace sdfray {
namespace {

Scene load_file(const std::string& rel) {
  LoadResult r = load_scene_file(std::string(SDFRAY_SOURCE_DIR) + "/" + rel);
  if (!r) ADD_FAILURE() << r.error->format();
  return r ? *r.scene : Scene{};
}

struct PixelTrace {
  std::vector<MarchResult> rays;
};

PixelTrace trace_pixels(const Scene& s, const Tape& tape, float k, int max_steps, int w, int h) {
  RenderSettings st = s.render;
  st.relaxation = k;
  st.max_steps = max_steps;
  PointEvaluator pe(tape);
  CameraRays cam(s.camera, w, h);
  PixelTrace out;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) out.rays.push_back(march(pe, cam.eye, cam.direction(x + 0.5f, y + 0.5f), st.max_distance, st));
  return out;
}

int count_differences(const PixelTrace& a, const PixelTrace& ref) {
  int n = 0;
  for (size_t i = 0; i < a.rays.size(); ++i) {
    const MarchResult &m = a.rays[i], &r = ref.rays[i];
    if (m.reason != r.reason) ++n;
    else if (m.reason == Termination::Hit && std::fabs(m.t - r.t) > 0.01f) ++n;
  }
  return n;
}

TEST(Artifacts, AutoRelaxationRemovesTheTwistedBoxArtifacts) {
  Scene s = load_file("examples/artifacts/twisted_box.sdfr");
  ASSERT_FALSE(s.render.relaxation_auto);  // the file asks for the thesis's k = 1
  const int w = 80, h = 60;
  Tape raw = compile(s);
  // The reference: tiny fixed steps, enough of them.
  PixelTrace ref = trace_pixels(s, raw, 0.1f, 20000, w, h);
  PixelTrace k1 = trace_pixels(s, raw, 1.f, s.render.max_steps, w, h);
  Scene automatic = s;
  automatic.render.relaxation_auto = true;
  MarchingField field = prepare_marching(automatic);
  EXPECT_NEAR(field.relaxation, 1.f / s.shape->lipschitz, 1e-6f);
  // "auto" divides the step budget by k: steps k times shorter, as many more of them.
  EXPECT_EQ(field.max_steps, static_cast<int>(std::ceil(s.render.max_steps / static_cast<double>(field.relaxation))));
  PixelTrace au = trace_pixels(s, field.tape, field.relaxation, field.max_steps, w, h);
  const int bad_k1 = count_differences(k1, ref), bad_auto = count_differences(au, ref);
  EXPECT_GT(bad_k1, 20) << "k = 1 should show holes or rim artifacts on this field";
  EXPECT_EQ(bad_auto, 0) << "relaxation auto should trace like the reference";
  // On an exact field "auto" is k = 1 with the field unchanged: the same image as k = 1.
  Scene exact = test::must_load("render { width: 64, height: 36 } scene = plane([0, 1, 0], 1) | sphere(1);");
  MarchingField ef = prepare_marching(exact);
  EXPECT_EQ(ef.relaxation, 1.f);
  EXPECT_EQ(ef.tape.to_text(), compile(exact).to_text());
}

TEST(Check, NamesTheTwistAndRecommendsOneOverL) {
  Scene s = load_file("examples/artifacts/twisted_box.sdfr");
  CheckReport r = check_scene(s);
  EXPECT_EQ(r.verdict, "over-estimating");
  EXPECT_NE(r.culprit.find("`twist` at 8:"), std::string::npos) << r.culprit;
  // The analytic bound L = sqrt(1 + (k r)^2), r the largest distance from the axis in the box.
  const float kr = 10.f * std::sqrt(0.5f * 0.5f + 0.05f * 0.05f);
  const float analytic = std::sqrt(1.f + kr * kr);
  const CheckReport::Advice* relax = nullptr;
  for (const auto& a : r.advice)
    if (a.key == "relaxation") relax = &a;
  ASSERT_NE(relax, nullptr) << format_report(r);
  const float k = std::stof(relax->value);
  EXPECT_NEAR(k, 1.f / analytic, 0.2f / analytic) << format_report(r);
  // The tracked bound of the twist node: the operator norm of the twist's Jacobian over 1.1 r
  // (kAxisMargin), within 15 % of that analytic column norm (and above it).
  const Shape& twist = *s.shape->children[1]->children[0];
  ASSERT_EQ(twist.kind, NodeKind::Twist);
  const float km = kAxisMargin * kr;
  EXPECT_NEAR(twist.lipschitz, 0.5f * (km + std::sqrt(km * km + 4.f)), 1e-4f);
  EXPECT_GE(twist.lipschitz, analytic);
  EXPECT_LE(twist.lipschitz, analytic * 1.15f);
}

TEST(Check, GrazingRaysAreReportedAndTheRecommendedStepsRemoveThem) {
  Scene s = load_file("examples/artifacts/grazing.sdfr");
  CheckReport r = check_scene(s);
  EXPECT_EQ(r.verdict, "exact");
  EXPECT_GT(r.max_steps_rays, 0);
  const CheckReport::Advice* steps = nullptr;
  for (const auto& a : r.advice)
    if (a.key == "max_steps") steps = &a;
  ASSERT_NE(steps, nullptr) << format_report(r);
  ASSERT_FALSE(apply_setting(s, "max_steps", steps->value));
  CheckReport again = check_scene(s);
  EXPECT_EQ(again.max_steps_rays, 0) << format_report(again);
  EXPECT_TRUE(again.fine()) << format_report(again);
}

TEST(Check, AnExactSceneNeedsNoChange) {
  Scene s = test::must_load("camera { eye: [0, 0, -4] } scene = sphere(1) | torus(1.5, 0.2);");
  CheckReport r = check_scene(s);
  EXPECT_LE(r.measured_ratio, 1.002f);
  EXPECT_TRUE(r.fine()) << format_report(r);
  EXPECT_EQ(r.share[2], 0.0);
  auto cli = test::run(std::string(SDFRAY_BINARY) + " check " SDFRAY_SOURCE_DIR "/examples/artifacts/twisted_box.sdfr --json");
  ASSERT_EQ(cli.status, 0) << cli.out;
  EXPECT_NE(cli.out.find("\"verdict\": \"over-estimating\""), std::string::npos) << cli.out;
}

// A 2D scene is a picture of the plane: its field is judged, and there is nothing to trace.
TEST(Check, A2DSceneHasNoTrace) {
  Scene s = test::must_load("scene = circle(1).scale([2, 1]);");
  ASSERT_EQ(s.dim, 2);
  CheckReport r = check_scene(s);
  EXPECT_EQ(r.dim, 2);
  EXPECT_TRUE(r.fine());
  EXPECT_EQ(r.width, 0);
  const std::string text = format_report(r);
  EXPECT_NE(text.find("\ntrace     none: a 2D scene is a picture of the plane, one sample of the field per pixel (no rays)\n"),
            std::string::npos)
      << text;
  EXPECT_EQ(text.find("steps "), std::string::npos) << text;
  EXPECT_NE(report_json(r).find("\"trace\": null"), std::string::npos) << report_json(r);
}

}  // namespace
}  // namespace sdfray
