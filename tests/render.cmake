# The renderer's suites: analytic scenes, determinism across threads, the CLI's error paths,
# golden images of the gallery, and the independent reference renderer of shared/bench/thesis.
sdfray_test(sdfray_render_tests
  ${CMAKE_SOURCE_DIR}/tests/render_test.cpp
  ${CMAKE_SOURCE_DIR}/tests/golden_test.cpp
  ${CMAKE_SOURCE_DIR}/tests/reference_test.cpp
  ${CMAKE_SOURCE_DIR}/tests/check_test.cpp
  ${CMAKE_SOURCE_DIR}/tests/aov_test.cpp
  ${CMAKE_SOURCE_DIR}/tests/prune_test.cpp)

# The scalar C++ port of the thesis scene, built from ../shared when it is there. The reference
# test fails with a clear message when it is not.
set(SDFRAY_NATIVE_THESIS ${CMAKE_SOURCE_DIR}/../shared/bench/thesis/native_thesis.cpp)
if(EXISTS ${SDFRAY_NATIVE_THESIS})
  add_executable(native_thesis ${SDFRAY_NATIVE_THESIS})
  target_compile_options(native_thesis PRIVATE -O3 -w)
  target_link_libraries(native_thesis PRIVATE Threads::Threads)
  add_dependencies(sdfray_render_tests native_thesis)
endif()
target_compile_definitions(sdfray_render_tests PRIVATE
  SDFRAY_NATIVE_THESIS_BIN="${CMAKE_CURRENT_BINARY_DIR}/native_thesis"
  SDFRAY_NATIVE_THESIS_SRC="${SDFRAY_NATIVE_THESIS}")
