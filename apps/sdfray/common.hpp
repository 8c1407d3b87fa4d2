// Shared by the subcommands: loading any scene format by its extension, and reporting errors
// with the documented exit codes.
#pragma once

#include <optional>
#include <string>

#include "sdfray/check/lipschitz.hpp"
#include "sdfray/lang/evaluate.hpp"

namespace sdfray::cli {

// Loads a .sdfr, .vm (or .json when supported) file; `-` reads a .sdfr scene from stdin.
LoadResult load_any(const std::string& path, const LoadOptions& opts);
// Prints the diagnostic to stderr and returns its exit code.
int report(const Diagnostic& d);
int report_usage(const std::string& message);
// For options that take a number a scene uses as a float (`--time`): "" when `text` is one
// (decimal, finite, within a float's range), else the complaint (a CLI11 check's contract).
std::string finite_float_check(std::string& text);
// The diagnostic of a field too steep for relaxation "auto" (prepare_marching), at the node
// most responsible, with its source line when the scene's file can be read again.
Diagnostic steep_field(const Scene& scene, const FieldTooSteep& e);
// A 3D scene's camera that gives no view (camera_problem), as a diagnostic (exit 65).
// `loaded`: the camera as the scene's file gave it, before `--set` overrides: when it gave a
// view, the overrides took it away, and the diagnostic names `--set`, not the file.
std::optional<Diagnostic> camera_diagnostic(const Scene& scene, const Camera* loaded = nullptr);

}  // namespace sdfray::cli
