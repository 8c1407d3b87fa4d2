// sdfray check: diagnoses a scene's field and tracing settings, and recommends changes.
#include <cstdio>
#include <memory>

#include "commands.hpp"
#include "common.hpp"
#include "sdfray/check/check.hpp"
#include "sdfray/ir/builder.hpp"

namespace sdfray::cli {

namespace {
struct CheckOptions {
  std::string scene;
  std::vector<std::string> sets;
  bool json = false;
};

int run_check(const CheckOptions& o) {
  LoadResult r = load_any(o.scene, {});
  if (!r) return report(*r.error);
  Scene scene = std::move(*r.scene);
  const Camera loaded = scene.camera;  // (before the overrides)
  for (const std::string& kv : o.sets) {
    size_t eq = kv.find('=');
    if (eq == std::string::npos || eq == 0) return report_usage("--set takes key=value, got `" + kv + "`");
    if (auto err = apply_setting(scene, kv.substr(0, eq), kv.substr(eq + 1))) return report(*err);
  }
  if (auto d = camera_diagnostic(scene, &loaded)) return report(*d);
  try {
    CheckReport rep = check_scene(scene);
    std::string out = o.json ? report_json(rep) + "\n" : format_report(rep);
    std::fputs(out.c_str(), stdout);
  } catch (const TapeTooLarge& e) {
    Diagnostic d;
    d.file = scene.source_name;
    d.message = e.what();
    return report(d);
  } catch (const FieldTooSteep& e) {
    return report(steep_field(scene, e));
  }
  return kExitOk;
}
}  // namespace

std::function<int()> add_check(CLI::App& app) {
  auto o = std::make_shared<CheckOptions>();
  app.add_option("scene", o->scene, "Scene file (.sdfr, .vm, .json)")->required();
  app.add_option("--set", o->sets, "Override a setting before checking: key=value (repeatable)");
  app.add_flag("--json", o->json, "Print the report as JSON");
  return [o] { return run_check(*o); };
}

}  // namespace sdfray::cli
