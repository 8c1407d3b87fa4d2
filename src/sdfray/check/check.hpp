// `sdfray check`: what is wrong with a scene's field and its tracing settings, and what to
// change. Measures the field's Lipschitz ratio in the region of interest (exact, a bound, or
// over-estimating, and which node is to blame), traces a low-resolution pass with the scene's
// settings (termination reasons, steps per ray, rays that ended inside, grazing rays out of
// steps), and recommends relaxation, max_steps and epsilon.
#pragma once

#include <string>
#include <vector>

#include "sdfray/check/lipschitz.hpp"
#include "sdfray/scene/scene.hpp"

namespace sdfray {

struct CheckReport {
  // The field.
  float composed_lipschitz = 1.f;  // from the shape graph (or estimated)
  bool lipschitz_estimated = false;
  float measured_ratio = 0.f;      // max |f(p) - f(q)| / |p - q| over sampled pairs
  vec3 worst_at{0, 0, 0};          // where that ratio was seen
  std::string verdict;             // "exact", "bound", "over-estimating"
  std::string culprit;             // the node to blame: "twist at 4:12"
  // The trace (3D only: a 2D scene has no rays).
  int dim = 3;
  int width = 0, height = 0;
  float relaxation = 1.f;          // the k traced with
  double share[3] = {0, 0, 0};     // hit, max distance, max steps
  double mean_steps = 0;
  int max_steps_rays = 0;
  int ended_inside = 0;
  // Recommendations: key, value, why.
  struct Advice {
    std::string key, value, why;
  };
  std::vector<Advice> advice;
  bool fine() const { return advice.empty(); }
};

CheckReport check_scene(const Scene& scene);
std::string format_report(const CheckReport& r);
std::string report_json(const CheckReport& r);

}  // namespace sdfray
