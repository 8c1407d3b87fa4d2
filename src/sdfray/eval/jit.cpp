#include "sdfray/eval/jit.hpp"

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <mutex>
#include <thread>
#include <vector>

#include "sdfray/eval/jit_module.hpp"

#ifndef SDFRAY_HAVE_JIT_MODULE
#define SDFRAY_HAVE_JIT_MODULE 0
#endif
#if SDFRAY_HAVE_JIT_MODULE
#include <dlfcn.h>
#include <unistd.h>
#endif

namespace sdfray {

// Each kernel's code is a module of its own in the process's one JIT, removed with the kernel.
struct JitKernel::Impl {
  void* tracker = nullptr;
  void* slots_tracker = nullptr;
  std::string name;
};

namespace {

std::mutex g_mutex;  // guards every call into the module but start()
std::once_flag g_load_once;
const JitModule* g_module = nullptr;
std::string g_load_error;
std::atomic<unsigned> g_serial{0};

#if SDFRAY_HAVE_JIT_MODULE
// Where the module may be: beside the running program, then where this build put it.
std::vector<std::string> module_paths() {
  std::vector<std::string> paths;
  char exe[4096];
  const ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
  if (n > 0) {
    std::string dir(exe, static_cast<size_t>(n));
    const size_t slash = dir.rfind('/');
    if (slash != std::string::npos) paths.push_back(dir.substr(0, slash + 1) + "libsdfray_jit.so");
  }
  if (paths.empty() || paths[0] != SDFRAY_JIT_MODULE_PATH) paths.emplace_back(SDFRAY_JIT_MODULE_PATH);
  return paths;
}
#endif

// The module, loaded once (g_module, or null with g_load_error).
void load_module() {
  std::call_once(g_load_once, [] {
#if SDFRAY_HAVE_JIT_MODULE
    std::string tried;
    for (const std::string& path : module_paths()) {
      void* lib = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
      if (!lib) {
        const char* e = dlerror();  // (it names the file)
        tried += "\n  " + (e ? std::string(e) : path + ": not loaded");
        continue;
      }
      auto entry = reinterpret_cast<const JitModule* (*)()>(dlsym(lib, "sdfray_jit_module"));
      const JitModule* m = entry ? entry() : nullptr;
      if (m && m->abi == kJitModuleAbi && m->op_count == kOpCount && m->instr_size == static_cast<int>(sizeof(Instr))) {
        g_module = m;
        return;
      }
      tried += "\n  " + path + ": " + (m ? "a module of another build" : "not sdfray's module");
    }
    g_load_error = "the compiled evaluator's module (libsdfray_jit.so) did not load:" + tried;
#else
    g_load_error = "this build has no compiled evaluator (LLVM was not found when it was configured)";
#endif
  });
}

// The module and LLVM started (jit_warm_up may have begun both); null with *why.
const JitModule* started(std::string* why) {
  load_module();
  if (!g_module) {
    *why = g_load_error;
    return nullptr;
  }
  return g_module->start(&sdfray_lanes16, why) ? g_module : nullptr;
}

// The thread of jit_warm_up(), joined at exit before the module's statics (LLVM's among
// them) are destroyed: the join is registered with atexit after the module is loaded, so it
// runs first.
std::thread g_warm_up;
std::once_flag g_warm_up_once;
void join_warm_up() {
  if (g_warm_up.joinable()) g_warm_up.join();
}

}  // namespace

JitKernel::~JitKernel() {
  if (!impl_ || !g_module) return;
  std::lock_guard<std::mutex> lock(g_mutex);
  if (impl_->tracker) g_module->remove(impl_->tracker);
  if (impl_->slots_tracker) g_module->remove(impl_->slots_tracker);
}

bool jit_configured() { return SDFRAY_HAVE_JIT_MODULE != 0; }

bool jit_built() {
  load_module();
  return g_module != nullptr;
}

void jit_warm_up() {
  if (!jit_configured()) return;
  std::call_once(g_warm_up_once, [] {
    // The module here (its statics constructed now), LLVM's start on the thread.
    load_module();
    if (!g_module) return;  // (compile() reports why)
    std::atexit(join_warm_up);
    g_warm_up = std::thread([] {
      std::string ignored;  // (compile() reports it)
      g_module->start(&sdfray_lanes16, &ignored);
    });
  });
}

std::unique_ptr<JitKernel> JitKernel::compile(const Tape& tape, std::string* why, bool with_slots) {
  const auto t0 = std::chrono::steady_clock::now();
  std::string reason;
  auto fail = [&](std::string msg) -> std::unique_ptr<JitKernel> {
    if (why) *why = std::move(msg);
    return nullptr;
  };
  if (tape.code.empty()) return fail("the tape is empty");
  const JitModule* m = started(&reason);
  if (!m) return fail(reason);
  std::unique_ptr<JitKernel> k(new JitKernel());
  {
    std::lock_guard<std::mutex> lock(g_mutex);
    k->impl_ = std::make_unique<Impl>();
    k->impl_->name = "sdfray_tape_" + std::to_string(g_serial.fetch_add(1));
    const uint64_t f = m->add(tape, k->impl_->name, false, &k->impl_->tracker, &reason);
    if (!f) return fail(reason);
    k->fn_ = reinterpret_cast<Fn>(static_cast<uintptr_t>(f));
  }
  if (with_slots && !k->add_slots(tape)) return nullptr;
  k->seconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return k;
}

bool JitKernel::add_slots(const Tape& tape) {
  if (has_slots()) return true;
  if (!g_module) return false;
  const auto t0 = std::chrono::steady_clock::now();
  std::lock_guard<std::mutex> lock(g_mutex);
  if (has_slots()) return true;  // another thread compiled it meanwhile
  std::string reason;
  const uint64_t f = g_module->add(tape, impl_->name + "_slots", true, &impl_->slots_tracker, &reason);
  if (!f) return false;
  fn_slots_.store(reinterpret_cast<FnSlots>(static_cast<uintptr_t>(f)), std::memory_order_release);
  seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return true;
}

}  // namespace sdfray
