# Warnings and sanitizers as INTERFACE targets, so that flags follow targets, not directories.
add_library(sdfray_warnings INTERFACE)
target_compile_options(sdfray_warnings INTERFACE -Wall -Wextra -Wshadow=local -Werror=switch
  -Wno-missing-field-initializers)
# sqrt and friends never set errno here, and floating-point exceptions are never trapped or
# read, which lets the lane loops vectorise (a float operation under a condition may then be
# computed for every lane and blended, without AVX-512's masks); results are unchanged (IEEE
# semantics are kept: no -ffast-math, no reassociation).
target_compile_options(sdfray_warnings INTERFACE -fno-math-errno -fno-trapping-math)
# No contraction of a * b + c into one fused multiply-add where the source does not ask for
# one (std::fma): GCC's default for C++ fuses where its inlining happens to put the two
# together, so an unrelated change elsewhere could move a ray's origin by a bit and change
# the image's bytes. The evaluators write their fused operations out (the same floats in the
# interpreter, the point evaluator and the compiled code).
target_compile_options(sdfray_warnings INTERFACE -ffp-contract=off)

if(SDFRAY_NATIVE)
  include(CheckCXXCompilerFlag)
  check_cxx_compiler_flag(-march=native SDFRAY_HAS_MARCH_NATIVE)
  if(SDFRAY_HAS_MARCH_NATIVE)
    target_compile_options(sdfray_warnings INTERFACE -march=native)
  endif()
endif()

if(SDFRAY_SANITIZE)
  target_compile_options(sdfray_warnings INTERFACE -fsanitize=address,undefined
    -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  target_link_options(sdfray_warnings INTERFACE -fsanitize=address,undefined)
endif()
