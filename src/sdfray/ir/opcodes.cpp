#include "sdfray/ir/opcodes.hpp"

#include <array>

namespace sdfray {

namespace {
constexpr std::array<OpInfo, kOpCount> kTable = {{
#define SDFRAY_X(name, num, arity, text, rule) {Op::name, arity, text, MaterialRule::rule},
    SDFRAY_OPCODES(SDFRAY_X)
#undef SDFRAY_X
}};

// The table is indexed by opcode number: check that the numbers are dense and in order.
constexpr bool numbers_are_dense() {
  for (int i = 0; i < kOpCount; ++i)
    if (static_cast<int>(kTable[i].op) != i) return false;
  return true;
}
static_assert(numbers_are_dense(), "opcode numbers must be 0..N-1 in table order");
}  // namespace

const OpInfo& op_info(Op op) { return kTable[static_cast<int>(op)]; }

std::optional<Op> op_from_text(std::string_view text) {
  for (const OpInfo& info : kTable)
    if (info.text == text) return info.op;
  return std::nullopt;
}

}  // namespace sdfray
