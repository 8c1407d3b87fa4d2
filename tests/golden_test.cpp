// Golden images: every gallery scene (examples/thesis.sdfr and examples/thesis/*.sdfr) rendered
// at 160 x 90 and compared with its stored reference in tests/golden/. Tolerance: mean absolute
// difference at most 0.5 levels of 255 per channel, and at most 0.5 % of the channels off by
// more than 16 levels (an edge pixel may flip between surfaces on another compiler).
// Regenerate with:  SDFRAY_UPDATE_GOLDEN=1 build/tests/sdfray_render_tests --gtest_filter='*Golden*'
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "sdfray/io/image.hpp"
#include "sdfray/lang/evaluate.hpp"
#include "sdfray/render/render.hpp"

namespace sdfray {
namespace {

namespace fs = std::filesystem;

std::vector<fs::path> gallery_scenes() {
  std::vector<fs::path> out{fs::path(SDFRAY_SOURCE_DIR) / "examples" / "thesis.sdfr"};
  for (const auto& e : fs::directory_iterator(fs::path(SDFRAY_SOURCE_DIR) / "examples" / "thesis"))
    if (e.path().extension() == ".sdfr") out.push_back(e.path());
  std::sort(out.begin() + 1, out.end());
  return out;
}

class Golden : public ::testing::TestWithParam<fs::path> {};

TEST_P(Golden, MatchesReference) {
  const fs::path scene_path = GetParam();
  LoadResult r = load_scene_file(scene_path.string());
  ASSERT_TRUE(r) << r.error->format();
  Scene& scene = *r.scene;
  ASSERT_FALSE(apply_setting(scene, "width", "160"));
  ASSERT_FALSE(apply_setting(scene, "height", "90"));
  RenderOptions opts;
  opts.threads = 2;
  RenderResult res = render(scene, opts);
  ASSERT_TRUE(res.error.empty()) << res.error;
  const std::string name = scene_path.stem().string();
  const fs::path ref_path = fs::path(SDFRAY_SOURCE_DIR) / "tests" / "golden" / (name + ".png");
  if (std::getenv("SDFRAY_UPDATE_GOLDEN")) {
    ASSERT_FALSE(write_image(ref_path.string(), res.image, scene.render.gamma));
    return;
  }
  std::string err;
  auto ref = read_png8(ref_path.string(), &err);
  ASSERT_TRUE(ref) << err << " (regenerate with SDFRAY_UPDATE_GOLDEN=1)";
  ASSERT_EQ(ref->width, res.image.width);
  ASSERT_EQ(ref->height, res.image.height);
  double sum = 0;
  size_t big = 0;
  for (size_t i = 0; i < ref->rgb.size(); ++i) {
    int d = std::abs(int(ref->rgb[i]) - int(res.image.rgb[i]));
    sum += d;
    big += d > 16;
  }
  const double mean = sum / ref->rgb.size();
  EXPECT_LE(mean, 0.5) << name;
  EXPECT_LE(big, ref->rgb.size() / 200) << name;
}

INSTANTIATE_TEST_SUITE_P(Gallery, Golden, ::testing::ValuesIn(gallery_scenes()),
                         [](const auto& scene) { return scene.param.stem().string(); });

}  // namespace
}  // namespace sdfray
