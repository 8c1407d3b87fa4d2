// Helpers shared by the test suites: loading scenes that must load, running the CLI.
#pragma once

#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <string>

#include "sdfray/lang/evaluate.hpp"

namespace sdfray::test {

inline Scene must_load(const std::string& text) {
  LoadResult r = load_scene_text("test.sdfr", text);
  if (!r) ADD_FAILURE() << r.error->format();
  return r ? *r.scene : Scene{};
}

struct RunResult {
  int status = -1;
  std::string out;
};

// Runs a shell command, capturing stdout (and stderr when `merge` is set).
inline RunResult run(const std::string& cmd, bool merge = true) {
  RunResult r;
  std::string full = merge ? cmd + " 2>&1" : cmd;
  FILE* p = popen(full.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  int st = pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

}  // namespace sdfray::test
