// The compiled evaluator: a tape translated to machine code for the host CPU (through LLVM),
// sixteen lanes per vector, every value kept in registers where they suffice. It computes
// the same floats as BatchEvaluator, bit for bit: the same operations in the same order, no
// fused or reassociated arithmetic beyond the tape's own mul-add, the same sin and cos
// polynomials, and the C library for the rarer functions (called sixteen lanes at a time).
// A second entry also stores every value in the batch evaluator's slots, so that materials
// can be followed through the choices (BatchEvaluator::eval_material).
//
// Built without LLVM, with its module missing, or on a CPU LLVM cannot target, compile()
// returns null and says why; the interpreter then runs the tape. The LLVM side is a module of
// its own, loaded on first use (eval/jit_module.hpp).
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "sdfray/ir/tape.hpp"

namespace sdfray {

class JitKernel {
 public:
  static constexpr int kBlock = 16;  // lanes per vector
  // The tape compiled, or null with the reason in *why. Without `with_slots`, the second
  // entry (run_slots) is left for add_slots().
  static std::unique_ptr<JitKernel> compile(const Tape& tape, std::string* why = nullptr, bool with_slots = true);
  // Compiles the second entry of a kernel compiled without it (`tape` the same tape), while
  // other threads may be running the first. Returns whether run_slots() may now be called.
  bool add_slots(const Tape& tape);
  bool has_slots() const { return fn_slots_.load(std::memory_order_acquire) != nullptr; }
  ~JitKernel();
  JitKernel(const JitKernel&) = delete;
  JitKernel& operator=(const JitKernel&) = delete;

  // f at blocks * 16 points: x, y, z and out hold blocks * 16 floats. Safe to call from any
  // number of threads at once.
  void run(const float* x, const float* y, const float* z, float* out, int blocks) const {
    for (int b = 0; b < blocks; ++b) {
      const int o = b * kBlock;
      fn_(x + o, y + o, z + o, out + o, 1);
    }
  }
  // The same, also storing every non-constant instruction's lanes: instruction i's lanes of
  // block b at slots[i * stride + 16 * b] (the batch evaluator's layout, for its materials).
  void run_slots(const float* x, const float* y, const float* z, float* out, int blocks, float* slots,
                 int64_t stride) const {
    for (int b = 0; b < blocks; ++b) {
      const int o = b * kBlock;
      fn_slots_.load(std::memory_order_relaxed)(x + o, y + o, z + o, out + o, 1, slots + o, stride);
    }
  }
  double compile_seconds() const { return seconds_; }

 private:
  JitKernel() = default;
  using Fn = void (*)(const float*, const float*, const float*, float*, int64_t);
  using FnSlots = void (*)(const float*, const float*, const float*, float*, int64_t, float*, int64_t);
  struct Impl;
  std::unique_ptr<Impl> impl_;
  Fn fn_ = nullptr;
  std::atomic<FnSlots> fn_slots_{nullptr};
  double seconds_ = 0;
};

// Whether this build made the compiled evaluator's module (LLVM found at configure time);
// it says nothing of whether the module loads.
bool jit_configured();
// Whether the compiled evaluator is at hand: its module (libsdfray_jit.so, beside the program
// or where the build put it) loaded. The first call loads it, and with it LLVM (tens of
// milliseconds): ask only when a tape is to be compiled.
bool jit_built();
// Loads the module and starts LLVM (its code generator and the JIT) on a thread of its own,
// so that a later compile() finds them ready; compile() waits for them if they are still
// starting.
void jit_warm_up();

// The interpreter's arithmetic for the opcodes the compiled code calls out for (tan, asin,
// acos, atan, exp, ln, pow, atan2, and sin and cos when a lane is beyond the polynomial's
// range): out[i] = op(a[i], b[i]) for 16 lanes. Defined beside the interpreter (batch.cpp).
extern "C" void sdfray_lanes16(uint32_t op, const float* a, const float* b, float* out);

}  // namespace sdfray
