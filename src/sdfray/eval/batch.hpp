// Batch evaluation: the tape run over up to kLanes points at once, in structure-of-arrays form.
// Each instruction is one loop over the lanes, which the compiler vectorises; the interpreter's
// dispatch is paid once per instruction instead of once per point. The renderer marches rays in
// packets through this evaluator. Results match the point evaluator bit for bit on the
// arithmetic ops (same float operations in the same order).
#pragma once

#include <cstdlib>
#include <memory>
#include <vector>

#include "sdfray/eval/point.hpp"
#include "sdfray/ir/tape.hpp"

namespace sdfray {

class JitKernel;

class BatchEvaluator {
 public:
  static constexpr int kLanes = 256;
  explicit BatchEvaluator(const Tape& tape);
  // f(x[i], y[i], z[i]) for i < n (n <= kLanes) into out[i].
  void eval(const float* x, const float* y, const float* z, int n, float* out) { run(x, y, z, n, out, false); }
  // The same for 16 * blocks lanes (at most kLanes) read in place, as eval() reads its padded
  // copies: for callers whose arrays already hold the padding (lanes past their count copies
  // of lane 0), and out room for every lane.
  void eval_blocks(const float* x, const float* y, const float* z, int blocks, float* out);
  // The same, with the material at each point in mats[i]: equal to
  // PointEvaluator::eval_material's. Only the instructions a material can reach are followed
  // (the tags and the choices above them), so this costs little more than eval.
  void eval_material(const float* x, const float* y, const float* z, int n, float* out, MaterialSample* mats);
  // Runs eval() with this tape's compiled code (eval/jit.hpp; the same floats) instead of
  // interpreting it; null: interpret. The kernel must outlive the evaluator's use of it.
  void use_kernel(const JitKernel* kernel) { kernel_ = kernel; }

 private:
  // `keep_slots`: leave every instruction's lanes in slots_ (for the materials).
  void run(const float* x, const float* y, const float* z, int n, float* out, bool keep_slots);
  const Tape* tape_;
  const JitKernel* kernel_ = nullptr;
  struct Free {
    void operator()(float* p) const;
  };
  std::unique_ptr<float[], Free> slots_;  // tape size x kLanes, 64-byte aligned
  std::vector<uint32_t> program_;         // indices of the non-constant instructions
  std::vector<uint32_t> material_program_;  // instructions whose material can be set
  std::vector<int32_t> material_slot_;      // per instruction: its row in mats_, or -1 (none)
  std::vector<MaterialSample> mats_;        // material rows x kLanes
  // The tape without its material tags (values_only), its slots and program: for eval()
  // when the tape has tags (value_slots_ null otherwise).
  Tape values_;
  std::unique_ptr<float[], Free> value_slots_;
  std::vector<uint32_t> value_program_;
};

// Runs any tape over up to kLanes points, with one workspace that grows to the longest tape
// seen: for the many short tapes of a pruned field (eval/spatial.hpp), where one
// BatchEvaluator per tape would cost a workspace each. The same arithmetic as BatchEvaluator.
class TapeRunner {
 public:
  static constexpr int kWide = 2 * BatchEvaluator::kLanes;
  void eval(const Tape& tape, const float* x, const float* y, const float* z, int n, float* out);
  // The same for up to kWide points (n <= kWide): one dispatch per instruction and one
  // broadcast per constant for twice the lanes (a sign picture's leaf tile of 16 x 16 in one run).
  void eval_wide(const Tape& tape, const float* x, const float* y, const float* z, int n, float* out);
  void eval_material(const Tape& tape, const float* x, const float* y, const float* z, int n, float* out,
                     MaterialSample* mats);

 private:
  template <int L>
  void run(const Tape& tape, const float* x, const float* y, const float* z, int n, float* out);
  struct Free {
    void operator()(float* p) const { std::free(p); }
  };
  std::unique_ptr<float[], Free> slots_;
  size_t capacity_ = 0;
  std::vector<uint32_t> prog_;
  std::vector<int32_t> slot_;
  std::vector<MaterialSample> mats_;
};

// A tape that is a chain of unions of spheres: the first sphere's distance (dist3), then each
// next one joined to what came before by min, or each by a smooth minimum of one constant
// blend k > 0, and perhaps a final min with a constant (a pruned cell's cap). The cells of
// sphere clouds (molecule.json's, the random spheres of bench/) are such tapes: every
// instruction a dist3, a constant, or a join of the running value (first) and the dist3 just
// before it, the last perhaps a min of the running value and a constant.
struct SphereChain {
  enum Join : uint8_t { kNone, kMin, kSmooth };
  Join join = kNone;  // kNone: not a chain
  bool capped = false;
  float k = 0.f, cap = 0.f;  // the blend (kSmooth), the final min's constant (capped)
  uint32_t first = 0, count = 0;  // the dist3s' instruction indices, in the caller's array
};
// The tape as a chain, its dist3s' indices appended to *dist3 (a chain of kNone, *dist3 as it
// was, when it is not one).
SphereChain sphere_chain(const Tape& tape, std::vector<uint32_t>* dist3);
// The chain's value at n points (n <= BatchEvaluator::kLanes), the tape's floats bit for bit:
// the running value stays in registers from sphere to sphere, where TapeRunner stores and
// loads every instruction's lanes (molecule.json's cells in half the instructions).
// `portable`: the loops that builds without AVX2 and FMA run, instead of the AVX code (for
// tests).
void run_chain(const Tape& tape, const SphereChain& chain, const uint32_t* dist3, const float* x, const float* y,
               const float* z, int n, float* out, bool portable = false);
// Two chains of smooth unions at once, each over its own points, their joins interleaved
// (one chain's joins wait on each other's latency): run_chain's floats for both. Only for
// chains of smooth unions of at most 64 spheres over at most one register of points each
// (16 with AVX-512, 8 with AVX2; never in the portable build): otherwise it returns false and
// computes nothing.
bool run_chain_pair(const Tape& ta, const SphereChain& ca, const float* xa, const float* ya, const float* za, int na,
                    float* outa, const Tape& tb, const SphereChain& cb, const float* xb, const float* yb,
                    const float* zb, int nb, float* outb, const uint32_t* dist3);
// Whether run_chain_pair takes this chain over n points.
bool chain_pairs(const SphereChain& c, int n);

}  // namespace sdfray
