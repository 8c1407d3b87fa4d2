#include "sdfray/check/lipschitz.hpp"

#include <algorithm>
#include <cmath>
#include <random>

#include <fmt/format.h>

#include "sdfray/eval/gradient.hpp"

namespace sdfray {

Bounds region_of_interest(const Scene& scene) {
  Bounds view;
  if (scene.dim == 2) {
    float aspect = static_cast<float>(scene.render.width) / scene.render.height;
    vec3 half{0.5f * scene.view.size * aspect, 0.5f * scene.view.size, 0.f};
    vec3 c{scene.view.center.x, scene.view.center.y, 0.f};
    view = {c - half, c + half};
  } else {
    float r = std::min(2.f * length(scene.camera.eye - scene.camera.target) + 1.f, scene.render.max_distance);
    view = Bounds::centered(vec3(r));
    view = {view.lo + scene.camera.target, view.hi + scene.camera.target};
  }
  if (!scene.shape) return view;
  Bounds b = scene.shape->bounds.expanded(0.25f).intersect(view);
  for (int i = 0; i < 3; ++i)
    if (b.lo[i] > b.hi[i]) return view;
  if (scene.dim == 2) b.lo.z = b.hi.z = 0.f;
  return b;
}

namespace {

// The child that sets a composite node's bound: follow the largest bound down to the node
// whose own operation raises it.
const Shape* culprit_of(const Shape* s) {
  while (true) {
    const Shape* worst = nullptr;
    for (const ShapePtr& c : s->children)
      if (!worst || c->lipschitz > worst->lipschitz || c->lipschitz < 0.f) worst = c.get();
    if (!worst || (worst->lipschitz >= 0.f && worst->lipschitz < s->lipschitz)) return s;
    if (worst->lipschitz <= 1.f && s->lipschitz >= 0.f) return s;
    s = worst;
  }
}

// The deepest node of unknown bound on the first path of unknown bounds: the custom expression
// that made the whole bound unknown.
const Shape* first_unknown(const Shape* s) {
  if (s->lipschitz >= 0.f) return nullptr;
  for (;;) {
    const Shape* next = nullptr;
    for (const ShapePtr& c : s->children)
      if (c->lipschitz < 0.f) {
        next = c.get();
        break;
      }
    if (!next) return s;
    s = next;
  }
}

}  // namespace

LipschitzInfo field_lipschitz(const Scene& scene) {
  LipschitzInfo info;
  if (!scene.shape) {
    // An imported tape: no graph to compose over, so sample.
    info.estimated = true;
  } else if (scene.shape->lipschitz >= 0.f) {
    info.bound = scene.shape->lipschitz;
    if (info.bound > 1.f) info.culprit = culprit_of(scene.shape.get());
    return info;
  } else {
    info.estimated = true;
    info.culprit = first_unknown(scene.shape.get());
  }
  // Sample |grad f| in the region of interest (fixed seed: the same answer every time), and
  // keep a margin of 10 % over the largest seen.
  Tape tape = compile(scene);
  GradientEvaluator g(tape);
  Bounds region = region_of_interest(scene);
  std::mt19937 rng(12345);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  float worst = 0.f;
  for (int i = 0; i < 4096; ++i) {
    vec3 p;
    for (int k = 0; k < 3; ++k) p[k] = region.lo[k] + (region.hi[k] - region.lo[k]) * u(rng);
    Dual d = g.eval(p);
    float n = length(d.d);
    if (std::isfinite(n)) worst = std::max(worst, n);
  }
  info.bound = std::max(1.f, 1.1f * worst);
  return info;
}

MarchingField prepare_marching(const Scene& scene) {
  MarchingField m;
  if (!scene.render.relaxation_auto) {
    m.tape = compile(scene);
    m.relaxation = scene.render.relaxation;
    m.max_steps = scene.render.max_steps;
    return m;
  }
  m.tape = compile(scene);
  if (scene.dim == 2) {
    // A picture of the plane takes no steps: k is irrelevant, and no bound is needed.
    m.max_steps = scene.render.max_steps;
    return m;
  }
  m.lipschitz = field_lipschitz(scene);
  const float bound = m.lipschitz.bound;
  if (!(bound <= kMaxAutoLipschitz)) {
    const Shape* c = m.lipschitz.culprit;
    throw FieldTooSteep(
        fmt::format("the field's Lipschitz bound is {:.3g}{}: relaxation \"auto\" would step f / L, too short to "
                    "reach anything (at most {:g}); give `relaxation` in the render block a fixed step factor",
                    bound, c ? fmt::format(" (from `{}`)", node_kind_name(c->kind)) : std::string(),
                    kMaxAutoLipschitz),
        c ? c->loc : SourceLoc{});
  }
  m.relaxation = 1.f / bound;
  const double budget = std::ceil(static_cast<double>(scene.render.max_steps) / m.relaxation);
  m.max_steps = static_cast<int>(std::min(budget, 1e6));
  return m;
}

}  // namespace sdfray
