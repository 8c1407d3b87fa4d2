#include "sdfray/ir/builder.hpp"

#include <bit>
#include <cmath>

namespace sdfray {

size_t TapeBuilder::KeyHash::operator()(const Key& k) const {
  size_t h = static_cast<size_t>(k.op);
  for (uint32_t v : {k.a, k.b, k.c, k.imm_bits}) h = h * 0x9E3779B97F4A7C15ull + v + (h >> 29);
  return h;
}

uint32_t TapeBuilder::intern(const Instr& in) {
  int arity = op_info(in.op).arity;
  Key key{in.op, arity >= 1 ? in.a : 0, arity >= 2 ? in.b : 0, arity >= 3 ? in.c : 0,
          std::bit_cast<uint32_t>(in.imm)};
  auto it = index_.find(key);
  if (it != index_.end()) return it->second;
  if (code_.size() >= kMaxInstructions)
    throw TapeTooLarge("the scene compiles to more than 16,777,216 instructions");
  Instr stored{in.op, key.a, key.b, key.c, in.imm};
  code_.push_back(stored);
  uint32_t id = static_cast<uint32_t>(code_.size() - 1);
  index_.emplace(key, id);
  return id;
}

uint32_t TapeBuilder::var(int axis) {
  static constexpr Op kVars[3] = {Op::VarX, Op::VarY, Op::VarZ};
  return intern({kVars[axis]});
}

uint32_t TapeBuilder::constant(float v) {
  if (v == 0.f) v = 0.f;  // one zero: -0 and +0 behave alike in every op but division
  return intern({Op::Const, 0, 0, 0, v});
}

bool TapeBuilder::is_const(uint32_t id, float* v) const {
  if (code_[id].op != Op::Const) return false;
  if (v) *v = code_[id].imm;
  return true;
}

uint32_t TapeBuilder::emit(Op op, uint32_t a, uint32_t b, uint32_t c, float imm) {
  const int arity = op_info(op).arity;
  if (op == Op::Const) return constant(imm);
  if (arity == 0) return intern({op});

  // Fold: an instruction whose arguments are all constants is a constant.
  float ca = 0, cb = 0, cc = 0;
  bool ka = is_const(a, &ca), kb = arity >= 2 && is_const(b, &cb), kc = arity >= 3 && is_const(c, &cc);
  if (op != Op::Material && ka && (arity < 2 || kb) && (arity < 3 || kc))
    return constant(apply_op<float>(op, ca, cb, cc, imm, nullptr));

  // Canonical order for commutative ops: the constant second, else the older value first.
  if (is_commutative(op) && (ka || (!kb && a > b))) {
    std::swap(a, b);
    std::swap(ka, kb);
    std::swap(ca, cb);
  }

  // Identities: exact for every float, NaN and infinities included, except the reassociation
  // of constant additions and multiplications, which may change the last bit.
  switch (op) {
    case Op::Add:
      if (kb && cb == 0.f) return a;
      // (x + c1) + c2 -> x + (c1 + c2): lets translations cancel.
      if (kb && code_[a].op == Op::Add && is_const(code_[a].b, &ca))
        return emit(Op::Add, code_[a].a, constant(ca + cb));
      break;
    case Op::Sub:
      if (kb) return emit(Op::Add, a, constant(-cb));
      break;
    case Op::Mul:
      if (kb && cb == 1.f) return a;
      if (kb && cb == -1.f) return emit(Op::Neg, a);
      if (kb && code_[a].op == Op::Mul && is_const(code_[a].b, &ca))
        return emit(Op::Mul, code_[a].a, constant(ca * cb));
      if (a == b) return emit(Op::Square, a);
      break;
    case Op::Div:
      if (kb && cb == 1.f) return a;
      break;
    case Op::Neg:
      if (code_[a].op == Op::Neg) return code_[a].a;
      break;
    case Op::Abs:
      if (code_[a].op == Op::Abs || code_[a].op == Op::Square) return a;
      if (code_[a].op == Op::Neg) return emit(Op::Abs, code_[a].a);
      break;
    case Op::Square:
      if (code_[a].op == Op::Neg || code_[a].op == Op::Abs) return emit(Op::Square, code_[a].a);
      break;
    case Op::Min:
    case Op::Max:
      if (a == b) return a;
      break;
    case Op::MulAdd:
      if (kc && cc == 0.f) return emit(Op::Mul, a, b);
      if (kb && cb == 1.f) return emit(Op::Add, a, c);
      break;
    case Op::Material:
      // The inner tag is overridden by the outer one.
      if (code_[a].op == Op::Material) return emit(Op::Material, code_[a].a, 0, 0, imm);
      break;
    default:
      break;
  }
  return intern({op, a, b, c, imm});
}

Tape TapeBuilder::finish(uint32_t out, int dim) const {
  // Mark what the output needs, counting each value's users.
  std::vector<uint8_t> live(out + 1, 0);
  std::vector<uint32_t> users(out + 1, 0);
  live[out] = 1;
  for (uint32_t i = out + 1; i-- > 0;) {
    if (!live[i]) continue;
    int arity = op_info(code_[i].op).arity;
    if (arity >= 1) live[code_[i].a] = 1, ++users[code_[i].a];
    if (arity >= 2) live[code_[i].b] = 1, ++users[code_[i].b];
    if (arity >= 3) live[code_[i].c] = 1, ++users[code_[i].c];
  }
  // Fused forms, the same floats with fewer instructions (each costs a dispatch in the
  // interpreter and a pass of the interval evaluator): x + constant as one instruction with
  // the constant as its immediate, and the length of a 3-vector, sqrt(fma(a, a, fma(b, b,
  // square(c)))) as math/vec.hpp's length() writes it, where its parts have no other user.
  std::vector<Instr> code(code_.begin(), code_.begin() + out + 1);
  for (uint32_t i = 0; i <= out; ++i) {
    if (!live[i]) continue;
    Instr& in = code[i];
    if (in.op == Op::Add && code_[in.b].op == Op::Const) {
      in = Instr{Op::AddImm, in.a, 0, 0, code_[in.b].imm};
      continue;
    }
    if (in.op != Op::Sqrt) continue;
    const uint32_t s1 = in.a;
    const Instr& f1 = code_[s1];
    if (f1.op != Op::MulAdd || f1.a != f1.b || users[s1] != 1) continue;
    // (The inner parts may have other users, as the squares of a coordinate shared by two
    // shapes do: they stay for those, and the length computes them again in registers.)
    const uint32_t s2 = f1.c;
    const Instr& f2 = code_[s2];
    if (f2.op != Op::MulAdd || f2.a != f2.b) continue;
    const uint32_t s3 = f2.c;
    if (code_[s3].op != Op::Square) continue;
    in = Instr{Op::Length3, f1.a, f2.a, code_[s3].a, 0.f};
  }
  // Then the distance to a point plus a constant, |p + o| + r (a sphere's field, moved): the
  // length of the point's three coordinates each plus a constant (or the coordinate itself:
  // x + 0 is x, but for a zero's sign, which its square loses), plus r, as one Dist3 where
  // the length has no other user (counted again over the fused code). The moved coordinates
  // may have others (shapes at the same x, say): Dist3 adds its offsets itself.
  std::vector<uint32_t> fused_users(out + 1, 0);
  std::fill(live.begin(), live.end(), uint8_t{0});
  live[out] = 1;
  for (uint32_t i = out + 1; i-- > 0;) {
    if (!live[i]) continue;
    const int arity = op_arity(code[i].op);
    if (arity >= 1) live[code[i].a] = 1, ++fused_users[code[i].a];
    if (arity >= 2) live[code[i].b] = 1, ++fused_users[code[i].b];
    if (arity >= 3) live[code[i].c] = 1, ++fused_users[code[i].c];
  }
  // The offset that value v adds to the coordinate `var`, when v is that coordinate plus a
  // constant (or the coordinate).
  auto offset = [&](uint32_t v, Op var, float* o) {
    if (code[v].op == var) return *o = 0.f, true;
    if (code[v].op != Op::AddImm || code[code[v].a].op != var) return false;
    *o = code[v].imm;
    return true;
  };
  if (dim == 3)
    for (uint32_t i = 0; i <= out; ++i) {
      Instr& in = code[i];
      if (!live[i] || in.op != Op::AddImm) continue;
      const uint32_t l = in.a;
      if (code[l].op != Op::Length3 || fused_users[l] != 1) continue;
      float ox, oy, oz;
      if (!offset(code[l].a, Op::VarX, &ox) || !offset(code[l].b, Op::VarY, &oy) || !offset(code[l].c, Op::VarZ, &oz))
        continue;
      in = dist3_instr(ox, oy, oz, in.imm);
    }
  // What the fused code needs, then the live instructions renumbered in order.
  std::fill(live.begin(), live.end(), uint8_t{0});
  live[out] = 1;
  for (uint32_t i = out + 1; i-- > 0;) {
    if (!live[i]) continue;
    int arity = op_info(code[i].op).arity;
    if (arity >= 1) live[code[i].a] = 1;
    if (arity >= 2) live[code[i].b] = 1;
    if (arity >= 3) live[code[i].c] = 1;
  }
  std::vector<uint32_t> renumber(out + 1, 0);
  Tape tape;
  tape.dim = dim;
  for (uint32_t i = 0; i <= out; ++i) {
    if (!live[i]) continue;
    tape.code.push_back(renumbered(code[i], [&](uint32_t arg) { return renumber[arg]; }));
    renumber[i] = static_cast<uint32_t>(tape.code.size() - 1);
  }
  return tape;
}

Sym sym_op(Op op, const Sym& a, const Sym& b, const Sym& c, float imm) {
  const int arity = op_info(op).arity;
  TapeBuilder* builder = a.b ? a.b : (arity >= 2 && b.b ? b.b : (arity >= 3 ? c.b : nullptr));
  if (!builder) return Sym(apply_op<float>(op, a.c, b.c, c.c, imm, nullptr));
  auto id = [&](const Sym& s) { return s.b ? s.id : builder->constant(s.c); };
  return Sym(builder, builder->emit(op, id(a), arity >= 2 ? id(b) : 0, arity >= 3 ? id(c) : 0, imm));
}

}  // namespace sdfray
