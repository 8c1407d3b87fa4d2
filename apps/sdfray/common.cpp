#include "common.hpp"

#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <fstream>
#include <iostream>
#include <sstream>

#include "sdfray/scene/csg_import.hpp"
#include "sdfray/scene/vm_import.hpp"

namespace sdfray::cli {

namespace {
bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}
}  // namespace

LoadResult load_any(const std::string& path, const LoadOptions& opts) {
  if (path == "-") {
    // (The scene file's limit: input that never ends is an error, not read on.)
    std::string text;
    if (!read_bounded(std::cin, kMaxSceneBytes, &text)) {
      LoadResult r;
      Diagnostic d;
      d.file = "<stdin>";
      d.message = fmt::format("the scene on standard input is larger than {} MiB", kMaxSceneBytes >> 20);
      r.error = d;
      return r;
    }
    return load_scene_text("<stdin>", text, opts);
  }
  if (ends_with(path, ".vm")) return load_vm_file(path);
  if (ends_with(path, ".json")) return load_csg_json_file(path);
  return load_scene_file(path, opts);
}

int report(const Diagnostic& d) {
  std::fputs(d.format().c_str(), stderr);
  return d.exit_code;
}

Diagnostic steep_field(const Scene& scene, const FieldTooSteep& e) {
  Diagnostic d;
  d.file = scene.source_name;
  d.line = e.loc.line, d.col = e.loc.col;
  d.message = e.what();
  if (d.line > 0) {
    std::ifstream in(scene.source_name);
    std::string text;
    for (int n = 0; n < d.line && std::getline(in, text); ++n) {
    }
    if (in) d.source_line = text;
  }
  return d;
}

std::optional<Diagnostic> camera_diagnostic(const Scene& scene, const Camera* loaded) {
  if (scene.dim != 3) return std::nullopt;
  auto why = camera_problem(scene.camera);
  if (!why) return std::nullopt;
  Diagnostic d;
  const bool by_set = loaded && !camera_problem(*loaded);
  d.file = by_set ? "--set" : scene.source_name;
  d.message = *why + (by_set ? " (as the overrides leave it)" : "");
  return d;
}

std::string finite_float_check(std::string& text) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(v) ||
      std::fabs(v) > static_cast<double>(std::numeric_limits<float>::max()))
    return fmt::format("expected a finite number, got `{}`", text);
  return std::string();
}

int report_usage(const std::string& message) {
  std::fputs(fmt::format("sdfray: error: {}\n", message).c_str(), stderr);
  return kExitUsage;
}

}  // namespace sdfray::cli
