// The Lipschitz bound of a scene's field, for `relaxation: "auto"` (steps of f / L) and for
// `sdfray check`. Every node carries a bound composed at construction (scene/shape.cpp); where a
// custom expression has no declared bound, the whole field's is estimated here by sampling its
// gradient in the region of interest, and flagged as estimated.
#pragma once

#include <stdexcept>
#include <string>

#include "sdfray/math/bounds.hpp"
#include "sdfray/scene/scene.hpp"

namespace sdfray {

struct LipschitzInfo {
  float bound = 1.f;
  bool estimated = false;         // sampled, not composed
  const Shape* culprit = nullptr;  // the node most responsible for a bound above 1
};

// Where the scene's field matters: its shape's bounds where finite, limited to a box around the
// camera's target (3D) or the view (2D).
Bounds region_of_interest(const Scene& scene);
LipschitzInfo field_lipschitz(const Scene& scene);
// What the marcher runs: the scene's tape and the step factor k, the fixed `relaxation`, or
// with "auto" k = 1 / L (L composed, or estimated), which is 1 on exact fields. (Scaling only
// the offending node instead would keep the other objects' steps, but it widens the hit test
// |f| < epsilon around that node by up to L^2 and moves silhouettes; the uniform k does not.)
struct MarchingField {
  Tape tape;
  float relaxation = 1.f;
  // The step budget: the scene's max_steps, divided by k under "auto" (steps k times shorter
  // need 1/k times as many to cover the same distance), at most 1,000,000.
  int max_steps = 256;
  LipschitzInfo lipschitz;
};
// Under "auto", a field whose bound is not finite or above this takes steps too short to
// reach anything within the step budget (a budget of max_steps * L, at most 1,000,000, would
// only turn the render into a wait): prepare_marching throws FieldTooSteep instead.
constexpr float kMaxAutoLipschitz = 1e4f;
struct FieldTooSteep : std::runtime_error {
  SourceLoc loc;  // the node most responsible (0: none known)
  FieldTooSteep(const std::string& message, SourceLoc at) : std::runtime_error(message), loc(at) {}
};
MarchingField prepare_marching(const Scene& scene);

}  // namespace sdfray
