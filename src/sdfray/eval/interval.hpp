// Interval evaluation: the tape run over boxes. For a box X x Y x Z the result encloses the
// float value the point evaluator computes at every point of the box, rounding, contracted
// multiply-adds and the C library's errors included. Along the way each min, max, smooth-min
// and select records which of its arguments can matter inside the box (choices()); the tape
// simplifier (ir/simplify.hpp) uses them to drop the rest. See docs/design.md.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "sdfray/ir/simplify.hpp"
#include "sdfray/ir/tape.hpp"

namespace sdfray {

// A closed interval [lo, hi] of floats, compared as numbers (so -0 and +0 are the same point).
// maybe_nan: the value may also be NaN. lo and hi bound the values that are not NaN; when no
// bound is known (a value that may be NaN only, or anything), they are -inf and +inf.
struct Interval {
  float lo = 0.f, hi = 0.f;
  bool maybe_nan = false;

  static Interval point(float v) {
    if (v != v) return everything();
    return {v, v, false};
  }
  static Interval everything() {
    constexpr float inf = std::numeric_limits<float>::infinity();
    return {-inf, inf, true};
  }
  // v lies in the interval (a NaN v only if maybe_nan).
  bool contains(float v) const { return v != v ? maybe_nan : (lo <= v && v <= hi); }
};

// Interval arithmetic for one opcode (c is only read by ternary ops, b by binary ones).
Interval interval_op(Op op, const Interval& a, const Interval& b, const Interval& c, float imm,
                     const Interval point[3]);

class IntervalEvaluator {
 public:
  explicit IntervalEvaluator(const Tape& tape) : tape_(&tape) {}
  // Evaluates another tape from now on, keeping the workspace (no allocation once it has
  // grown to the longest tape).
  void retarget(const Tape& tape) { tape_ = &tape; }
  // The enclosure of the field over the box x * y * z; fills choices().
  Interval eval(Interval x, Interval y, Interval z);
  // One Choice per instruction of the tape, from the last eval.
  const std::vector<uint8_t>& choices() const { return choices_; }
  // The enclosure of every instruction, from the last eval.
  const std::vector<Interval>& values() const { return slots_; }
  // After eval: decides more choices, from the top down. A value only matters below a
  // ceiling that its users set: min(a, b) takes b wherever a > b.hi, a smooth minimum with
  // blend k wherever a >= b.hi + k, and where a node's value is at or above its own ceiling
  // its users ignore it. So an argument whose enclosure lies above its node's ceiling (by
  // 1.5 k for a smooth minimum, whose blend can lower the value by k / 4) is dropped: the
  // simplified tape still computes the whole tape's float, and its material, at every point
  // of the box. This is what shortens long chains of unions, where the interval of a prefix
  // overlaps everything but only its part near the box can win.
  //
  // `cap` (finite): the output itself only matters below it, as if the tape ended in
  // min(f, cap); the tape then also drops what can only matter at or above the cap.
  void drop_irrelevant(float cap = kNoCap);
  // drop_irrelevant(cap), then the tape simplified over the choices into *out (not the tape
  // evaluated): the same tape as Simplifier::run gives over choices(), in one forward pass,
  // the backward pass's needed instructions serving as its liveness. With a finite cap that
  // the output's enclosure reaches, the tape ends in min(..., cap): over the box it computes
  // min(f, cap) of the whole tape's f, bit for bit (f where f < cap, cap elsewhere).
  void specialise(Tape* out, float cap = kNoCap);
  static constexpr float kNoCap = std::numeric_limits<float>::infinity();

 private:
  const Tape* tape_;
  std::vector<Interval> slots_;
  std::vector<uint8_t> choices_;
  std::vector<float> ceiling_;
  std::vector<uint8_t> live_;
  std::vector<uint32_t> alias_;  // specialise(): each needed value's index in the output
};

// One tape over up to kLanes boxes in one pass: for each box the enclosures and choices
// IntervalEvaluator gives, bit for bit. The commonest opcodes run as branch-free loops over
// the lanes (vectorised), so an instruction costs one dispatch for all the boxes rather than
// one per box; the rest go through interval_op lane by lane. For a cell's children, which
// all start from the cell's tape (eval/spatial.hpp, render/sign_picture.hpp).
class IntervalBatch {
 public:
  static constexpr int kLanes = 8;
  explicit IntervalBatch(const Tape& tape) : tape_(&tape) {}
  void retarget(const Tape& tape) { tape_ = &tape; }
  const Tape& tape() const { return *tape_; }
  // out[k]: the enclosure of the field over the box x[k] * y[k] * z[k], for k < n <= kLanes.
  void eval(const Interval* x, const Interval* y, const Interval* z, int n, Interval* out);
  // For box k of the last eval: IntervalEvaluator::specialise's tape (the ceilings, then the
  // simplified tape) into *out.
  void specialise(int k, Tape* out);
  // The same for every box k < n of the last eval whose outs[k] is not null, in one backward
  // and one forward pass for them all; caps[k] (when caps is given) as IntervalEvaluator's cap.
  void specialise_all(Tape* const* outs, const float* caps = nullptr);
  // For a sign picture, where only whether the field is below 0 matters: specialise_all with
  // floors beside the ceilings. Values below a floor are all alike to the output, as values
  // at or above a ceiling are; the output's floor and ceiling are both 0, min and max pass
  // floors as max and min pass ceilings, and neg turns each into the other. So a side of a
  // max that lies below 0 over the box goes, as a side of a min above 0 does. Each tape g
  // then has, at every point of its box, g < 0 exactly where the whole tape's f < 0, and g
  // NaN exactly where f is (its values may differ otherwise; no cap is appended).
  void specialise_signs(Tape* const* outs);

 private:
  const Tape* tape_;
  int n_ = 0;
  std::vector<float> lo_, hi_;    // instruction i, lane k: [i * kLanes + k]
  std::vector<int32_t> nan_;      // 0 or -1 (all bits)
  std::vector<int32_t> choices_;  // the same layout
  // The ceilings (IntervalEvaluator::drop_irrelevant) of the lanes in `wanted` (a bit each),
  // in one backward pass; live_bits_[i]: the lanes that need instruction i.
  template <bool kSigns>
  void drop_irrelevant(unsigned wanted, const float* caps);
  void specialise_lanes(Tape* const* outs, const float* caps, bool signs);
  Interval lane(uint32_t i, int k) const {
    const size_t j = size_t(i) * kLanes + static_cast<size_t>(k);
    return {lo_[j], hi_[j], nan_[j] != 0};
  }
  std::vector<uint8_t> live_bits_;
  std::vector<float> ceil_, floor_;
  std::vector<int32_t> live_;     // 0 or -1
  std::vector<uint32_t> alias_;
  std::vector<Instr> emit_;
};

// The choice a min/max/smooth-min/select instruction makes over argument enclosures a, b, c
// (kBoth for every other opcode).
uint8_t interval_choice(Op op, const Interval& a, const Interval& b, const Interval& c);

}  // namespace sdfray
