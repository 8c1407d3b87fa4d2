#include "sdfray/lang/lexer.hpp"

#include <fmt/format.h>

#include <cctype>
#include <cmath>
#include <cstdlib>

namespace sdfray {

namespace {
bool ident_start(char c) { return std::isalpha(static_cast<unsigned char>(c)) || c == '_'; }
bool ident_char(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; }
}  // namespace

std::vector<Token> lex(const SourceFile& src) {
  const std::string& s = src.text();
  std::vector<Token> out;
  size_t i = 0;
  int line = 1, col = 1;
  auto advance = [&](size_t n) {
    for (size_t k = 0; k < n && i < s.size(); ++k, ++i) {
      if (s[i] == '\n') ++line, col = 1;
      else ++col;
    }
  };
  while (i < s.size()) {
    char c = s[i];
    if (c == ' ' || c == '\t' || c == '\r' || c == '\n') {
      advance(1);
      continue;
    }
    if (c == '/' && i + 1 < s.size() && s[i + 1] == '/') {
      while (i < s.size() && s[i] != '\n') advance(1);
      continue;
    }
    if (c == '/' && i + 1 < s.size() && s[i + 1] == '*') {
      int l0 = line, c0 = col;
      advance(2);
      while (i < s.size() && !(s[i] == '*' && i + 1 < s.size() && s[i + 1] == '/')) advance(1);
      if (i >= s.size()) src.fail(l0, c0, 2, "unterminated comment: `/*` has no closing `*/`");
      advance(2);
      continue;
    }
    Token t;
    t.loc = {line, col, 1};
    if (std::isdigit(static_cast<unsigned char>(c)) ||
        (c == '.' && i + 1 < s.size() && std::isdigit(static_cast<unsigned char>(s[i + 1])))) {
      size_t b = i;
      while (i < s.size() && std::isdigit(static_cast<unsigned char>(s[i]))) advance(1);
      if (i < s.size() && s[i] == '.' && !(i + 1 < s.size() && ident_start(s[i + 1]))) {
        advance(1);
        while (i < s.size() && std::isdigit(static_cast<unsigned char>(s[i]))) advance(1);
      }
      if (i < s.size() && (s[i] == 'e' || s[i] == 'E')) {
        size_t j = i + 1;
        if (j < s.size() && (s[j] == '+' || s[j] == '-')) ++j;
        if (j < s.size() && std::isdigit(static_cast<unsigned char>(s[j]))) {
          advance(j - i);
          while (i < s.size() && std::isdigit(static_cast<unsigned char>(s[i]))) advance(1);
        }
      }
      t.kind = Tok::Number;
      t.text = s.substr(b, i - b);
      t.number = std::strtod(t.text.c_str(), nullptr);
      if (i < s.size() && ident_start(s[i])) {
        size_t b2 = i;
        while (b2 < s.size() && ident_char(s[b2])) ++b2;
        std::string suffix = s.substr(i, b2 - i);
        if (suffix == "deg") {
          t.number = t.number * 3.14159265358979323846 / 180.0;
          t.text += suffix;
          advance(3);
        } else {
          src.fail(line, col, static_cast<int>(suffix.size()),
                   fmt::format("unexpected `{}` after the number `{}` (the only unit is `deg`)",
                               suffix, t.text));
        }
      }
      if (!std::isfinite(t.number))
        src.fail(t.loc.line, t.loc.col, static_cast<int>(t.text.size()),
                 fmt::format("the number `{}` is too large", t.text));
      t.loc.length = static_cast<int>(t.text.size());
      out.push_back(std::move(t));
      continue;
    }
    if (ident_start(c)) {
      size_t b = i;
      while (i < s.size() && ident_char(s[i])) advance(1);
      t.kind = Tok::Ident;
      t.text = s.substr(b, i - b);
      t.loc.length = static_cast<int>(t.text.size());
      out.push_back(std::move(t));
      continue;
    }
    if (c == '"') {
      advance(1);
      std::string text;
      while (i < s.size() && s[i] != '"' && s[i] != '\n') {
        text += s[i];
        advance(1);
      }
      if (i >= s.size() || s[i] != '"')
        src.fail(t.loc.line, t.loc.col, 1, "unterminated string: missing the closing `\"`");
      advance(1);
      t.kind = Tok::String;
      t.text = std::move(text);
      t.loc.length = col - t.loc.col;
      out.push_back(std::move(t));
      continue;
    }
    static const char* const kTwo[] = {"=>", "<=", ">=", "==", "!="};
    bool matched = false;
    for (const char* p : kTwo) {
      if (s.compare(i, 2, p) == 0) {
        t.kind = Tok::Punct;
        t.text = std::string(p, 2);  // (assign(p, 2) set off GCC 12's false -Wmaybe-uninitialized)
        t.loc.length = 2;
        advance(2);
        matched = true;
        break;
      }
    }
    if (!matched) {
      static const std::string kOne = "()[]{},:;.=+-*/%|&?!<>";
      if (kOne.find(c) == std::string::npos) {
        std::string shown = (static_cast<unsigned char>(c) < 32 || static_cast<unsigned char>(c) >= 127)
                                ? fmt::format("\\x{:02x}", static_cast<unsigned char>(c))
                                : std::string(1, c);
        src.fail(line, col, 1, fmt::format("unexpected character `{}`{}", shown,
                                           c == '#' ? " (comments start with `//`)" : ""));
      }
      t.kind = Tok::Punct;
      t.text.assign(1, c);
      advance(1);
    }
    out.push_back(std::move(t));
  }
  Token end;
  end.kind = Tok::End;
  end.loc = {line, col, 1};
  out.push_back(end);
  return out;
}

}  // namespace sdfray
