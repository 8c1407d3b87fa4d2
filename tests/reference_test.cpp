// An independent reference: shared/bench/thesis/native_thesis.cpp, a hand-written scalar C++
// port of the thesis scene, against sdfray's render of shared/bench/thesis/thesis.sdfr at
// 320 x 180. Required: mean absolute difference <= 0.05/255 and at most 0.1 % of the pixels off
// by more than 2/255.
#include <gtest/gtest.h>

#include <filesystem>

#include "sdfray/io/image.hpp"
#include "test_util.hpp"

namespace sdfray {
namespace {

namespace fs = std::filesystem;

TEST(Reference, ThesisSceneMatchesTheNativePort) {
  const fs::path scene = fs::path(SDFRAY_SHARED_DIR) / "bench" / "thesis" / "thesis.sdfr";
  ASSERT_TRUE(fs::exists(SDFRAY_NATIVE_THESIS_SRC))
      << "the reference renderer " << SDFRAY_NATIVE_THESIS_SRC << " is missing: this test needs ../shared";
  ASSERT_TRUE(fs::exists(scene)) << scene << " is missing: this test needs ../shared";
  ASSERT_TRUE(fs::exists(SDFRAY_NATIVE_THESIS_BIN)) << "native_thesis was not built";
  const fs::path dir = fs::temp_directory_path() / "sdfray_reference";
  fs::create_directories(dir);
  const std::string native_out = (dir / "native.ppm").string(), ours = (dir / "sdfray.ppm").string();
  auto a = test::run(std::string(SDFRAY_NATIVE_THESIS_BIN) + " 320 180 2 " + native_out);
  ASSERT_EQ(a.status, 0) << a.out;
  auto b = test::run(std::string(SDFRAY_BINARY) + " render " + scene.string() + " --width 320 --height 180 --quiet -o " + ours);
  ASSERT_EQ(b.status, 0) << b.out;
  std::string err;
  auto ra = read_ppm(native_out, &err);
  ASSERT_TRUE(ra) << err;
  auto rb = read_ppm(ours, &err);
  ASSERT_TRUE(rb) << err;
  ASSERT_EQ(ra->rgb.size(), rb->rgb.size());
  double sum = 0;
  size_t off = 0;
  const size_t pixels = ra->rgb.size() / 3;
  for (size_t p = 0; p < pixels; ++p) {
    int worst = 0;
    for (int c = 0; c < 3; ++c) {
      int d = std::abs(int(ra->rgb[p * 3 + c]) - int(rb->rgb[p * 3 + c]));
      sum += d;
      worst = std::max(worst, d);
    }
    off += worst > 2;
  }
  const double mean = sum / ra->rgb.size();
  EXPECT_LE(mean, 0.05) << "mean absolute difference in levels of 255";
  EXPECT_LE(off, pixels / 1000) << "pixels off by more than 2 levels";
  RecordProperty("mean_abs_diff", std::to_string(mean));
}

}  // namespace
}  // namespace sdfray
