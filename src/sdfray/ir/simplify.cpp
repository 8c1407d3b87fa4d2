#include "sdfray/ir/simplify.hpp"

namespace sdfray {

namespace {
int arity_of(Op op) { return op_arity(op); }

// The argument a decided choice instruction stands for, or `self` when it is undecided.
uint32_t chosen(const Instr& in, uint8_t choice, uint32_t self) {
  switch (in.op) {
    case Op::Min:
    case Op::Max:
    case Op::SmoothMin:
      if (choice == kFirst) return in.a;
      if (choice == kSecond) return in.b;
      return self;
    case Op::Select:
      if (choice == kFirst) return in.b;
      if (choice == kSecond) return in.c;
      return self;
    default:
      return self;
  }
}
}  // namespace

void Simplifier::run(const Tape& in, const uint8_t* choices, Tape* out, SimplifyStats* stats) {
  const size_t n = in.code.size();
  out->dim = in.dim;
  out->code.clear();
  if (n == 0) return;
  alias_.resize(n);
  renumber_.resize(n);
  live_.assign(n, 0);
  const Instr* code = in.code.data();
  size_t decided = 0;

  // Forward: each value's computing instruction, through chains of decided choices.
  for (uint32_t i = 0; i < n; ++i) {
    const uint32_t c = chosen(code[i], choices[i], i);
    decided += c != i;
    alias_[i] = c == i ? i : alias_[c];
  }
  // Backward: what the output needs. A kept instruction reads its arguments' aliases.
  const uint32_t root = alias_[n - 1];
  live_[root] = 1;
  for (uint32_t i = root + 1; i-- > 0;) {
    if (!live_[i]) continue;
    const Instr& ins = code[i];
    const int arity = arity_of(ins.op);
    if (arity >= 1) live_[alias_[ins.a]] = 1;
    if (arity >= 2) live_[alias_[ins.b]] = 1;
    if (arity >= 3) live_[alias_[ins.c]] = 1;
  }
  // Emit in order; the root is the last live instruction, so it stays last.
  out->code.resize(root + 1);
  Instr* emitted = out->code.data();
  uint32_t count = 0;
  for (uint32_t i = 0; i <= root; ++i) {
    if (!live_[i]) continue;
    renumber_[i] = count;
    emitted[count++] = renumbered(code[i], [&](uint32_t arg) { return renumber_[alias_[arg]]; });
  }
  out->code.resize(count);
  if (stats) *stats = SimplifyStats{n, count, decided};
}

Tape simplify(const Tape& tape, const std::vector<uint8_t>& choices, SimplifyStats* stats) {
  Tape out;
  Simplifier s;
  s.run(tape, choices.data(), &out, stats);
  return out;
}

}  // namespace sdfray
