#include "sdfray/scene/scene.hpp"

namespace sdfray {

std::vector<Light> Scene::effective_lights() const {
  if (!lights.empty()) return lights;
  return {Light{}};
}

std::string Scene::material_label(int id) const {
  if (id <= 1 || id >= static_cast<int>(materials.size())) return "-";
  return materials[id].name;
}

}  // namespace sdfray
