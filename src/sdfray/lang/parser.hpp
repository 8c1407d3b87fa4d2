// The parser: tokens -> syntax tree (lang/ast.hpp), by recursive descent over the grammar of
// docs/language.md. Nesting is bounded (kMaxNesting) so that no input can exhaust the stack.
#pragma once

#include "sdfray/lang/ast.hpp"
#include "sdfray/lang/diagnostic.hpp"

namespace sdfray {

constexpr int kMaxNesting = 256;

Program parse_program(const SourceFile& src);
// A lone expression (`sdfray eval -e`).
AstPtr parse_expression(const SourceFile& src);

}  // namespace sdfray
