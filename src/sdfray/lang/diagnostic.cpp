#include "sdfray/lang/diagnostic.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace sdfray {

std::string Diagnostic::format() const {
  std::string out;
  if (line > 0)
    out = fmt::format("{}:{}:{}: error: {}\n", file, line, col, message);
  else if (!file.empty())
    out = fmt::format("{}: error: {}\n", file, message);
  else
    out = fmt::format("sdfray: error: {}\n", message);
  if (line > 0 && !source_line.empty()) {
    std::string gutter = fmt::format("{:>5}", line);
    // A very long line (a generated scene) is shown as a window around the caret.
    constexpr int kWindow = 100;
    std::string shown = source_line;
    int c = col, n = std::max(1, length);
    if (static_cast<int>(shown.size()) > kWindow) {
      int begin = std::max(0, std::min(col - 1 - kWindow / 2, static_cast<int>(shown.size()) - kWindow));
      shown = shown.substr(begin, kWindow);
      c -= begin;
      if (begin > 0) shown = "..." + shown, c += 3;
      if (begin + kWindow < static_cast<int>(source_line.size())) shown += "...";
      n = std::max(1, std::min(n, static_cast<int>(shown.size()) - c + 1));
    }
    // Control characters (a NUL would end the message where it is printed) show as `?`, one
    // column each, so the caret stays under its character; so does each byte that is not part
    // of a well-formed UTF-8 character (a binary file, or a window cut through a character),
    // so that the message is text a terminal shows as it is.
    for (char& ch : shown)
      if ((static_cast<unsigned char>(ch) < 0x20 && ch != '\t') || ch == '\x7f') ch = '?';
    for (size_t i = 0; i < shown.size();) {
      const auto byte = [&](size_t k) { return k < shown.size() ? static_cast<unsigned char>(shown[k]) : 0u; };
      const unsigned b = byte(i);
      // The sequence's length by its first byte, and the range of its second (no overlong
      // forms, surrogates or code points past U+10FFFF).
      int len = 0;
      unsigned lo = 0x80, hi = 0xBF;
      if (b < 0x80) len = 1;
      else if (b >= 0xC2 && b <= 0xDF) len = 2;
      else if (b >= 0xE0 && b <= 0xEF) len = 3, lo = b == 0xE0 ? 0xA0 : 0x80, hi = b == 0xED ? 0x9F : 0xBF;
      else if (b >= 0xF0 && b <= 0xF4) len = 4, lo = b == 0xF0 ? 0x90 : 0x80, hi = b == 0xF4 ? 0x8F : 0xBF;
      bool ok = len > 0;
      for (int j = 1; ok && j < len; ++j) {
        const unsigned next = byte(i + static_cast<size_t>(j));
        ok = j == 1 ? next >= lo && next <= hi : (next & 0xC0u) == 0x80u;
      }
      if (!ok) {
        shown[i++] = '?';
        continue;
      }
      i += static_cast<size_t>(len);
    }
    out += fmt::format("{} | {}\n", gutter, shown);
    // Tabs in the line keep their width in the caret line.
    std::string pad;
    for (int i = 0; i + 1 < c && i < static_cast<int>(shown.size()); ++i)
      pad += shown[i] == '\t' ? '\t' : ' ';
    out += fmt::format("{} | {}^{}\n", std::string(gutter.size(), ' '), pad, std::string(n - 1, '~'));
  }
  return out;
}

SourceFile::SourceFile(std::string name, std::string text)
    : name_(std::move(name)), text_(std::move(text)) {
  line_starts_.push_back(0);
  for (size_t i = 0; i < text_.size(); ++i)
    if (text_[i] == '\n') line_starts_.push_back(i + 1);
}

std::string_view SourceFile::line(int n) const {
  if (n < 1 || n > static_cast<int>(line_starts_.size())) return {};
  size_t b = line_starts_[n - 1];
  size_t e = text_.find('\n', b);
  if (e == std::string::npos) e = text_.size();
  std::string_view s(text_.data() + b, e - b);
  if (!s.empty() && s.back() == '\r') s.remove_suffix(1);
  return s;
}

void SourceFile::fail(int line_no, int col, int length, std::string message, int exit_code) const {
  Diagnostic d;
  d.file = name_;
  d.line = line_no;
  d.col = col;
  d.length = length;
  d.message = std::move(message);
  d.source_line = std::string(line(line_no));
  d.exit_code = exit_code;
  throw LangError(std::move(d));
}

int edit_distance(std::string_view a, std::string_view b) {
  // Optimal string alignment distance: insertions, deletions, substitutions and adjacent
  // transpositions each cost one.
  const size_t n = a.size(), m = b.size();
  std::vector<std::vector<int>> d(n + 1, std::vector<int>(m + 1, 0));
  for (size_t i = 0; i <= n; ++i) d[i][0] = static_cast<int>(i);
  for (size_t j = 0; j <= m; ++j) d[0][j] = static_cast<int>(j);
  for (size_t i = 1; i <= n; ++i)
    for (size_t j = 1; j <= m; ++j) {
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1,
                          d[i - 1][j - 1] + (a[i - 1] != b[j - 1] ? 1 : 0)});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1])
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
    }
  return d[n][m];
}

std::string did_you_mean(std::string_view name, const std::vector<std::string>& candidates) {
  const std::string* best = nullptr;
  int best_d = 1 << 30;
  for (const std::string& c : candidates) {
    int d = edit_distance(name, c);
    if (d < best_d || (d == best_d && best && c < *best)) best_d = d, best = &c;
  }
  // Close means at most a third of the name's letters changed (at least one, at most three).
  int limit = std::clamp(static_cast<int>(name.size()) / 3, 1, 3);
  if (best && best_d <= limit && best_d > 0) return fmt::format("; did you mean `{}`?", *best);
  return "";
}

std::optional<Diagnostic> read_source_file(const std::string& path, std::string* text) {
  // (A folder opens as a stream that reads nothing: it would pass for an empty scene.)
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    Diagnostic d;
    d.file = path;
    d.message = "is a folder, not a file";
    d.exit_code = kExitNoInput;
    return d;
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    Diagnostic d;
    d.file = path;
    d.message = "cannot open the file (missing or unreadable)";
    d.exit_code = kExitNoInput;
    return d;
  }
  if (!read_bounded(in, kMaxInputBytes, text)) {
    Diagnostic d;
    d.file = path;
    d.message = fmt::format("the file is larger than {} MiB", kMaxInputBytes >> 20);
    return d;
  }
  return std::nullopt;
}

bool read_bounded(std::istream& in, size_t limit, std::string* text) {
  text->clear();
  constexpr size_t kChunk = size_t(1) << 20;
  while (in && text->size() <= limit) {
    const size_t at = text->size();
    text->resize(at + kChunk);
    in.read(text->data() + at, static_cast<std::streamsize>(kChunk));
    text->resize(at + static_cast<size_t>(in.gcount()));
  }
  return text->size() <= limit;
}

}  // namespace sdfray
