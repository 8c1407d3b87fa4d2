// Between the compiled evaluator (eval/jit.hpp, in the core) and its LLVM side
// (eval/jit_llvm.cpp), which is built as a module of its own, libsdfray_jit.so, beside the
// program, and loaded when a tape is first compiled (or jit_warm_up() asks for it). A process
// that never compiles a tape never loads LLVM: its shared library took 60 to 100 ms and about
// 3,000 page faults to load, at every start of the program, however small the work.
#pragma once

#include <cstdint>
#include <string>

#include "sdfray/ir/opcodes.hpp"
#include "sdfray/ir/tape.hpp"

namespace sdfray {

// Changed whenever JitModule changes: a module of another build is refused.
constexpr int kJitModuleAbi = 1;
using Lanes16 = void (*)(uint32_t op, const float* a, const float* b, float* out);

struct JitModule {
  // What the program checks before using the module: this table's version, and the tape's
  // layout as the module was built with it (a module of another build of sdfray, whose
  // opcodes or instructions differ, is refused).
  int abi;
  int op_count;
  int instr_size;
  // Starts LLVM and the process's JIT, once (later calls return the first's outcome); false
  // with the reason in *error. `lanes16`: what the compiled code calls for the rarer functions.
  bool (*start)(Lanes16 lanes16, std::string* error);
  // Compiles `tape` as the function `name` (the second entry, with slots, when `slots`):
  // its address, with in *handle what remove() takes to free its code; 0 with *why.
  uint64_t (*add)(const Tape& tape, const std::string& name, bool slots, void** handle, std::string* why);
  void (*remove)(void* handle);
};

}  // namespace sdfray

// The module's one exported symbol.
extern "C" const sdfray::JitModule* sdfray_jit_module();
