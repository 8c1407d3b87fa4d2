// sdfray: the command line. Parses the subcommand and its options, runs it, and maps every
// outcome to the documented exit codes (CLI.md): 0 ok, 64 usage, 65 bad scene or data,
// 66 missing input, 70 internal error, 73 output not writable.
#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <map>

#include "commands.hpp"
#include "sdfray/lang/diagnostic.hpp"
#include "sdfray/util/memory.hpp"

namespace {

std::string version_text() {
#if defined(__AVX512F__)
  const char* simd = "AVX-512";
#elif defined(__AVX2__)
  const char* simd = "AVX2";
#elif defined(__SSE2__)
  const char* simd = "SSE2";
#else
  const char* simd = "scalar";
#endif
  return fmt::format("sdfray {} ({} build, SIMD: {}, backends: cpu)", SDFRAY_VERSION, SDFRAY_BUILD_TYPE, simd);
}

}  // namespace

int main(int argc, char** argv) {
  sdfray::tune_heap_for_rendering();
  CLI::App app{"sdfray: signed distance fields, sphere-traced.\n"};
  app.footer(
      "Exit codes: 0 success; 64 bad usage; 65 error in the scene or its input data; 66 a file is "
      "missing or unreadable; 70 internal error; 73 an output cannot be written.");
  app.require_subcommand(0, 1);
  bool show_version = false;
  app.add_flag("--version", show_version, "Print the version, build type, SIMD width and backends");
  std::map<CLI::App*, std::function<int()>> runners;
  auto sub = [&](const char* name, const char* help, auto add) {
    CLI::App* s = app.add_subcommand(name, help);
    runners[s] = add(*s);
  };

  sub("render", "Sphere-trace a scene to an image", sdfray::cli::add_render);
  sub("eval", "Print the field's distance (and material) at points", sdfray::cli::add_eval);
  sub("check", "Diagnose the field and the tracing settings, and recommend changes", sdfray::cli::add_check);
  sub("dump", "Print what a scene compiles to (--tape or --tree)", sdfray::cli::add_dump);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    // As every other message without a file: `sdfray: error: ...` (docs/cli.md).
    std::fputs(fmt::format("sdfray: error: {}\nRun with --help for more information.\n", e.what()).c_str(), stderr);
    return sdfray::kExitUsage;
  }
  if (show_version) {
    std::puts(version_text().c_str());
    return 0;
  }
  for (auto& [s, run] : runners) {
    if (!s->parsed()) continue;
    try {
      return run();
    } catch (const std::bad_alloc&) {
      std::fputs("sdfray: error: out of memory\n", stderr);
      return sdfray::kExitInternal;
    } catch (const std::exception& e) {
      std::fputs(fmt::format("sdfray: internal error: {}\n", e.what()).c_str(), stderr);
      return sdfray::kExitInternal;
    }
  }
  std::fputs(app.help().c_str(), stdout);
  return sdfray::kExitUsage;
}
