#include "sdfray/scene/csg_import.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "sdfray/shapes/primitives.hpp"
#include "sdfray/util/bigstack.hpp"

namespace sdfray {

namespace {

using json = nlohmann::json;

// The box of the format: a rounded rectangle in xz (one radius per quadrant) extruded along y,
// its top and bottom edges rounded by their own radii. Each case is a 1-Lipschitz formula and
// the cases agree where they meet (x = 0, z = 0, y = 0) as long as a corner radius is at most
// the half-size of its side, or the radii are equal; the field is a bound (the inward offset by
// the edge rounding is not an exact distance at sharp corners).
struct CsgBox {
  template <class T>
  static T f(const vec<3, T>& p, const float* a) {
    const T zero(0.f);
    T px_pos = less(zero, p.x), pz_pos = less(zero, p.z);
    T r = select(px_pos, select(pz_pos, T(a[3]), T(a[4])), select(pz_pos, T(a[5]), T(a[6])));
    vec<2, T> q{abs(p.x) - T(a[0]) + r, abs(p.z) - T(a[2]) + r};
    T d2 = min(max(q.x, q.y), zero) + length(max(q, zero)) - r;
    T er = select(less(zero, p.y), T(a[7]), T(a[8]));
    vec<2, T> w{d2 + er, abs(p.y) - (T(a[1]) - er)};
    return min(max(w.x, w.y), zero) + length(max(w, zero)) - er;
  }
};

const PrimitiveDef kCsgBox = {
    "csg_box",
    3,
    {{"b", ParamType::Vec3, "half-size"},
     {"r0", ParamType::Number, "corner radius, x > 0, z > 0"},
     {"r1", ParamType::Number, "corner radius, x > 0, z <= 0"},
     {"r2", ParamType::Number, "corner radius, x <= 0, z > 0"},
     {"r3", ParamType::Number, "corner radius, x <= 0, z <= 0"},
     {"top", ParamType::Number, "edge rounding above y = 0"},
     {"bottom", ParamType::Number, "edge rounding below y = 0"}},
    false,
    1.f,
    "CSG-JSON box: a rounded rectangle in xz extruded along y with rounded top and bottom edges",
    &CsgBox::f<float>,
    &CsgBox::f<Dual>,
    &CsgBox::f<Sym>,
    [](const float* a) {
      return Bounds::centered({a[0], a[1], a[2]});
    }};

const PrimitiveDef& find3(std::string_view name, size_t nparams) {
  for (const PrimitiveDef* d : find_primitives(name))
    if (d->dim == 3 && d->params.size() == nparams) return *d;
  throw std::logic_error(fmt::format("the catalog has no 3D `{}`", name));
}

// A cursor over JSON text already known to be valid: finds an object's member or an array's
// element by skipping the values before it (nesting counted, not recursed into).
struct JsonCursor {
  const std::string& t;
  size_t i = 0;

  void ws() {
    while (i < t.size() && (t[i] == ' ' || t[i] == '\t' || t[i] == '\n' || t[i] == '\r')) ++i;
  }
  bool string(std::string* out) {
    if (i >= t.size() || t[i] != '"') return false;
    for (++i; i < t.size() && t[i] != '"'; ++i) {
      if (t[i] == '\\') ++i;  // the escaped character is not the end
      if (out && i < t.size()) out->push_back(t[i]);
    }
    if (i >= t.size()) return false;
    ++i;
    return true;
  }
  bool skip() {
    ws();
    if (i >= t.size()) return false;
    if (t[i] == '"') return string(nullptr);
    if (t[i] != '{' && t[i] != '[') {
      while (i < t.size() && std::string_view(",}] \t\r\n").find(t[i]) == std::string_view::npos)
        ++i;
      return true;
    }
    int depth = 0;
    do {
      if (t[i] == '"') {
        if (!string(nullptr)) return false;
        continue;
      }
      if (t[i] == '{' || t[i] == '[') ++depth;
      if (t[i] == '}' || t[i] == ']') --depth;
      ++i;
    } while (depth > 0 && i < t.size());
    return depth == 0;
  }
  // At an object: moves to the value of `key`.
  bool member(std::string_view key) {
    ws();
    if (i >= t.size() || t[i] != '{') return false;
    ++i;
    for (;;) {
      ws();
      std::string k;
      if (!string(&k)) return false;
      ws();
      if (i >= t.size() || t[i] != ':') return false;
      ++i;
      ws();
      if (k == key) return true;
      if (!skip()) return false;
      ws();
      if (i >= t.size() || t[i] != ',') return false;
      ++i;
    }
  }
  // At an array: moves to element n.
  bool element(size_t n) {
    ws();
    if (i >= t.size() || t[i] != '[') return false;
    ++i;
    for (size_t k = 0; k < n; ++k) {
      if (!skip()) return false;
      ws();
      if (i >= t.size() || t[i] != ',') return false;
      ++i;
    }
    ws();
    return true;
  }
};

// One node of the document, checked, with where its children are.
struct Item {
  const json* j = nullptr;
  int parent = -1;
  char side = 0;  // 'L', 'R' (0: the root)
  int left = -1, right = -1;
  // primitive
  const PrimitiveDef* prim = nullptr;
  std::vector<float> params;
  int material = 0;
  // operator
  NodeKind op = NodeKind::Union;
  float k = 0.f;
  float m[12] = {};
};

class Importer {
 public:
  Importer(const std::string& name, const std::string& text) : src_(name, text) {}

  LoadResult run(CsgImportInfo* info) {
    LoadResult result;
    try {
      json doc;
      try {
        doc = json::parse(src_.text());
      } catch (const json::parse_error& e) {
        parse_failure(e);
      } catch (const json::out_of_range& e) {
        number_overflow(e);
      }
      duplicate_keys();
      Scene scene;
      scene.source_name = src_.name();
      scene.dim = 3;
      scene.shape = build(doc, scene, info);
      frame(doc, scene);
      result.scene = std::move(scene);
    } catch (const LangError& e) {
      result.error = e.diag;
    } catch (const json::exception& e) {
      // Not expected after a successful parse; reported rather than let through.
      Diagnostic d;
      d.file = src_.name();
      d.message = fmt::format("malformed JSON: {}", e.what());
      result.error = d;
    }
    return result;
  }

 private:
  SourceFile src_;
  std::vector<Item> items_;
  std::map<std::array<float, 3>, int> colours_;

  std::pair<int, int> line_col(size_t byte) const {
    int line = 1, col = 1;
    for (size_t i = 0; i < byte && i < src_.text().size(); ++i) {
      if (src_.text()[i] == '\n') {
        ++line;
        col = 1;
      } else {
        ++col;
      }
    }
    return {line, col};
  }

  [[noreturn]] void parse_failure(const json::parse_error& e) {
    // nlohmann's byte is 1-based, at the character that stopped the parse.
    const size_t byte = std::min<size_t>(e.byte == 0 ? 0 : e.byte - 1, src_.text().size());
    auto [line, col] = line_col(byte);
    std::string what = e.what();
    // "[json.exception.parse_error.101] parse error at line 1, column 5: syntax error ...".
    size_t colon = what.find(": ");
    std::string detail = colon == std::string::npos ? what : what.substr(colon + 2);
    if (src_.text().find_first_not_of(" \t\r\n") == std::string::npos) detail = "the file is empty";
    src_.fail(line, col, 1, fmt::format("malformed JSON: {}", detail));
  }

  // A key given twice in one object is an error (the parser would keep the last, and the
  // node would silently lose the first): the text, parsed already, is walked again without
  // recursion, each open object's keys in a set (as written: keys spelt with other escapes
  // are not compared).
  void duplicate_keys() const {
    const std::string& t = src_.text();
    struct Open {
      bool object;
      bool key_next;
      std::unordered_map<std::string_view, size_t> keys;  // key -> where it was first
    };
    std::vector<Open> open;
    for (size_t i = 0; i < t.size();) {
      const char c = t[i];
      if (c == '{' || c == '[') {
        open.push_back(Open{c == '{', c == '{', {}});
        ++i;
      } else if (c == '}' || c == ']') {
        if (!open.empty()) open.pop_back();
        ++i;
      } else if (c == ',') {
        if (!open.empty() && open.back().object) open.back().key_next = true;
        ++i;
      } else if (c == '"') {
        const size_t begin = i;
        JsonCursor cur{t, i};
        if (!cur.string(nullptr)) return;  // (not reached: the text parsed)
        i = cur.i;
        if (open.empty() || !open.back().object || !open.back().key_next) continue;
        open.back().key_next = false;
        const std::string_view key(t.data() + begin + 1, i - begin - 2);
        auto [at, fresh] = open.back().keys.emplace(key, begin);
        if (!fresh) {
          auto [line, col] = line_col(begin);
          auto [first_line, first_col] = line_col(at->second);
          src_.fail(line, col, static_cast<int>(std::min<size_t>(key.size() + 2, 40)),
                    fmt::format("malformed JSON: the key \"{}\" is given twice in one object (first at {}:{})",
                                std::string(key), first_line, first_col));
        }
      } else {
        ++i;
      }
    }
  }

  // A number too large for a double (nlohmann: "number overflow parsing '1e400'"): at its
  // first place in the text, where it can be found there.
  [[noreturn]] void number_overflow(const json::out_of_range& e) const {
    const std::string what = e.what();
    const size_t open = what.find('\''), close = what.rfind('\'');
    const std::string token = open != std::string::npos && close > open ? what.substr(open + 1, close - open - 1) : "";
    const size_t at = token.empty() ? std::string::npos : src_.text().find(token);
    const std::string message = token.empty() ? "malformed JSON: a number is too large"
                                              : fmt::format("malformed JSON: the number {} is too large", token);
    if (at != std::string::npos) {
      auto [line, col] = line_col(at);
      src_.fail(line, col, static_cast<int>(std::min<size_t>(token.size(), 40)), message);
    }
    Diagnostic d;
    d.file = src_.name();
    d.message = message;
    throw LangError(std::move(d));
  }

  // `root.leftChild.rightChild`; the middle of a very deep path elided.
  std::string path(int i) const {
    std::vector<char> sides;
    for (int n = i; n >= 0 && items_[n].parent >= 0; n = items_[n].parent)
      sides.push_back(items_[n].side);
    std::reverse(sides.begin(), sides.end());
    auto step = [](char s) { return s == 'L' ? ".leftChild" : ".rightChild"; };
    std::string out = "root";
    constexpr size_t kShown = 3;
    if (sides.size() <= 2 * kShown + 1) {
      for (char s : sides) out += step(s);
      return out;
    }
    for (size_t n = 0; n < kShown; ++n) out += step(sides[n]);
    out += fmt::format("...({} more)...", sides.size() - 2 * kShown);
    for (size_t n = sides.size() - kShown; n < sides.size(); ++n)
      out += step(sides[n]) + (n == sides.size() - kShown);
    return out;
  }

  // Where node i (or its `key`, `key[n]`) is in the text: the parsed tree keeps no positions, so
  // the path is followed through the text again, without recursion.
  struct Span {
    size_t begin = 0, end = 0;
  };
  std::optional<Span> locate(int i, std::string_view key) const {
    std::vector<char> sides;
    for (int n = i; n >= 0 && items_[n].parent >= 0; n = items_[n].parent)
      sides.push_back(items_[n].side);
    JsonCursor c{src_.text()};
    c.ws();
    for (auto s = sides.rbegin(); s != sides.rend(); ++s)
      if (!c.member(*s == 'L' ? "leftChild" : "rightChild")) return std::nullopt;
    if (!key.empty()) {
      const size_t bracket = key.find('[');
      if (!c.member(key.substr(0, bracket))) return std::nullopt;
      if (bracket != std::string_view::npos &&
          !c.element(std::stoul(std::string(key.substr(bracket + 1)))))
        return std::nullopt;
    }
    Span span{c.i, c.i + 1};
    const char first = c.i < c.t.size() ? c.t[c.i] : '{';
    if (first != '{' && first != '[' && c.skip()) span.end = c.i;  // a scalar: underline it all
    return span;
  }

  [[noreturn]] void fail(int i, std::string_view key, const std::string& message) const {
    std::string text = key.empty() ? fmt::format("{}: {}", path(i), message)
                                   : fmt::format("{}.{}: {}", path(i), key, message);
    if (std::optional<Span> at = locate(i, key)) {
      auto [line, col] = line_col(at->begin);
      src_.fail(line, col, static_cast<int>(std::min<size_t>(at->end - at->begin, 40)),
                std::move(text));
    }
    Diagnostic d;
    d.file = src_.name();
    d.message = std::move(text);
    throw LangError(std::move(d));
  }

  const json& member(int i, const json& obj, const char* key) const {
    auto it = obj.find(key);
    if (it == obj.end()) fail(i, "", fmt::format("missing key `{}`", key));
    return *it;
  }

  float number(int i, const json& v, const std::string& key) const {
    if (!v.is_number()) fail(i, key, fmt::format("expected a number, got {}", describe(v)));
    const double x = v.get<double>();
    if (!std::isfinite(x) || std::fabs(x) > std::numeric_limits<float>::max())
      fail(i, key, fmt::format("{} is not a finite number", v.dump()));
    return static_cast<float>(x);
  }

  float number(int i, const json& obj, const char* key, bool non_negative) const {
    float x = number(i, member(i, obj, key), key);
    if (non_negative && x < 0.f)
      fail(i, key, fmt::format("must be >= 0, got {}", member(i, obj, key).dump()));
    return x;
  }

  std::vector<float> numbers(int i, const json& obj, const char* key, size_t count,
                             bool non_negative) const {
    const json& v = member(i, obj, key);
    if (!v.is_array() || v.size() != count)
      fail(i, key, fmt::format("expected an array of {} numbers, got {}", count, describe(v)));
    std::vector<float> out;
    for (size_t n = 0; n < count; ++n) {
      float x = number(i, v[n], fmt::format("{}[{}]", key, n));
      if (non_negative && x < 0.f)
        fail(i, fmt::format("{}[{}]", key, n), fmt::format("must be >= 0, got {}", v[n].dump()));
      out.push_back(x);
    }
    return out;
  }

  static std::string describe(const json& v) {
    if (v.is_array()) return fmt::format("an array of {}", v.size());
    if (v.is_object()) return "an object";
    if (v.is_string()) return fmt::format("the string {}", v.dump());
    if (v.is_boolean()) return v.get<bool>() ? "true" : "false";
    if (v.is_null()) return "null";
    return fmt::format("the number {}", v.dump());
  }

  std::string string(int i, const json& obj, const char* key) const {
    const json& v = member(i, obj, key);
    if (!v.is_string()) fail(i, key, fmt::format("expected a string, got {}", describe(v)));
    return v.get<std::string>();
  }

  int material(Scene& scene, const std::vector<float>& c) {
    std::array<float, 3> key{c[0], c[1], c[2]};
    auto it = colours_.find(key);
    if (it != colours_.end()) return it->second;
    Material m;
    m.name = fmt::format("color{}", colours_.size() + 1);
    m.color = {c[0], c[1], c[2]};
    scene.materials.push_back(m);
    int id = static_cast<int>(scene.materials.size()) - 1;
    colours_.emplace(key, id);
    return id;
  }

  void check(int i, Scene& scene) {
    Item& it = items_[i];
    const json& j = *it.j;
    if (!j.is_object()) fail(i, "", fmt::format("a node must be an object, got {}", describe(j)));
    std::vector<float> m = numbers(i, j, "matrix", 12, false);
    std::copy(m.begin(), m.end(), it.m);
    const std::string type = string(i, j, "nodeType");
    if (type == "primitive") {
      const std::string prim = string(i, j, "primitiveType");
      if (prim == "sphere") {
        it.prim = &find3("sphere", 1);
        it.params = {number(i, j, "radius", true)};
      } else if (prim == "box") {
        std::vector<float> s = numbers(i, j, "sides", 3, true);
        std::vector<float> b = numbers(i, j, "bevel", 4, true);
        float top = number(i, j, "round_x", true), bottom = number(i, j, "round_y", true);
        for (float r : {top, bottom})
          if (r > 0.5f * s[1])
            fail(i, r == top ? "round_x" : "round_y",
                 fmt::format("must be at most half of sides[1] ({:g}), got {:g}", 0.5f * s[1], r));
        it.prim = &kCsgBox;
        it.params = {0.5f * s[0], 0.5f * s[1], 0.5f * s[2], b[0], b[1], b[2], b[3], top, bottom};
      } else if (prim == "cylinder") {
        float h = number(i, j, "height", true), r = number(i, j, "radius", true);
        it.prim = &find3("capped_cylinder", 2);
        it.params = {0.5f * h, r};
      } else if (prim == "cone") {
        float r = number(i, j, "radius", true), h = number(i, j, "height", true);
        it.prim = &find3("capped_cone", 3);
        it.params = {0.5f * h, r, 0.f};
      } else {
        fail(i, "primitiveType",
             fmt::format("unknown primitive \"{}\" (sphere, box, cylinder or cone){}", prim,
                         did_you_mean(prim, {"sphere", "box", "cylinder", "cone"})));
      }
      if (j.contains("color")) it.material = material(scene, numbers(i, j, "color", 3, true));
    } else if (type == "binaryOperator") {
      const std::string mode = string(i, j, "blendMode");
      it.k = number(i, j, "blendRadius", true);
      const bool smooth = it.k > 0.f;
      if (mode == "union") {
        it.op = smooth ? NodeKind::SmoothUnion : NodeKind::Union;
      } else if (mode == "sub") {
        it.op = smooth ? NodeKind::SmoothDifference : NodeKind::Difference;
      } else if (mode == "inter") {
        it.op = smooth ? NodeKind::SmoothIntersection : NodeKind::Intersection;
      } else {
        fail(i, "blendMode",
             fmt::format("unknown blend mode \"{}\" (union, sub or inter){}", mode,
                         did_you_mean(mode, {"union", "sub", "inter"})));
      }
      member(i, j, "leftChild");
      member(i, j, "rightChild");
    } else {
      fail(i, "nodeType",
           fmt::format("unknown node type \"{}\" (primitive or binaryOperator){}", type,
                       did_you_mean(type, {"primitive", "binaryOperator"})));
    }
  }

  ShapePtr place(const Item& it, ShapePtr s) const {
    const float* m = it.m;
    const bool linear_identity = m[0] == 1.f && m[1] == 0.f && m[2] == 0.f && m[4] == 0.f &&
                                 m[5] == 1.f && m[6] == 0.f && m[8] == 0.f && m[9] == 0.f &&
                                 m[10] == 1.f;
    if (linear_identity) {
      if (m[3] == 0.f && m[7] == 0.f && m[11] == 0.f) return s;
      // q = p + t: the child translated by -t.
      return make_node(NodeKind::Translate, {std::move(s)}, {0.f - m[3], 0.f - m[7], 0.f - m[11]});
    }
    return make_affine(std::move(s), m);
  }

  ShapePtr build(const json& doc, Scene& scene, CsgImportInfo* info) {
    items_.push_back({&doc});
    std::vector<int> stack{0}, order;
    std::vector<int> depth{0};
    int max_depth = 0;
    size_t primitives = 0;
    while (!stack.empty()) {
      int i = stack.back();
      stack.pop_back();
      order.push_back(i);
      check(i, scene);
      max_depth = std::max(max_depth, depth[i]);
      if (items_[i].prim) {
        ++primitives;
        continue;
      }
      for (char side : {'R', 'L'}) {
        const json* child = &(*items_[i].j)[side == 'L' ? "leftChild" : "rightChild"];
        Item c;
        c.j = child;
        c.parent = i;
        c.side = side;
        items_.push_back(c);
        depth.push_back(depth[i] + 1);
        int ci = static_cast<int>(items_.size()) - 1;
        (side == 'L' ? items_[i].left : items_[i].right) = ci;
        stack.push_back(ci);
      }
    }
    // Children come after their parent in `order`: build from the end.
    std::vector<ShapePtr> shapes(items_.size());
    for (auto n = order.rbegin(); n != order.rend(); ++n) {
      Item& it = items_[*n];
      ShapePtr s;
      if (it.prim) {
        s = make_primitive(it.prim, it.params);
        if (it.material) s = make_material(std::move(s), it.material);
      } else {
        std::vector<float> params;
        if (it.k > 0.f) params.push_back(it.k);
        s = make_node(it.op, {std::move(shapes[it.left]), std::move(shapes[it.right])},
                      std::move(params));
      }
      s = place(it, std::move(s));
      if (!s) fail(*n, "matrix", "the linear part of the matrix is singular");
      shapes[*n] = std::move(s);
    }
    if (info) {
      info->nodes = items_.size();
      info->primitives = primitives;
      info->depth = max_depth;
      info->materials = colours_.size();
    }
    return shapes[0];
  }

  // A camera that frames the model's box (from the file's aabb, else the shape's bounds),
  // looking from the front (-z), a little from the right and above.
  void frame(const json& doc, Scene& scene) const {
    vec3 lo(-1.f), hi(1.f);
    auto lo_it = doc.find("aabb_min"), hi_it = doc.find("aabb_max");
    auto vec_of = [&](const json& v, const char* key) {
      if (!v.is_array() || v.size() != 3)
        fail(0, key, fmt::format("expected an array of 3 numbers, got {}", describe(v)));
      return vec3{number(0, v[0], fmt::format("{}[0]", key)),
                  number(0, v[1], fmt::format("{}[1]", key)),
                  number(0, v[2], fmt::format("{}[2]", key))};
    };
    if (lo_it != doc.end() && hi_it != doc.end()) {
      lo = vec_of(*lo_it, "aabb_min");
      hi = vec_of(*hi_it, "aabb_max");
    } else if (scene.shape->bounds.finite()) {
      lo = scene.shape->bounds.lo;
      hi = scene.shape->bounds.hi;
    }
    const vec3 center = (lo + hi) * 0.5f;
    const float radius = std::max(0.5f * length(hi - lo), 1e-3f);
    Camera& cam = scene.camera;
    cam.target = center;
    cam.fov = 40.f * kPi / 180.f;
    const float dist = 0.8f * radius / std::tan(0.5f * cam.fov);
    cam.eye = center + normalize(vec3{0.45f, 0.5f, -1.f}) * dist;
    scene.render.max_distance = dist + 4.f * radius;
    scene.render.epsilon = std::clamp(1e-3f * radius, 1e-5f, 1e-2f);
    scene.render.shadow_push = 10.f * scene.render.epsilon;
    scene.render.background = {0.03f, 0.035f, 0.045f};
    scene.ambient = 0.15f;
    Light key;
    key.directional = true;
    key.position = normalize(vec3{-0.4f, -1.f, 0.55f});
    key.intensity = 0.75f;
    scene.lights = {key};
  }
};

}  // namespace

const PrimitiveDef& csg_box_primitive() { return kCsgBox; }

LoadResult load_csg_json_text(const std::string& name, const std::string& text,
                              CsgImportInfo* info) {
  // The document's tree and the shape graph are walked iteratively, but freeing them (and the
  // evaluations that follow) recurse once per level: a big stack keeps any depth safe.
  LoadResult result;
  run_with_big_stack([&] { result = Importer(name, text).run(info); });
  return result;
}

LoadResult load_csg_json_file(const std::string& path, CsgImportInfo* info) {
  std::string text;
  if (auto err = read_source_file(path, &text)) {
    LoadResult r;
    r.error = *err;
    return r;
  }
  return load_csg_json_text(path, text, info);
}

}  // namespace sdfray
