// Import of Fidget/MPR `.vm` tape files: one SSA clause per line, `_id op args...`, the last
// clause the output (< 0 inside). They load straight into a Tape through the TapeBuilder, so
// they are folded and deduplicated like any scene; a scene made from one has default settings
// and the `sign` style.
#pragma once

#include <string>

#include "sdfray/lang/evaluate.hpp"

namespace sdfray {

LoadResult load_vm_file(const std::string& path);
LoadResult load_vm_text(const std::string& name, const std::string& text);

}  // namespace sdfray
