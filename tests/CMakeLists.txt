# The test suites, run by ctest. Each suite's file list lives in its own .cmake file.
find_package(GTest REQUIRED)
find_package(rapidcheck REQUIRED)
include(GoogleTest)

# sdfray_test(NAME SOURCES...): one gtest executable, its tests discovered into ctest.
function(sdfray_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE sdfray::core GTest::gtest GTest::gtest_main rapidcheck)
  target_compile_definitions(${name} PRIVATE
    SDFRAY_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    SDFRAY_SHARED_DIR="${CMAKE_SOURCE_DIR}/../shared"
    SDFRAY_BINARY="$<TARGET_FILE:sdfray>")
  add_dependencies(${name} sdfray)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

include(${CMAKE_CURRENT_SOURCE_DIR}/unit.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/lang.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/render.cmake OPTIONAL)
include(${CMAKE_CURRENT_SOURCE_DIR}/catalog.cmake OPTIONAL)
