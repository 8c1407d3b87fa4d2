// Runs a function on a thread with a large stack. The language's passes recurse over syntax
// trees and shape graphs whose depth is bounded (lang/parser.hpp); running them here keeps that
// bound far from the stack's limit in every build, the sanitizer's included.
#pragma once

#include <functional>

namespace sdfray {

void run_with_big_stack(const std::function<void()>& fn, size_t stack_bytes = size_t(512) << 20);

}  // namespace sdfray
