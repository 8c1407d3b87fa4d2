// sdfray dump: what a scene compiles to: the shape graph (--tree) or the tape (--tape).
#include <fmt/format.h>

#include <cstdio>
#include <memory>

#include "commands.hpp"
#include "common.hpp"
#include "sdfray/ir/builder.hpp"
#include "sdfray/util/bigstack.hpp"

namespace sdfray::cli {

namespace {

struct DumpOptions {
  std::string scene, expr;
  bool tape = false, tree = false;
};

void print_tree(const Scene& scene, const Shape& s, int depth, std::string& out) {
  out.append(static_cast<size_t>(depth) * 2, ' ');
  if (s.kind == NodeKind::Primitive) {
    out += fmt::format("{} {}D ({})", s.prim->name, s.dim, s.prim->exact ? "exact" : "bound");
  } else {
    out += fmt::format("{} {}D", node_kind_name(s.kind), s.dim);
  }
  if (!s.params.empty()) out += fmt::format(" [{}]", fmt::join(s.params, ", "));
  if (s.kind == NodeKind::Material) out += fmt::format(" {}", scene.material_label(s.material));
  if (s.lipschitz >= 0.f) out += fmt::format(" L={:g}", s.lipschitz);
  if (s.loc.line) out += fmt::format("  @{}:{}", s.loc.line, s.loc.col);
  out += '\n';
  for (const ShapePtr& c : s.children) print_tree(scene, *c, depth + 1, out);
}

int run_dump(const DumpOptions& o) {
  if (o.scene.empty() == o.expr.empty()) return report_usage("dump takes a SCENE file or -e EXPR (one of the two)");
  if (o.tape && o.tree) return report_usage("dump takes --tape or --tree, not both");
  LoadResult r = o.expr.empty() ? load_any(o.scene, {}) : load_shape_expression(o.expr, {});
  if (!r) return report(*r.error);
  const Scene& scene = *r.scene;
  std::string out;
  if (o.tree) {
    if (!scene.shape) {
      out = fmt::format("(an imported tape of {} instructions; no shape graph)\n", scene.imported->size());
    } else {
      run_with_big_stack([&] { print_tree(scene, *scene.shape, 0, out); });
    }
  } else {
    try {
      Tape tape = compile(scene);
      out = fmt::format("# {} instruction{}, {}D\n", tape.size(), tape.size() == 1 ? "" : "s", tape.dim);
      out += tape.to_text();
    } catch (const TapeTooLarge& e) {
      Diagnostic d;
      d.file = scene.source_name;
      d.message = e.what();
      return report(d);
    }
  }
  std::fputs(out.c_str(), stdout);
  return std::fflush(stdout) == 0 ? kExitOk : kExitCantCreate;
}

}  // namespace

std::function<int()> add_dump(CLI::App& app) {
  auto o = std::make_shared<DumpOptions>();
  app.add_option("scene", o->scene, "Scene file (.sdfr, .vm, .json)");
  app.add_option("-e,--expr", o->expr, "A shape expression instead of a file");
  app.add_flag("--tape", o->tape, "Print the tape (the default)");
  app.add_flag("--tree", o->tree, "Print the shape graph");
  return [o] { return run_dump(*o); };
}

}  // namespace sdfray::cli
