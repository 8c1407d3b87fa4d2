// Scene: everything a render needs, independent of where it came from (a .sdfr file, a .vm
// tape, a CSG-JSON tree or C++). The language fills it (lang/evaluate.hpp); lowering turns its
// shape into a Tape (scene/lower.hpp); the renderer reads the rest.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "sdfray/ir/tape.hpp"
#include "sdfray/math/vec.hpp"
#include "sdfray/scene/shape.hpp"

namespace sdfray {

enum class HitTest { Abs, Positive };
enum class NormalMethod { Forward, Central, Tetrahedron, Exact };
enum class ShadowMode { Hard, Soft, None };
enum class Style2D { Field, Sign };
enum class MarchMethod { Sphere, Overrelaxed };
enum class TextureKind { None, Checker, Stripes, Image };
enum class Projection { Planar, Cylindrical, Spherical, Triplanar };

struct RenderSettings {
  int width = 800, height = 450;
  float epsilon = 1e-3f;
  float max_distance = 100.f;
  int max_steps = 256;
  float relaxation = 1.f;       // the thesis's k, when relaxation_auto is off
  bool relaxation_auto = true;  // "auto": k = 1 / L (1 on exact fields)
  HitTest hit = HitTest::Abs;
  NormalMethod normals = NormalMethod::Forward;
  float normal_h = 1e-3f;
  ShadowMode shadows = ShadowMode::Hard;
  float shadow_push = 0.01f;
  float shadow_softness = 8.f;
  vec3 background{0.f, 0.f, 0.f};
  int samples = 1;
  float gamma = 2.2f;
  Style2D style = Style2D::Field;
  MarchMethod march = MarchMethod::Sphere;
  float omega = 1.6f;  // the over-relaxation factor of march "overrelaxed"
  float ao = 0.f;      // ambient occlusion strength (0: off)
  float fog = 0.f;     // fog density per unit of distance (0: off)
};

struct Camera {
  vec3 eye{0.f, 0.f, -3.f};
  vec3 target{0.f, 0.f, 0.f};
  vec3 up{0.f, 1.f, 0.f};
  float fov = 45.f * kPi / 180.f;  // vertical, radians
};
// Why the camera gives no view (`eye` at `target`, `up` along the view direction, or not
// finite), or nothing when it is sound: its rays' directions would be NaN.
std::optional<std::string> camera_problem(const Camera& c);

// The 2D view: `size` is the full height in world units.
struct View2D {
  vec2 center{0.f, 0.f};
  float size = 2.f;
};

struct Light {
  bool directional = false;
  vec3 position{2.f, 4.f, -3.f};  // or the direction the light travels, when directional
  vec3 color{1.f, 1.f, 1.f};
  float intensity = 1.f;
};

struct Texture {
  TextureKind kind = TextureKind::None;
  float scale = 1.f;         // checker(n), stripes(n): cells per unit of u and v
  std::string image_path;    // image("file.png"), resolved against the scene file
};

struct Material {
  std::string name;  // "" for the default material
  vec3 color{0.8f, 0.8f, 0.8f};
  float ambient = 1.f, diffuse = 1.f, specular = 0.5f, shininess = 5.f;
  Texture texture;
  Projection projection = Projection::Planar;
};

struct Scene {
  std::string source_name;  // the file it came from, for messages
  ShapePtr shape;                       // from .sdfr files, JSON and C++
  std::shared_ptr<const Tape> imported;  // from .vm files: a tape with no shape graph
  int dim = 3;
  RenderSettings render;
  Camera camera;
  View2D view;
  float ambient = 0.1f;
  std::vector<Light> lights;  // empty: the default light
  // materials[0] is unused (id 0: no hit), materials[1] the default, then declared ones.
  std::vector<Material> materials{Material{"(none)"}, Material{""}};
  bool style_given = false;  // the file named a 2D style (else the source format's default)
  // 3D: the renderer sees the field only inside this box (rays start where they enter it and
  // stop where they leave it). Set for 3D .vm models, whose frame is the cube [-1, 1]^3.
  std::optional<Bounds> clip;

  // Lights as the renderer sees them: the default one when none was declared.
  std::vector<Light> effective_lights() const;
  // The material's display name: `-` for the default.
  std::string material_label(int id) const;
};

// Lowers a shape to a tape (folded, deduplicated, dead code removed).
Tape lower(const Shape& shape);
// The scene's tape: its imported tape, or its shape lowered. Throws TapeTooLarge.
Tape compile(const Scene& scene);

}  // namespace sdfray
