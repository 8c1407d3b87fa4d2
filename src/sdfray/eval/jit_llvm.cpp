// The compiled evaluator's LLVM side (eval/jit_module.hpp): the IR of a tape, the process's
// JIT, and the module's one entry point, sdfray_jit_module(). Built as libsdfray_jit.so beside
// the program and loaded by eval/jit.cpp when a tape is first compiled.
#include <llvm/ExecutionEngine/Orc/JITTargetMachineBuilder.h>
#include <llvm/ExecutionEngine/Orc/LLJIT.h>
#include <llvm/ExecutionEngine/Orc/ThreadSafeModule.h>
#include <llvm/IR/IRBuilder.h>
#include <llvm/IR/Intrinsics.h>
#include <llvm/IR/LLVMContext.h>
#include <llvm/IR/Module.h>
#include <llvm/IR/Verifier.h>
#include <llvm/Support/TargetSelect.h>
#include <llvm/Support/raw_ostream.h>

#include <limits>
#include <memory>
#include <mutex>
#include <string>

#include "sdfray/eval/jit.hpp"
#include "sdfray/eval/jit_module.hpp"
#include "sdfray/math/scalar.hpp"

namespace sdfray {

namespace {

// The interpreter's lanes (sdfray_lanes16, in the program), which the compiled code calls for
// the rarer functions: given by start().
Lanes16 g_lanes16 = nullptr;

// Builds the IR of one tape over one block of 16 lanes, each instruction one vector
// operation (a few for min, max, sign, smooth-min, sin and cos).
class Emitter {
 public:
  static constexpr size_t kLongTape = 400, kChunk = 64;
  Emitter(llvm::LLVMContext& ctx, llvm::Module& m) : ctx_(ctx), m_(m), b_(ctx) {
    f32_ = llvm::Type::getFloatTy(ctx);
    vec_ = llvm::FixedVectorType::get(f32_, JitKernel::kBlock);
    i32v_ = llvm::FixedVectorType::get(llvm::Type::getInt32Ty(ctx), JitKernel::kBlock);
  }

  // `with_slots`: the function takes two more arguments, a slot array and its stride, and
  // stores every non-constant instruction's lanes at slots[index * stride + lane].
  llvm::Function* emit(const Tape& tape, const std::string& name, bool with_slots) {
    llvm::Type* ptr = llvm::PointerType::getUnqual(f32_);
    llvm::Type* i64 = llvm::Type::getInt64Ty(ctx_);
    std::vector<llvm::Type*> params{ptr, ptr, ptr, ptr, i64};
    if (with_slots) params.insert(params.end(), {ptr, i64});
    auto* fty = llvm::FunctionType::get(llvm::Type::getVoidTy(ctx_), params, false);
    fn_ = llvm::Function::Create(fty, llvm::Function::ExternalLinkage, name, m_);
    fn_->addFnAttr("min-legal-vector-width", "512");
    fn_->addFnAttr("prefer-vector-width", "512");
    fn_->addFnAttr(llvm::Attribute::NoUnwind);
    // Long tapes: LLVM's optimising code generator grows faster than linearly with a basic
    // block's length (scheduling, above all). They are compiled without optimisation, in
    // blocks of kChunk instructions, which keeps compiling linear (about 50 us an instruction).
    const bool long_tape = tape.code.size() > kLongTape;
    if (long_tape || with_slots) {
      fn_->addFnAttr(llvm::Attribute::OptimizeNone);
      fn_->addFnAttr(llvm::Attribute::NoInline);
    }
    llvm::Value* args[7];
    int k = 0;
    for (llvm::Argument& a : fn_->args()) args[k++] = &a;

    // One block of 16 lanes per call (the caller loops): a loop here would let LLVM hoist the
    // constants into registers, and with more of them than registers it spills them all.
    auto* entry = llvm::BasicBlock::Create(ctx_, "entry", fn_);
    b_.SetInsertPoint(entry);
    // Spill slots for the calls out.
    slot_a_ = b_.CreateAlloca(vec_, nullptr, "a");
    slot_b_ = b_.CreateAlloca(vec_, nullptr, "b");
    slot_o_ = b_.CreateAlloca(vec_, nullptr, "o");
    llvm::Value* off = llvm::ConstantInt::get(i64, 0);
    auto load = [&](llvm::Value* base) {
      return b_.CreateAlignedLoad(vec_, vector_at(base, off), llvm::MaybeAlign(4));
    };
    std::vector<llvm::Value*> v(tape.code.size(), nullptr);
    auto store_slot = [&](size_t n) {
      if (!with_slots || tape.code[n].op == Op::Const) return;
      llvm::Value* at = b_.CreateAdd(b_.CreateMul(llvm::ConstantInt::get(i64, n), args[6]), off);
      b_.CreateAlignedStore(v[n], vector_at(args[5], at), llvm::MaybeAlign(4));
    };
    llvm::Value* point[3] = {nullptr, nullptr, nullptr};
    for (size_t n = 0; n < tape.code.size(); ++n) {
      // (At the top, so that no kind of instruction skips it.)
      if (long_tape && n > 0 && n % kChunk == 0) {
        auto* next = llvm::BasicBlock::Create(ctx_, "chunk", fn_);
        b_.CreateBr(next);
        b_.SetInsertPoint(next);
      }
      const Instr& in = tape.code[n];
      const int arity = op_info(in.op).arity;
      llvm::Value* a = arity >= 1 ? v[in.a] : nullptr;
      llvm::Value* bb = arity >= 2 ? v[in.b] : nullptr;
      llvm::Value* c = arity >= 3 ? v[in.c] : nullptr;
      if (in.op == Op::VarX || in.op == Op::VarY || in.op == Op::VarZ) {
        const int axis = static_cast<int>(in.op) - static_cast<int>(Op::VarX);
        if (!point[axis]) point[axis] = load(args[axis]);
        v[n] = point[axis];
        store_slot(n);
        continue;
      }
      if (in.op == Op::Dist3) {  // |p + o| + r, as apply_dist3 rounds it
        llvm::Value* d[3];
        for (int axis = 0; axis < 3; ++axis) {
          if (!point[axis]) point[axis] = load(args[axis]);
          d[axis] = b_.CreateFAdd(point[axis], splat(offset_of(in, axis)));
        }
        llvm::Value* sq = fma(d[0], d[0], fma(d[1], d[1], b_.CreateFMul(d[2], d[2])));
        v[n] = b_.CreateFAdd(intrinsic(llvm::Intrinsic::sqrt, {sq}), splat(in.imm));
        store_slot(n);
        continue;
      }
      v[n] = op(in, a, bb, c);
      store_slot(n);
    }

    llvm::Value* result = v.empty() ? splat(0.f) : v.back();
    b_.CreateAlignedStore(result, vector_at(args[3], off), llvm::MaybeAlign(4));
    b_.CreateRetVoid();
    return fn_;
  }

 private:
  // &base[off] as a pointer to a vector of 16 floats.
  llvm::Value* vector_at(llvm::Value* base, llvm::Value* off) {
    return b_.CreatePointerCast(b_.CreateGEP(f32_, base, off), llvm::PointerType::getUnqual(vec_));
  }
  llvm::Constant* splat(float x) { return llvm::ConstantFP::get(vec_, static_cast<double>(x)); }
  llvm::Value* intrinsic(llvm::Intrinsic::ID id, std::initializer_list<llvm::Value*> args) {
    return b_.CreateIntrinsic(id, {vec_}, llvm::ArrayRef<llvm::Value*>(args.begin(), args.size()));
  }
  llvm::Value* fma(llvm::Value* a, llvm::Value* b, llvm::Value* c) { return intrinsic(llvm::Intrinsic::fma, {a, b, c}); }
  llvm::Value* floor(llvm::Value* a) { return intrinsic(llvm::Intrinsic::floor, {a}); }
  // min and max as scalar.hpp defines them: NaN if either is NaN.
  llvm::Value* min(llvm::Value* a, llvm::Value* b) {
    llvm::Value* m = b_.CreateSelect(b_.CreateFCmpOLT(b, a), b, a);
    return b_.CreateSelect(b_.CreateFCmpUNO(a, b), splat(std::numeric_limits<float>::quiet_NaN()), m);
  }
  llvm::Value* max(llvm::Value* a, llvm::Value* b) {
    llvm::Value* m = b_.CreateSelect(b_.CreateFCmpOGT(b, a), b, a);
    return b_.CreateSelect(b_.CreateFCmpUNO(a, b), splat(std::numeric_limits<float>::quiet_NaN()), m);
  }
  llvm::Value* boolean(llvm::Value* cond) { return b_.CreateSelect(cond, splat(1.f), splat(0.f)); }

  // The interpreter's lanes for `op`, through sdfray_lanes16.
  llvm::Value* call_out(Op op, llvm::Value* a, llvm::Value* b) {
    llvm::Type* ptr = llvm::PointerType::getUnqual(f32_);
    llvm::Type* i32 = llvm::Type::getInt32Ty(ctx_);
    auto* fty = llvm::FunctionType::get(llvm::Type::getVoidTy(ctx_), {i32, ptr, ptr, ptr}, false);
    llvm::Value* callee = b_.CreateIntToPtr(
        llvm::ConstantInt::get(llvm::Type::getInt64Ty(ctx_), reinterpret_cast<uint64_t>(g_lanes16)),
        llvm::PointerType::getUnqual(fty));
    b_.CreateAlignedStore(a, slot_a_, llvm::MaybeAlign(64));
    if (b) b_.CreateAlignedStore(b, slot_b_, llvm::MaybeAlign(64));
    auto cast = [&](llvm::Value* p) { return b_.CreatePointerCast(p, ptr); };
    b_.CreateCall(fty, callee,
                  {llvm::ConstantInt::get(i32, static_cast<uint32_t>(op)), cast(slot_a_), cast(slot_b_), cast(slot_o_)});
    return b_.CreateAlignedLoad(vec_, slot_o_, llvm::MaybeAlign(64));
  }

  // scalar.hpp's sincos_reduced, lane for lane, and the C library (through the interpreter's
  // lanes) for a block with any lane beyond kTrigReduceLimit.
  llvm::Value* trig(Op op, llvm::Value* a) {
    llvm::Value* q = intrinsic(llvm::Intrinsic::nearbyint, {b_.CreateFMul(a, splat(0.636619772367581343f))});
    llvm::Value* nq = b_.CreateFNeg(q);
    llvm::Value* r = fma(nq, splat(1.57079637050628662109375f), a);
    r = fma(nq, splat(-4.37113900018624283e-8f), r);
    r = b_.CreateSelect(b_.CreateFCmpOEQ(q, splat(0.f)), a, r);
    llvm::Value* z = b_.CreateFMul(r, r);
    llvm::Value* sp = fma(fma(splat(-1.9515295891e-4f), z, splat(8.3321608736e-3f)), z, splat(-1.6666654611e-1f));
    llvm::Value* sr = fma(b_.CreateFMul(sp, z), r, r);
    llvm::Value* cp = fma(fma(splat(2.443315711809948e-5f), z, splat(-1.388731625493765e-3f)), z,
                          splat(4.166664568298827e-2f));
    llvm::Value* cr = fma(b_.CreateFMul(cp, z), z, fma(splat(-0.5f), z, splat(1.f)));
    llvm::Value* quadrant = b_.CreateAnd(b_.CreateFPToSI(q, i32v_), llvm::ConstantInt::get(i32v_, 3));
    auto bit = [&](llvm::Value* x, int m) {
      return b_.CreateICmpNE(b_.CreateAnd(x, llvm::ConstantInt::get(i32v_, m)), llvm::ConstantInt::get(i32v_, 0));
    };
    llvm::Value* odd = bit(quadrant, 1);
    llvm::Value* ss = b_.CreateSelect(odd, cr, sr);
    llvm::Value* cc = b_.CreateSelect(odd, sr, cr);
    llvm::Value* res;
    if (op == Op::Sin) {
      res = b_.CreateSelect(bit(quadrant, 2), b_.CreateFNeg(ss), ss);
    } else {
      llvm::Value* q1 = b_.CreateAdd(quadrant, llvm::ConstantInt::get(i32v_, 1));
      res = b_.CreateSelect(bit(q1, 2), b_.CreateFNeg(cc), cc);
    }
    // !(|a| <= limit) in any lane: the whole block again, the interpreter's way.
    llvm::Value* far = b_.CreateFCmpUGT(intrinsic(llvm::Intrinsic::fabs, {a}), splat(kTrigReduceLimit));
    llvm::Value* any = b_.CreateICmpNE(b_.CreateBitCast(far, llvm::Type::getInt16Ty(ctx_)),
                                       llvm::ConstantInt::get(llvm::Type::getInt16Ty(ctx_), 0));
    llvm::BasicBlock* from = b_.GetInsertBlock();
    auto* slow = llvm::BasicBlock::Create(ctx_, "trig_far", fn_);
    auto* join = llvm::BasicBlock::Create(ctx_, "trig_join", fn_);
    b_.CreateCondBr(any, slow, join);
    b_.SetInsertPoint(slow);
    llvm::Value* lib = call_out(op, a, nullptr);
    b_.CreateBr(join);
    llvm::BasicBlock* slow_end = b_.GetInsertBlock();
    b_.SetInsertPoint(join);
    llvm::PHINode* phi = b_.CreatePHI(vec_, 2);
    phi->addIncoming(res, from);
    phi->addIncoming(lib, slow_end);
    return phi;
  }

  llvm::Value* op(const Instr& in, llvm::Value* a, llvm::Value* b, llvm::Value* c) {
    switch (in.op) {
      case Op::Const: return splat(in.imm);
      case Op::VarX:
      case Op::VarY:
      case Op::VarZ: return nullptr;  // loaded by the caller
      case Op::Neg: return b_.CreateFNeg(a);
      case Op::Abs: return intrinsic(llvm::Intrinsic::fabs, {a});
      case Op::Sqrt: return intrinsic(llvm::Intrinsic::sqrt, {a});
      case Op::Square: return b_.CreateFMul(a, a);
      case Op::Sin:
      case Op::Cos: return trig(in.op, a);
      case Op::Tan:
      case Op::Asin:
      case Op::Acos:
      case Op::Atan:
      case Op::Exp:
      case Op::Ln: return call_out(in.op, a, nullptr);
      case Op::Floor: return floor(a);
      case Op::Fract: return b_.CreateFSub(a, floor(a));
      case Op::Sign:
        return b_.CreateSelect(b_.CreateFCmpOGT(a, splat(0.f)), splat(1.f),
                               b_.CreateSelect(b_.CreateFCmpOLT(a, splat(0.f)), splat(-1.f), a));
      case Op::Add: return b_.CreateFAdd(a, b);
      case Op::Sub: return b_.CreateFSub(a, b);
      case Op::Mul: return b_.CreateFMul(a, b);
      case Op::Div: return b_.CreateFDiv(a, b);
      case Op::Min: return min(a, b);
      case Op::Max: return max(a, b);
      case Op::Pow:
      case Op::Atan2: return call_out(in.op, a, b);
      case Op::Mod: return fma(b_.CreateFNeg(b), floor(b_.CreateFDiv(a, b)), a);
      case Op::Less: return boolean(b_.CreateFCmpOLT(a, b));
      case Op::LessEqual: return boolean(b_.CreateFCmpOLE(a, b));
      case Op::Equal: return boolean(b_.CreateFCmpOEQ(a, b));
      case Op::Select: return b_.CreateSelect(b_.CreateFCmpUNE(a, splat(0.f)), b, c);
      case Op::SmoothMin: {
        // scalar.hpp's smooth_min: min(a, b) unless k > 0.
        llvm::Value* m = min(a, b);
        llvm::Value* h = b_.CreateFDiv(max(b_.CreateFSub(c, intrinsic(llvm::Intrinsic::fabs, {b_.CreateFSub(a, b)})), splat(0.f)), c);
        llvm::Value* s = fma(b_.CreateFNeg(b_.CreateFMul(b_.CreateFMul(h, h), c)), splat(0.25f), m);
        return b_.CreateSelect(b_.CreateFCmpOGT(c, splat(0.f)), s, m);
      }
      case Op::Material: return a;
      case Op::MulAdd: return fma(a, b, c);
      case Op::AddImm: return b_.CreateFAdd(a, splat(in.imm));
      case Op::Length3: return intrinsic(llvm::Intrinsic::sqrt, {fma(a, a, fma(b, b, b_.CreateFMul(c, c)))});
      case Op::Dist3: return nullptr;  // by the caller
    }
    return splat(std::numeric_limits<float>::quiet_NaN());
  }

  llvm::LLVMContext& ctx_;
  llvm::Module& m_;
  llvm::IRBuilder<> b_;
  llvm::Type* f32_ = nullptr;
  llvm::FixedVectorType* vec_ = nullptr;
  llvm::FixedVectorType* i32v_ = nullptr;
  llvm::Function* fn_ = nullptr;
  llvm::Value *slot_a_ = nullptr, *slot_b_ = nullptr, *slot_o_ = nullptr;
};

std::string error_text(llvm::Error e) { return llvm::toString(std::move(e)); }

std::once_flag g_init;
bool g_init_ok = false;
std::string g_jit_error;
// One JIT for the process (starting one costs more than compiling a tape), never destroyed: a
// kernel still cached at exit may remove its code after the module's statics are gone.
llvm::orc::LLJIT* g_jit = nullptr;

// LLVM's code generator and the process's JIT, once.
bool start(Lanes16 lanes16, std::string* error) {
  std::call_once(g_init, [&] {
    g_lanes16 = lanes16;
    if (llvm::InitializeNativeTarget() || llvm::InitializeNativeTargetAsmPrinter()) {
      g_jit_error = "LLVM has no code generator for this CPU";
      return;
    }
    auto jtmb = llvm::orc::JITTargetMachineBuilder::detectHost();
    if (!jtmb) {
      g_jit_error = "LLVM does not know this CPU: " + error_text(jtmb.takeError());
      return;
    }
    jtmb->setCodeGenOptLevel(llvm::CodeGenOpt::Less);
    auto jit = llvm::orc::LLJITBuilder().setJITTargetMachineBuilder(std::move(*jtmb)).create();
    if (!jit) {
      g_jit_error = "LLVM's JIT did not start: " + error_text(jit.takeError());
      return;
    }
    g_jit = jit->release();
    g_init_ok = true;
  });
  if (!g_init_ok && error) *error = g_jit_error;
  return g_init_ok;
}

// One module holding the tape's function `name` (the second entry when `slots`), added to the
// JIT under a tracker of its own (in *handle); returns its address, or 0 with *why.
uint64_t add(const Tape& tape, const std::string& name, bool slots, void** handle, std::string* why) {
  auto ctx = std::make_unique<llvm::LLVMContext>();
  auto module = std::make_unique<llvm::Module>("sdfray_tape", *ctx);
  module->setDataLayout(g_jit->getDataLayout());
  module->setTargetTriple(g_jit->getTargetTriple().str());
  {
    Emitter e(*ctx, *module);
    e.emit(tape, name, slots);
  }
  std::string verify;
  llvm::raw_string_ostream os(verify);
  if (llvm::verifyModule(*module, &os)) {
    *why = "the compiled tape is malformed: " + os.str();
    return 0;
  }
  auto tracker = g_jit->getMainJITDylib().createResourceTracker();
  if (auto err = g_jit->addIRModule(tracker, llvm::orc::ThreadSafeModule(std::move(module), std::move(ctx)))) {
    *why = "LLVM did not take the tape: " + error_text(std::move(err));
    return 0;
  }
  auto sym = g_jit->lookup(name);
  if (!sym) {
    *why = "LLVM did not compile the tape: " + error_text(sym.takeError());
    llvm::consumeError(tracker->remove());
    return 0;
  }
  *handle = new llvm::orc::ResourceTrackerSP(std::move(tracker));
  return sym->getAddress();
}

void remove(void* handle) {
  auto* tracker = static_cast<llvm::orc::ResourceTrackerSP*>(handle);
  llvm::consumeError((*tracker)->remove());
  delete tracker;
}

const JitModule kModule{kJitModuleAbi, kOpCount, static_cast<int>(sizeof(Instr)), &start, &add, &remove};

}  // namespace

}  // namespace sdfray

extern "C" __attribute__((visibility("default"))) const sdfray::JitModule* sdfray_jit_module() {
  return &sdfray::kModule;
}
