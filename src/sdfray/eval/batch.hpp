// Batch evaluation: the tape run over up to kLanes points at once, in structure-of-arrays form.
// Each instruction is one loop over the lanes, which the compiler vectorises; the interpreter's
// dispatch is paid once per instruction instead of once per point. The renderer marches rays in
// packets through this evaluator. Results match the point evaluator bit for bit on the
// arithmetic ops (same float operations in the same order).
#pragma once

#include <memory>
#include <vector>

#include "sdfray/ir/tape.hpp"

namespace sdfray {

class BatchEvaluator {
 public:
  static constexpr int kLanes = 64;
  explicit BatchEvaluator(const Tape& tape);
  // f(x[i], y[i], z[i]) for i < n (n <= kLanes) into out[i].
  void eval(const float* x, const float* y, const float* z, int n, float* out);

 private:
  const Tape* tape_;
  struct Free {
    void operator()(float* p) const;
  };
  std::unique_ptr<float[], Free> slots_;  // tape size x kLanes, 64-byte aligned
  std::vector<uint32_t> program_;         // indices of the non-constant instructions
};

}  // namespace sdfray
