// The renderer: Scene + Tape -> image, on the CPU. The thesis made explicit: per-pixel rays from
// a pinhole camera, sphere marching with its three stopping conditions (chapter 3), normals and
// Phong shading with hard shadows (chapter 4), materials and textures (chapter 7), and pictures
// of the plane for 2D scenes (chapter 5). Rays march in packets through the batch evaluator;
// tiles are shared by a pool of threads, and the image does not depend on their number.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "sdfray/eval/batch.hpp"
#include "sdfray/eval/point.hpp"
#include "sdfray/eval/spatial.hpp"
#include "sdfray/io/image.hpp"
#include "sdfray/scene/scene.hpp"

namespace sdfray {

enum class Termination : uint8_t { Hit = 0, MaxDistance = 1, MaxSteps = 2 };

struct MarchResult {
  float t = 0.f;       // distance along the ray (max_distance on a miss, as the thesis says)
  int steps = 0;       // field evaluations
  Termination reason = Termination::MaxDistance;
  float f = 0.f;       // the field at the last point evaluated
};

// One ray, from o along the unit d, up to tmax: the reference marcher.
MarchResult march(PointEvaluator& field, vec3 o, vec3 d, float tmax, const RenderSettings& s);

// Every step of one ray, for `render --pixel`.
struct MarchStep {
  vec3 p;
  float t, f;
};
MarchResult march_traced(PointEvaluator& field, vec3 o, vec3 d, float tmax, const RenderSettings& s,
                         std::vector<MarchStep>* steps);

// The pinhole camera of LANGUAGE.md: vertical fov, square pixels.
struct CameraRays {
  vec3 eye, forward, right, up;
  float tan_half_fov, aspect;
  int width, height;
  CameraRays(const Camera& c, int width, int height);
  // The unit direction through image point (px, py) in pixels (pixel centres at +0.5).
  // (Inline: the tiles call it for every pixel.)
  vec3 direction(float px, float py) const {
    const float u = (px / static_cast<float>(width) * 2.f - 1.f) * tan_half_fov * aspect;
    const float v = (1.f - py / static_cast<float>(height) * 2.f) * tan_half_fov;
    return normalize(forward + right * u + up * v);
  }
};

// The normal at p by the scene's method; f0 = f(p).
vec3 surface_normal(PointEvaluator& field, const Tape& tape, vec3 p, float f0, const RenderSettings& s);

// The texture coordinates of p under a projection (the thesis's cylindrical one among them).
vec2 project_uv(Projection proj, vec3 p);
// The texture's value (a colour factor) at (u, v), averaged over a footprint of that width in
// uv units (checker and stripes are box-filtered; 0: point sampled).
vec3 texture_lookup(const Texture& tex, const ImageF* image, vec2 uv, float footprint = 0.f);

struct RenderStats {
  uint64_t primary_rays = 0, shadow_rays = 0;
  uint64_t primary_steps = 0, shadow_steps = 0;
  int max_steps_seen = 0;
  uint64_t reasons[3] = {0, 0, 0};  // primary rays by termination
  uint64_t ended_inside = 0;        // primary rays whose last point had f < -epsilon
  double seconds = 0;
  int threads = 1;
  // Pruning: whether a spatial index of pruned tapes was used, what it held, and the mean
  // tape length per evaluation (instructions run per group of lanes sharing a tape), and the
  // lanes those groups held.
  bool pruned = false;
  SpatialStats prune;
  uint64_t tape_instructions = 0, tape_groups = 0, tape_lanes = 0;
  // The compiled evaluator: whether the whole tape ran as machine code, the time compiling it
  // took (within `seconds`), and why not when it was asked for and is missing.
  bool jit = false;
  bool jit_reused = false;  // the code compiled for the same tape by an earlier render
  double jit_seconds = 0;
  int free_boxes = 0;  // the view's free boxes the marcher ended rays in (RenderOptions::free_space)
  // Camera rays that started past the eye, where the cones of their packets stopped
  // (RenderOptions::free_space, with a spatial index of a finite shape).
  uint64_t cone_rays = 0;
  uint64_t tiles_missed = 0;  // tiles whose cone took every camera ray to its end (Worker::tile_misses)
  std::string jit_missing;
};

// Arbitrary output variables: per-pixel values beside the image, for diagnosis. Each is a point
// sample of the pixel's central sub-sample (the centre itself for odd sample grids).
enum class Aov : uint8_t { Depth, Normal, Steps, Reason, Material, F, Color };
constexpr int kAovCount = 7;
constexpr unsigned aov_bit(Aov a) { return 1u << static_cast<unsigned>(a); }
// The name used by `--aov` and as the EXR layer ("depth", "normal", ...); "color" is the linear
// beauty image.
const char* aov_name(Aov a);
std::optional<Aov> aov_from_name(std::string_view name);

struct AovImages {
  int width = 0, height = 0;
  unsigned layers = 0;  // aov_bit()s present
  // Per pixel, row-major, top row first; normal and color hold three floats per pixel.
  std::vector<float> depth;     // distance along the ray where marching stopped (3D)
  std::vector<float> normal;    // unit surface normal at hits, (0, 0, 0) elsewhere (3D)
  std::vector<float> steps;     // field evaluations of the primary ray (3D)
  std::vector<float> reason;    // Termination: 0 hit, 1 max distance, 2 max steps (3D)
  std::vector<float> material;  // material id (Scene::materials; 1: the default) at hits (3D) or at
                                // the point (2D); 0 where nothing was hit
  std::vector<float> f;         // the field at the last point evaluated
  std::vector<float> color;     // linear RGB before encoding
  bool has(Aov a) const { return (layers & aov_bit(a)) != 0; }
};

struct RenderOptions {
  int threads = 0;  // 0: all cores
  std::function<void(double)> progress;  // called with the done fraction, from one thread
  unsigned aovs = 0;  // aov_bit()s to record
  // Evaluate with the tapes of a spatial index (eval/spatial.hpp), or per screen tile for
  // sign pictures (render/sign_picture.hpp): fewer instructions per evaluation; the same
  // bytes in 2D, within a fraction of a level in 3D (empty cells are crossed in one step).
  // Auto: 2D fields of at least 256 instructions, 3D fields of at least 128. On: also 2D
  // sign pictures of any size (per screen tile; the index needs the same sizes as Auto).
  // Off: the whole tape everywhere (`--no-prune`).
  enum class Prune : uint8_t { Auto, On, Off };
  Prune prune = Prune::Auto;
  // Compile the whole tape to machine code (eval/jit.hpp) where the build has LLVM: the same
  // image, faster, after about 0.1 ms of compiling per instruction. Auto: when the render
  // is large enough to pay for it (pixels x samples at least 2^18) and no spatial index
  // serves the points; On: always (`--jit`); Off: never (`--no-jit`).
  enum class Jit : uint8_t { Auto, On, Off };
  Jit jit = Jit::Auto;
  // End rays in the view's free boxes (eval/spatial.hpp's free_boxes) without an index: the
  // same image, fewer steps (`--no-free-space` turns it off, to compare; so does Prune::Off,
  // the brute-force path).
  bool free_space = true;
  // The packet marcher's bookkeeping and its grouping of lanes by cell in their plain loops
  // even where the build has AVX-512 (whose loops give the same image): for tests that
  // compare the two.
  bool portable_marching = false;
};

struct RenderResult {
  Image8 image;
  RenderStats stats;
  AovImages aov;      // the layers asked for in RenderOptions::aovs
  std::string error;  // e.g. an unreadable texture; image is empty then
};

// Renders with the marching field of prepare_marching (check/lipschitz.hpp).
RenderResult render(const Scene& scene, const RenderOptions& opts);
// Renders `tape` (the scene's field, possibly normalised) stepping by k = `relaxation`.
RenderResult render_tape(const Scene& scene, const Tape& tape, float relaxation, const RenderOptions& opts);
// Whether render_tape would compile the whole tape with these options (Jit::On, or Auto on a
// render it would not prune, of enough pixel samples to pay): for loading the compiler early
// (jit_warm_up) only where it will be used.
bool render_would_compile(const Scene& scene, const Tape& tape, const RenderOptions& opts);

// The 8-bit value of a linear intensity: clamp(v, 0, 1)^(1/gamma), rounded.
uint8_t encode_channel(float v, float gamma);

}  // namespace sdfray
