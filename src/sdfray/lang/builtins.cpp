// The language's functions and methods: GLSL math over numbers and vectors (constant or
// symbolic), the primitives of the registry, the booleans, custom fields, textures, and the
// shape methods (transforms and operators).
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "sdfray/lang/value.hpp"

namespace sdfray::lang {

namespace {

using Args = std::vector<Value>;
using Locs = std::vector<Loc>;
using Names = std::vector<std::string>;

void no_named(Evaluator& ev, std::string_view fname, const Locs& locs, const Names& names) {
  for (size_t i = 0; i < names.size(); ++i)
    if (!names[i].empty())
      ev.fail(locs[i], fmt::format("`{}` takes its arguments by position, not by name: drop `{}:`",
                                   fname, names[i]));
}

bool is_arith(const Value& v) { return v.type == VType::Number || v.type == VType::Vector; }

// Component-wise application with scalar broadcast, as GLSL's genType functions.
Value componentwise(Evaluator& ev, const Ast& call, std::string_view fname, const Args& args,
                    const Locs& locs, size_t arity, Op op, const std::string& sig) {
  if (args.size() != arity)
    ev.fail(call.loc, fmt::format("`{}` takes {} argument{}, got {}: {}", fname, arity,
                                  arity == 1 ? "" : "s", args.size(), sig));
  size_t n = 1;
  for (size_t i = 0; i < args.size(); ++i) {
    if (!is_arith(args[i]))
      ev.fail(locs[i], fmt::format("`{}` takes numbers or vectors, got {}", fname, type_phrase(args[i])));
    if (args[i].nums.size() != 1) {
      if (n != 1 && n != args[i].nums.size())
        ev.fail(locs[i], fmt::format("`{}` of vectors of different sizes", fname));
      n = args[i].nums.size();
    }
  }
  std::vector<Num> out(n);
  for (size_t k = 0; k < n; ++k) {
    auto at = [&](size_t i) { return args[i].nums[args[i].nums.size() == 1 ? 0 : k]; };
    out[k] = ev.num_op(op, at(0), arity >= 2 ? at(1) : Num{}, arity >= 3 ? at(2) : Num{});
  }
  bool all_num = true;
  for (const Value& a : args) all_num = all_num && a.is_num();
  return all_num ? Value::num(out[0]) : Value::vector(std::move(out));
}

Builtin unary_fn(std::string name, Op op) {
  return [name, op](Evaluator& ev, const Ast& call, const Args& a, const Locs& l, const Names& n) {
    no_named(ev, name, l, n);
    return componentwise(ev, call, name, a, l, 1, op, fmt::format("{}(x)", name));
  };
}
Builtin binary_fn(std::string name, Op op) {
  return [name, op](Evaluator& ev, const Ast& call, const Args& a, const Locs& l, const Names& n) {
    no_named(ev, name, l, n);
    return componentwise(ev, call, name, a, l, 2, op, fmt::format("{}(a, b)", name));
  };
}

const Value& want_vector(Evaluator& ev, const Value& v, const Loc& at, std::string_view fname) {
  if (v.type != VType::Vector)
    ev.fail(at, fmt::format("`{}` takes vectors, got {}", fname, type_phrase(v)));
  return v;
}

// As the shapes' dot (math/vec.hpp): fused multiply-adds, last component first, so that
// `field(p => length(p) - 1)` and `sphere(1)` compute the same floats.
Num dot_nums(Evaluator& ev, const Value& a, const Value& b) {
  const size_t n = a.nums.size();
  Num s = ev.num_op(Op::Mul, a.nums[n - 1], b.nums[n - 1]);
  for (size_t i = n - 1; i-- > 0;) s = ev.num_op(Op::MulAdd, a.nums[i], b.nums[i], s);
  return s;
}

void want_count(Evaluator& ev, const Ast& call, std::string_view fname, const Args& a, size_t n,
                const std::string& sig) {
  if (a.size() != n)
    ev.fail(call.loc, fmt::format("`{}` takes {} argument{}, got {}: {}", fname, n, n == 1 ? "" : "s", a.size(), sig));
}

Num length_num(Evaluator& ev, const Value& v) {
  if (v.is_num()) return ev.num_op(Op::Abs, v.nums[0]);
  return ev.num_op(Op::Sqrt, dot_nums(ev, v, v));
}

// ---- primitives -------------------------------------------------------------------------------

std::string expected_phrase(const std::vector<const PrimitiveDef*>& defs, size_t i) {
  std::vector<std::string> types;
  for (const PrimitiveDef* d : defs) {
    std::string t(param_type_name(d->params[i].type));
    if (std::find(types.begin(), types.end(), t) == types.end()) types.push_back(t);
  }
  std::string joined = types.size() == 1 ? types[0] : fmt::format("{} or {}", fmt::join(types.begin(), types.end() - 1, ", "), types.back());
  return fmt::format("{} {} {}", joined == "number" ? "a" : "a", joined, defs[0]->params[i].meaning);
}

bool accepts(ParamType t, const Value& v) {
  switch (t) {
    case ParamType::Number: return v.is_num();
    case ParamType::Vec2: return v.is_vec(2);
    case ParamType::Vec3: return v.is_vec(3);
    case ParamType::Vec4: return v.is_vec(4);
    case ParamType::Vec2List:
      if (v.type != VType::List) return false;
      for (const Value& e : v.list)
        if (!e.is_vec(2)) return false;
      return true;
  }
  return false;
}

// Binds a call to one of the definitions of a primitive's name: definitions differ by the
// dimension of their vectors (`box([1, 2])`, `box([1, 2, 3])`) or by their parameter lists
// (`capped_cylinder(h, r)`, `capped_cylinder(a, b, r)`). The first that binds and whose types
// match is chosen; otherwise the most specific error is reported.
Value call_primitive(Evaluator& ev, const Ast& call, const std::vector<const PrimitiveDef*>& defs,
                     const Args& args, const Locs& locs, const Names& names) {
  std::string sig;
  for (size_t i = 0; i < defs.size(); ++i) sig += (i ? " or " : "") + defs[i]->signature();
  std::optional<LangError> bind_error, type_error;
  // Groups of definitions with the same parameter names, in registry order.
  std::vector<std::vector<const PrimitiveDef*>> groups;
  for (const PrimitiveDef* d : defs) {
    bool placed = false;
    for (auto& g : groups) {
      const auto& p0 = g[0]->params;
      bool same = p0.size() == d->params.size();
      for (size_t i = 0; same && i < p0.size(); ++i) same = p0[i].name == d->params[i].name;
      if (same) {
        g.push_back(d);
        placed = true;
        break;
      }
    }
    if (!placed) groups.push_back({d});
  }
  for (const auto& group : groups) {
    const PrimitiveDef& first = *group[0];
    std::vector<std::string> pnames;
    size_t required = 0;
    for (const ParamSpec& p : first.params) {
      pnames.emplace_back(p.name);
      if (!p.has_default) ++required;
    }
    std::optional<BoundArgs> bound;
    try {
      bound = ev.bind(call, first.name, pnames, required, args, locs, names, sig);
    } catch (const LangError& e) {
      // Prefer the error of the definition with as many parameters as there are arguments.
      if (!bind_error || first.params.size() == args.size()) bind_error = e;
      continue;
    }
    const BoundArgs& b = *bound;
    const PrimitiveDef* chosen = nullptr;
    for (const PrimitiveDef* d : group) {
      bool ok = true;
      for (size_t i = 0; i < d->params.size() && ok; ++i) ok = !b.has(i) || accepts(d->params[i].type, b[i]);
      if (ok) {
        chosen = d;
        break;
      }
    }
    if (!chosen) {
      if (type_error) continue;
      try {
        // Name the first argument that no definition of the group accepts.
        for (size_t i = 0; i < first.params.size(); ++i) {
          if (!b.has(i)) continue;
          bool any = false;
          for (const PrimitiveDef* d : group) any = any || accepts(d->params[i].type, b[i]);
          if (!any)
            ev.fail(b.locs[i], fmt::format("`{}` takes {} as `{}`, got {}: {}", first.name,
                                           expected_phrase(group, i), first.params[i].name,
                                           type_phrase(b[i]), sig));
        }
        ev.fail(call.loc, fmt::format("`{}` takes arguments of one dimension: {}", first.name, sig));
      } catch (const LangError& e) {
        type_error = e;
      }
      continue;
    }
    std::vector<float> params;
    for (size_t i = 0; i < chosen->params.size(); ++i) {
      const ParamSpec& p = chosen->params[i];
      std::string what = fmt::format("`{}`'s {} `{}`", chosen->name, p.meaning, p.name);
      if (!b.has(i)) {
        for (int k = 0; k < std::max(0, param_width(p.type)); ++k) params.push_back(p.default_value[k]);
        continue;
      }
      switch (p.type) {
        case ParamType::Number: params.push_back(ev.want_number(b[i], b.locs[i], what)); break;
        case ParamType::Vec2: {
          vec2 v = ev.want_vec2(b[i], b.locs[i], what);
          params.insert(params.end(), {v.x, v.y});
          break;
        }
        case ParamType::Vec3: {
          vec3 v = ev.want_vec3(b[i], b.locs[i], what);
          params.insert(params.end(), {v.x, v.y, v.z});
          break;
        }
        case ParamType::Vec4: {
          vec4 v = ev.want_vec4(b[i], b.locs[i], what);
          params.insert(params.end(), {v[0], v[1], v[2], v[3]});
          break;
        }
        case ParamType::Vec2List: {
          const auto& pts = b[i].list;
          if (pts.empty() || pts.size() > static_cast<size_t>(kMaxListPoints))
            ev.fail(b.locs[i], fmt::format("{} must hold 1 to {} points, got {}", what, kMaxListPoints, pts.size()));
          params.push_back(static_cast<float>(pts.size()));
          for (const Value& pt : pts) {
            vec2 v = ev.want_vec2(pt, b.locs[i], what);
            params.insert(params.end(), {v.x, v.y});
          }
          break;
        }
      }
    }
    if (chosen->name == "plane" && params[0] == 0.f && params[1] == 0.f && params[2] == 0.f)
      ev.fail(b.locs[0], "`plane`'s normal `n` must not be the zero vector");
    // Sizes are not negative (a negative radius would turn the shape inside out, as the
    // CSG-JSON import refuses it too).
    {
      size_t at = 0;
      for (size_t i = 0; i < chosen->params.size(); ++i) {
        const ParamSpec& p = chosen->params[i];
        const int width = param_width(p.type);
        static constexpr std::string_view kSizes[] = {"radius",       "half-size",     "semi-axes",
                                                      "major radius", "minor radius",  "outer radius",
                                                      "rounding radius", "half-height", "half-thickness"};
        const bool size = std::find(std::begin(kSizes), std::end(kSizes), p.meaning) != std::end(kSizes);
        if (width <= 0) break;  // (a list: the parameters after it are not sizes here)
        for (int k = 0; size && b.has(i) && k < width; ++k)
          if (params[at + static_cast<size_t>(k)] < 0.f)
            ev.fail(b.locs[i], fmt::format("`{}`'s {} `{}` must be >= 0, got {}", chosen->name, p.meaning, p.name,
                                           width == 1 ? fmt::format("{}", params[at]) : std::string("a negative component")));
        at += static_cast<size_t>(width);
      }
    }
    ev.count_shape();
    return Value::of_shape(make_primitive(chosen, std::move(params), {call.loc.line, call.loc.col}));
  }
  if (type_error) throw *type_error;
  throw *bind_error;
}

// ---- booleans ---------------------------------------------------------------------------------

std::vector<ShapePtr> want_shapes(Evaluator& ev, std::string_view fname, const Args& a, const Locs& l,
                                  size_t from, size_t to) {
  std::vector<ShapePtr> out;
  for (size_t i = from; i < to; ++i) {
    if (a[i].type != VType::Shape)
      ev.fail(l[i], fmt::format("`{}` combines shapes, got {}", fname, type_phrase(a[i])));
    if (!out.empty() && a[i].shape->dim != out[0]->dim)
      ev.fail(l[i], fmt::format("`{}` combines shapes of one dimension: a {}D and a {}D shape", fname,
                                out[0]->dim, a[i].shape->dim));
    out.push_back(a[i].shape);
  }
  return out;
}

Builtin nary_boolean(std::string name, NodeKind kind) {
  return [name, kind](Evaluator& ev, const Ast& call, const Args& a, const Locs& l, const Names& n) {
    no_named(ev, name, l, n);
    if (a.size() < 2)
      ev.fail(call.loc, fmt::format("`{}` takes two or more shapes, got {}", name, a.size()));
    ev.count_shape();
    return Value::of_shape(make_node(kind, want_shapes(ev, name, a, l, 0, a.size()), {}, {call.loc.line, call.loc.col}));
  };
}

Builtin binary_boolean(std::string name, NodeKind kind) {
  return [name, kind](Evaluator& ev, const Ast& call, const Args& a, const Locs& l, const Names& n) {
    BoundArgs b = ev.bind(call, name, {"a", "b"}, 2, a, l, n, name + "(a: shape, b: shape)");
    Args shapes = {b[0], b[1]};
    ev.count_shape();
    return Value::of_shape(make_node(kind, want_shapes(ev, name, shapes, b.locs, 0, 2), {}, {call.loc.line, call.loc.col}));
  };
}

// A choice among named forms, given as a string: `kernel: "exp"`.
int want_choice(Evaluator& ev, const Value& v, const Loc& at, const std::string& what,
                const std::vector<std::string>& allowed) {
  std::string list = fmt::format("\"{}\"", fmt::join(allowed, "\", \""));
  if (v.type != VType::String) ev.fail(at, fmt::format("{} must be one of {}, got {}", what, list, type_phrase(v)));
  for (size_t i = 0; i < allowed.size(); ++i)
    if (v.str == allowed[i]) return static_cast<int>(i);
  ev.fail(at, fmt::format("{} must be one of {}, got \"{}\"", what, list, v.str));
}

Builtin smooth_boolean(std::string name, NodeKind kind) {
  return [name, kind](Evaluator& ev, const Ast& call, const Args& a, const Locs& l, const Names& n) {
    BoundArgs b = ev.bind(call, name, {"a", "b", "k", "kernel"}, 3, a, l, n,
                          name + "(a: shape, b: shape, k: number, kernel: \"poly\" or \"exp\" or \"root\")");
    Args shapes = {b[0], b[1]};
    auto children = want_shapes(ev, name, shapes, b.locs, 0, 2);
    float k = ev.want_number(b[2], b.locs[2], fmt::format("`{}`'s blend width `k`", name));
    if (k < 0.f) ev.fail(b.locs[2], fmt::format("`{}`'s blend width `k` must be >= 0, got {}", name, k));
    // The order of SmoothKernel.
    int kernel = b.has(3) ? want_choice(ev, b[3], b.locs[3], fmt::format("`{}`'s `kernel`", name), {"poly", "exp", "root"}) : 0;
    ev.count_shape();
    return Value::of_shape(make_node(kind, std::move(children), {k, static_cast<float>(kernel)}, {call.loc.line, call.loc.col}));
  };
}

// ---- custom fields ------------------------------------------------------------------------------

Value point_value(int dim) {
  std::vector<Num> c;
  static const Op kVars[3] = {Op::VarX, Op::VarY, Op::VarZ};
  for (int i = 0; i < dim; ++i) {
    auto e = std::make_shared<Expr>();
    e->op = kVars[i];
    c.push_back(Num{0.f, e});
  }
  return Value::vector(std::move(c));
}

ExprPtr as_expr(const Num& n) {
  if (n.e) return n.e;
  auto k = std::make_shared<Expr>();
  k->op = Op::Const;
  k->imm = n.v;
  return k;
}

const Value& want_lambda(Evaluator& ev, const Value& v, const Loc& at, std::string_view fname) {
  if (v.type != VType::Lambda)
    ev.fail(at, fmt::format("`{}` takes a function of the point, such as `p => length(p) - 1`, got {}",
                            fname, type_phrase(v)));
  return v;
}

float optional_lipschitz(Evaluator& ev, const BoundArgs& b, size_t i, std::string_view fname, bool* given) {
  *given = b.has(i);
  if (!b.has(i)) return -1.f;
  float l = ev.want_number(b[i], b.locs[i], fmt::format("`{}`'s `lipschitz`", fname));
  if (!(l > 0.f)) ev.fail(b.locs[i], fmt::format("`{}`'s `lipschitz` must be > 0, got {}", fname, l));
  return l;
}

Builtin field_fn(std::string name, int dim) {
  return [name, dim](Evaluator& ev, const Ast& call, const Args& a, const Locs& l, const Names& n) {
    std::string sig = fmt::format("{}(f: p => number, lipschitz: number)", name);
    BoundArgs b = ev.bind(call, name, {"f", "lipschitz"}, 1, a, l, n, sig);
    const Value& lam = want_lambda(ev, b[0], b.locs[0], name);
    bool declared;
    float lip = optional_lipschitz(ev, b, 1, name, &declared);
    Value r = ev.call_lambda(lam, {point_value(dim)}, b.locs[0]);
    if (!r.is_num())
      ev.fail(lam.lambda->items[0]->loc,
              fmt::format("the function given to `{}` must return a number (the distance), got {}", name, type_phrase(r)));
    ev.count_shape();
    return Value::of_shape(make_field(dim, as_expr(r.nums[0]), lip, declared, {call.loc.line, call.loc.col}));
  };
}

// ---- textures -----------------------------------------------------------------------------------

Builtin pattern_texture(std::string name, TextureKind kind) {
  return [name, kind](Evaluator& ev, const Ast& call, const Args& a, const Locs& l, const Names& n) {
    BoundArgs b = ev.bind(call, name, {"n"}, 1, a, l, n, name + "(n: number)");
    float v = ev.want_number(b[0], b.locs[0], fmt::format("`{}`'s cell count `n`", name));
    if (!(v > 0.f)) ev.fail(b.locs[0], fmt::format("`{}`'s cell count `n` must be > 0, got {}", name, v));
    Value t;
    t.type = VType::Texture;
    t.texture.kind = kind;
    t.texture.scale = v;
    return t;
  };
}

Value image_texture(Evaluator& ev, const Ast& call, const Args& a, const Locs& l, const Names& n) {
  BoundArgs b = ev.bind(call, "image", {"file"}, 1, a, l, n, "image(file: string)");
  if (b[0].type != VType::String)
    ev.fail(b.locs[0], fmt::format("`image` takes a file name in quotes, got {}", type_phrase(b[0])));
  namespace fs = std::filesystem;
  fs::path p(b[0].str);
  const std::string& scene_name = ev.source().name();
  if (p.is_relative() && !scene_name.empty() && scene_name[0] != '<')
    p = fs::path(scene_name).parent_path() / p;
  std::error_code ec;
  if (!fs::is_regular_file(p, ec))
    ev.fail(b.locs[0], fmt::format("the texture file \"{}\" is missing or not a file", p.string()), kExitNoInput);
  Value t;
  t.type = VType::Texture;
  t.texture.kind = TextureKind::Image;
  t.texture.image_path = p.string();
  return t;
}

// ---- the function table -------------------------------------------------------------------------

std::map<std::string, Builtin> make_functions() {
  std::map<std::string, Builtin> f;
  const std::pair<const char*, Op> unary[] = {
      {"abs", Op::Abs},   {"sign", Op::Sign}, {"sqrt", Op::Sqrt}, {"exp", Op::Exp},
      {"log", Op::Ln},    {"sin", Op::Sin},   {"cos", Op::Cos},   {"tan", Op::Tan},
      {"asin", Op::Asin}, {"acos", Op::Acos}, {"floor", Op::Floor}, {"fract", Op::Fract}};
  for (const auto& [name, op] : unary) f[name] = unary_fn(name, op);
  const std::pair<const char*, Op> binary[] = {
      {"min", Op::Min}, {"max", Op::Max}, {"pow", Op::Pow}, {"mod", Op::Mod}};
  for (const auto& [name, op] : binary) f[name] = binary_fn(name, op);
  f["atan"] = [](Evaluator& ev, const Ast& call, const Args& a, const Locs& l, const Names& n) {
    no_named(ev, "atan", l, n);
    if (a.size() == 2) return componentwise(ev, call, "atan", a, l, 2, Op::Atan2, "atan(y, x) or atan(x)");
    return componentwise(ev, call, "atan", a, l, 1, Op::Atan, "atan(y, x) or atan(x)");
  };
  f["radians"] = [](Evaluator& ev, const Ast& call, const Args& a, const Locs& l, const Names& n) {
    no_named(ev, "radians", l, n);
    Args args = {a.empty() ? Value() : a[0], Value::number(kPi / 180.f)};
    want_count(ev, call, "radians", a, 1, "radians(degrees)");
    return componentwise(ev, call, "radians", args, {l[0], l[0]}, 2, Op::Mul, "radians(degrees)");
  };
  f["clamp"] = [](Evaluator& ev, const Ast& call, const Args& a, const Locs& l, const Names& n) {
    no_named(ev, "clamp", l, n);
    want_count(ev, call, "clamp", a, 3, "clamp(x, lo, hi)");
    Value lo = componentwise(ev, call, "clamp", {a[0], a[1]}, {l[0], l[1]}, 2, Op::Max, "clamp(x, lo, hi)");
    return componentwise(ev, call, "clamp", {lo, a[2]}, {l[0], l[2]}, 2, Op::Min, "clamp(x, lo, hi)");
  };
  f["mix"] = [](Evaluator& ev, const Ast& call, const Args& a, const Locs& l, const Names& n) {
    no_named(ev, "mix", l, n);
    want_count(ev, call, "mix", a, 3, "mix(a, b, t)");
    Value d = componentwise(ev, call, "mix", {a[1], a[0]}, {l[1], l[0]}, 2, Op::Sub, "mix(a, b, t)");
    Value s = componentwise(ev, call, "mix", {d, a[2]}, {l[1], l[2]}, 2, Op::Mul, "mix(a, b, t)");
    return componentwise(ev, call, "mix", {a[0], s}, {l[0], l[1]}, 2, Op::Add, "mix(a, b, t)");
  };
  f["smoothstep"] = [](Evaluator& ev, const Ast& call, const Args& a, const Locs& l, const Names& n) {
    no_named(ev, "smoothstep", l, n);
    const std::string sig = "smoothstep(edge0, edge1, x)";
    want_count(ev, call, "smoothstep", a, 3, sig);
    Value num = componentwise(ev, call, "smoothstep", {a[2], a[0]}, {l[2], l[0]}, 2, Op::Sub, sig);
    Value den = componentwise(ev, call, "smoothstep", {a[1], a[0]}, {l[1], l[0]}, 2, Op::Sub, sig);
    Value t = componentwise(ev, call, "smoothstep", {num, den}, {l[2], l[1]}, 2, Op::Div, sig);
    t = componentwise(ev, call, "smoothstep", {t, Value::number(0.f)}, {l[2], l[2]}, 2, Op::Max, sig);
    t = componentwise(ev, call, "smoothstep", {t, Value::number(1.f)}, {l[2], l[2]}, 2, Op::Min, sig);
    Value three_minus = componentwise(ev, call, "smoothstep", {Value::number(3.f), componentwise(ev, call, "smoothstep", {Value::number(2.f), t}, {l[2], l[2]}, 2, Op::Mul, sig)}, {l[2], l[2]}, 2, Op::Sub, sig);
    Value tt = componentwise(ev, call, "smoothstep", {t, t}, {l[2], l[2]}, 2, Op::Mul, sig);
    return componentwise(ev, call, "smoothstep", {tt, three_minus}, {l[2], l[2]}, 2, Op::Mul, sig);
  };
  f["length"] = [](Evaluator& ev, const Ast& call, const Args& a, const Locs& l, const Names& n) {
    no_named(ev, "length", l, n);
    want_count(ev, call, "length", a, 1, "length(v)");
    if (!is_arith(a[0])) ev.fail(l[0], fmt::format("`length` takes a vector, got {}", type_phrase(a[0])));
    return Value::num(length_num(ev, a[0]));
  };
  f["distance"] = [](Evaluator& ev, const Ast& call, const Args& a, const Locs& l, const Names& n) {
    no_named(ev, "distance", l, n);
    want_count(ev, call, "distance", a, 2, "distance(a, b)");
    Value d = componentwise(ev, call, "distance", a, l, 2, Op::Sub, "distance(a, b)");
    return Value::num(length_num(ev, d));
  };
  f["dot"] = [](Evaluator& ev, const Ast& call, const Args& a, const Locs& l, const Names& n) {
    no_named(ev, "dot", l, n);
    want_count(ev, call, "dot", a, 2, "dot(a, b)");
    want_vector(ev, a[0], l[0], "dot");
    want_vector(ev, a[1], l[1], "dot");
    if (a[0].nums.size() != a[1].nums.size())
      ev.fail(call.loc, fmt::format("`dot` of {} and {}: the sizes differ", type_phrase(a[0]), type_phrase(a[1])));
    return Value::num(dot_nums(ev, a[0], a[1]));
  };
  f["normalize"] = [](Evaluator& ev, const Ast& call, const Args& a, const Locs& l, const Names& n) {
    no_named(ev, "normalize", l, n);
    want_count(ev, call, "normalize", a, 1, "normalize(v)");
    want_vector(ev, a[0], l[0], "normalize");
    Num len = length_num(ev, a[0]);
    std::vector<Num> out;
    for (const Num& c : a[0].nums) out.push_back(ev.num_op(Op::Div, c, len));
    return Value::vector(std::move(out));
  };
  f["cross"] = [](Evaluator& ev, const Ast& call, const Args& a, const Locs& l, const Names& n) {
    no_named(ev, "cross", l, n);
    want_count(ev, call, "cross", a, 2, "cross(a: vec3, b: vec3)");
    for (int i = 0; i < 2; ++i)
      if (!a[i].is_vec(3)) ev.fail(l[i], fmt::format("`cross` takes vec3s, got {}", type_phrase(a[i])));
    const auto& u = a[0].nums;
    const auto& v = a[1].nums;
    auto m = [&](int i, int j) { return ev.num_op(Op::Sub, ev.num_op(Op::Mul, u[i], v[j]), ev.num_op(Op::Mul, u[j], v[i])); };
    return Value::vector({m(1, 2), m(2, 0), m(0, 1)});
  };
  for (int dim = 2; dim <= 4; ++dim) {
    std::string name = fmt::format("vec{}", dim);
    f[name] = [name, dim](Evaluator& ev, const Ast& call, const Args& a, const Locs& l, const Names& n) {
      no_named(ev, name, l, n);
      std::vector<Num> c;
      for (size_t i = 0; i < a.size(); ++i) {
        if (!is_arith(a[i])) ev.fail(l[i], fmt::format("`{}` takes numbers and vectors, got {}", name, type_phrase(a[i])));
        c.insert(c.end(), a[i].nums.begin(), a[i].nums.end());
      }
      if (a.size() == 1 && c.size() == 1) c.assign(dim, c[0]);
      if (static_cast<int>(c.size()) != dim)
        ev.fail(call.loc, fmt::format("`{}` needs {} components, got {}", name, dim, c.size()));
      return Value::vector(std::move(c));
    };
  }
  // Primitives, from the registry.
  for (const PrimitiveDef& d : primitives()) {
    std::string name(d.name);
    if (f.count(name)) continue;
    std::vector<const PrimitiveDef*> defs = find_primitives(name);
    f[name] = [defs](Evaluator& ev, const Ast& call, const Args& a, const Locs& l, const Names& n) {
      return call_primitive(ev, call, defs, a, l, n);
    };
  }
  f["union"] = nary_boolean("union", NodeKind::Union);
  f["intersection"] = nary_boolean("intersection", NodeKind::Intersection);
  f["difference"] = binary_boolean("difference", NodeKind::Difference);
  f["xor"] = binary_boolean("xor", NodeKind::Xor);
  f["smooth_union"] = smooth_boolean("smooth_union", NodeKind::SmoothUnion);
  f["smooth_intersection"] = smooth_boolean("smooth_intersection", NodeKind::SmoothIntersection);
  f["smooth_difference"] = smooth_boolean("smooth_difference", NodeKind::SmoothDifference);
  f["field"] = field_fn("field", 3);
  f["field2d"] = field_fn("field2d", 2);
  f["checker"] = pattern_texture("checker", TextureKind::Checker);
  f["stripes"] = pattern_texture("stripes", TextureKind::Stripes);
  f["image"] = image_texture;
  return f;
}

// ---- methods ------------------------------------------------------------------------------------

SourceLoc sl(const Ast& call) { return {call.loc.line, call.loc.col}; }

// A vector argument of the shape's dimension, as three floats (z = `fill` in 2D).
vec3 want_dim_vec(Evaluator& ev, const Value& v, const Loc& at, int dim, const std::string& what, float fill) {
  if (dim == 2) {
    vec2 u = ev.want_vec2(v, at, what + " of a 2D shape");
    return {u.x, u.y, fill};
  }
  return ev.want_vec3(v, at, what + " of a 3D shape");
}

void want_dim(Evaluator& ev, const Ast& call, const Value& self, int dim, std::string_view name) {
  if (self.shape->dim != dim)
    ev.fail(call.loc, fmt::format("`.{}` applies to {}D shapes, got a {}D shape", name, dim, self.shape->dim));
}

// The 3x3 matrix (row-major) of a rotation by `angle` about the unit `axis` (Rodrigues).
std::vector<float> rotation_matrix(vec3 k, float angle) {
  float c = std::cos(angle), s = std::sin(angle), t = 1.f - c;
  return {t * k.x * k.x + c,       t * k.x * k.y - s * k.z, t * k.x * k.z + s * k.y,
          t * k.x * k.y + s * k.z, t * k.y * k.y + c,       t * k.y * k.z - s * k.x,
          t * k.x * k.z - s * k.y, t * k.y * k.z + s * k.x, t * k.z * k.z + c};
}

// A shape turned by `angle` about `axis`: its point is turned by -angle before evaluation.
Value rotated(const Value& self, vec3 axis, float angle, const Ast& call) {
  return Value::of_shape(make_node(NodeKind::Transform, {self.shape}, rotation_matrix(axis, -angle), sl(call)));
}

Method one_number(std::string name, NodeKind kind, float lo, bool lo_open, std::string meaning, int need_dim = 0) {
  return [=](Evaluator& ev, const Ast& call, const Value& self, const Args& a, const Locs& l, const Names& n) {
    if (need_dim) want_dim(ev, call, self, need_dim, name);
    BoundArgs b = ev.bind(call, "." + name, {meaning}, 1, a, l, n, fmt::format(".{}({}: number)", name, meaning));
    float v = ev.want_number(b[0], b.locs[0], fmt::format("`.{}`'s `{}`", name, meaning));
    if (v < lo || (lo_open && v == lo))
      ev.fail(b.locs[0], fmt::format("`.{}`'s `{}` must be {} {}, got {}", name, meaning, lo_open ? ">" : ">=", lo, v));
    return Value::of_shape(make_node(kind, {self.shape}, {v}, sl(call)));
  };
}

Method rotate_axis(std::string name, vec3 axis) {
  return [=](Evaluator& ev, const Ast& call, const Value& self, const Args& a, const Locs& l, const Names& n) {
    want_dim(ev, call, self, 3, name);
    BoundArgs b = ev.bind(call, "." + name, {"angle"}, 1, a, l, n, fmt::format(".{}(angle: number)", name));
    return rotated(self, axis, ev.want_number(b[0], b.locs[0], fmt::format("`.{}`'s angle", name)), call);
  };
}

Method warp_like(std::string name) {
  return [=](Evaluator& ev, const Ast& call, const Value& self, const Args& a, const Locs& l, const Names& n) {
    int dim = self.shape->dim;
    std::string ret = name == "warp" ? fmt::format("vec{}", dim) : "number";
    BoundArgs b = ev.bind(call, "." + name, {"f", "lipschitz"}, 1, a, l, n,
                          fmt::format(".{}(f: p => {}, lipschitz: number)", name, ret));
    const Value& lam = want_lambda(ev, b[0], b.locs[0], "." + name);
    bool declared;
    float lip = optional_lipschitz(ev, b, 1, "." + name, &declared);
    Value r = ev.call_lambda(lam, {point_value(dim)}, b.locs[0]);
    const Loc& body = lam.lambda->items[0]->loc;
    if (name == "warp") {
      if (!r.is_vec(dim))
        ev.fail(body, fmt::format("the function given to `.warp` of a {}D shape must return a vec{}, got {}", dim, dim, type_phrase(r)));
      return Value::of_shape(make_warp(self.shape, as_expr(r.nums[0]), as_expr(r.nums[1]),
                                       dim == 3 ? as_expr(r.nums[2]) : nullptr, lip, sl(call)));
    }
    if (!r.is_num())
      ev.fail(body, fmt::format("the function given to `.displace` must return a number, got {}", type_phrase(r)));
    float l_shape = self.shape->lipschitz;
    (void)l_shape;
    return Value::of_shape(make_displace(self.shape, as_expr(r.nums[0]), lip, sl(call)));
  };
}

std::map<std::string, Method> make_methods() {
  std::map<std::string, Method> m;
  m["translate"] = [](Evaluator& ev, const Ast& call, const Value& self, const Args& a, const Locs& l, const Names& n) {
    BoundArgs b = ev.bind(call, ".translate", {"v"}, 1, a, l, n, ".translate(v: vec2 or vec3)");
    vec3 t = want_dim_vec(ev, b[0], b.locs[0], self.shape->dim, "`.translate`'s offset", 0.f);
    return Value::of_shape(make_node(NodeKind::Translate, {self.shape}, {t.x, t.y, t.z}, sl(call)));
  };
  m["rotate"] = [](Evaluator& ev, const Ast& call, const Value& self, const Args& a, const Locs& l, const Names& n) {
    if (self.shape->dim == 2) {
      BoundArgs b = ev.bind(call, ".rotate", {"angle"}, 1, a, l, n, ".rotate(angle) of a 2D shape");
      return rotated(self, {0, 0, 1}, ev.want_number(b[0], b.locs[0], "`.rotate`'s angle"), call);
    }
    BoundArgs b = ev.bind(call, ".rotate", {"axis", "angle"}, 2, a, l, n, ".rotate(axis: vec3, angle: number) of a 3D shape");
    vec3 axis = ev.want_vec3(b[0], b.locs[0], "`.rotate`'s axis");
    if (length(axis) == 0.f) ev.fail(b.locs[0], "`.rotate`'s axis must not be the zero vector");
    return rotated(self, normalize(axis), ev.want_number(b[1], b.locs[1], "`.rotate`'s angle"), call);
  };
  m["rotate_x"] = rotate_axis("rotate_x", {1, 0, 0});
  m["rotate_y"] = rotate_axis("rotate_y", {0, 1, 0});
  m["rotate_z"] = rotate_axis("rotate_z", {0, 0, 1});
  static constexpr float kMinScale = 1e-30f, kMaxScale = 1e30f;
  m["scale"] = [](Evaluator& ev, const Ast& call, const Value& self, const Args& a, const Locs& l, const Names& n) {
    BoundArgs b = ev.bind(call, ".scale", {"s"}, 1, a, l, n, ".scale(s: number or vector)");
    if (b[0].is_num()) {
      float s = ev.want_number(b[0], b.locs[0], "`.scale`'s factor");
      if (!(s > 0.f)) ev.fail(b.locs[0], fmt::format("`.scale`'s factor must be > 0, got {}", s));
      // (The point is divided by it: past these, p / s or its product with s overflows.)
      if (!(s >= kMinScale && s <= kMaxScale))
        ev.fail(b.locs[0], fmt::format("`.scale`'s factor must be in [1e-30, 1e30], got {}", s));
      return Value::of_shape(make_node(NodeKind::Scale, {self.shape}, {s}, sl(call)));
    }
    vec3 s = want_dim_vec(ev, b[0], b.locs[0], self.shape->dim, "`.scale`'s factors", 1.f);
    if (!(s.x > 0.f && s.y > 0.f && s.z > 0.f)) ev.fail(b.locs[0], "`.scale`'s factors must be > 0");
    for (int k = 0; k < 3; ++k)
      if (!(s[k] >= kMinScale && s[k] <= kMaxScale)) ev.fail(b.locs[0], "`.scale`'s factors must be in [1e-30, 1e30]");
    if (s.x == s.y && (self.shape->dim == 2 || s.y == s.z))
      return Value::of_shape(make_node(NodeKind::Scale, {self.shape}, {s.x}, sl(call)));
    return Value::of_shape(make_node(NodeKind::ScaleAxes, {self.shape}, {s.x, s.y, s.z}, sl(call)));
  };
  m["mirror"] = [](Evaluator& ev, const Ast& call, const Value& self, const Args& a, const Locs& l, const Names& n) {
    BoundArgs b = ev.bind(call, ".mirror", {"normal"}, 1, a, l, n, ".mirror(normal: vec2 or vec3)");
    vec3 v = want_dim_vec(ev, b[0], b.locs[0], self.shape->dim, "`.mirror`'s normal", 0.f);
    if (length(v) == 0.f) ev.fail(b.locs[0], "`.mirror`'s normal must not be the zero vector");
    v = normalize(v);
    return Value::of_shape(make_node(NodeKind::Mirror, {self.shape}, {v.x, v.y, v.z}, sl(call)));
  };
  m["reflect"] = [](Evaluator& ev, const Ast& call, const Value& self, const Args& a, const Locs& l, const Names& n) {
    if (self.shape->dim == 2) {
      BoundArgs b = ev.bind(call, ".reflect", {"a", "b"}, 2, a, l, n, ".reflect(a: vec2, b: vec2) of a 2D shape");
      vec2 pa = ev.want_vec2(b[0], b.locs[0], "`.reflect`'s point `a`");
      vec2 pb = ev.want_vec2(b[1], b.locs[1], "`.reflect`'s point `b`");
      vec2 d = pb - pa;
      if (length(d) == 0.f) ev.fail(b.locs[1], "`.reflect`'s points `a` and `b` must differ");
      vec2 nrm = normalize(vec2{-d.y, d.x});
      return Value::of_shape(make_node(NodeKind::Reflect, {self.shape}, {nrm.x, nrm.y, 0.f, -dot(nrm, pa)}, sl(call)));
    }
    BoundArgs b = ev.bind(call, ".reflect", {"n", "h"}, 1, a, l, n, ".reflect(n: vec3, h: number) of a 3D shape");
    vec3 nrm = ev.want_vec3(b[0], b.locs[0], "`.reflect`'s normal");
    float h = b.has(1) ? ev.want_number(b[1], b.locs[1], "`.reflect`'s offset") : 0.f;
    float len = length(nrm);
    if (len == 0.f) ev.fail(b.locs[0], "`.reflect`'s normal must not be the zero vector");
    nrm = nrm / len;
    return Value::of_shape(make_node(NodeKind::Reflect, {self.shape}, {nrm.x, nrm.y, nrm.z, h / len}, sl(call)));
  };
  m["twist"] = one_number("twist", NodeKind::Twist, -INFINITY, false, "k", 3);
  m["bend"] = one_number("bend", NodeKind::Bend, -INFINITY, false, "k", 3);
  m["round"] = one_number("round", NodeKind::Round, 0.f, false, "r");
  m["onion"] = one_number("onion", NodeKind::Onion, 0.f, true, "t");
  m["elongate"] = [](Evaluator& ev, const Ast& call, const Value& self, const Args& a, const Locs& l, const Names& n) {
    BoundArgs b = ev.bind(call, ".elongate", {"h", "form"}, 1, a, l, n,
                          ".elongate(h: vec2 or vec3, form: \"clamp\" or \"exact\")");
    vec3 h = want_dim_vec(ev, b[0], b.locs[0], self.shape->dim, "`.elongate`'s half-lengths", 0.f);
    if (h.x < 0 || h.y < 0 || h.z < 0) ev.fail(b.locs[0], "`.elongate`'s half-lengths must be >= 0");
    // The order of ElongateForm.
    int form = b.has(1) ? want_choice(ev, b[1], b.locs[1], "`.elongate`'s `form`", {"clamp", "exact"}) : 0;
    return Value::of_shape(make_node(NodeKind::Elongate, {self.shape}, {h.x, h.y, h.z, static_cast<float>(form)}, sl(call)));
  };
  m["repeat"] = [](Evaluator& ev, const Ast& call, const Value& self, const Args& a, const Locs& l, const Names& n) {
    const int dim = self.shape->dim;
    BoundArgs b = ev.bind(call, ".repeat", {"period", "count"}, 1, a, l, n,
                          ".repeat(period: number or vector, count: number or vector)");
    auto vec_or_num = [&](size_t i, const std::string& what) {
      if (b[i].is_num()) {
        float v = ev.want_number(b[i], b.locs[i], what);
        return dim == 2 ? vec3{v, v, 0.f} : vec3{v, v, v};
      }
      return want_dim_vec(ev, b[i], b.locs[i], dim, what, 0.f);
    };
    vec3 period = vec_or_num(0, "`.repeat`'s period");
    if (period.x < 0 || period.y < 0 || period.z < 0) ev.fail(b.locs[0], "`.repeat`'s period must be >= 0 (0: no repetition)");
    if (!b.has(1)) return Value::of_shape(make_node(NodeKind::Repeat, {self.shape}, {period.x, period.y, period.z}, sl(call)));
    vec3 count = vec_or_num(1, "`.repeat`'s count");
    for (int i = 0; i < 3; ++i)
      if (count[i] < 0 || count[i] != std::floor(count[i]))
        ev.fail(b.locs[1], "`.repeat`'s count must be whole numbers >= 0 (copies on each side)");
    return Value::of_shape(make_node(NodeKind::RepeatLimited, {self.shape},
                                     {period.x, period.y, period.z, count.x, count.y, count.z}, sl(call)));
  };
  m["repeat_mirrored"] = [](Evaluator& ev, const Ast& call, const Value& self, const Args& a, const Locs& l, const Names& n) {
    const int dim = self.shape->dim;
    BoundArgs b = ev.bind(call, ".repeat_mirrored", {"period"}, 1, a, l, n, ".repeat_mirrored(period: number or vector)");
    vec3 period;
    if (b[0].is_num()) {
      float v = ev.want_number(b[0], b.locs[0], "`.repeat_mirrored`'s period");
      period = dim == 2 ? vec3{v, v, 0.f} : vec3{v, v, v};
    } else {
      period = want_dim_vec(ev, b[0], b.locs[0], dim, "`.repeat_mirrored`'s period", 0.f);
    }
    if (period.x < 0 || period.y < 0 || period.z < 0)
      ev.fail(b.locs[0], "`.repeat_mirrored`'s period must be >= 0 (0: no repetition)");
    return Value::of_shape(make_node(NodeKind::Repeat, {self.shape}, {period.x, period.y, period.z, 1.f}, sl(call)));
  };
  m["repeat_polar"] = [](Evaluator& ev, const Ast& call, const Value& self, const Args& a, const Locs& l, const Names& n) {
    BoundArgs b = ev.bind(call, ".repeat_polar", {"n"}, 1, a, l, n, ".repeat_polar(n: number)");
    float c = ev.want_number(b[0], b.locs[0], "`.repeat_polar`'s count");
    if (c < 1 || c != std::floor(c) || c > 100000) ev.fail(b.locs[0], fmt::format("`.repeat_polar`'s count must be a whole number in [1, 100000], got {}", c));
    return Value::of_shape(make_node(NodeKind::RepeatPolar, {self.shape}, {c}, sl(call)));
  };
  m["extrude"] = one_number("extrude", NodeKind::Extrude, 0.f, false, "h", 2);
  m["revolve"] = [](Evaluator& ev, const Ast& call, const Value& self, const Args& a, const Locs& l, const Names& n) {
    want_dim(ev, call, self, 2, "revolve");
    BoundArgs b = ev.bind(call, ".revolve", {"offset"}, 0, a, l, n, ".revolve(offset: number)");
    float o = b.has(0) ? ev.want_number(b[0], b.locs[0], "`.revolve`'s offset") : 0.f;
    return Value::of_shape(make_node(NodeKind::Revolve, {self.shape}, {o}, sl(call)));
  };
  m["material"] = [](Evaluator& ev, const Ast& call, const Value& self, const Args& a, const Locs& l, const Names& n) {
    BoundArgs b = ev.bind(call, ".material", {"m"}, 1, a, l, n, ".material(m: material)");
    if (b[0].type != VType::Material)
      ev.fail(b.locs[0], fmt::format("`.material` takes a material declared with `material NAME {{ ... }}`, got {}",
                                     type_phrase(b[0])));
    return Value::of_shape(make_material(self.shape, b[0].material, sl(call)));
  };
  m["warp"] = warp_like("warp");
  m["displace"] = warp_like("displace");
  return m;
}

}  // namespace

const std::map<std::string, Builtin>& builtin_functions() {
  static const std::map<std::string, Builtin> f = make_functions();
  return f;
}

const std::map<std::string, Method>& shape_methods() {
  static const std::map<std::string, Method> m = make_methods();
  return m;
}

}  // namespace sdfray::lang
