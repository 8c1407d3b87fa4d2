#include "sdfray/lang/parser.hpp"

#include <fmt/format.h>

#include "sdfray/lang/lexer.hpp"

namespace sdfray {

namespace {

std::string describe(const Token& t, bool lone = false) {
  switch (t.kind) {
    case Tok::Number: return fmt::format("the number `{}`", t.text);
    case Tok::String: return fmt::format("the string \"{}\"", t.text);
    case Tok::Ident: return fmt::format("`{}`", t.text);
    case Tok::Punct: return fmt::format("`{}`", t.text);
    case Tok::End: return lone ? "the end of the expression" : "the end of the file";
  }
  return "?";
}

class Parser {
 public:
  Parser(const SourceFile& src, bool lone = false) : src_(src), toks_(lex(src)), lone_(lone) {}

  Program program() {
    Program prog;
    while (peek().kind != Tok::End) prog.stmts.push_back(statement());
    prog.end = peek().loc;
    return prog;
  }

  AstPtr lone_expression() {
    AstPtr e = expr();
    if (peek().kind != Tok::End) fail(peek(), fmt::format("expected the end of the expression, got {}", describe(peek(), lone_)));
    return e;
  }

 private:
  const SourceFile& src_;
  std::vector<Token> toks_;
  bool lone_ = false;  // a lone expression (`eval -e`), not a file
  size_t pos_ = 0;
  int nesting_ = 0;

  const Token& peek(size_t k = 0) const { return toks_[std::min(pos_ + k, toks_.size() - 1)]; }
  const Token& next() { return toks_[pos_ < toks_.size() - 1 ? pos_++ : pos_]; }
  bool is(std::string_view punct, size_t k = 0) const {
    return peek(k).kind == Tok::Punct && peek(k).text == punct;
  }
  bool accept(std::string_view punct) {
    if (!is(punct)) return false;
    next();
    return true;
  }
  [[noreturn]] void fail(const Token& t, std::string msg) const {
    src_.fail(t.loc.line, t.loc.col, t.loc.length, std::move(msg));
  }
  [[noreturn]] void fail_at(const Loc& l, std::string msg) const {
    src_.fail(l.line, l.col, l.length, std::move(msg));
  }
  // A missing token is reported where it belongs: just after the previous token when the
  // next one is on a later line (`let r = 1` then `scene = ...` on the next line), else at
  // the next token.
  [[noreturn]] void fail_missing(std::string msg) const {
    const Token& t = peek();
    if (pos_ > 0) {
      const Token& prev = toks_[pos_ - 1];
      if (t.kind == Tok::End || t.loc.line > prev.loc.line)
        src_.fail(prev.loc.line, prev.loc.col + prev.loc.length, 1, std::move(msg));
    }
    fail(t, std::move(msg));
  }
  const Token& expect(std::string_view punct, std::string_view context) {
    if (!is(punct))
      fail_missing(fmt::format("expected `{}` {}, got {}", punct, context, describe(peek(), lone_)));
    return next();
  }
  std::string expect_ident(std::string_view what) {
    if (peek().kind != Tok::Ident) fail(peek(), fmt::format("expected {}, got {}", what, describe(peek(), lone_)));
    return next().text;
  }

  static std::string nesting_message() {
    return fmt::format("expression nested too deeply (more than {} levels): split it into "
                       "parts with `let`", kMaxNesting);
  }

  AstPtr node(AstKind kind, Loc loc) {
    auto n = std::make_unique<Ast>();
    n->kind = kind;
    n->loc = loc;
    return n;
  }
  // Seals a node: computes its depth and enforces the nesting bound.
  AstPtr seal(AstPtr n) {
    int d = 0;
    for (const AstPtr& c : n->items) d = std::max(d, c->depth);
    for (const Arg& a : n->args) d = std::max(d, a.value->depth);
    n->depth = d + 1;
    if (n->depth > kMaxNesting)
      fail_at(n->loc, nesting_message());
    return n;
  }

  Stmt statement() {
    const Token& t = peek();
    if (t.kind != Tok::Ident)
      fail(t, fmt::format("expected a statement (`scene = ...;`, `let`, `fn`, `render`, `camera`, "
                          "`view`, `ambient`, `light` or `material`), got {}",
                          describe(t, lone_)));
    Stmt s;
    s.loc = t.loc;
    const std::string kw = t.text;
    if (kw == "render" || kw == "camera" || kw == "view" || kw == "light") {
      next();
      s.kind = kw == "render" ? StmtKind::Render
               : kw == "camera" ? StmtKind::Camera
               : kw == "view"   ? StmtKind::View
                                : StmtKind::Light;
      s.fields = block(kw);
      accept(";");
      return s;
    }
    if (kw == "material") {
      next();
      s.kind = StmtKind::Material;
      s.name_loc = peek().loc;
      s.name = expect_ident("a material name after `material`");
      s.fields = block("material");
      accept(";");
      return s;
    }
    if (kw == "ambient") {
      next();
      s.kind = StmtKind::Ambient;
      s.value = expr();
      accept(";");
      return s;
    }
    if (kw == "let") {
      next();
      s.kind = StmtKind::Let;
      s.name_loc = peek().loc;
      s.name = expect_ident("a name after `let`");
      expect("=", fmt::format("after `let {}`", s.name));
      s.value = expr();
      expect(";", "after the value of `let`");
      return s;
    }
    if (kw == "fn") {
      next();
      s.kind = StmtKind::Fn;
      s.name_loc = peek().loc;
      s.name = expect_ident("a function name after `fn`");
      expect("(", fmt::format("after `fn {}`", s.name));
      if (!is(")")) {
        do {
          s.param_locs.push_back(peek().loc);
          s.params.push_back(expect_ident("a parameter name"));
        } while (accept(","));
      }
      expect(")", "to close the parameter list");
      expect("=", fmt::format("after the parameters of `{}`", s.name));
      s.value = expr();
      expect(";", "after the body of `fn`");
      return s;
    }
    if (kw == "scene") {
      next();
      s.kind = StmtKind::Scene;
      expect("=", "after `scene`");
      s.value = expr();
      expect(";", "after the scene's shape");
      return s;
    }
    if (is("=", 1) && !did_you_mean(kw, {"scene"}).empty())
      fail(t, fmt::format("unknown statement `{}`; did you mean `scene`?", kw));
    if (is("(", 1))
      fail(t, fmt::format("`{}(...)` on its own is not a statement: write `scene = {}(...);` for "
                          "the shape to render, or `let name = {}(...);` to bind it",
                          kw, kw, kw));
    if (is("=", 1))
      fail(t, fmt::format("`{} = ...` is not a statement: write `let {} = ...;` to bind a name, or "
                          "`scene = ...;` for the shape to render",
                          kw, kw));
    const std::vector<std::string> keywords = {"scene", "let",   "fn",    "render",  "camera",
                                               "view",  "ambient", "light", "material"};
    std::string hint = did_you_mean(kw, keywords);
    if (hint.empty())
      hint = ": a statement starts with `scene`, `let`, `fn`, `render`, `camera`, `view`, "
             "`ambient`, `light` or `material`";
    fail(t, fmt::format("unknown statement `{}`{}", kw, hint));
  }

  std::vector<Field> block(std::string_view what) {
    expect("{", fmt::format("to open the `{}` block", what));
    std::vector<Field> fields;
    while (!is("}")) {
      Field f;
      f.loc = peek().loc;
      f.name = expect_ident(fmt::format("a setting name in the `{}` block", what));
      expect(":", fmt::format("after the setting name `{}`", f.name));
      f.value = expr();
      fields.push_back(std::move(f));
      if (!accept(",")) break;
    }
    if (!is("}"))
      fail_missing(fmt::format("expected `,` or `}}` in the `{}` block, got {}", what, describe(peek(), lone_)));
    next();
    return fields;
  }

  struct NestGuard {
    Parser& p;
    NestGuard(Parser& parser, const Token& at) : p(parser) {
      if (++p.nesting_ > kMaxNesting)
        p.fail(at, nesting_message());
    }
    ~NestGuard() { --p.nesting_; }
  };

  AstPtr expr() {
    NestGuard guard(*this, peek());
    if (peek().kind == Tok::Ident && is("=>", 1)) {
      const Token& name = next();
      next();
      auto n = node(AstKind::Lambda, name.loc);
      n->text = name.text;
      n->items.push_back(expr());
      return seal(std::move(n));
    }
    return ternary();
  }

  AstPtr ternary() {
    AstPtr c = chain("|");
    if (!is("?")) return c;
    Loc loc = next().loc;
    auto n = node(AstKind::Ternary, loc);
    n->items.push_back(std::move(c));
    n->items.push_back(expr());
    expect(":", "between the branches of `?`");
    n->items.push_back(expr());
    return seal(std::move(n));
  }

  // a | b | c and a & b & c are kept as one flat node, so that long unions nest only once.
  AstPtr chain(std::string_view op) {
    AstPtr first = op == "|" ? chain("&") : compare();
    if (!is(op)) return first;
    auto n = node(AstKind::Chain, peek().loc);
    n->text = std::string(op);
    n->items.push_back(std::move(first));
    while (is(op)) {
      next();
      n->items.push_back(op == "|" ? chain("&") : compare());
    }
    return seal(std::move(n));
  }

  AstPtr compare() {
    AstPtr l = additive();
    static const char* const kOps[] = {"<", "<=", ">", ">=", "==", "!="};
    for (const char* op : kOps) {
      if (is(op)) {
        auto n = node(AstKind::Binary, next().loc);
        n->text = std::string(op);  // (`= op` set off GCC 12's false -Wrestrict)
        n->items.push_back(std::move(l));
        n->items.push_back(additive());
        for (const char* op2 : kOps)
          if (is(op2))
            fail(peek(), fmt::format("comparisons do not chain: `a {} b {} c` is not allowed; "
                                     "put parentheses around the first comparison",
                                     op, op2));
        return seal(std::move(n));
      }
    }
    return l;
  }

  AstPtr additive() {
    AstPtr l = term();
    while (is("+") || is("-")) {
      auto n = node(AstKind::Binary, peek().loc);
      n->text = next().text;
      n->items.push_back(std::move(l));
      n->items.push_back(term());
      l = seal(std::move(n));
    }
    return l;
  }

  AstPtr term() {
    AstPtr l = unary();
    while (is("*") || is("/")) {
      auto n = node(AstKind::Binary, peek().loc);
      n->text = next().text;
      n->items.push_back(std::move(l));
      n->items.push_back(unary());
      l = seal(std::move(n));
    }
    return l;
  }

  AstPtr unary() {
    if (is("-") || is("!")) {
      NestGuard guard(*this, peek());
      auto n = node(AstKind::Unary, peek().loc);
      n->text = next().text;
      n->items.push_back(unary());
      return seal(std::move(n));
    }
    return postfix();
  }

  void call_args(std::vector<Arg>& args) {
    // After `(`.
    while (!is(")")) {
      Arg a;
      if (peek().kind == Tok::Ident && is(":", 1)) {
        a.name_loc = peek().loc;
        a.name = next().text;
        next();
      }
      a.value = expr();
      args.push_back(std::move(a));
      if (!accept(",")) break;
    }
    if (!is(")"))
      fail_missing(fmt::format("expected `,` or `)` in the argument list, got {}", describe(peek(), lone_)));
    next();
  }

  AstPtr postfix() {
    AstPtr e = primary();
    while (is(".")) {
      next();
      Loc loc = peek().loc;
      std::string name = expect_ident("a method or component name after `.`");
      if (accept("(")) {
        auto n = node(AstKind::Method, loc);
        n->text = name;
        n->items.push_back(std::move(e));
        call_args(n->args);
        e = seal(std::move(n));
      } else {
        auto n = node(AstKind::Member, loc);
        n->text = name;
        n->items.push_back(std::move(e));
        e = seal(std::move(n));
      }
    }
    return e;
  }

  AstPtr primary() {
    const Token& t = peek();
    switch (t.kind) {
      case Tok::Number: {
        next();
        auto n = node(AstKind::Number, t.loc);
        n->number = t.number;
        return n;
      }
      case Tok::String: {
        next();
        auto n = node(AstKind::String, t.loc);
        n->text = t.text;
        return n;
      }
      case Tok::Ident: {
        next();
        if (accept("(")) {
          auto n = node(AstKind::Call, t.loc);
          n->text = t.text;
          call_args(n->args);
          return seal(std::move(n));
        }
        auto n = node(AstKind::Ident, t.loc);
        n->text = t.text;
        return n;
      }
      case Tok::Punct:
        if (t.text == "(") {
          next();
          AstPtr e = expr();
          expect(")", "to close `(`");
          return e;
        }
        if (t.text == "[") {
          next();
          auto n = node(AstKind::Vector, t.loc);
          while (!is("]")) {
            n->items.push_back(expr());
            if (!accept(",")) break;
          }
          if (!is("]"))
            fail_missing(fmt::format("expected `,` or `]` in the vector, got {}", describe(peek(), lone_)));
          next();
          return seal(std::move(n));
        }
        break;
      case Tok::End:
        break;
    }
    std::string msg = fmt::format("expected an expression, got {}", describe(t, lone_));
    if (t.kind == Tok::End) fail_missing(std::move(msg));
    fail(t, std::move(msg));
  }
};

}  // namespace

Program parse_program(const SourceFile& src) { return Parser(src).program(); }
AstPtr parse_expression(const SourceFile& src) { return Parser(src, true).lone_expression(); }

}  // namespace sdfray
