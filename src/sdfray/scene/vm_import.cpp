#include "sdfray/scene/vm_import.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>
#include <unordered_map>

#include "sdfray/ir/builder.hpp"

namespace sdfray {

namespace {

struct Word {
  std::string_view text;
  int col;
};

std::vector<Word> split(std::string_view line) {
  std::vector<Word> out;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
    size_t b = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t' && line[i] != '\r') ++i;
    if (i > b) out.push_back({line.substr(b, i - b), static_cast<int>(b) + 1});
  }
  return out;
}

}  // namespace

LoadResult load_vm_text(const std::string& name, const std::string& text) {
  LoadResult result;
  SourceFile src(name, text);
  try {
    TapeBuilder b;
    std::unordered_map<std::string, uint32_t> ids;
    bool uses_z = false, any = false;
    uint32_t last = 0;
    std::istringstream in(text);
    std::string line;
    int line_no = 0;
    while (std::getline(in, line)) {
      ++line_no;
      std::string_view view(line);
      size_t hash = view.find('#');
      if (hash != std::string_view::npos) view = view.substr(0, hash);
      std::vector<Word> w = split(view);
      if (w.empty()) continue;
      auto fail = [&](const Word& at, std::string msg) {
        src.fail(line_no, at.col, static_cast<int>(at.text.size()), std::move(msg));
      };
      if (w.size() < 2) fail(w[0], fmt::format("a clause is `_id op args...`, got only `{}`", w[0].text));
      std::string id(w[0].text);
      if (ids.count(id)) fail(w[0], fmt::format("the id `{}` is defined twice", id));
      std::optional<Op> op = op_from_text(w[1].text);
      // Only the operations of the .vm format are accepted here.
      static const char* const kVm[] = {"var-x", "var-y", "var-z", "const", "add", "sub", "mul", "div", "max",
                                        "min", "neg", "square", "sqrt", "exp", "ln", "sin", "cos", "abs"};
      bool known = op && std::find_if(std::begin(kVm), std::end(kVm), [&](const char* k) { return w[1].text == k; }) != std::end(kVm);
      if (!known) {
        std::vector<std::string> names(std::begin(kVm), std::end(kVm));
        fail(w[1], fmt::format("unknown operation `{}`{}", w[1].text, did_you_mean(w[1].text, names)));
      }
      uint32_t value;
      if (*op == Op::Const) {
        if (w.size() != 3) fail(w[1], "`const` takes one number");
        float v = 0;
        std::string num(w[2].text);
        char* end = nullptr;
        v = std::strtof(num.c_str(), &end);
        if (end != num.c_str() + num.size() || !std::isfinite(v))
          fail(w[2], fmt::format("`{}` is not a finite number", w[2].text));
        value = b.constant(v);
      } else {
        const int arity = op_info(*op).arity;
        if (static_cast<int>(w.size()) != 2 + arity)
          fail(w[1], fmt::format("`{}` takes {} argument{}, got {}", w[1].text, arity, arity == 1 ? "" : "s",
                                 w.size() - 2));
        uint32_t args[3] = {0, 0, 0};
        for (int k = 0; k < arity; ++k) {
          auto it = ids.find(std::string(w[2 + k].text));
          if (it == ids.end()) fail(w[2 + k], fmt::format("`{}` is not defined by an earlier clause", w[2 + k].text));
          args[k] = it->second;
        }
        if (*op == Op::VarZ) uses_z = true;
        value = arity == 0 ? b.var(*op == Op::VarX ? 0 : *op == Op::VarY ? 1 : 2)
                           : b.emit(*op, args[0], args[1], args[2]);
      }
      ids.emplace(std::move(id), value);
      last = value;
      any = true;
    }
    if (!any) src.fail(0, 0, 0, "the file has no clauses");
    Scene scene;
    scene.source_name = name;
    scene.dim = uses_z ? 3 : 2;
    scene.imported = std::make_shared<Tape>(b.finish(last, scene.dim));
    scene.render.style = Style2D::Sign;
    scene.view = View2D{{0.f, 0.f}, 2.f};
    if (scene.dim == 3) {
      // The models' frame: the cube [-1, 1]^3 with z up, seen from +x, +y and above.
      scene.clip = Bounds::box(vec3(-1.f), vec3(1.f));
      scene.camera.up = {0.f, 0.f, 1.f};
      scene.camera.target = {0.f, 0.f, 0.f};
      scene.camera.eye = vec3{2.2f, 3.6f, 2.4f};
      scene.camera.fov = 40.f * 3.14159265f / 180.f;
    }
    result.scene = std::move(scene);
  } catch (const LangError& e) {
    result.error = e.diag;
  } catch (const TapeTooLarge& e) {
    Diagnostic d;
    d.file = name;
    d.message = e.what();
    result.error = d;
  }
  return result;
}

LoadResult load_vm_file(const std::string& path) {
  std::string text;
  if (auto err = read_source_file(path, &text)) {
    LoadResult r;
    r.error = *err;
    return r;
  }
  return load_vm_text(path, text);
}

}  // namespace sdfray
