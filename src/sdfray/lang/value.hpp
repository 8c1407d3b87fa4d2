// Internal to the language: the values a program computes and the evaluator's state, shared by
// evaluate.cpp (statements, expressions, settings) and builtins.cpp (functions and methods).
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "sdfray/lang/ast.hpp"
#include "sdfray/lang/diagnostic.hpp"
#include "sdfray/lang/evaluate.hpp"
#include "sdfray/scene/scene.hpp"

namespace sdfray::lang {

// A number: a constant, or (inside `p => ...`) an expression of the point.
struct Num {
  float v = 0.f;
  ExprPtr e;
  bool symbolic() const { return e != nullptr; }
};

struct Env;
using EnvPtr = std::shared_ptr<const Env>;

enum class VType { Number, Vector, List, String, Shape, Material, Function, Lambda, Texture };

struct Value {
  VType type = VType::Number;
  std::vector<Num> nums;    // Number: 1; Vector: 2..4
  std::vector<Value> list;  // List
  std::string str;          // String; Function: its name
  ShapePtr shape;
  int material = 0;
  const Stmt* fn = nullptr;       // Function
  const Ast* lambda = nullptr;    // Lambda
  EnvPtr env;                     // Lambda: the scope it closes over
  Texture texture;

  static Value number(float v) { Value r; r.nums = {Num{v, nullptr}}; return r; }
  static Value num(Num n) { Value r; r.nums = {std::move(n)}; return r; }
  static Value vector(std::vector<Num> c) { Value r; r.type = VType::Vector; r.nums = std::move(c); return r; }
  static Value of_shape(ShapePtr s) { Value r; r.type = VType::Shape; r.shape = std::move(s); return r; }
  bool is_num() const { return type == VType::Number; }
  bool is_vec(int n) const { return type == VType::Vector && static_cast<int>(nums.size()) == n; }
  bool symbolic() const;
};

// "a number", "a vec3", "a 2D shape"...
std::string type_phrase(const Value& v);

struct Env {
  std::unordered_map<std::string, Value> vars;
  EnvPtr parent;
  const Value* find(const std::string& name) const;
  void names(std::vector<std::string>& out) const;
};

class Evaluator;

// A positional-or-named argument list bound to a function's parameter names.
struct BoundArgs {
  std::vector<std::optional<Value>> values;
  std::vector<Loc> locs;
  Loc call;
  bool has(size_t i) const { return i < values.size() && values[i].has_value(); }
  const Value& operator[](size_t i) const { return *values[i]; }
};

using Builtin = std::function<Value(Evaluator&, const Ast& call, const std::vector<Value>& args,
                                    const std::vector<Loc>& locs, const std::vector<std::string>& names)>;

class Evaluator {
 public:
  Evaluator(const SourceFile& src, const LoadOptions& opts);
  Scene run(const Program& prog);
  // Applies one settings statement to an existing scene (render --set).
  Scene override_setting(Scene scene, const Stmt& block);
  Scene run_expression(const Ast& expr);

  // Expressions.
  Value eval(const Ast& e, const EnvPtr& env);
  Value call_function(const Stmt& fn, const Ast& call, std::vector<Value> args,
                      const std::vector<Loc>& locs, const std::vector<std::string>& names);
  Value call_lambda(const Value& lambda, std::vector<Value> args, const Loc& at);

  // Errors.
  [[noreturn]] void fail(const Loc& at, std::string msg, int code = kExitData) const {
    src_.fail(at.line, at.col, at.length, std::move(msg), code);
  }
  // Values.
  float want_number(const Value& v, const Loc& at, const std::string& what) const;
  vec3 want_vec3(const Value& v, const Loc& at, const std::string& what) const;
  vec2 want_vec2(const Value& v, const Loc& at, const std::string& what) const;
  vec4 want_vec4(const Value& v, const Loc& at, const std::string& what) const;
  BoundArgs bind(const Ast& call, std::string_view fname, const std::vector<std::string>& params,
                 size_t required, const std::vector<Value>& args, const std::vector<Loc>& locs,
                 const std::vector<std::string>& names, const std::string& signature) const;
  Num num_op(Op op, const Num& a, const Num& b = {}, const Num& c = {});
  void count_shape();

  Scene& scene() { return scene_; }
  const SourceFile& source() const { return src_; }
  const LoadOptions& options() const { return opts_; }
  std::unordered_map<std::string, int> material_ids;

 private:
  const SourceFile& src_;
  LoadOptions opts_;
  Scene scene_;
  std::shared_ptr<Env> globals_;
  int call_depth_ = 0;
  size_t expr_nodes_ = 0;
  size_t shape_nodes_ = 0;

  Value eval_binary(const Ast& e, const EnvPtr& env);
  Value eval_member(const Ast& e, const EnvPtr& env);
  Value eval_call(const Ast& e, const EnvPtr& env);
  Value eval_method(const Ast& e, const EnvPtr& env);
  void apply_block(const Stmt& s, const EnvPtr& env);
};

using Method = std::function<Value(Evaluator&, const Ast& call, const Value& self,
                                   const std::vector<Value>& args, const std::vector<Loc>& locs,
                                   const std::vector<std::string>& names)>;

// builtins.cpp
const std::map<std::string, Builtin>& builtin_functions();
const std::map<std::string, Method>& shape_methods();

}  // namespace sdfray::lang
