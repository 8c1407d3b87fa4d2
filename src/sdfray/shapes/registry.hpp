// The catalog's registry: every primitive with its name, dimension, parameters, exactness and
// Lipschitz constant, and its formula instantiated for each number type. The language binds
// calls through it, the docs and tests iterate over it: nothing about a shape is listed twice.
#pragma once

#include <span>
#include <string_view>
#include <vector>

#include "sdfray/ir/builder.hpp"
#include "sdfray/math/bounds.hpp"
#include "sdfray/math/dual.hpp"
#include "sdfray/math/vec.hpp"

namespace sdfray {

// Vec2List: a list of points (`polygon`), flattened as its count followed by the coordinates.
enum class ParamType { Number, Vec2, Vec3, Vec4, Vec2List };
constexpr int kMaxListPoints = 1024;
int param_width(ParamType t);  // floats taken; Vec2List: -1 (variable)
std::string_view param_type_name(ParamType t);

struct ParamSpec {
  std::string_view name;
  ParamType type;
  std::string_view meaning;     // "half-size", "radius"...
  bool has_default = false;
  float default_value[4] = {0, 0, 0, 0};
};

template <class T>
using PrimFn = T (*)(const vec<3, T>&, const float*);

struct PrimitiveDef {
  std::string_view name;
  int dim;  // 2 or 3
  std::vector<ParamSpec> params;
  bool exact;        // true: the exact Euclidean distance; false: a bound
  float lipschitz;   // the constant L with |f(p) - f(q)| <= L |p - q|
  std::string_view summary;
  PrimFn<float> eval_float;
  PrimFn<Dual> eval_dual;
  PrimFn<Sym> eval_sym;
  // Where the shape is (inside or within reach of its surface); null: everywhere.
  Bounds (*bounds)(const float* params) = nullptr;

  template <class T>
  T eval(const vec<3, T>& p, const float* a) const;
  // "box(b: vec3)".
  std::string signature() const;
};

template <>
inline float PrimitiveDef::eval<float>(const vec<3, float>& p, const float* a) const {
  return eval_float(p, a);
}
template <>
inline Dual PrimitiveDef::eval<Dual>(const vec<3, Dual>& p, const float* a) const {
  return eval_dual(p, a);
}
template <>
inline Sym PrimitiveDef::eval<Sym>(const vec<3, Sym>& p, const float* a) const {
  return eval_sym(p, a);
}

// Instantiates a primitive struct's generic formula for every number type.
#define SDFRAY_PRIM(S) &prim::S::f<float>, &prim::S::f<Dual>, &prim::S::f<Sym>

std::span<const PrimitiveDef> primitives();
// The parts of the table: the thesis set (registry.cpp) and the rest of the catalog
// (catalog_3d.cpp, catalog_2d.cpp).
void append_thesis_primitives(std::vector<PrimitiveDef>& defs);
void append_catalog_primitives_3d(std::vector<PrimitiveDef>& defs);
void append_catalog_primitives_2d(std::vector<PrimitiveDef>& defs);
// Every definition of that name (a 2D and a 3D one share `box`, `segment`).
std::vector<const PrimitiveDef*> find_primitives(std::string_view name);

}  // namespace sdfray
