// The Tape: sdfray's one intermediate form. A flat SSA list where instruction i defines value
// i from earlier values; the last instruction is the field's value. Scenes are lowered to it
// (scene/lower.hpp), .vm files load into it, and every evaluator runs it.
#pragma once

#include <bit>
#include <cstdint>
#include <string>
#include <vector>

#include "sdfray/ir/opcodes.hpp"

namespace sdfray {

struct Instr {
  Op op = Op::Const;
  uint32_t a = 0, b = 0, c = 0;  // argument value indices (as many as the arity); Dist3: its offsets
  float imm = 0.f;               // Const: the value; Material: the material id
};

// Dist3's offset along axis k (has_offsets): the float in its argument field.
inline float offset_of(const Instr& in, int k) { return std::bit_cast<float>(k == 0 ? in.a : k == 1 ? in.b : in.c); }
inline Instr dist3_instr(float ox, float oy, float oz, float imm) {
  return Instr{Op::Dist3, std::bit_cast<uint32_t>(ox), std::bit_cast<uint32_t>(oy), std::bit_cast<uint32_t>(oz), imm};
}
// An instruction over the values of earlier ones (v) and the point: apply_op, with Dist3's
// offsets read from the instruction.
template <class T>
T apply_instr(const Instr& in, const T* v, const T* point) {
  if (in.op == Op::Dist3) return apply_dist3<T>(offset_of(in, 0), offset_of(in, 1), offset_of(in, 2), in.imm, point);
  return apply_op<T>(in.op, v[in.a], v[in.b], v[in.c], in.imm, point);
}
// An instruction with its arguments renumbered by `map` (the argument fields past its arity
// zeroed; Dist3's offsets kept).
template <class Map>
Instr renumbered(const Instr& in, Map map) {
  if (has_offsets(in.op)) return in;
  const int arity = op_arity(in.op);
  return Instr{in.op, arity >= 1 ? map(in.a) : 0u, arity >= 2 ? map(in.b) : 0u, arity >= 3 ? map(in.c) : 0u, in.imm};
}

struct Tape {
  std::vector<Instr> code;
  int dim = 3;  // 2: the field ignores z

  uint32_t output() const { return static_cast<uint32_t>(code.size() - 1); }
  size_t size() const { return code.size(); }
  // One instruction per line, as `_<hex id> <op> <args>`, the .vm notation.
  std::string to_text() const;
  // Number of instructions of each opcode (for tests and `dump --tape` statistics).
  size_t count(Op op) const;
  // The same dimension and instructions, field by field (immediates by their bits).
  bool same_as(const Tape& other) const;
};

// The tape without its material tags, for evaluators that compute the value alone: a tag
// passes its argument's value through, so each user of one reads the argument instead (the
// same floats, with fewer instructions to run). Without tags, or when the result would not
// come last (a tape with instructions the result does not use), the tape as it is.
Tape values_only(const Tape& tape);

// The material every point of the field takes, when the tape's material rules give one
// everywhere (the material evaluators' result is then {id, 0, 0} at every point): each tag
// the same id, say, however the shapes are combined, blended or selected. 0: no material
// anywhere (no tags); -1: materials that differ from point to point, or may.
int uniform_material(const Tape& tape);

}  // namespace sdfray
