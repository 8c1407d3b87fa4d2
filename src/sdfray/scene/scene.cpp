#include "sdfray/scene/scene.hpp"

#include <cmath>

namespace sdfray {

std::optional<std::string> camera_problem(const Camera& c) {
  const vec3 forward = c.target - c.eye;
  for (int a = 0; a < 3; ++a)
    if (!std::isfinite(c.eye[a]) || !std::isfinite(c.target[a]) || !std::isfinite(c.up[a]) || !std::isfinite(forward[a]))
      return std::string("the camera's `eye`, `target` and `up` must be finite");
  const float along = length(forward);
  if (!(along > 0.f)) return std::string("the camera's `eye` and `target` are the same point: it looks nowhere");
  const float up = length(c.up);
  // (The sine of the angle between `up` and the view direction, against a few ulps.)
  if (!(length(cross(c.up, forward)) > 1e-6f * up * along))
    return std::string("the camera's `up` is zero or along its view direction (`target` - `eye`): no picture is upright");
  return std::nullopt;
}

std::vector<Light> Scene::effective_lights() const {
  if (!lights.empty()) return lights;
  return {Light{}};
}

std::string Scene::material_label(int id) const {
  if (id <= 1 || id >= static_cast<int>(materials.size())) return "-";
  return materials[id].name;
}

}  // namespace sdfray
