#include "sdfray/ir/tape.hpp"

#include <fmt/format.h>

#include <bit>
#include <vector>

namespace sdfray {

std::string Tape::to_text() const {
  std::string out;
  for (size_t i = 0; i < code.size(); ++i) {
    const Instr& in = code[i];
    const OpInfo& info = op_info(in.op);
    out += fmt::format("_{:x} {}", i, info.text);
    if (in.op == Op::Const) out += fmt::format(" {:.9g}", in.imm);
    if (info.arity >= 1) out += fmt::format(" _{:x}", in.a);
    if (info.arity >= 2) out += fmt::format(" _{:x}", in.b);
    if (info.arity >= 3) out += fmt::format(" _{:x}", in.c);
    if (in.op == Op::Material) out += fmt::format(" {}", static_cast<int>(in.imm));
    if (in.op == Op::AddImm) out += fmt::format(" {:.9g}", in.imm);
    if (in.op == Op::Dist3)
      out += fmt::format(" {:.9g} {:.9g} {:.9g} {:.9g}", offset_of(in, 0), offset_of(in, 1), offset_of(in, 2), in.imm);
    out += '\n';
  }
  return out;
}

bool Tape::same_as(const Tape& other) const {
  if (dim != other.dim || code.size() != other.code.size()) return false;
  for (size_t i = 0; i < code.size(); ++i) {
    const Instr &x = code[i], &y = other.code[i];
    if (x.op != y.op || x.a != y.a || x.b != y.b || x.c != y.c ||
        std::bit_cast<uint32_t>(x.imm) != std::bit_cast<uint32_t>(y.imm))
      return false;
  }
  return true;
}

Tape values_only(const Tape& tape) {
  if (tape.code.empty() || tape.count(Op::Material) == 0) return tape;
  Tape out;
  out.dim = tape.dim;
  out.code.reserve(tape.code.size() - tape.count(Op::Material));
  thread_local std::vector<uint32_t> at;  // each instruction's value in `out`
  at.resize(tape.code.size());
  for (size_t i = 0; i < tape.code.size(); ++i) {
    const Instr& in = tape.code[i];
    if (in.op == Op::Material) {
      at[i] = at[in.a];
      continue;
    }
    at[i] = static_cast<uint32_t>(out.code.size());
    out.code.push_back(renumbered(in, [&](uint32_t a) { return at[a]; }));
  }
  if (at.back() + 1 != out.code.size()) return tape;
  return out;
}

int uniform_material(const Tape& tape) {
  // Per instruction: the one id its material is at every point (0: none), or kMany. The
  // rules are the evaluators' (MaterialRule): a tag sets its id; a pick, choice or blend
  // between two sides is one id only where both sides are that id (a blend of equal ids
  // blends nothing); `First` takes the first argument's id that is not none.
  constexpr int kMany = -1;
  std::vector<int> one(tape.code.size(), 0);
  for (size_t i = 0; i < tape.code.size(); ++i) {
    const Instr& in = tape.code[i];
    const OpInfo& info = op_info(in.op);
    const int a = info.arity >= 1 ? one[in.a] : 0, b = info.arity >= 2 ? one[in.b] : 0,
              c = info.arity >= 3 ? one[in.c] : 0;
    auto both = [](int u, int v) { return u == v ? u : kMany; };
    switch (info.material) {
      case MaterialRule::Tag:
        one[i] = static_cast<int>(in.imm);
        break;
      case MaterialRule::Pick:
      case MaterialRule::Blend:
        one[i] = both(a, b);
        break;
      case MaterialRule::Choose:
        one[i] = both(b, c);
        break;
      case MaterialRule::First:
        one[i] = a != 0 ? a : b != 0 ? b : c;
        break;
    }
  }
  return tape.code.empty() ? 0 : one.back();
}

size_t Tape::count(Op op) const {
  size_t n = 0;
  for (const Instr& in : code) n += in.op == op;
  return n;
}

}  // namespace sdfray
