// The Tape: sdfray's one intermediate form. A flat SSA list where instruction i defines value
// i from earlier values; the last instruction is the field's value. Scenes are lowered to it
// (scene/lower.hpp), .vm files load into it, and every evaluator runs it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "sdfray/ir/opcodes.hpp"

namespace sdfray {

struct Instr {
  Op op = Op::Const;
  uint32_t a = 0, b = 0, c = 0;  // argument value indices (as many as the arity)
  float imm = 0.f;               // Const: the value; Material: the material id
};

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

}  // namespace sdfray
