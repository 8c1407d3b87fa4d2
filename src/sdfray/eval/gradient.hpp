// The gradient evaluator: forward-mode automatic differentiation over the tape (Dual numbers).
#pragma once

#include <vector>

#include "sdfray/ir/tape.hpp"
#include "sdfray/math/dual.hpp"

namespace sdfray {

class GradientEvaluator {
 public:
  explicit GradientEvaluator(const Tape& tape) : tape_(&tape) {}
  // The value and gradient of the field at p.
  Dual eval(vec3 p);

 private:
  const Tape* tape_;
  std::vector<Dual> slots_;
};

}  // namespace sdfray
