// sdfray eval: distances (and materials, and gradients) at points read from stdin or a file.
#include <fmt/format.h>

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>

#include "commands.hpp"
#include "common.hpp"
#include "sdfray/eval/gradient.hpp"
#include "sdfray/eval/point.hpp"
#include "sdfray/ir/builder.hpp"

namespace sdfray::cli {

namespace {

struct EvalOptions {
  std::string scene, expr, points;
  bool gradient = false;
  float time = 0.f;
};

std::string g9(float v) {
  if (v == 0.f) v = 0.f;  // -0 prints as 0
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", static_cast<double>(v));
  return buf;
}

int run_eval(const EvalOptions& o) {
  if (o.scene.empty() == o.expr.empty())
    return report_usage("eval takes a SCENE file or -e EXPR (one of the two)");
  LoadOptions lo;
  lo.time = o.time;
  LoadResult r = o.expr.empty() ? load_any(o.scene, lo) : load_shape_expression(o.expr, lo);
  if (!r) return report(*r.error);
  const Scene& scene = *r.scene;
  Tape tape;
  try {
    tape = compile(scene);
  } catch (const TapeTooLarge& e) {
    Diagnostic d;
    d.file = scene.source_name;
    d.message = e.what();
    return report(d);
  }
  std::istream* in = &std::cin;
  std::ifstream file;
  std::string points_name = "<stdin>";
  if (!o.points.empty()) {
    std::error_code ec;
    const bool folder = std::filesystem::is_directory(o.points, ec);
    if (!folder) file.open(o.points);
    if (folder || !file) {
      Diagnostic d;
      d.file = o.points;
      d.message = folder ? "the points file is a folder" : "cannot open the points file (missing or unreadable)";
      d.exit_code = kExitNoInput;
      return report(d);
    }
    in = &file;
    points_name = o.points;
  }
  PointEvaluator pe(tape);
  GradientEvaluator ge(tape);
  const int dim = scene.dim;
  std::string line, out;
  int line_no = 0;
  while (std::getline(*in, line)) {
    ++line_no;
    for (char& c : line)
      if (c == '\t' || c == '\r') c = ' ';
    // Numbers as the scene language writes them (decimal, finite in float: no hex, no inf or
    // nan), separated by spaces or by one comma each.
    float v[3] = {0.f, 0.f, 0.f};
    int n = 0;
    const char* s = line.c_str();
    // (A NUL would end the line's text where it is: what follows it would pass unread.)
    bool bad = line.find('\0') != std::string::npos, comma = false;
    auto decimal = [](const char* a, const char* b) {
      if (a < b && (*a == '+' || *a == '-')) ++a;
      int digits = 0;
      while (a < b && std::isdigit(static_cast<unsigned char>(*a))) ++a, ++digits;
      if (a < b && *a == '.') {
        ++a;
        while (a < b && std::isdigit(static_cast<unsigned char>(*a))) ++a, ++digits;
      }
      if (digits == 0) return false;
      if (a < b && (*a == 'e' || *a == 'E')) {
        ++a;
        if (a < b && (*a == '+' || *a == '-')) ++a;
        int e = 0;
        while (a < b && std::isdigit(static_cast<unsigned char>(*a))) ++a, ++e;
        if (e == 0) return false;
      }
      return a == b;
    };
    while (*s && !bad) {
      while (*s == ' ') ++s;
      if (!*s) break;
      if (*s == ',') {
        if (n == 0 || comma) {  // (a comma before the first number, or two in a row)
          bad = true;
          break;
        }
        comma = true;
        ++s;
        continue;
      }
      const char* end = s;
      while (*end && *end != ' ' && *end != ',') ++end;
      errno = 0;
      const float x = std::strtof(std::string(s, end).c_str(), nullptr);
      if (!decimal(s, end) || (errno == ERANGE && !(std::fabs(x) < 1.f)) || !std::isfinite(x) || n >= 3) {
        bad = true;
        break;
      }
      v[n++] = x;
      comma = false;
      s = end;
    }
    bad = bad || comma;  // (a trailing comma)
    if (n == 0 && !bad) continue;  // blank line
    if (bad || n != dim) {
      Diagnostic d;
      d.file = points_name;
      d.line = line_no;
      d.col = 1;
      d.length = static_cast<int>(line.size());
      d.source_line = line;
      d.message = fmt::format("expected a point of {} decimal numbers ({}), finite in float, separated by spaces or commas",
                              dim, dim == 2 ? "x y" : "x y z");
      std::fputs(out.c_str(), stdout);
      return report(d);
    }
    MaterialSample m;
    float dist = pe.eval_material(vec3{v[0], v[1], v[2]}, &m);
    out += g9(dist);
    out += ' ';
    out += scene.material_label(m.id);
    if (o.gradient) {
      Dual g = ge.eval(vec3{v[0], v[1], v[2]});
      for (int k = 0; k < dim; ++k) out += ' ' + g9(g.d[k]);
    }
    out += '\n';
    if (out.size() > (1 << 16)) {
      std::fputs(out.c_str(), stdout);
      out.clear();
    }
  }
  std::fputs(out.c_str(), stdout);
  return std::fflush(stdout) == 0 ? kExitOk : kExitCantCreate;
}

}  // namespace

std::function<int()> add_eval(CLI::App& app) {
  auto o = std::make_shared<EvalOptions>();
  app.add_option("scene", o->scene, "Scene file (.sdfr, .vm, .json); `-` reads a scene from stdin");
  app.add_option("-e,--expr", o->expr, "A shape expression to evaluate instead of a file");
  app.add_option("--points", o->points, "Read points from this file instead of stdin");
  app.add_flag("--gradient", o->gradient, "Append the gradient (automatic differentiation)");
  app.add_option("--time", o->time, "The value of `t` in the scene (seconds)")
      ->check(CLI::Validator(finite_float_check, "NUMBER"));
  return [o] { return run_eval(*o); };
}

}  // namespace sdfray::cli
