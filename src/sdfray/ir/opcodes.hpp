// The opcode table: the one list of tape instructions. Every consumer (evaluators, the tape
// builder's folding, the .vm importer, `sdfray dump --tape`) is driven by it. Numbers are
// explicit and stable: never renumber, only append.
//
// X(Name, number, arity, text, material rule)
//   material rule: how the material of a result follows from its arguments
//   (Pick: the argument min/max chose; Tag: set by the instruction; Blend: the dominant side of
//   a smooth blend; Choose: the branch a select took; First: the first argument that has one).
#pragma once

#include <cstdint>
#include <optional>
#include <string_view>

#include "sdfray/math/scalar.hpp"

#define SDFRAY_OPCODES(X)                    \
  X(Const, 0, 0, "const", First)             \
  X(VarX, 1, 0, "var-x", First)              \
  X(VarY, 2, 0, "var-y", First)              \
  X(VarZ, 3, 0, "var-z", First)              \
  X(Neg, 4, 1, "neg", First)                 \
  X(Abs, 5, 1, "abs", First)                 \
  X(Sqrt, 6, 1, "sqrt", First)               \
  X(Square, 7, 1, "square", First)           \
  X(Sin, 8, 1, "sin", First)                 \
  X(Cos, 9, 1, "cos", First)                 \
  X(Tan, 10, 1, "tan", First)                \
  X(Asin, 11, 1, "asin", First)              \
  X(Acos, 12, 1, "acos", First)              \
  X(Atan, 13, 1, "atan", First)              \
  X(Exp, 14, 1, "exp", First)                \
  X(Ln, 15, 1, "ln", First)                  \
  X(Floor, 16, 1, "floor", First)            \
  X(Fract, 17, 1, "fract", First)            \
  X(Sign, 18, 1, "sign", First)              \
  X(Add, 19, 2, "add", First)                \
  X(Sub, 20, 2, "sub", First)                \
  X(Mul, 21, 2, "mul", First)                \
  X(Div, 22, 2, "div", First)                \
  X(Min, 23, 2, "min", Pick)                 \
  X(Max, 24, 2, "max", Pick)                 \
  X(Pow, 25, 2, "pow", First)                \
  X(Atan2, 26, 2, "atan2", First)            \
  X(Mod, 27, 2, "mod", First)                \
  X(Less, 28, 2, "less", First)              \
  X(LessEqual, 29, 2, "less-equal", First)   \
  X(Equal, 30, 2, "equal", First)            \
  X(Select, 31, 3, "select", Choose)         \
  X(SmoothMin, 32, 3, "smooth-min", Blend)   \
  X(Material, 33, 1, "material", Tag)        \
  X(MulAdd, 34, 3, "mul-add", First)         \
  X(AddImm, 35, 1, "add-imm", First)         \
  X(Length3, 36, 3, "length3", First)       \
  X(Dist3, 37, 0, "dist3", First)

namespace sdfray {

enum class Op : uint8_t {
#define SDFRAY_X(name, num, arity, text, rule) name = num,
  SDFRAY_OPCODES(SDFRAY_X)
#undef SDFRAY_X
};

enum class MaterialRule : uint8_t { First, Pick, Tag, Blend, Choose };

struct OpInfo {
  Op op;
  int arity;
  std::string_view text;
  MaterialRule material;
};

constexpr int kOpCount = 0
#define SDFRAY_X(name, num, arity, text, rule) +1
    SDFRAY_OPCODES(SDFRAY_X)
#undef SDFRAY_X
    ;

const OpInfo& op_info(Op op);
// op_info(op).arity, inline (for the inner loops of the evaluators and the simplifier).
inline int op_arity(Op op) {
  static constexpr auto table = [] {
    struct T {
      uint8_t arity[256] = {};
    } t;
#define SDFRAY_X(name, num, ar, text, rule) t.arity[num] = ar;
    SDFRAY_OPCODES(SDFRAY_X)
#undef SDFRAY_X
    return t;
  }();
  return table.arity[static_cast<uint8_t>(op)];
}
std::optional<Op> op_from_text(std::string_view text);
inline bool is_commutative(Op op) {
  return op == Op::Add || op == Op::Mul || op == Op::Min || op == Op::Max || op == Op::Equal;
}

// Dist3 (a fused form, TapeBuilder::finish): |p + o| + imm, the distance from the point to -o
// plus a constant, rounded as the instructions it stands for: three x + constant, length3,
// and + imm. It reads the point, as the Var ops do, and has no arguments: the offset o is
// kept in the instruction's argument fields, as float bits (has_offsets; apply_instr in
// ir/tape.hpp reads them).
inline bool has_offsets(Op op) { return op == Op::Dist3; }
template <class T>
SDFRAY_HD T apply_dist3(float ox, float oy, float oz, float imm, const T* point) {
  const T a = point[0] + T(ox), b = point[1] + T(oy), c = point[2] + T(oz);
  return sqrt(fma(a, a, fma(b, b, square(c)))) + T(imm);
}

// The meaning of every opcode, once, over any number type T (float, Dual, Sym, ...).
// Const reads imm; the Var ops read the point; Material passes its argument through.
template <class T>
SDFRAY_HD T apply_op(Op op, const T& a, const T& b, const T& c, float imm, const T* point) {
  switch (op) {
    case Op::Const: return T(imm);
    case Op::VarX: return point[0];
    case Op::VarY: return point[1];
    case Op::VarZ: return point[2];
    case Op::Neg: return -a;
    case Op::Abs: return abs(a);
    case Op::Sqrt: return sqrt(a);
    case Op::Square: return square(a);
    case Op::Sin: return sin(a);
    case Op::Cos: return cos(a);
    case Op::Tan: return tan(a);
    case Op::Asin: return asin(a);
    case Op::Acos: return acos(a);
    case Op::Atan: return atan(a);
    case Op::Exp: return exp(a);
    case Op::Ln: return log(a);
    case Op::Floor: return floor(a);
    case Op::Fract: return fract(a);
    case Op::Sign: return sign(a);
    case Op::Add: return a + b;
    case Op::Sub: return a - b;
    case Op::Mul: return a * b;
    case Op::Div: return a / b;
    case Op::Min: return min(a, b);
    case Op::Max: return max(a, b);
    case Op::Pow: return pow(a, b);
    case Op::Atan2: return atan2(a, b);
    case Op::Mod: return mod(a, b);
    case Op::Less: return less(a, b);
    case Op::LessEqual: return less_equal(a, b);
    case Op::Equal: return equal(a, b);
    case Op::Select: return select(a, b, c);
    case Op::SmoothMin: return smooth_min(a, b, c);
    case Op::Material: return a;
    case Op::MulAdd: return fma(a, b, c);
    // Fused forms (TapeBuilder::finish): a + imm, and sqrt(a^2 + b^2 + c^2) rounded as the
    // square, two fused multiply-adds and the square root it stands for.
    case Op::AddImm: return a + T(imm);
    case Op::Length3: return sqrt(fma(a, a, fma(b, b, square(c))));
    // The offsets are in the instruction, not here: apply_instr. (NaN, not a wrong distance.)
    case Op::Dist3: return T(__builtin_nanf(""));
  }
  return a;
}

}  // namespace sdfray
