// Evaluation: syntax tree -> Scene. Gives the program its meaning: binds names, checks types,
// applies settings with their defaults, and builds the shape graph. Entry points for files,
// text and lone expressions; each returns the Scene or the first error as a Diagnostic.
#pragma once

#include <optional>
#include <string>

#include "sdfray/lang/diagnostic.hpp"
#include "sdfray/scene/scene.hpp"

namespace sdfray {

struct LoadOptions {
  float time = 0.f;  // the value of `t`
};

struct LoadResult {
  std::optional<Scene> scene;
  std::optional<Diagnostic> error;
  explicit operator bool() const { return scene.has_value(); }
};

// Bounds on what a scene may build (errors when exceeded).
constexpr int kMaxCallDepth = 100;
constexpr size_t kMaxShapeNodes = 1'000'000;
constexpr size_t kMaxExprNodes = 2'000'000;
constexpr int kMaxImageSide = 16384;
constexpr long long kMaxImagePixels = 1LL << 27;

// The largest scene (`.sdfr`) file or standard input load_scene_file and `-` read.
constexpr size_t kMaxSceneBytes = size_t(16) << 20;
LoadResult load_scene_file(const std::string& path, const LoadOptions& opts = {});
LoadResult load_scene_text(const std::string& name, const std::string& text,
                           const LoadOptions& opts = {});
// A shape expression alone (`sdfray eval -e "torus(1, 0.25)"`): a scene with every default.
LoadResult load_shape_expression(const std::string& expr, const LoadOptions& opts = {});

// Overrides one render, camera or view setting of a loaded scene (`render --set key=value`),
// with the same validation as in a file. `value` is an expression of the language.
// Returns the error; an unknown key has exit code 64 (bad usage).
std::optional<Diagnostic> apply_setting(Scene& scene, const std::string& key, const std::string& value);

}  // namespace sdfray
