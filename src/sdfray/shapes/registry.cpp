#include "sdfray/shapes/registry.hpp"

#include "sdfray/shapes/primitives.hpp"

namespace sdfray {

int param_width(ParamType t) {
  switch (t) {
    case ParamType::Number: return 1;
    case ParamType::Vec2: return 2;
    case ParamType::Vec3: return 3;
    case ParamType::Vec4: return 4;
    case ParamType::Vec2List: return -1;
  }
  return 1;
}

std::string_view param_type_name(ParamType t) {
  switch (t) {
    case ParamType::Number: return "number";
    case ParamType::Vec2: return "vec2";
    case ParamType::Vec3: return "vec3";
    case ParamType::Vec4: return "vec4";
    case ParamType::Vec2List: return "list of vec2";
  }
  return "?";
}

std::string PrimitiveDef::signature() const {
  std::string s(name);
  s += '(';
  for (size_t i = 0; i < params.size(); ++i) {
    if (i) s += ", ";
    s += params[i].name;
    s += ": ";
    s += param_type_name(params[i].type);
  }
  return s + ')';
}

void append_thesis_primitives(std::vector<PrimitiveDef>& defs) {
  using P = ParamType;
  std::vector<PrimitiveDef> thesis = {
      {"circle", 2, {{"r", P::Number, "radius"}}, true, 1.f, "disc of radius r",
       SDFRAY_PRIM(Circle), [](const float* a) { return Bounds::centered({a[0], a[0], 0}); }},
      {"box", 2, {{"b", P::Vec2, "half-size"}}, true, 1.f, "rectangle of half-size b",
       SDFRAY_PRIM(Box2), [](const float* a) { return Bounds::centered({a[0], a[1], 0}); }},
      {"segment", 2, {{"a", P::Vec2, "end point"}, {"b", P::Vec2, "end point"}}, true, 1.f,
       "line segment from a to b", SDFRAY_PRIM(Segment2),
       [](const float* a) { return Bounds::box(min(vec3{a[0], a[1], 0}, vec3{a[2], a[3], 0}), max(vec3{a[0], a[1], 0}, vec3{a[2], a[3], 0})); }},
      {"sphere", 3, {{"r", P::Number, "radius"}}, true, 1.f, "sphere of radius r",
       SDFRAY_PRIM(Sphere), [](const float* a) { return Bounds::centered(vec3(a[0])); }},
      {"box", 3, {{"b", P::Vec3, "half-size"}}, true, 1.f, "box of half-size b",
       SDFRAY_PRIM(Box3), [](const float* a) { return Bounds::centered({a[0], a[1], a[2]}); }},
      {"plane", 3, {{"n", P::Vec3, "normal"}, {"h", P::Number, "offset", true, {0, 0, 0}}}, true,
       1.f, "half-space dot(p, n) + h < 0", SDFRAY_PRIM(Plane)},
      {"segment", 3, {{"a", P::Vec3, "end point"}, {"b", P::Vec3, "end point"}}, true, 1.f,
       "line segment from a to b", SDFRAY_PRIM(Segment3),
       [](const float* a) { return Bounds::box(min(vec3{a[0], a[1], a[2]}, vec3{a[3], a[4], a[5]}), max(vec3{a[0], a[1], a[2]}, vec3{a[3], a[4], a[5]})); }},
      {"capsule", 3,
       {{"a", P::Vec3, "end point"}, {"b", P::Vec3, "end point"}, {"r", P::Number, "radius"}},
       true, 1.f, "segment from a to b thickened by r", SDFRAY_PRIM(Capsule),
       [](const float* a) { return Bounds::box(min(vec3{a[0], a[1], a[2]}, vec3{a[3], a[4], a[5]}), max(vec3{a[0], a[1], a[2]}, vec3{a[3], a[4], a[5]})).expanded(a[6]); }},
      {"torus", 3, {{"R", P::Number, "major radius"}, {"r", P::Number, "minor radius"}}, true,
       1.f, "torus about the y axis", SDFRAY_PRIM(Torus),
       [](const float* a) { return Bounds::centered({a[0] + a[1], a[1], a[0] + a[1]}); }},
      {"cylinder", 3, {{"r", P::Number, "radius"}}, true, 1.f, "infinite cylinder along y",
       SDFRAY_PRIM(Cylinder), [](const float* a) { return Bounds::box({-a[0], -Bounds::kInf, -a[0]}, {a[0], Bounds::kInf, a[0]}); }},
  };
  defs.insert(defs.end(), thesis.begin(), thesis.end());
}

namespace {

const std::vector<PrimitiveDef>& table() {
  static const std::vector<PrimitiveDef> defs = [] {
    std::vector<PrimitiveDef> d;
    append_thesis_primitives(d);
    append_catalog_primitives_3d(d);
    append_catalog_primitives_2d(d);
    return d;
  }();
  return defs;
}

}  // namespace

std::span<const PrimitiveDef> primitives() { return table(); }

std::vector<const PrimitiveDef*> find_primitives(std::string_view name) {
  std::vector<const PrimitiveDef*> out;
  for (const PrimitiveDef& d : table())
    if (d.name == name) out.push_back(&d);
  return out;
}

}  // namespace sdfray
