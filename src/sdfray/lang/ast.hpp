// The syntax tree of a .sdfr file: what was written, where, with no meaning attached yet
// (lang/evaluate.cpp gives it one). Every node keeps its source position.
#pragma once

#include <algorithm>
#include <memory>
#include <string>
#include <vector>

namespace sdfray {

struct Loc {
  int line = 0, col = 0, length = 1;
};

struct Ast;
using AstPtr = std::unique_ptr<Ast>;

struct Arg {
  std::string name;  // "" when positional
  Loc name_loc;
  AstPtr value;
};

enum class AstKind {
  Number,   // number
  String,   // text
  Ident,    // text
  Vector,   // items: [a, b, c]
  Unary,    // text: "-" or "!", items[0]
  Binary,   // text: operator, items[0], items[1]
  Chain,    // text: "|" or "&", items: the operands of a | b | c (kept flat)
  Ternary,  // items: cond, then, else
  Call,     // text: callee name, args
  Method,   // items[0]: receiver, text: method name, args
  Member,   // items[0]: receiver, text: member (swizzle) name
  Lambda,   // text: parameter name, items[0]: body
};

struct Ast {
  AstKind kind;
  Loc loc;
  double number = 0;
  std::string text;
  std::vector<AstPtr> items;
  std::vector<Arg> args;
  int depth = 1;  // levels of nesting below and including this node
};

struct Field {
  std::string name;
  Loc loc;
  AstPtr value;
};

enum class StmtKind { Render, Camera, View, Ambient, Light, Material, Let, Fn, Scene };

struct Stmt {
  StmtKind kind;
  Loc loc;                   // the keyword
  std::string name;          // material, let and fn names
  Loc name_loc;
  std::vector<Field> fields;  // settings blocks
  std::vector<std::string> params;  // fn
  std::vector<Loc> param_locs;
  AstPtr value;              // ambient, let, fn body, scene
};

struct Program {
  std::vector<Stmt> stmts;
  Loc end;  // the end of the file
};

}  // namespace sdfray
