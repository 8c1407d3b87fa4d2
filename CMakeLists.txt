cmake_minimum_required(VERSION 3.25)
project(sdfray VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SDFRAY_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(SDFRAY_NATIVE "Optimise for the build machine's CPU (-march=native)" ON)
option(SDFRAY_TESTS "Build the test suite" ON)
option(SDFRAY_JIT "Compile tapes to machine code with LLVM (llvm-14-dev) when it is installed" ON)

include(cmake/Warnings.cmake)
include(cmake/Dependencies.cmake)

# ---- the core library: everything but the command line ---------------------------------
add_library(sdfray_core STATIC
  src/sdfray/ir/opcodes.cpp
  src/sdfray/ir/tape.cpp
  src/sdfray/ir/builder.cpp
  src/sdfray/ir/simplify.cpp
  src/sdfray/eval/point.cpp
  src/sdfray/eval/gradient.cpp
  src/sdfray/eval/interval.cpp
  src/sdfray/shapes/registry.cpp
  src/sdfray/shapes/catalog_3d.cpp
  src/sdfray/shapes/catalog_2d.cpp
  src/sdfray/scene/shape.cpp
  src/sdfray/scene/scene.cpp
  src/sdfray/scene/lower.cpp
  src/sdfray/scene/vm_import.cpp
  src/sdfray/scene/csg_import.cpp
  src/sdfray/lang/diagnostic.cpp
  src/sdfray/lang/lexer.cpp
  src/sdfray/lang/parser.cpp
  src/sdfray/lang/evaluate.cpp
  src/sdfray/lang/builtins.cpp
  src/sdfray/util/bigstack.cpp
  src/sdfray/util/memory.cpp
  src/sdfray/eval/batch.cpp
  src/sdfray/eval/jit.cpp
  src/sdfray/eval/spatial.cpp
  src/sdfray/eval/trim.cpp
  src/sdfray/render/render.cpp
  src/sdfray/render/sign_picture.cpp
  src/sdfray/check/lipschitz.cpp
  src/sdfray/check/check.cpp
  src/sdfray/io/image.cpp
  src/sdfray/io/font.cpp
  src/sdfray/render/aov_output.cpp
)
add_library(sdfray::core ALIAS sdfray_core)
# The batch evaluator's lane loops are written in blocks of 16 floats: let them use whole
# 512-bit registers where the CPU has them (the flag only states a preference).
if(SDFRAY_NATIVE AND SDFRAY_HAS_MARCH_NATIVE)
  set_source_files_properties(src/sdfray/eval/batch.cpp PROPERTIES COMPILE_OPTIONS -mprefer-vector-width=512)
endif()
# The packet marchers' update loops keep ended rays' state by writing it back unchanged: let
# the compiler store every lane instead of masking the stores (masked stores are microcoded
# on AMD's cores). Every array they write is the marcher's own, on its stack.
include(CheckCXXCompilerFlag)
check_cxx_compiler_flag(-fallow-store-data-races SDFRAY_HAS_STORE_DATA_RACES)
if(SDFRAY_HAS_STORE_DATA_RACES)
  set_property(SOURCE src/sdfray/render/render.cpp APPEND PROPERTY COMPILE_OPTIONS -fallow-store-data-races)
endif()
target_include_directories(sdfray_core PUBLIC src)
# The compiled evaluator's LLVM side is a module of its own, loaded when a tape is first
# compiled (eval/jit_module.hpp): the program itself does not link LLVM, whose shared library
# cost every start 60 to 100 ms. It is built beside the program; the core also knows this
# build's path to it (for the tests, in a folder of their own).
if(SDFRAY_JIT AND TARGET sdfray_llvm)
  add_library(sdfray_jit MODULE src/sdfray/eval/jit_llvm.cpp src/sdfray/ir/opcodes.cpp)
  target_include_directories(sdfray_jit PRIVATE src)
  target_link_libraries(sdfray_jit PRIVATE sdfray_llvm sdfray_warnings Threads::Threads)
  set_target_properties(sdfray_jit PROPERTIES PREFIX "lib" LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}
    CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
  set_property(SOURCE src/sdfray/eval/jit.cpp APPEND PROPERTY COMPILE_DEFINITIONS SDFRAY_HAVE_JIT_MODULE=1
    "SDFRAY_JIT_MODULE_PATH=\"${CMAKE_BINARY_DIR}/libsdfray_jit.so\"")
  target_link_libraries(sdfray_core PRIVATE ${CMAKE_DL_LIBS})
  add_dependencies(sdfray_core sdfray_jit)
endif()
target_link_libraries(sdfray_core PUBLIC sdfray_warnings sdfray_deps)
target_compile_definitions(sdfray_core PUBLIC SDFRAY_VERSION="${PROJECT_VERSION}"
  SDFRAY_BUILD_TYPE="$<IF:$<BOOL:${SDFRAY_SANITIZE}>,${CMAKE_BUILD_TYPE}+asan+ubsan,${CMAKE_BUILD_TYPE}>")

# ---- the command line ---------------------------------------------------------------------
add_executable(sdfray
  apps/sdfray/main.cpp
  apps/sdfray/cmd_eval.cpp
  apps/sdfray/cmd_dump.cpp
  apps/sdfray/cmd_render.cpp
  apps/sdfray/cmd_check.cpp
  apps/sdfray/common.cpp
)
target_link_libraries(sdfray PRIVATE sdfray::core sdfray_cli_deps)

# ---- tests --------------------------------------------------------------------------------
if(SDFRAY_TESTS AND EXISTS ${CMAKE_SOURCE_DIR}/tests/CMakeLists.txt)
  enable_testing()
  add_subdirectory(tests)
endif()
