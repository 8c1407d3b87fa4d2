// The subcommands: each registers its options on the CLI11 app and runs when chosen.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>

namespace sdfray::cli {

// Each returns the function that runs the subcommand once the command line is parsed.
std::function<int()> add_eval(CLI::App& app);
std::function<int()> add_dump(CLI::App& app);
std::function<int()> add_render(CLI::App& app);
std::function<int()> add_check(CLI::App& app);


}  // namespace sdfray::cli
