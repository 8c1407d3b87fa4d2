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

# The compiled evaluator (eval/jit_llvm.cpp, the module libsdfray_jit.so): LLVM 14 (Debian's
# llvm-14-dev). Without it the tapes are interpreted (the same numbers, slower).
#
# The module links the static libraries of the parts of LLVM it uses (the JIT and the host's
# code generator, as llvm-config lists them; llvm-14-dev ships them) where they are there, and
# LLVM's shared library otherwise. Loading the whole shared library cost about 3,700 page
# faults and 60 ms; the module with only those parts (unused sections dropped, their symbols
# hidden) about 1,800 and 15 ms: the thesis scene's render, LLVM loaded and a tape compiled,
# took 0.16 s instead of 0.20.
if(SDFRAY_JIT)
  find_path(SDFRAY_LLVM_INCLUDE llvm/ExecutionEngine/Orc/LLJIT.h HINTS /usr/lib/llvm-14/include NO_DEFAULT_PATH)
  find_library(SDFRAY_LLVM_LIBRARY NAMES LLVM-14 LLVM HINTS /usr/lib/llvm-14/lib NO_DEFAULT_PATH)
  find_program(SDFRAY_LLVM_CONFIG NAMES llvm-config-14 llvm-config HINTS /usr/lib/llvm-14/bin NO_DEFAULT_PATH)
  set(SDFRAY_LLVM_STATIC "")
  if(SDFRAY_LLVM_CONFIG)
    execute_process(COMMAND ${SDFRAY_LLVM_CONFIG} --link-static --libs orcjit native
      OUTPUT_VARIABLE llvm_libs OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE llvm_rc ERROR_QUIET)
    execute_process(COMMAND ${SDFRAY_LLVM_CONFIG} --libdir
      OUTPUT_VARIABLE llvm_libdir OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
    find_library(SDFRAY_ZLIB NAMES z)
    find_library(SDFRAY_TINFO NAMES tinfo ncurses)
    if(llvm_rc EQUAL 0 AND EXISTS "${llvm_libdir}/libLLVMOrcJIT.a" AND SDFRAY_ZLIB AND SDFRAY_TINFO)
      separate_arguments(llvm_libs UNIX_COMMAND "${llvm_libs}")
      set(SDFRAY_LLVM_STATIC ${llvm_libs})
    endif()
  endif()
  if(SDFRAY_LLVM_INCLUDE AND SDFRAY_LLVM_STATIC)
    add_library(sdfray_llvm INTERFACE)
    target_include_directories(sdfray_llvm SYSTEM INTERFACE ${SDFRAY_LLVM_INCLUDE})
    target_link_directories(sdfray_llvm INTERFACE ${llvm_libdir})
    target_link_libraries(sdfray_llvm INTERFACE ${SDFRAY_LLVM_STATIC} ${SDFRAY_ZLIB} ${SDFRAY_TINFO} ${CMAKE_DL_LIBS} m)
    target_link_options(sdfray_llvm INTERFACE -Wl,--gc-sections -Wl,--exclude-libs,ALL)
    message(STATUS "sdfray: compiled evaluator with LLVM's static libraries in ${llvm_libdir}")
  elseif(SDFRAY_LLVM_INCLUDE AND SDFRAY_LLVM_LIBRARY)
    add_library(sdfray_llvm INTERFACE)
    target_include_directories(sdfray_llvm SYSTEM INTERFACE ${SDFRAY_LLVM_INCLUDE})
    target_link_libraries(sdfray_llvm INTERFACE ${SDFRAY_LLVM_LIBRARY})
    message(STATUS "sdfray: compiled evaluator with ${SDFRAY_LLVM_LIBRARY}")
  else()
    message(WARNING "sdfray: LLVM 14 (llvm-14-dev) not found: tapes will be interpreted")
  endif()
endif()
