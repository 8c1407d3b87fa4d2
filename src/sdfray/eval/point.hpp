// Point evaluation of a tape in 32-bit floats, with the material of the result followed through
// the min/max choices (the thesis's vec2(d, id)).
#pragma once

#include <vector>

#include "sdfray/ir/tape.hpp"
#include "sdfray/math/vec.hpp"

namespace sdfray {

// The material at a point: the id of the leaf that produced the distance. Inside a smooth blend
// `other` is the id of the other side and `weight` its share of the colour (0..0.5).
struct MaterialSample {
  int id = 0;
  int other = 0;
  float weight = 0.f;
};

class PointEvaluator {
 public:
  explicit PointEvaluator(const Tape& tape) : tape_(&tape) {}
  float eval(vec3 p);
  float eval(float x, float y, float z) { return eval(vec3{x, y, z}); }
  // The distance and the material at p.
  float eval_material(vec3 p, MaterialSample* material);

 private:
  const Tape* tape_;
  std::vector<float> slots_;
  std::vector<MaterialSample> mats_;
};

}  // namespace sdfray
