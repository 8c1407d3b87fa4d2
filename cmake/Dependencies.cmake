# Every dependency is a Debian 12 package; ./sdfray installs the missing ones.
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(SPNG REQUIRED IMPORTED_TARGET spng)
find_package(fmt REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(tinyexr REQUIRED)

add_library(sdfray_deps INTERFACE)
target_link_libraries(sdfray_deps INTERFACE Threads::Threads PkgConfig::SPNG fmt::fmt
  nlohmann_json::nlohmann_json tinyexr::tinyexr)

add_library(sdfray_cli_deps INTERFACE)
target_link_libraries(sdfray_cli_deps INTERFACE CLI11::CLI11)

# The compiled evaluator (eval/jit.cpp): LLVM 14's shared library (Debian's llvm-14-dev).
# Without it the tapes are interpreted (the same numbers, slower).
if(SDFRAY_JIT)
  find_path(SDFRAY_LLVM_INCLUDE llvm/ExecutionEngine/Orc/LLJIT.h HINTS /usr/lib/llvm-14/include NO_DEFAULT_PATH)
  find_library(SDFRAY_LLVM_LIBRARY NAMES LLVM-14 LLVM HINTS /usr/lib/llvm-14/lib NO_DEFAULT_PATH)
  if(SDFRAY_LLVM_INCLUDE AND SDFRAY_LLVM_LIBRARY)
    add_library(sdfray_llvm INTERFACE)
    target_include_directories(sdfray_llvm SYSTEM INTERFACE ${SDFRAY_LLVM_INCLUDE})
    target_link_libraries(sdfray_llvm INTERFACE ${SDFRAY_LLVM_LIBRARY})
    message(STATUS "sdfray: compiled evaluator with ${SDFRAY_LLVM_LIBRARY}")
  else()
    message(WARNING "sdfray: LLVM 14 (llvm-14-dev) not found: tapes will be interpreted")
  endif()
endif()
