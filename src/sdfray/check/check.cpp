#include "sdfray/check/check.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <random>

#include "sdfray/eval/point.hpp"
#include "sdfray/render/render.hpp"

namespace sdfray {

namespace {

std::string where(const Shape* s) {
  if (!s) return "";
  std::string name = s->kind == NodeKind::Primitive ? std::string(s->prim->name) : std::string(node_kind_name(s->kind));
  return s->loc.line ? fmt::format("`{}` at {}:{}", name, s->loc.line, s->loc.col) : fmt::format("`{}`", name);
}

// The low-resolution pass: the scene at about 160 pixels across, with its own settings.
RenderStats trace(const Scene& scene, int* w, int* h) {
  Scene low = scene;
  int width = std::min(scene.render.width, 160);
  int height = std::max(1, static_cast<int>(std::lround(double(width) * scene.render.height / scene.render.width)));
  low.render.width = width;
  low.render.height = height;
  low.render.samples = 1;
  *w = width;
  *h = height;
  RenderOptions o;
  o.threads = 0;
  return render(low, o).stats;
}

}  // namespace

CheckReport check_scene(const Scene& scene) {
  CheckReport r;
  LipschitzInfo info = field_lipschitz(scene);
  r.composed_lipschitz = info.bound;
  r.lipschitz_estimated = info.estimated;
  r.culprit = where(info.culprit);

  // Measure the ratio on pairs in the region of interest: near pairs (local slope) and far.
  Tape tape = compile(scene);
  PointEvaluator pe(tape);
  Bounds region = region_of_interest(scene);
  std::mt19937 rng(2024);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  const vec3 ext = region.hi - region.lo;
  const float size = std::max({ext.x, ext.y, ext.z});
  for (int i = 0; i < 20000; ++i) {
    vec3 p;
    for (int k = 0; k < 3; ++k) p[k] = region.lo[k] + ext[k] * u(rng);
    vec3 d{u(rng) - 0.5f, u(rng) - 0.5f, scene.dim == 3 ? u(rng) - 0.5f : 0.f};
    vec3 q = p + d * (0.01f * size);
    float dist = length(p - q);
    if (!(dist > 0.f)) continue;
    float ratio = std::fabs(pe.eval(p) - pe.eval(q)) / dist;
    if (std::isfinite(ratio) && ratio > r.measured_ratio) r.measured_ratio = ratio, r.worst_at = p;
  }
  const bool exact = scene.shape && scene.shape->exact;
  if (r.measured_ratio > 1.002f || r.composed_lipschitz > 1.002f)
    r.verdict = "over-estimating";
  else
    r.verdict = exact ? "exact" : "bound";

  // The trace, with the scene's own settings (a 2D scene is a picture of the plane, each
  // pixel one sample of the field: no rays, no steps, nothing to trace).
  r.dim = scene.dim;
  if (scene.dim == 2) return r;
  MarchingField field = prepare_marching(scene);
  r.relaxation = field.relaxation;
  RenderStats st = trace(scene, &r.width, &r.height);
  const double rays = std::max<uint64_t>(st.primary_rays, 1);
  for (int k = 0; k < 3; ++k) r.share[k] = st.reasons[k] / rays;
  r.mean_steps = st.primary_steps / rays;
  r.max_steps_rays = static_cast<int>(st.reasons[2]);
  r.ended_inside = static_cast<int>(st.ended_inside);

  // Recommendations.
  const float bound = std::max(r.composed_lipschitz, r.measured_ratio);
  if (scene.dim == 3 && bound > 1.002f && !scene.render.relaxation_auto && scene.render.relaxation > 1.f / bound * 1.01f) {
    r.advice.push_back({"relaxation", fmt::format("{:.3g}", 1.f / bound),
                        fmt::format("the field over-estimates by up to {:.3g}x ({}); steps of f * k with k = 1/L "
                                    "cannot overshoot (or use \"auto\", which steps by f / L with a step budget 1/k times larger)",
                                    bound, r.culprit.empty() ? "measured" : r.culprit)});
  }
  if (scene.dim == 3 && r.max_steps_rays > 0) {
    // Raise max_steps until the grazing rays finish, within reason.
    int steps = scene.render.max_steps;
    int remaining = r.max_steps_rays;
    while (remaining > 0 && steps < 256 * scene.render.max_steps && steps < 1000000) {
      steps *= 2;
      Scene more = scene;
      more.render.max_steps = steps;
      int w, h;
      remaining = static_cast<int>(trace(more, &w, &h).reasons[2]);
    }
    r.advice.push_back({"max_steps", std::to_string(steps),
                        fmt::format("{} rays ({:.2f} %) ran out of steps before reaching a surface or the maximum "
                                    "distance (grazing rays); with {} steps {} remain",
                                    r.max_steps_rays, 100.0 * r.share[2], steps, remaining)});
  }
  if (scene.dim == 3 && r.ended_inside > 0 && bound <= 1.002f) {
    r.advice.push_back({"epsilon", fmt::format("{:.3g}", scene.render.epsilon * 0.5f),
                        fmt::format("{} rays ended inside a surface", r.ended_inside)});
  }
  return r;
}

std::string format_report(const CheckReport& r) {
  std::string s;
  s += fmt::format("field     {}: Lipschitz bound {:.4g}{}, measured ratio {:.4g}", r.verdict, r.composed_lipschitz,
                   r.lipschitz_estimated ? " (estimated by sampling)" : " (composed from the shape graph)",
                   r.measured_ratio);
  if (r.measured_ratio > 1.002f) s += fmt::format(" at ({:.3g}, {:.3g}, {:.3g})", r.worst_at.x, r.worst_at.y, r.worst_at.z);
  s += "\n";
  if (!r.culprit.empty() && r.verdict == "over-estimating") s += fmt::format("blame     {}\n", r.culprit);
  if (r.dim == 2) {
    s += "trace     none: a 2D scene is a picture of the plane, one sample of the field per pixel (no rays)\n";
    s += "advice    none: no settings of the marcher apply to a 2D picture\n";
    return s;
  }
  s += fmt::format("trace     {} x {} with k = {:.4g}: hit {:.2f} %, max distance {:.2f} %, max steps {:.2f} %\n", r.width,
                   r.height, r.relaxation, 100 * r.share[0], 100 * r.share[1], 100 * r.share[2]);
  s += fmt::format("steps     {:.2f} per ray; {} rays out of steps, {} ended inside a surface\n", r.mean_steps,
                   r.max_steps_rays, r.ended_inside);
  if (r.fine()) {
    s += "advice    none: the settings suit this field\n";
  } else {
    for (const auto& a : r.advice) s += fmt::format("advice    --set {}={}: {}\n", a.key, a.value, a.why);
  }
  return s;
}

std::string report_json(const CheckReport& r) {
  nlohmann::json j;
  j["verdict"] = r.verdict;
  j["lipschitz"] = r.composed_lipschitz;
  j["lipschitz_estimated"] = r.lipschitz_estimated;
  j["measured_ratio"] = r.measured_ratio;
  j["worst_at"] = {r.worst_at.x, r.worst_at.y, r.worst_at.z};
  j["culprit"] = r.culprit;
  j["dim"] = r.dim;
  if (r.dim == 2) j["trace"] = nullptr;  // (no rays: a picture of the plane)
  else j["trace"] = {{"width", r.width}, {"height", r.height}, {"relaxation", r.relaxation},
                {"hit", r.share[0]}, {"max_distance", r.share[1]}, {"max_steps", r.share[2]},
                {"mean_steps", r.mean_steps}, {"max_steps_rays", r.max_steps_rays}, {"ended_inside", r.ended_inside}};
  j["advice"] = nlohmann::json::array();
  for (const auto& a : r.advice) j["advice"].push_back({{"key", a.key}, {"value", a.value}, {"why", a.why}});
  return j.dump(2);
}

}  // namespace sdfray
