#include "sdfray/eval/gradient.hpp"

#include "sdfray/eval/run.hpp"

namespace sdfray {

Dual GradientEvaluator::eval(vec3 p) {
  const Dual point[3] = {Dual::variable(p.x, 0), Dual::variable(p.y, 1), Dual::variable(p.z, 2)};
  return run_tape<Dual>(*tape_, point, slots_);
}

}  // namespace sdfray
