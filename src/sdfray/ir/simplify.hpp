// Tape simplification: the tape specialised to a region, from the choices an interval
// evaluation made there (eval/interval.hpp). A decided min, max, smooth-min or select is
// replaced by the argument it picks, and whatever no longer reaches the output is dropped. At
// every point of the region the simplified tape computes the same float, bit for bit, and the
// same material as the original. Linear in the tape's length.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "sdfray/ir/tape.hpp"

namespace sdfray {

// What each instruction needs inside a box (IntervalEvaluator::choices() holds one per
// instruction); only min, max, smooth-min and select are ever decided.
enum Choice : uint8_t {
  kBoth = 0,   // undecided (and every instruction that is not a choice)
  kFirst = 1,  // min/max/smooth-min: argument a alone; select: the `then` value (argument b)
  kSecond = 2  // min/max/smooth-min: argument b alone; select: the `else` value (argument c)
};

struct SimplifyStats {
  size_t before = 0;   // instructions in
  size_t after = 0;    // instructions out
  size_t decided = 0;  // choice instructions replaced by one argument
};

// A reusable workspace: run() allocates nothing once its buffers have grown to the tape.
class Simplifier {
 public:
  // choices: one per instruction of `in` (IntervalEvaluator::choices()). `out` may not be `in`.
  void run(const Tape& in, const uint8_t* choices, Tape* out, SimplifyStats* stats = nullptr);

 private:
  std::vector<uint32_t> alias_;     // the instruction each value is computed by
  std::vector<uint32_t> renumber_;  // new index of each kept instruction
  std::vector<uint8_t> live_;
};

Tape simplify(const Tape& tape, const std::vector<uint8_t>& choices,
              SimplifyStats* stats = nullptr);

}  // namespace sdfray
