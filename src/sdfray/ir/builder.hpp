// TapeBuilder: appends instructions to a tape under construction, folding constants, applying
// a few algebraic identities and merging common subexpressions as it goes (hash-consing), so a
// value is computed once however often the scene names it. finish() removes dead code and fuses x + constant and 3-vector lengths into one instruction each.
// Sym is the number type that records into a builder: running a shape's generic formula over
// Sym lowers it to tape instructions (scene/lower.cpp).
#pragma once

#include <cstdint>
#include <stdexcept>
#include <unordered_map>
#include <vector>

#include "sdfray/ir/tape.hpp"

namespace sdfray {

// Thrown when a scene grows past the instruction bound; the language turns it into a
// diagnostic at the scene statement.
struct TapeTooLarge : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class TapeBuilder {
 public:
  static constexpr size_t kMaxInstructions = size_t(1) << 24;

  uint32_t var(int axis);
  uint32_t constant(float v);
  uint32_t emit(Op op, uint32_t a = 0, uint32_t b = 0, uint32_t c = 0, float imm = 0.f);
  bool is_const(uint32_t id, float* v = nullptr) const;
  const Instr& at(uint32_t id) const { return code_[id]; }
  size_t size() const { return code_.size(); }
  // The tape of everything `out` depends on, in order, ending with `out`.
  Tape finish(uint32_t out, int dim) const;

 private:
  struct Key {
    Op op;
    uint32_t a, b, c;
    uint32_t imm_bits;
    bool operator==(const Key&) const = default;
  };
  struct KeyHash {
    size_t operator()(const Key& k) const;
  };
  uint32_t intern(const Instr& in);
  std::vector<Instr> code_;
  std::unordered_map<Key, uint32_t, KeyHash> index_;
};

// A number that is either a constant not yet in any tape, or a value of a tape being built.
struct Sym {
  TapeBuilder* b = nullptr;
  uint32_t id = 0;
  float c = 0.f;
  Sym() = default;
  Sym(float v) : c(v) {}  // NOLINT: constants promote implicitly, as floats do
  Sym(TapeBuilder* builder, uint32_t value) : b(builder), id(value) {}
  bool is_const() const { return b == nullptr; }
};

Sym sym_op(Op op, const Sym& a, const Sym& b = Sym(), const Sym& c = Sym(), float imm = 0.f);

inline Sym operator+(const Sym& a, const Sym& b) { return sym_op(Op::Add, a, b); }
inline Sym operator-(const Sym& a, const Sym& b) { return sym_op(Op::Sub, a, b); }
inline Sym operator*(const Sym& a, const Sym& b) { return sym_op(Op::Mul, a, b); }
inline Sym operator/(const Sym& a, const Sym& b) { return sym_op(Op::Div, a, b); }
inline Sym operator-(const Sym& a) { return sym_op(Op::Neg, a); }
inline Sym min(const Sym& a, const Sym& b) { return sym_op(Op::Min, a, b); }
inline Sym max(const Sym& a, const Sym& b) { return sym_op(Op::Max, a, b); }
inline Sym abs(const Sym& a) { return sym_op(Op::Abs, a); }
inline Sym sqrt(const Sym& a) { return sym_op(Op::Sqrt, a); }
inline Sym square(const Sym& a) { return sym_op(Op::Square, a); }
inline Sym sin(const Sym& a) { return sym_op(Op::Sin, a); }
inline Sym cos(const Sym& a) { return sym_op(Op::Cos, a); }
inline Sym tan(const Sym& a) { return sym_op(Op::Tan, a); }
inline Sym asin(const Sym& a) { return sym_op(Op::Asin, a); }
inline Sym acos(const Sym& a) { return sym_op(Op::Acos, a); }
inline Sym atan(const Sym& a) { return sym_op(Op::Atan, a); }
inline Sym atan2(const Sym& y, const Sym& x) { return sym_op(Op::Atan2, y, x); }
inline Sym exp(const Sym& a) { return sym_op(Op::Exp, a); }
inline Sym log(const Sym& a) { return sym_op(Op::Ln, a); }
inline Sym pow(const Sym& a, const Sym& b) { return sym_op(Op::Pow, a, b); }
inline Sym floor(const Sym& a) { return sym_op(Op::Floor, a); }
inline Sym fract(const Sym& a) { return sym_op(Op::Fract, a); }
inline Sym mod(const Sym& a, const Sym& b) { return sym_op(Op::Mod, a, b); }
inline Sym sign(const Sym& a) { return sym_op(Op::Sign, a); }
inline Sym less(const Sym& a, const Sym& b) { return sym_op(Op::Less, a, b); }
inline Sym less_equal(const Sym& a, const Sym& b) { return sym_op(Op::LessEqual, a, b); }
inline Sym equal(const Sym& a, const Sym& b) { return sym_op(Op::Equal, a, b); }
inline Sym select(const Sym& c, const Sym& a, const Sym& b) { return sym_op(Op::Select, c, a, b); }
inline Sym smooth_min(const Sym& a, const Sym& b, const Sym& k) {
  return sym_op(Op::SmoothMin, a, b, k);
}
inline Sym fma(const Sym& a, const Sym& b, const Sym& c) { return sym_op(Op::MulAdd, a, b, c); }
inline Sym clamp(const Sym& x, const Sym& lo, const Sym& hi) { return min(max(x, lo), hi); }
inline Sym mix(const Sym& a, const Sym& b, const Sym& t) { return a + (b - a) * t; }

}  // namespace sdfray
