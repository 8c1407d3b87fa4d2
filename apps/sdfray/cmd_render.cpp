// sdfray render: a scene to an image (PNG or PPM), with overrides, statistics, a progress bar
// and a one-pixel trace for debugging.
#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cctype>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>

#include "commands.hpp"
#include "common.hpp"
#include "sdfray/check/lipschitz.hpp"
#include "sdfray/ir/builder.hpp"
#include "sdfray/render/aov_output.hpp"
#include "sdfray/eval/jit.hpp"
#include "sdfray/render/render.hpp"

namespace sdfray::cli {

namespace {

struct RenderCliOptions {
  std::string scene, output = "out.png", pixel;
  std::optional<int> width, height, samples;
  int threads = 0;
  int frames = 1;
  std::optional<float> time;
  std::vector<std::string> sets, aovs;
  bool stats = false, json = false, quiet = false, no_prune = false, prune = false, no_jit = false, jit = false,
       no_free_space = false;
};

const char* reason_name(int r) { return r == 0 ? "hit" : r == 1 ? "max distance" : "max steps"; }

int trace_pixel(const Scene& scene, const Tape& tape, const std::string& spec) {
  int x = 0, y = 0;
  char extra = 0;
  if (std::sscanf(spec.c_str(), "%d,%d%c", &x, &y, &extra) != 2 || x < 0 || y < 0 ||
      x >= scene.render.width || y >= scene.render.height)
    return report_usage(fmt::format("--pixel takes X,Y inside the {} x {} image, got `{}`", scene.render.width,
                                    scene.render.height, spec));
  PointEvaluator pe(tape);
  std::string out;
  if (scene.dim == 2) {
    const auto& v = scene.view;
    float aspect = static_cast<float>(scene.render.width) / scene.render.height;
    vec2 q{v.center.x + ((x + 0.5f) / scene.render.width - 0.5f) * v.size * aspect,
           v.center.y + (0.5f - (y + 0.5f) / scene.render.height) * v.size};
    out = fmt::format("pixel {},{} -> point ({:.9g}, {:.9g}): f = {:.9g}\n", x, y, q.x, q.y, pe.eval(vec3{q.x, q.y, 0}));
  } else {
    CameraRays cam(scene.camera, scene.render.width, scene.render.height);
    vec3 d = cam.direction(x + 0.5f, y + 0.5f);
    std::vector<MarchStep> steps;
    MarchResult r = march_traced(pe, cam.eye, d, scene.render.max_distance, scene.render, &steps);
    out = fmt::format("pixel {},{}: ray from ({:.6g}, {:.6g}, {:.6g}) along ({:.6g}, {:.6g}, {:.6g})\n", x, y,
                      cam.eye.x, cam.eye.y, cam.eye.z, d.x, d.y, d.z);
    for (size_t i = 0; i < steps.size(); ++i) {
      const MarchStep& s = steps[i];
      out += fmt::format("step {:4}  p = ({:.6g}, {:.6g}, {:.6g})  t = {:.9g}  f = {:.9g}  step = {:.9g}\n", i + 1,
                         s.p.x, s.p.y, s.p.z, s.t, s.f, s.f * scene.render.relaxation);
    }
    out += fmt::format("{} after {} steps at t = {:.9g}, f = {:.9g}\n", reason_name(static_cast<int>(r.reason)),
                       r.steps, r.t, r.f);
  }
  std::fputs(out.c_str(), stdout);
  return kExitOk;
}

int run_render(const RenderCliOptions& o) {
  // (The extension in any case: out.PNG is a PNG.)
  auto ends_with = [&](const char* suffix) {
    std::string_view v(o.output), x(suffix);
    if (v.size() < x.size()) return false;
    for (size_t i = 0; i < x.size(); ++i)
      if (std::tolower(static_cast<unsigned char>(v[v.size() - x.size() + i])) != x[i]) return false;
    return true;
  };
  const bool exr = ends_with(".exr");
  if (!ends_with(".png") && !ends_with(".ppm") && !exr)
    return report_usage(fmt::format("-o {}: the output must end in .png, .ppm or .exr", o.output));
  if (o.no_jit && o.jit) return report_usage("--jit and --no-jit contradict each other");
  // AOV layers: a comma-separated list, repeatable; "all" names every one.
  unsigned aovs = 0, named = 0;  // (named: the layers asked for by name, not by "all")
  for (const std::string& list : o.aovs) {
    size_t start = 0;
    while (start <= list.size()) {
      size_t comma = list.find(',', start);
      std::string name = list.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
      start = comma == std::string::npos ? list.size() + 1 : comma + 1;
      if (name == "all") {
        aovs |= (1u << kAovCount) - 1 - aov_bit(Aov::Color);
        continue;
      }
      auto a = aov_from_name(name);
      if (!a)
        return report_usage(fmt::format(
            "--aov: unknown layer `{}` (expected depth, normal, steps, reason, material, f, color or all)", name));
      aovs |= aov_bit(*a);
      named |= aov_bit(*a);
    }
  }
  LoadOptions lo;
  if (o.time) lo.time = *o.time;
  LoadResult r = load_any(o.scene, lo);
  if (!r) return report(*r.error);
  Scene scene = std::move(*r.scene);
  // Overrides, each checked as a setting of the file would be.
  std::vector<std::pair<std::string, std::string>> overrides;
  if (o.width) overrides.emplace_back("width", std::to_string(*o.width));
  if (o.height) overrides.emplace_back("height", std::to_string(*o.height));
  if (o.samples) overrides.emplace_back("samples", std::to_string(*o.samples));
  const size_t options = overrides.size();  // (these came from --width, --height, --samples)
  for (const std::string& kv : o.sets) {
    size_t eq = kv.find('=');
    if (eq == std::string::npos || eq == 0) return report_usage(fmt::format("--set takes key=value, got `{}`", kv));
    overrides.emplace_back(kv.substr(0, eq), kv.substr(eq + 1));
  }
  const Camera loaded = scene.camera;  // (before the overrides)
  for (size_t i = 0; i < overrides.size(); ++i) {
    const auto& [k, v] = overrides[i];
    if (auto err = apply_setting(scene, k, v)) {
      if (i < options) {
        // Named by the option the user gave, not by the setting it stands for.
        err->file = "--" + k;
        err->line = err->col = 0;
        err->source_line.clear();
      }
      return report(*err);
    }
  }
  if (auto d = camera_diagnostic(scene, &loaded)) return report(*d);
  MarchingField field;
  try {
    field = prepare_marching(scene);
  } catch (const TapeTooLarge& e) {
    Diagnostic d;
    d.file = scene.source_name;
    d.message = e.what();
    return report(d);
  } catch (const FieldTooSteep& e) {
    return report(steep_field(scene, e));
  }
  const Tape& tape = field.tape;
  const bool scene_auto = scene.render.relaxation_auto;
  scene.render.relaxation = field.relaxation;
  scene.render.relaxation_auto = false;
  scene.render.max_steps = field.max_steps;
  if (!o.pixel.empty()) return trace_pixel(scene, tape, o.pixel);
  if (scene.dim == 2) {
    // "all" is the layers a 2D scene has; a 3D layer asked for by name is an error.
    for (Aov a : {Aov::Depth, Aov::Normal, Aov::Steps, Aov::Reason})
      if (!(named & aov_bit(a))) aovs &= ~aov_bit(a);
    for (Aov a : {Aov::Depth, Aov::Normal, Aov::Steps, Aov::Reason})
      if (aovs & aov_bit(a))
        return report_usage(fmt::format("--aov {}: the layer needs a 3D scene; {} is 2D (2D layers: f, material, color)",
                                        aov_name(a), scene.source_name));
  }
  if (exr) aovs |= aov_bit(Aov::Color);

  RenderOptions ro;
  ro.threads = o.threads;
  ro.aovs = aovs;
  if (o.no_prune && o.prune) return report_usage("--prune and --no-prune contradict each other");
  ro.prune = o.no_prune ? RenderOptions::Prune::Off : o.prune ? RenderOptions::Prune::On : RenderOptions::Prune::Auto;
  ro.free_space = !o.no_free_space;
  ro.jit = o.no_jit ? RenderOptions::Jit::Off : o.jit ? RenderOptions::Jit::On : RenderOptions::Jit::Auto;
  // The compiler (its module and LLVM) loads on a thread of its own while the outputs are
  // checked and the render starts, where the render will compile the tape.
  if (render_would_compile(scene, tape, ro)) jit_warm_up();
  const bool bar = !o.quiet && isatty(2);
  int last_shown = -1;
  if (bar) {
    ro.progress = [&](double f) {
      int pct = static_cast<int>(f * 100.0);
      if (pct == last_shown) return;
      last_shown = pct;
      int filled = pct * 30 / 100;
      std::fprintf(stderr, "\rrendering [%s%s] %3d%%", std::string(filled, '#').c_str(),
                   std::string(30 - filled, ' ').c_str(), pct);
      if (pct == 100) std::fputs("\r\033[K", stderr);
      std::fflush(stderr);
    };
  }
  // A render that could not run (an image texture missing, ...): its message, exit code 66.
  auto render_failed = [&](const std::string& message) {
    Diagnostic d;
    d.file = scene.source_name;
    d.message = message;
    d.exit_code = kExitNoInput;
    return report(d);
  };
  // An output that cannot be written is reported before the render, not after it: its folder
  // must exist and be writable (the write itself still reports anything else).
  {
    std::error_code ec;
    std::filesystem::path folder = std::filesystem::path(o.output).parent_path();
    if (folder.empty()) folder = ".";
    std::string why;
    const auto st = std::filesystem::status(folder, ec);
    if (ec) why = ec.message();
    else if (!std::filesystem::is_directory(st)) why = std::filesystem::exists(st) ? "Not a directory" : "No such file or directory";
    else if (access(folder.c_str(), W_OK | X_OK) != 0) why = std::strerror(errno);
    else if (std::filesystem::is_directory(o.output, ec)) why = "Is a directory";
    std::string path = o.output;
    // (The layers' pictures beside a PNG or PPM: a folder in the way of one would leave the
    // image written and the layers not.)
    for (int i = 0; i < kAovCount && why.empty() && !exr; ++i)
      if ((aovs & aov_bit(static_cast<Aov>(i))) && std::filesystem::is_directory(aov_picture_path(o.output, static_cast<Aov>(i)), ec))
        path = aov_picture_path(o.output, static_cast<Aov>(i)), why = "Is a directory";
    if (!why.empty()) {
      Diagnostic d;
      d.message = fmt::format("cannot write \"{}\": {}", path, why);
      d.exit_code = kExitCantCreate;
      return report(d);
    }
  }
  RenderResult res = render_tape(scene, tape, field.relaxation, ro);
  if (!res.error.empty()) return render_failed(res.error);
  // --frames: the same render again in this process (what persists, the compiled tape, is
  // reused); each frame must give the first frame's bytes.
  std::vector<double> frame_seconds{res.stats.seconds};
  bool reused = false;
  auto same_floats = [](const std::vector<float>& a, const std::vector<float>& b) {
    return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0);
  };
  auto same_aovs = [&](const AovImages& a, const AovImages& b) {
    return a.layers == b.layers && same_floats(a.depth, b.depth) && same_floats(a.normal, b.normal) &&
           same_floats(a.steps, b.steps) && same_floats(a.reason, b.reason) && same_floats(a.material, b.material) &&
           same_floats(a.f, b.f) && same_floats(a.color, b.color);
  };
  for (int f = 1; f < o.frames; ++f) {
    RenderResult again = render_tape(scene, tape, field.relaxation, ro);
    if (!again.error.empty()) return render_failed(again.error);
    frame_seconds.push_back(again.stats.seconds);
    reused = again.stats.jit_reused;
    if (again.image.rgb != res.image.rgb || !same_aovs(again.aov, res.aov)) {
      Diagnostic d;
      d.file = scene.source_name;
      d.message = fmt::format("--frames: frame {} differs from frame 1 (the renderer is not deterministic here)", f + 1);
      d.exit_code = kExitInternal;
      return report(d);
    }
  }
  double median_seconds = frame_seconds[0];
  if (frame_seconds.size() > 1) {
    std::vector<double> rest(frame_seconds.begin() + 1, frame_seconds.end());
    std::sort(rest.begin(), rest.end());
    median_seconds = rest.size() % 2 ? rest[rest.size() / 2] : 0.5 * (rest[rest.size() / 2 - 1] + rest[rest.size() / 2]);
  }
  auto cant_write = [&](const std::string& message) {
    Diagnostic d;
    d.message = message;
    d.exit_code = kExitCantCreate;
    return report(d);
  };
  std::vector<std::string> written;
  if (exr) {
    if (auto err = write_exr(o.output, res.aov)) return cant_write(*err);
  } else {
    // All or nothing: the image and its layers are renamed into place once every one is
    // written, so a failure leaves the files that were there as they were.
    OutputFiles files;
    if (auto err = files.add_image(o.output, res.image, scene.render.gamma)) return cant_write(*err);
    AovLegend legend;
    legend.epsilon = scene.render.epsilon;
    legend.max_steps = scene.render.max_steps;
    for (const Material& m : scene.materials) legend.material_names.push_back(m.name);
    for (int i = 0; i < kAovCount; ++i) {
      Aov a = static_cast<Aov>(i);
      if (!res.aov.has(a)) continue;
      std::string path = aov_picture_path(o.output, a);
      if (auto err = files.add_image(path, aov_picture(res.aov, a, legend), 2.2f)) return cant_write(*err);
      written.push_back(path);
    }
    if (auto err = files.commit()) return cant_write(*err);
  }
  const RenderStats& st = res.stats;
  const double prim = static_cast<double>(std::max<uint64_t>(st.primary_rays, 1));
  if (o.json) {
    nlohmann::json j;
    j["output"] = o.output;
    j["aov_pictures"] = written;
    j["dim"] = scene.dim;
    j["width"] = scene.render.width;
    j["height"] = scene.render.height;
    j["samples"] = scene.render.samples;
    j["threads"] = st.threads;
    j["seconds"] = st.seconds;
    j["frames"] = o.frames;
    j["frame_seconds"] = frame_seconds;
    j["median_frame_seconds"] = median_seconds;
    j["jit_reused"] = reused;
    j["free_boxes"] = st.free_boxes;
    j["cone_rays"] = st.cone_rays;
    j["tiles_missed"] = st.tiles_missed;
    j["primary_rays"] = st.primary_rays;
    j["shadow_rays"] = st.shadow_rays;
    j["mean_steps_primary"] = st.primary_steps / prim;
    j["mean_steps_shadow"] = st.shadow_rays ? static_cast<double>(st.shadow_steps) / st.shadow_rays : 0.0;
    j["max_steps"] = st.max_steps_seen;        // the most a primary ray took
    j["step_budget"] = scene.render.max_steps;  // what a ray may take (scaled under "auto")
    j["tape_size"] = tape.size();
    j["pruned"] = st.pruned;
    j["mean_tape_per_eval"] = st.tape_groups ? static_cast<double>(st.tape_instructions) / st.tape_groups
                                             : static_cast<double>(tape.size());
    if (st.tape_groups) j["mean_lanes_per_group"] = static_cast<double>(st.tape_lanes) / st.tape_groups;
    j["evaluations"] = st.tape_lanes;
    j["evaluation_groups"] = st.tape_groups;
    if (st.pruned)
      j["prune"] = {{"cells", st.prune.cells}, {"leaves", st.prune.leaves}, {"tapes", st.prune.tapes},
                    {"mean_leaf_size", st.prune.mean_leaf_size}, {"depth", st.prune.depth},
                    {"build_seconds", st.prune.seconds},
                    {"method", st.prune.screen_tiles ? "tiles" : "cells"}, {"decided", st.prune.empty},
                    {"cap_per_side", st.prune.cap_per_side}, {"blocks", st.prune.blocks},
                    {"chains", st.prune.chains}};
    j["jit"] = st.jit;
    j["jit_seconds"] = st.jit_seconds;
    j["relaxation"] = field.relaxation;
    j["lipschitz"] = field.lipschitz.bound;
    j["reasons"] = {{"hit", st.reasons[0] / prim}, {"max_distance", st.reasons[1] / prim},
                    {"max_steps", st.reasons[2] / prim}};
    std::puts(j.dump(2).c_str());
  } else if (o.stats) {
    std::string s;
    s += fmt::format("time      {:.3f} s ({} thread{})\n", st.seconds, st.threads, st.threads == 1 ? "" : "s");
    if (o.frames > 1)
      s += fmt::format("frames    {}: the first {:.3f} s, the median of the rest {:.3f} s{}; the same bytes\n", o.frames,
                       frame_seconds[0], median_seconds, reused ? " (the compiled tape reused)" : "");
    s += fmt::format("image     {} x {}, {} sample{} per pixel -> {}\n", scene.render.width, scene.render.height,
                     scene.render.samples, scene.render.samples == 1 ? "" : "s", o.output);
    s += fmt::format("tape      {} instructions\n", tape.size());
    if (st.pruned && st.prune.screen_tiles)
      s += fmt::format("pruning   per screen tile: {} tiles on intervals ({} decided, {} levels), {:.1f} "
                       "instructions per leaf tile on average, {:.1f} ms of intervals and simplifying per thread; "
                       "{:.1f} instructions per evaluation\n",
                       st.prune.cells, st.prune.empty, st.prune.depth, st.prune.mean_leaf_size, st.prune.seconds * 1e3,
                       st.tape_groups ? static_cast<double>(st.tape_instructions) / st.tape_groups : 0.0);
    else if (st.pruned)
      s += fmt::format("pruning   {} cells (depth {}), {} distinct tapes ({} chains of spheres), {:.1f} instructions "
                       "per leaf on average, built in {:.1f} ms; {:.1f} instructions per evaluation; {}\n",
                       st.prune.cells, st.prune.depth, st.prune.tapes, st.prune.chains, st.prune.mean_leaf_size,
                       st.prune.seconds * 1e3,
                       st.tape_groups ? static_cast<double>(st.tape_instructions) / st.tape_groups : 0.0,
                       st.prune.cap_per_side > 0.f
                           ? fmt::format("cells capped at {:g} of their side", st.prune.cap_per_side)
                           : std::string("exact cells"));
    else
      s += "pruning   none: the whole tape everywhere\n";
    if (st.jit)
      s += fmt::format("compiled  the whole tape to machine code in {:.1f} ms\n", st.jit_seconds * 1e3);
    else
      s += fmt::format("compiled  no: interpreted ({})\n", st.jit_missing);
    if (scene.dim == 3)
      s += fmt::format("marching  k = {:.4g}{}, at most {} steps per ray\n", field.relaxation,
                     scene_auto ? fmt::format(" (auto: 1/L, L = {:.4g}{})", field.lipschitz.bound,
                                              field.lipschitz.estimated ? " estimated" : "")
                                : "",
                     field.max_steps);
    if (scene.dim == 2) {
      s += fmt::format("samples   {} ({} field evaluations; pruned cells of decided sign need none)\n",
                       st.primary_rays, st.primary_steps);
    } else {
      s += fmt::format("rays      {} primary, {} shadow\n", st.primary_rays, st.shadow_rays);
      s += fmt::format("steps     {:.2f} per primary ray (max {}), {:.2f} per shadow ray\n", st.primary_steps / prim,
                       st.max_steps_seen, st.shadow_rays ? static_cast<double>(st.shadow_steps) / st.shadow_rays : 0.0);
    }
    for (const std::string& w : written) s += fmt::format("aov       {}\n", w);
    if (scene.dim == 3)
      s += fmt::format("reasons   hit {:.2f} %, max distance {:.2f} %, max steps {:.2f} %\n",
                       100.0 * st.reasons[0] / prim, 100.0 * st.reasons[1] / prim, 100.0 * st.reasons[2] / prim);
    std::fputs(s.c_str(), stdout);
  }
  return kExitOk;
}

}  // namespace

std::function<int()> add_render(CLI::App& app) {
  auto o = std::make_shared<RenderCliOptions>();
  app.add_option("scene", o->scene, "Scene file (.sdfr, .vm, .json); `-` reads a scene from stdin")->required();
  auto* output = app.add_option("-o,--output", o->output,
                 "Output image: .png or .ppm (default out.png), or .exr for float layers (beauty and --aov)");
  app.add_option("--aov", o->aovs,
                 "Diagnostic layers, comma-separated: depth, normal, steps, reason, material, f, color, all; "
                 "as false-colour PNGs beside a PNG output (out-depth.png, ...) or EXR layers");
  app.add_option("--width", o->width, "Image width in pixels");
  app.add_option("--height", o->height, "Image height in pixels");
  app.add_option("--samples", o->samples, "Samples per pixel (a square number: 1, 4, 9, ...)");
  app.add_option("--threads", o->threads, "Worker threads (default: all cores)")->check(CLI::Range(0, 1024));
  app.add_option("--frames", o->frames,
                 "Render N times in one process (for timing: the compiled tape is reused, and every frame must "
                 "give the same bytes); --json and --stats report the median frame after the first")
      ->check(CLI::Range(1, 1000));
  app.add_option("--time", o->time, "The value of `t` (seconds)")->check(CLI::Validator(finite_float_check, "NUMBER"));
  app.add_option("--set", o->sets, "Override a render/camera/view setting: key=value (repeatable)");
  app.add_option("--pixel", o->pixel, "Trace one pixel X,Y and print every step");
  app.add_flag("--stats", o->stats, "Print time, rays, steps per ray and termination reasons");
  app.add_flag("--json", o->json, "Print the statistics as JSON");
  app.add_flag("--quiet", o->quiet, "No progress bar");
  app.add_flag("--prune", o->prune, "Prune wherever it can serve: 2D sign pictures per screen tile at any size; the spatial index, as by default, for 3D fields of 128 instructions or more and other 2D pictures of 256 or more");
  app.add_flag("--jit", o->jit, "Compile the tape to machine code even for a small render (the default: large ones)");
  app.add_flag("--no-jit", o->no_jit, "Interpret the tape instead of compiling it to machine code (same image)");
  app.add_flag("--no-free-space", o->no_free_space,
               "March every ray to its end, also where the field is known to lie above epsilon the rest of its way "
               "(same image, more steps)");
  app.add_flag("--no-prune", o->no_prune, "Evaluate the whole tape everywhere (no pruning; the same image: 2D sign pictures to the byte, 3D within a fraction of a level, where rays cross empty cells in one step)");
  return [o, output, &app] {
    // A trace writes no image: an output or layers asked for beside it would be left unwritten.
    if (!o->pixel.empty() && (output->count() > 0 || app.count("--aov") > 0))
      return report_usage("--pixel traces one ray and writes no image: drop -o and --aov, or --pixel");
    return run_render(*o);
  };
}

}  // namespace sdfray::cli
