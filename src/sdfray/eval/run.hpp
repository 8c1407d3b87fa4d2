// The reference interpreter: one pass over a tape, over any number type. The point evaluator
// (float) and the gradient evaluator (Dual) are this loop; faster evaluators are checked
// against it.
#pragma once

#include <vector>

#include "sdfray/ir/tape.hpp"

namespace sdfray {

template <class T>
T run_tape(const Tape& tape, const T point[3], std::vector<T>& slots) {
  slots.resize(tape.code.size());
  T* v = slots.data();
  const Instr* code = tape.code.data();
  const size_t n = tape.code.size();
  for (size_t i = 0; i < n; ++i) {
    const Instr& in = code[i];
    v[i] = apply_instr<T>(in, v, point);
  }
  return v[n - 1];
}

}  // namespace sdfray
