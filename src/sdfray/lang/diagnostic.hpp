// Diagnostics: an error with its place in the source, formatted as
//   file:line:col: error: message
//      3 | scene = sphre(1);
//        |         ^~~~~
// Every error sdfray reports about user input goes through here. Inside the language's
// passes a Diagnostic travels as a LangError exception; the public entry points
// (lang/evaluate.hpp) catch it and return it as a value.
#pragma once

#include <iosfwd>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace sdfray {

// The documented exit codes (CLI.md).
enum ExitCode : int {
  kExitOk = 0,
  kExitUsage = 64,
  kExitData = 65,
  kExitNoInput = 66,
  kExitInternal = 70,
  kExitCantCreate = 73,
};

struct Diagnostic {
  std::string file;     // "scene.sdfr", "<expr>", "<stdin>"
  int line = 0, col = 0;  // 1-based; 0: no position
  int length = 1;       // columns to underline
  std::string message;
  std::string source_line;  // the text of `line`, for the excerpt
  int exit_code = kExitData;

  std::string format() const;
};

struct LangError : std::runtime_error {
  Diagnostic diag;
  explicit LangError(Diagnostic d) : std::runtime_error(d.message), diag(std::move(d)) {}
};

// The source text of a file, with line lookup for excerpts.
class SourceFile {
 public:
  SourceFile(std::string name, std::string text);
  const std::string& name() const { return name_; }
  const std::string& text() const { return text_; }
  std::string_view line(int n) const;  // 1-based
  [[noreturn]] void fail(int line, int col, int length, std::string message,
                         int exit_code = kExitData) const;

 private:
  std::string name_, text_;
  std::vector<size_t> line_starts_;
};

// Edit distance, for "did you mean".
// Reads a whole file into `text`; a file that cannot be opened gives the diagnostic of every
// loader ("cannot open the file (missing or unreadable)", exit code 66).
std::optional<Diagnostic> read_source_file(const std::string& path, std::string* text);
// The longest input read_source_file reads (a CSG-JSON tree of 200,000 levels is 45 MB): past
// it, a file (or a device that never ends, such as /dev/zero) is an error, not read on.
constexpr size_t kMaxInputBytes = size_t(256) << 20;
// Reads `in` to its end into *text; false, with *text holding what was read, when it holds
// more than `limit` bytes (it stops reading just past the limit).
bool read_bounded(std::istream& in, size_t limit, std::string* text);

int edit_distance(std::string_view a, std::string_view b);
// "; did you mean `x`?" when one candidate is close to `name`, else "".
std::string did_you_mean(std::string_view name, const std::vector<std::string>& candidates);

}  // namespace sdfray
