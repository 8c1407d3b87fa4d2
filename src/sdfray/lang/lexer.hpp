// The lexer: source text -> tokens (numbers with `deg` applied, strings, identifiers,
// punctuation). Comments and white space are dropped.
#pragma once

#include <string>
#include <vector>

#include "sdfray/lang/ast.hpp"
#include "sdfray/lang/diagnostic.hpp"

namespace sdfray {

enum class Tok { Number, String, Ident, Punct, End };

struct Token {
  Tok kind;
  std::string text;  // identifier, string contents, punctuation, or the number as written
  double number = 0;
  Loc loc;
};

std::vector<Token> lex(const SourceFile& src);

}  // namespace sdfray
