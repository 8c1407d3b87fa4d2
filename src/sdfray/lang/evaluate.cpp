// Evaluation of statements and expressions, and the settings blocks with their validation.
// Functions and methods live in builtins.cpp.
#include "sdfray/lang/evaluate.hpp"

#include <fmt/format.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>
#include <unordered_set>

#include "sdfray/ir/builder.hpp"
#include "sdfray/lang/parser.hpp"
#include "sdfray/lang/value.hpp"
#include "sdfray/util/bigstack.hpp"

namespace sdfray {
namespace lang {

// The deepest shape graph a scene may build (check_shape_graph).
constexpr int kMaxShapeDepth = 4096;

void check_shape_graph(const Evaluator& ev, const Shape& root, const Loc& at);

bool Value::symbolic() const {
  for (const Num& n : nums)
    if (n.symbolic()) return true;
  for (const Value& v : list)
    if (v.symbolic()) return true;
  return false;
}

std::string type_phrase(const Value& v) {
  switch (v.type) {
    case VType::Number: return "a number";
    case VType::Vector: return fmt::format("a vec{}", v.nums.size());
    case VType::List: return "a list";
    case VType::String: return "a string";
    case VType::Shape: return fmt::format("a {}D shape", v.shape->dim);
    case VType::Material: return "a material";
    case VType::Function: return "a function";
    case VType::Lambda: return "a function";
    case VType::Texture: return "a texture";
  }
  return "a value";
}

const Value* Env::find(const std::string& name) const {
  for (const Env* e = this; e; e = e->parent.get()) {
    auto it = e->vars.find(name);
    if (it != e->vars.end()) return &it->second;
  }
  return nullptr;
}

void Env::names(std::vector<std::string>& out) const {
  for (const Env* e = this; e; e = e->parent.get())
    for (const auto& [k, v] : e->vars) out.push_back(k);
}

Evaluator::Evaluator(const SourceFile& src, const LoadOptions& opts)
    : src_(src), opts_(opts), globals_(std::make_shared<Env>()) {
  globals_->vars["pi"] = Value::number(kPi);
  globals_->vars["tau"] = Value::number(kTau);
  globals_->vars["t"] = Value::number(opts.time);
  scene_.source_name = src.name();
}

void Evaluator::count_shape() {
  if (++shape_nodes_ > kMaxShapeNodes)
    throw TapeTooLarge(fmt::format("the scene builds more than {} shape nodes", kMaxShapeNodes));
}

Num Evaluator::num_op(Op op, const Num& a, const Num& b, const Num& c) {
  const int arity = op_info(op).arity;
  bool sym = a.symbolic() || (arity >= 2 && b.symbolic()) || (arity >= 3 && c.symbolic());
  if (!sym) return Num{apply_op<float>(op, a.v, b.v, c.v, 0.f, nullptr), nullptr};
  if (++expr_nodes_ > kMaxExprNodes)
    throw TapeTooLarge(fmt::format("the scene builds more than {} expression nodes", kMaxExprNodes));
  auto lift = [](const Num& n) -> ExprPtr {
    if (n.e) return n.e;
    auto k = std::make_shared<Expr>();
    k->op = Op::Const;
    k->imm = n.v;
    return k;
  };
  auto e = std::make_shared<Expr>();
  e->op = op;
  e->a = lift(a);
  if (arity >= 2) e->b = lift(b);
  if (arity >= 3) e->c = lift(c);
  return Num{0.f, e};
}

float Evaluator::want_number(const Value& v, const Loc& at, const std::string& what) const {
  if (!v.is_num()) fail(at, fmt::format("{} must be a number, got {}", what, type_phrase(v)));
  if (v.nums[0].symbolic())
    fail(at, fmt::format("{} must be a constant; it cannot depend on the point of a `=>` function", what));
  // (A NaN is shown as `nan` whatever its sign bit, which fmt would print as `-nan`.)
  if (!std::isfinite(v.nums[0].v))
    fail(at, fmt::format("{} must be finite, got {}", what, std::isnan(v.nums[0].v) ? std::string("nan")
                                                                                      : fmt::format("{}", v.nums[0].v)));
  return v.nums[0].v;
}

vec3 Evaluator::want_vec3(const Value& v, const Loc& at, const std::string& what) const {
  if (!v.is_vec(3)) fail(at, fmt::format("{} must be a vec3, got {}", what, type_phrase(v)));
  vec3 r;
  for (int i = 0; i < 3; ++i) {
    if (v.nums[i].symbolic())
      fail(at, fmt::format("{} must be a constant; it cannot depend on the point of a `=>` function", what));
    if (!std::isfinite(v.nums[i].v)) fail(at, fmt::format("{} must be finite", what));
    r[i] = v.nums[i].v;
  }
  return r;
}

vec2 Evaluator::want_vec2(const Value& v, const Loc& at, const std::string& what) const {
  if (!v.is_vec(2)) fail(at, fmt::format("{} must be a vec2, got {}", what, type_phrase(v)));
  vec2 r;
  for (int i = 0; i < 2; ++i) {
    if (v.nums[i].symbolic())
      fail(at, fmt::format("{} must be a constant; it cannot depend on the point of a `=>` function", what));
    if (!std::isfinite(v.nums[i].v)) fail(at, fmt::format("{} must be finite", what));
    r[i] = v.nums[i].v;
  }
  return r;
}

vec4 Evaluator::want_vec4(const Value& v, const Loc& at, const std::string& what) const {
  if (!v.is_vec(4)) fail(at, fmt::format("{} must be a vec4, got {}", what, type_phrase(v)));
  vec4 r;
  for (int i = 0; i < 4; ++i) {
    if (v.nums[i].symbolic())
      fail(at, fmt::format("{} must be a constant; it cannot depend on the point of a `=>` function", what));
    if (!std::isfinite(v.nums[i].v)) fail(at, fmt::format("{} must be finite", what));
    r[i] = v.nums[i].v;
  }
  return r;
}

BoundArgs Evaluator::bind(const Ast& call, std::string_view fname,
                          const std::vector<std::string>& params, size_t required,
                          const std::vector<Value>& args, const std::vector<Loc>& locs,
                          const std::vector<std::string>& names,
                          const std::string& signature) const {
  BoundArgs b;
  b.call = call.loc;
  b.values.resize(params.size());
  b.locs.resize(params.size(), call.loc);
  size_t positional = 0;
  for (size_t i = 0; i < args.size(); ++i) {
    size_t slot;
    if (names[i].empty()) {
      if (positional >= params.size())
        fail(locs[i], fmt::format("`{}` takes {} argument{}, got {}: {}", fname, params.size(),
                                  params.size() == 1 ? "" : "s", args.size(), signature));
      slot = positional++;
    } else {
      auto it = std::find(params.begin(), params.end(), names[i]);
      if (it == params.end())
        fail(locs[i], fmt::format("`{}` has no parameter `{}`: {}{}", fname, names[i], signature,
                                  did_you_mean(names[i], params)));
      slot = static_cast<size_t>(it - params.begin());
    }
    if (b.values[slot])
      fail(locs[i], fmt::format("`{}` is given twice in the call to `{}`", params[slot], fname));
    b.values[slot] = args[i];
    b.locs[slot] = locs[i];
  }
  for (size_t i = 0; i < required; ++i)
    if (!b.values[i])
      fail(call.loc, fmt::format("`{}` is missing its argument `{}`: {}", fname, params[i], signature));
  return b;
}

// ---- expressions ----------------------------------------------------------------------------

namespace {

bool is_arith(const Value& v) { return v.type == VType::Number || v.type == VType::Vector; }

}  // namespace

Value Evaluator::eval(const Ast& e, const EnvPtr& env) {
  switch (e.kind) {
    case AstKind::Number: {
      float v = static_cast<float>(e.number);
      if (!std::isfinite(v)) {
        std::string_view line = src_.line(e.loc.line);
        std::string text(line.substr(std::min(line.size(), static_cast<size_t>(e.loc.col - 1)), e.loc.length));
        fail(e.loc, fmt::format("the number `{}` is too large for a 32-bit float (at most about 3.4e38)", text));
      }
      return Value::number(v);
    }
    case AstKind::String: {
      Value v;
      v.type = VType::String;
      v.str = e.text;
      return v;
    }
    case AstKind::Ident: {
      if (const Value* v = env->find(e.text)) return *v;
      if (builtin_functions().count(e.text))
        fail(e.loc, fmt::format("`{}` is a function: call it as `{}(...)`", e.text, e.text));
      std::vector<std::string> names;
      env->names(names);
      fail(e.loc, fmt::format("unknown name `{}`{}", e.text, did_you_mean(e.text, names)));
    }
    case AstKind::Vector: {
      if (e.items.empty()) fail(e.loc, "an empty vector `[]`: vectors have 2, 3 or 4 components");
      std::vector<Value> items;
      for (const AstPtr& i : e.items) items.push_back(eval(*i, env));
      if (items[0].type == VType::Vector || items[0].type == VType::List) {
        Value list;
        list.type = VType::List;
        for (size_t i = 0; i < items.size(); ++i) {
          if (items[i].type != VType::Vector)
            fail(e.items[i]->loc, fmt::format("a list holds vectors, got {}", type_phrase(items[i])));
          list.list.push_back(std::move(items[i]));
        }
        return list;
      }
      if (items.size() > 4)
        fail(e.loc, fmt::format("a vector has 2, 3 or 4 components, got {}", items.size()));
      if (items.size() < 2)
        fail(e.loc, "a vector has 2, 3 or 4 components, got 1 (write the number without brackets)");
      std::vector<Num> c;
      for (size_t i = 0; i < items.size(); ++i) {
        if (!items[i].is_num())
          fail(e.items[i]->loc, fmt::format("a vector's components are numbers, got {}", type_phrase(items[i])));
        c.push_back(items[i].nums[0]);
      }
      return Value::vector(std::move(c));
    }
    case AstKind::Unary: {
      Value v = eval(*e.items[0], env);
      if (e.text == "-") {
        if (v.type == VType::Shape)
          fail(e.loc, "cannot negate a shape: use `a - b` to subtract one shape from another");
        if (!is_arith(v)) fail(e.loc, fmt::format("cannot negate {}", type_phrase(v)));
        for (Num& n : v.nums) n = num_op(Op::Neg, n);
        return v;
      }
      if (!v.is_num()) fail(e.loc, fmt::format("`!` needs a number, got {}", type_phrase(v)));
      return Value::num(num_op(Op::Equal, v.nums[0], Num{0.f, nullptr}));
    }
    case AstKind::Binary:
      return eval_binary(e, env);
    case AstKind::Chain: {
      const bool is_union = e.text == "|";
      std::vector<ShapePtr> shapes;
      for (const AstPtr& i : e.items) {
        Value v = eval(*i, env);
        if (v.type != VType::Shape)
          fail(i->loc, fmt::format("`{}` combines shapes, got {}", e.text, type_phrase(v)));
        if (!shapes.empty() && v.shape->dim != shapes[0]->dim)
          fail(i->loc, fmt::format("`{}` combines shapes of one dimension: a {}D and a {}D shape",
                                   e.text, shapes[0]->dim, v.shape->dim));
        shapes.push_back(v.shape);
      }
      count_shape();
      return Value::of_shape(make_node(is_union ? NodeKind::Union : NodeKind::Intersection,
                                       std::move(shapes), {}, {e.loc.line, e.loc.col}));
    }
    case AstKind::Ternary: {
      Value c = eval(*e.items[0], env);
      if (!c.is_num())
        fail(e.items[0]->loc, fmt::format("the condition of `?` must be a number, got {}", type_phrase(c)));
      if (!c.nums[0].symbolic()) return eval(*e.items[c.nums[0].v != 0.f ? 1 : 2], env);
      Value a = eval(*e.items[1], env), b = eval(*e.items[2], env);
      if (!is_arith(a) || !is_arith(b) || a.nums.size() != b.nums.size())
        fail(e.loc, fmt::format("a condition on the point chooses between two numbers or vectors of one size, "
                                "got {} and {}", type_phrase(a), type_phrase(b)));
      for (size_t i = 0; i < a.nums.size(); ++i) a.nums[i] = num_op(Op::Select, c.nums[0], a.nums[i], b.nums[i]);
      return a;
    }
    case AstKind::Call:
      return eval_call(e, env);
    case AstKind::Method:
      return eval_method(e, env);
    case AstKind::Member:
      return eval_member(e, env);
    case AstKind::Lambda: {
      Value v;
      v.type = VType::Lambda;
      v.lambda = &e;
      v.env = env;
      return v;
    }
  }
  fail(e.loc, "internal error: unknown syntax node", kExitInternal);
}

Value Evaluator::eval_binary(const Ast& e, const EnvPtr& env) {
  Value a = eval(*e.items[0], env), b = eval(*e.items[1], env);
  const std::string& op = e.text;
  if (a.type == VType::Shape || b.type == VType::Shape) {
    if (op == "-" && a.type == VType::Shape && b.type == VType::Shape) {
      if (a.shape->dim != b.shape->dim)
        fail(e.loc, fmt::format("`-` subtracts shapes of one dimension: a {}D and a {}D shape",
                                a.shape->dim, b.shape->dim));
      count_shape();
      return Value::of_shape(make_node(NodeKind::Difference, {a.shape, b.shape}, {}, {e.loc.line, e.loc.col}));
    }
    if (a.type == VType::Shape && b.type == VType::Shape)
      fail(e.loc, fmt::format("`{}` does not apply to shapes: combine them with `|` (union), `&` "
                              "(intersection) or `-` (difference)",
                              op));
    fail(e.loc, fmt::format("`{}` between {} and {}: shapes are changed by methods such as "
                            "`.translate(...)` or `.round(...)`",
                            op, type_phrase(a), type_phrase(b)));
  }
  if (!is_arith(a) || !is_arith(b))
    fail(e.loc, fmt::format("`{}` needs numbers or vectors, got {} and {}", op, type_phrase(a), type_phrase(b)));
  if (op == "<" || op == "<=" || op == ">" || op == ">=" || op == "==" || op == "!=") {
    if (!a.is_num() || !b.is_num())
      fail(e.loc, fmt::format("`{}` compares numbers, got {} and {}", op, type_phrase(a), type_phrase(b)));
    const Num &x = a.nums[0], &y = b.nums[0];
    if (op == "<") return Value::num(num_op(Op::Less, x, y));
    if (op == "<=") return Value::num(num_op(Op::LessEqual, x, y));
    if (op == ">") return Value::num(num_op(Op::Less, y, x));
    if (op == ">=") return Value::num(num_op(Op::LessEqual, y, x));
    if (op == "==") return Value::num(num_op(Op::Equal, x, y));
    return Value::num(num_op(Op::Equal, num_op(Op::Equal, x, y), Num{0.f, nullptr}));
  }
  Op o = op == "+" ? Op::Add : op == "-" ? Op::Sub : op == "*" ? Op::Mul : Op::Div;
  if (a.type == VType::Vector && b.type == VType::Vector && a.nums.size() != b.nums.size())
    fail(e.loc, fmt::format("`{}` between vectors of different sizes: {} and {}", op, type_phrase(a), type_phrase(b)));
  size_t n = std::max(a.nums.size(), b.nums.size());
  std::vector<Num> r(n);
  for (size_t i = 0; i < n; ++i)
    r[i] = num_op(o, a.nums[a.nums.size() == 1 ? 0 : i], b.nums[b.nums.size() == 1 ? 0 : i]);
  return n == 1 && a.is_num() && b.is_num() ? Value::num(r[0]) : Value::vector(std::move(r));
}

Value Evaluator::eval_member(const Ast& e, const EnvPtr& env) {
  Value v = eval(*e.items[0], env);
  if (v.type != VType::Vector) {
    if (v.type == VType::Shape)
      fail(e.loc, fmt::format("a shape has no component `{}`; methods are called with parentheses, "
                              "as in `.translate([1, 0, 0])`",
                              e.text));
    fail(e.loc, fmt::format("`.{}` reads components of a vector, got {}", e.text, type_phrase(v)));
  }
  const std::string& sw = e.text;
  if (sw.size() > 4) fail(e.loc, fmt::format("`.{}` is not a swizzle: at most 4 components", sw));
  std::vector<Num> out;
  for (char ch : sw) {
    int idx = -1;
    const char* sets[] = {"xyzw", "rgba"};
    for (const char* set : sets)
      for (int k = 0; k < 4; ++k)
        if (set[k] == ch) idx = k;
    if (idx < 0)
      fail(e.loc, fmt::format("`.{}` is not a component: use x, y, z, w (or r, g, b, a)", sw));
    if (idx >= static_cast<int>(v.nums.size()))
      fail(e.loc, fmt::format("`.{}` reads component `{}` of {}", sw, ch, type_phrase(v)));
    out.push_back(v.nums[idx]);
  }
  if (out.size() == 1) return Value::num(out[0]);
  return Value::vector(std::move(out));
}

Value Evaluator::eval_call(const Ast& e, const EnvPtr& env) {
  std::vector<Value> args;
  std::vector<Loc> locs;
  std::vector<std::string> names;
  for (const Arg& a : e.args) {
    args.push_back(eval(*a.value, env));
    locs.push_back(a.name.empty() ? a.value->loc : a.name_loc);
    names.push_back(a.name);
  }
  if (const Value* v = env->find(e.text)) {
    if (v->type == VType::Function) return call_function(*v->fn, e, std::move(args), locs, names);
    if (v->type == VType::Lambda) {
      for (const std::string& n : names)
        if (!n.empty()) fail(e.loc, "a `=>` function takes positional arguments only");
      return call_lambda(*v, std::move(args), e.loc);
    }
    fail(e.loc, fmt::format("`{}` is {}, not a function", e.text, type_phrase(*v)));
  }
  auto it = builtin_functions().find(e.text);
  if (it == builtin_functions().end()) {
    std::vector<std::string> cands;
    for (const auto& [k, f] : builtin_functions()) cands.push_back(k);
    env->names(cands);
    std::string hint = did_you_mean(e.text, cands);
    if (hint.empty() && shape_methods().count(e.text))
      hint = fmt::format("; `{}` is a method: write `shape.{}(...)`", e.text, e.text);
    fail(e.loc, fmt::format("unknown function `{}`{}", e.text, hint));
  }
  return it->second(*this, e, args, locs, names);
}

Value Evaluator::eval_method(const Ast& e, const EnvPtr& env) {
  Value self = eval(*e.items[0], env);
  std::vector<Value> args;
  std::vector<Loc> locs;
  std::vector<std::string> names;
  for (const Arg& a : e.args) {
    args.push_back(eval(*a.value, env));
    locs.push_back(a.name.empty() ? a.value->loc : a.name_loc);
    names.push_back(a.name);
  }
  auto it = shape_methods().find(e.text);
  if (it == shape_methods().end()) {
    std::vector<std::string> cands;
    for (const auto& [k, f] : shape_methods()) cands.push_back(k);
    fail(e.loc, fmt::format("unknown method `.{}`{}", e.text, did_you_mean(e.text, cands)));
  }
  if (self.type != VType::Shape)
    fail(e.loc, fmt::format("`.{}` is a method of shapes, got {}", e.text, type_phrase(self)));
  count_shape();
  return it->second(*this, e, self, args, locs, names);
}

Value Evaluator::call_function(const Stmt& fn, const Ast& call, std::vector<Value> args,
                               const std::vector<Loc>& locs, const std::vector<std::string>& names) {
  std::string sig = fmt::format("{}({})", fn.name, fmt::join(fn.params, ", "));
  BoundArgs b = bind(call, fn.name, fn.params, fn.params.size(), args, locs, names, sig);
  if (call_depth_ >= kMaxCallDepth)
    fail(call.loc, fmt::format("calls nested more than {} deep (is `{}` recursive without end?)",
                               kMaxCallDepth, fn.name));
  auto local = std::make_shared<Env>();
  local->parent = globals_;
  for (size_t i = 0; i < fn.params.size(); ++i) local->vars[fn.params[i]] = b[i];
  ++call_depth_;
  Value r = eval(*fn.value, local);
  --call_depth_;
  return r;
}

Value Evaluator::call_lambda(const Value& lambda, std::vector<Value> args, const Loc& at) {
  if (args.size() != 1)
    fail(at, fmt::format("a `{} => ...` function takes 1 argument, got {}", lambda.lambda->text, args.size()));
  if (call_depth_ >= kMaxCallDepth)
    fail(at, fmt::format("calls nested more than {} deep", kMaxCallDepth));
  auto local = std::make_shared<Env>();
  local->parent = lambda.env;
  local->vars[lambda.lambda->text] = std::move(args[0]);
  ++call_depth_;
  Value r = eval(*lambda.lambda->items[0], local);
  --call_depth_;
  return r;
}

// ---- settings -------------------------------------------------------------------------------

namespace {

struct SettingCtx {
  Evaluator& ev;
  const Field& f;
  const EnvPtr& env;
  Value value() const { return ev.eval(*f.value, env); }
  std::string what() const { return fmt::format("`{}`", f.name); }
  float number(float lo, float hi, bool lo_open = false) const {
    float v = ev.want_number(value(), f.value->loc, what());
    if (v < lo || (lo_open && v == lo) || v > hi) {
      std::string range = std::isinf(hi) ? fmt::format("{} {}", lo_open ? ">" : ">=", lo)
                                         : fmt::format("in {}{}, {}]", lo_open ? "(" : "[", lo, hi);
      ev.fail(f.value->loc, fmt::format("{} must be {}, got {}", what(), range, v));
    }
    return v;
  }
  int integer(int lo, int hi) const {
    float v = ev.want_number(value(), f.value->loc, what());
    if (v != std::floor(v)) ev.fail(f.value->loc, fmt::format("{} must be a whole number, got {}", what(), v));
    if (v < lo || v > hi) ev.fail(f.value->loc, fmt::format("{} must be in [{}, {}], got {}", what(), lo, hi, v));
    return static_cast<int>(v);
  }
  vec3 v3() const { return ev.want_vec3(value(), f.value->loc, what()); }
  vec2 v2() const { return ev.want_vec2(value(), f.value->loc, what()); }
  // An enumerated setting: a string, or a bare name such as `planar`.
  std::string choice(const std::vector<std::string>& allowed) const {
    std::string s;
    if (f.value->kind == AstKind::Ident && !env->find(f.value->text)) {
      s = f.value->text;
    } else {
      Value v = value();
      if (v.type != VType::String)
        ev.fail(f.value->loc, fmt::format("{} must be one of \"{}\", got {}", what(),
                                          fmt::join(allowed, "\", \""), type_phrase(v)));
      s = v.str;
    }
    if (std::find(allowed.begin(), allowed.end(), s) == allowed.end())
      ev.fail(f.value->loc, fmt::format("{} must be one of \"{}\", got \"{}\"{}", what(),
                                        fmt::join(allowed, "\", \""), s, did_you_mean(s, allowed)));
    return s;
  }
};

using Handler = std::function<void(const SettingCtx&)>;

}  // namespace

void Evaluator::apply_block(const Stmt& s, const EnvPtr& env) {
  std::vector<std::pair<std::string, Handler>> table;
  const char* block = "";
  RenderSettings& r = scene_.render;
  Camera& cam = scene_.camera;
  Light light;
  Material mat;
  bool light_has_pos = false, light_has_dir = false;
  switch (s.kind) {
    case StmtKind::Render:
      block = "render";
      table = {
          {"width", [&](const SettingCtx& c) { r.width = c.integer(1, kMaxImageSide); }},
          {"height", [&](const SettingCtx& c) { r.height = c.integer(1, kMaxImageSide); }},
          {"epsilon", [&](const SettingCtx& c) { r.epsilon = c.number(0.f, 1.f, true); }},
          {"max_distance", [&](const SettingCtx& c) { r.max_distance = c.number(0.f, 1e9f, true); }},
          {"max_steps", [&](const SettingCtx& c) { r.max_steps = c.integer(1, 1'000'000); }},
          {"relaxation",
           [&](const SettingCtx& c) {
             // "auto" (the default): steps of f / L, L the field's Lipschitz bound.
             const Ast& v = *c.f.value;
             if ((v.kind == AstKind::String || (v.kind == AstKind::Ident && !c.env->find(v.text))) &&
                 v.text == "auto") {
               r.relaxation_auto = true;
               return;
             }
             if (v.kind == AstKind::String)
               c.ev.fail(v.loc, fmt::format("`relaxation` must be \"auto\" or a number in (0, 1], got \"{}\"{}",
                                            v.text, did_you_mean(v.text, {"auto"})));
             r.relaxation = c.number(0.f, 1.f, true);
             r.relaxation_auto = false;
           }},
          {"hit",
           [&](const SettingCtx& c) { r.hit = c.choice({"abs", "positive"}) == "abs" ? HitTest::Abs : HitTest::Positive; }},
          {"normals",
           [&](const SettingCtx& c) {
             std::string v = c.choice({"forward", "central", "tetrahedron", "exact"});
             r.normals = v == "forward" ? NormalMethod::Forward
                         : v == "central" ? NormalMethod::Central
                         : v == "tetrahedron" ? NormalMethod::Tetrahedron
                                              : NormalMethod::Exact;
           }},
          {"normal_h", [&](const SettingCtx& c) { r.normal_h = c.number(0.f, 1.f, true); }},
          {"shadows",
           [&](const SettingCtx& c) {
             std::string v = c.choice({"hard", "soft", "none"});
             r.shadows = v == "hard" ? ShadowMode::Hard : v == "soft" ? ShadowMode::Soft : ShadowMode::None;
           }},
          {"shadow_push", [&](const SettingCtx& c) { r.shadow_push = c.number(0.f, 1e3f); }},
          {"shadow_softness", [&](const SettingCtx& c) { r.shadow_softness = c.number(0.f, 1e4f, true); }},
          {"background",
           [&](const SettingCtx& c) {
             vec3 b = c.v3();
             if (b.x < 0 || b.y < 0 || b.z < 0)
               c.ev.fail(c.f.value->loc, "`background` components must be >= 0");
             r.background = b;
           }},
          {"samples",
           [&](const SettingCtx& c) {
             int n = c.integer(1, 256);
             int side = static_cast<int>(std::lround(std::sqrt(n)));
             if (side * side != n)
               c.ev.fail(c.f.value->loc, fmt::format("`samples` must be a square number (1, 4, 9, 16, ...) "
                                                     "for the stratified grid, got {}", n));
             r.samples = n;
           }},
          {"gamma", [&](const SettingCtx& c) { r.gamma = c.number(0.f, 10.f, true); }},
          {"style",
           [&](const SettingCtx& c) {
             r.style = c.choice({"field", "sign"}) == "field" ? Style2D::Field : Style2D::Sign;
             scene_.style_given = true;
           }},
          {"march",
           [&](const SettingCtx& c) {
             r.march = c.choice({"sphere", "overrelaxed"}) == "sphere" ? MarchMethod::Sphere : MarchMethod::Overrelaxed;
           }},
          {"omega", [&](const SettingCtx& c) { r.omega = c.number(1.f, 2.f, true); }},
          {"ao", [&](const SettingCtx& c) { r.ao = c.number(0.f, 10.f); }},
          {"fog", [&](const SettingCtx& c) { r.fog = c.number(0.f, 1e3f); }},
      };
      break;
    case StmtKind::Camera:
      block = "camera";
      table = {
          {"eye", [&](const SettingCtx& c) { cam.eye = c.v3(); }},
          {"target", [&](const SettingCtx& c) { cam.target = c.v3(); }},
          {"up", [&](const SettingCtx& c) { cam.up = c.v3(); }},
          {"fov", [&](const SettingCtx& c) { cam.fov = c.number(0.f, 3.1f, true); }},
      };
      break;
    case StmtKind::View:
      block = "view";
      table = {
          {"center", [&](const SettingCtx& c) { scene_.view.center = c.v2(); }},
          {"size", [&](const SettingCtx& c) { scene_.view.size = c.number(0.f, 1e9f, true); }},
      };
      break;
    case StmtKind::Light:
      block = "light";
      table = {
          {"position", [&](const SettingCtx& c) { light.position = c.v3(); light_has_pos = true; }},
          {"direction",
           [&](const SettingCtx& c) {
             vec3 d = c.v3();
             if (length(d) == 0.f) c.ev.fail(c.f.value->loc, "`direction` must not be the zero vector");
             light.position = normalize(d);
             light.directional = true;
             light_has_dir = true;
           }},
          {"color", [&](const SettingCtx& c) { light.color = c.v3(); }},
          {"intensity", [&](const SettingCtx& c) { light.intensity = c.number(0.f, 1e6f); }},
      };
      break;
    case StmtKind::Material:
      block = "material";
      mat.name = s.name;
      table = {
          {"color", [&](const SettingCtx& c) { mat.color = c.v3(); }},
          {"ambient", [&](const SettingCtx& c) { mat.ambient = c.number(0.f, 1e3f); }},
          {"diffuse", [&](const SettingCtx& c) { mat.diffuse = c.number(0.f, 1e3f); }},
          {"specular", [&](const SettingCtx& c) { mat.specular = c.number(0.f, 1e3f); }},
          {"shininess", [&](const SettingCtx& c) { mat.shininess = c.number(0.f, 16.f); }},
          {"texture",
           [&](const SettingCtx& c) {
             Value v = c.value();
             if (v.type != VType::Texture)
               c.ev.fail(c.f.value->loc, fmt::format("`texture` must be checker(n), stripes(n) or "
                                                     "image(\"file.png\"), got {}", type_phrase(v)));
             mat.texture = v.texture;
           }},
          {"projection",
           [&](const SettingCtx& c) {
             std::string v = c.choice({"planar", "cylindrical", "spherical", "triplanar"});
             mat.projection = v == "planar" ? Projection::Planar
                              : v == "cylindrical" ? Projection::Cylindrical
                              : v == "spherical" ? Projection::Spherical
                                                 : Projection::Triplanar;
           }},
      };
      break;
    default:
      break;
  }
  std::set<std::string> seen;
  for (const Field& f : s.fields) {
    auto it = std::find_if(table.begin(), table.end(), [&](const auto& e) { return e.first == f.name; });
    if (it == table.end()) {
      std::vector<std::string> names;
      for (const auto& e : table) names.push_back(e.first);
      std::string hint = did_you_mean(f.name, names);
      if (hint.empty()) hint = fmt::format("; the settings are `{}`", fmt::join(names, "`, `"));
      fail(f.loc, fmt::format("unknown setting `{}` in the `{}` block{}", f.name, block, hint));
    }
    if (!seen.insert(f.name).second) fail(f.loc, fmt::format("`{}` is set twice in the `{}` block", f.name, block));
    it->second(SettingCtx{*this, f, env});
  }
  if (s.kind == StmtKind::Render && static_cast<long long>(r.width) * r.height > kMaxImagePixels)
    fail(s.loc, fmt::format("the image of {} x {} pixels is larger than the limit of {} pixels", r.width,
                            r.height, kMaxImagePixels));
  if (s.kind == StmtKind::Light) {
    if (light_has_pos && light_has_dir) fail(s.loc, "a light has a `position` or a `direction`, not both");
    scene_.lights.push_back(light);
  }
  if (s.kind == StmtKind::Material) {
    if (material_ids.count(s.name))
      fail(s.name_loc, fmt::format("the material `{}` is declared twice", s.name));
    int id = static_cast<int>(scene_.materials.size());
    scene_.materials.push_back(mat);
    material_ids[s.name] = id;
    Value v;
    v.type = VType::Material;
    v.material = id;
    v.str = s.name;
    globals_->vars[s.name] = v;
  }
}

namespace {
// A `=>` function bound to a name closes over the scope that holds the name: a cycle of
// shared_ptrs, which would leak the scope and everything in it. Released when a run ends.
struct ReleaseNames {
  Env& globals;
  ~ReleaseNames() { globals.vars.clear(); }
};
}  // namespace

Scene Evaluator::run(const Program& prog) {
  ReleaseNames release{*globals_};
  std::set<StmtKind> once;
  const Stmt* scene_stmt = nullptr;
  auto run_statement = [&](const Stmt& s) {
    switch (s.kind) {
      case StmtKind::Render:
      case StmtKind::Camera:
      case StmtKind::View:
        if (!once.insert(s.kind).second)
          fail(s.loc, fmt::format("a second `{}` block: give every setting in one block",
                                  s.kind == StmtKind::Render ? "render" : s.kind == StmtKind::Camera ? "camera" : "view"));
        apply_block(s, globals_);
        break;
      case StmtKind::Light:
      case StmtKind::Material:
        if (s.kind == StmtKind::Material && (globals_->find(s.name) && !material_ids.count(s.name)))
          fail(s.name_loc, fmt::format("`{}` is already defined", s.name));
        apply_block(s, globals_);
        break;
      case StmtKind::Ambient: {
        if (!once.insert(s.kind).second) fail(s.loc, "`ambient` is given twice");
        Value v = eval(*s.value, globals_);
        float a = want_number(v, s.value->loc, "`ambient`");
        if (a < 0.f || a > 1.f) fail(s.value->loc, fmt::format("`ambient` must be in [0, 1], got {}", a));
        scene_.ambient = a;
        break;
      }
      case StmtKind::Let:
      case StmtKind::Fn: {
        if (globals_->vars.count(s.name)) {
          const char* what = (s.name == "pi" || s.name == "tau" || s.name == "t")
                                 ? "a built-in constant and cannot be redefined"
                                 : "already defined";
          fail(s.name_loc, fmt::format("`{}` is {}", s.name, what));
        }
        if (builtin_functions().count(s.name))
          fail(s.name_loc, fmt::format("`{}` is a built-in function and cannot be redefined", s.name));
        if (s.kind == StmtKind::Let) {
          globals_->vars[s.name] = eval(*s.value, globals_);
        } else {
          std::set<std::string> ps;
          for (size_t i = 0; i < s.params.size(); ++i)
            if (!ps.insert(s.params[i]).second)
              fail(s.param_locs[i], fmt::format("the parameter `{}` is named twice", s.params[i]));
          Value v;
          v.type = VType::Function;
          v.fn = &s;
          v.str = s.name;
          globals_->vars[s.name] = v;
        }
        break;
      }
      case StmtKind::Scene: {
        if (scene_stmt) fail(s.loc, fmt::format("a second `scene = ...;`: the first is at line {}", scene_stmt->loc.line));
        scene_stmt = &s;
        Value v = eval(*s.value, globals_);
        if (v.type != VType::Shape)
          fail(s.value->loc, fmt::format("`scene` must be a shape, got {}", type_phrase(v)));
        check_shape_graph(*this, *v.shape, s.value->loc);
        scene_.shape = v.shape;
        scene_.dim = v.shape->dim;
        break;
      }
    }
  };
  std::unordered_map<std::string, int> defined_at;  // let, fn and material names: their line
  for (const Stmt& s : prog.stmts) {
    if (s.kind == StmtKind::Let || s.kind == StmtKind::Fn || s.kind == StmtKind::Material) {
      auto it = defined_at.find(s.name);
      if (it != defined_at.end())
        fail(s.name_loc, fmt::format("`{}` is already defined at line {}", s.name, it->second));
    }
    try {
      run_statement(s);
    } catch (const TapeTooLarge& e) {
      fail(s.value ? s.value->loc : s.loc, e.what());
    }
    if (s.kind == StmtKind::Let || s.kind == StmtKind::Fn || s.kind == StmtKind::Material)
      defined_at.emplace(s.name, s.name_loc.line);
  }
  if (!scene_stmt) fail(prog.end, "the file has no `scene = ...;` statement: nothing to render");
  return std::move(scene_);
}

// The shape graph shares nodes (a `let` used twice), but lowering walks it as a tree, once
// per use, and recursively. Bound the size of that tree (custom fields weigh their
// expressions) and its depth, so that no scene can make the later passes run out of time or
// stack.
void check_shape_graph(const Evaluator& ev, const Shape& root, const Loc& at) {
  struct Info {
    double size;
    int depth;
  };
  std::unordered_map<const Shape*, Info> memo;
  std::unordered_set<const Expr*> seen_exprs;
  auto expr_size = [&](const Expr* e0) {
    double n = 0;
    std::vector<const Expr*> todo{e0};
    while (!todo.empty()) {
      const Expr* e = todo.back();
      todo.pop_back();
      if (!e || !seen_exprs.insert(e).second) continue;
      ++n;
      todo.insert(todo.end(), {e->a.get(), e->b.get(), e->c.get()});
    }
    return n;
  };
  std::vector<std::pair<const Shape*, bool>> stack{{&root, false}};
  while (!stack.empty()) {
    auto [s, children_done] = stack.back();
    if (memo.count(s)) {
      stack.pop_back();
      continue;
    }
    if (!children_done) {
      stack.back().second = true;
      for (const ShapePtr& c : s->children)
        if (!memo.count(c.get())) stack.push_back({c.get(), false});
      continue;
    }
    stack.pop_back();
    Info info{1, 0};
    for (const Expr* e : {s->expr[0].get(), s->expr[1].get(), s->expr[2].get()}) info.size += expr_size(e);
    for (const ShapePtr& c : s->children) {
      const Info& ci = memo.at(c.get());
      info.size += ci.size;
      info.depth = std::max(info.depth, ci.depth);
    }
    ++info.depth;
    if (info.size > static_cast<double>(kMaxShapeNodes))
      ev.fail(at, fmt::format("the shape is too large: it expands to more than {} nodes (a shape "
                           "used in several places counts once for each use)",
                           kMaxShapeNodes));
    if (info.depth > kMaxShapeDepth)
      ev.fail(at, fmt::format("the shape is nested more than {} levels deep", kMaxShapeDepth));
    memo.emplace(s, info);
  }
}

Scene Evaluator::override_setting(Scene scene, const Stmt& block) {
  scene_ = std::move(scene);
  apply_block(block, globals_);
  return std::move(scene_);
}

Scene Evaluator::run_expression(const Ast& expr) {
  ReleaseNames release{*globals_};
  Value v;
  try {
    v = eval(expr, globals_);
  } catch (const TapeTooLarge& e) {
    fail(expr.loc, e.what());
  }
  if (v.type != VType::Shape) fail(expr.loc, fmt::format("the expression must be a shape, got {}", type_phrase(v)));
  check_shape_graph(*this, *v.shape, expr.loc);
  scene_.shape = v.shape;
  scene_.dim = v.shape->dim;
  return std::move(scene_);
}

}  // namespace lang

// ---- entry points ---------------------------------------------------------------------------

namespace {

template <class F>
LoadResult guarded(const SourceFile& src, F&& body) {
  LoadResult result;
  run_with_big_stack([&] {
    try {
      result.scene = body();
    } catch (const LangError& e) {
      result.error = e.diag;
    } catch (const TapeTooLarge& e) {
      Diagnostic d;
      d.file = src.name();
      d.message = e.what();
      result.error = d;
    }
  });
  return result;
}

}  // namespace

LoadResult load_scene_text(const std::string& name, const std::string& text, const LoadOptions& opts) {
  SourceFile src(name, text);
  return guarded(src, [&] {
    Program prog = parse_program(src);
    lang::Evaluator ev(src, opts);
    return ev.run(prog);
  });
}

LoadResult load_shape_expression(const std::string& expr, const LoadOptions& opts) {
  SourceFile src("<expr>", expr);
  return guarded(src, [&] {
    AstPtr e = parse_expression(src);
    lang::Evaluator ev(src, opts);
    return ev.run_expression(*e);
  });
}

LoadResult load_scene_file(const std::string& path, const LoadOptions& opts) {
  std::string text;
  if (auto err = read_source_file(path, &text)) {
    LoadResult r;
    r.error = *err;
    return r;
  }
  if (text.size() > kMaxSceneBytes) {
    LoadResult r;
    Diagnostic d;
    d.file = path;
    d.message = fmt::format("the scene file is larger than {} MiB", kMaxSceneBytes >> 20);
    r.error = d;
    return r;
  }
  return load_scene_text(path, text, opts);
}

std::optional<Diagnostic> apply_setting(Scene& scene, const std::string& key, const std::string& value) {
  // The override is read as the one-setting block `render { key: value }` (or camera, view:
  // the block the key belongs to), so that it is checked exactly as in a file.
  std::vector<const char*> blocks = {"render", "camera", "view"};
  const bool camera_key = key == "eye" || key == "target" || key == "up" || key == "fov";
  const bool view_key = key == "center" || key == "size";
  if (camera_key || view_key) {
    // (A camera setting on a 2D scene, or a view's on a 3D one, would change nothing.)
    if ((camera_key && scene.dim == 2) || (view_key && scene.dim == 3)) {
      Diagnostic d;
      d.file = "--set";
      d.message = fmt::format("`{}` is a setting of the {} block, for {} scenes; {} is {}D", key,
                              camera_key ? "camera" : "view", camera_key ? "3D" : "2D",
                              scene.source_name.empty() ? std::string("the scene") : scene.source_name, scene.dim);
      d.exit_code = kExitUsage;
      return d;
    }
    blocks = {camera_key ? "camera" : "view"};
  }
  std::optional<Diagnostic> first_error;
  for (const char* block : blocks) {
    std::string text = fmt::format("{} {{ {}: {} }}", block, key, value);
    SourceFile src(fmt::format("--set {}={}", key, value), text);
    LoadResult r = guarded(src, [&] {
      Program prog = parse_program(src);
      if (prog.stmts.size() != 1 || prog.stmts[0].fields.size() != 1)
        src.fail(1, 1, 1, fmt::format("`--set {}={}` must be one setting", key, value));
      lang::Evaluator ev(src, {});
      return ev.override_setting(scene, prog.stmts[0]);
    });
    if (r.scene) {
      scene = std::move(*r.scene);
      return std::nullopt;
    }
    if (r.error->message.rfind("unknown setting", 0) != 0) return r.error;
  }
  Diagnostic d;
  d.file = "--set";
  std::vector<std::string> all = {"width", "height", "epsilon", "max_distance", "max_steps", "relaxation", "hit",
                                  "normals", "normal_h", "shadows", "shadow_push", "shadow_softness", "background",
                                  "samples", "gamma", "style", "march", "omega", "ao", "fog", "eye", "target", "up", "fov", "center", "size"};
  d.message = fmt::format("unknown setting `{}`{}", key, did_you_mean(key, all));
  d.exit_code = kExitUsage;
  return d;
}

}  // namespace sdfray
