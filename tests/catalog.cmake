# The catalog suite: hand-computed values of the catalog primitives and the verification cases
# the harness checks (sign, distance, eikonal, Lipschitz) for every 2D and 3D primitive.
sdfray_test(sdfray_catalog_tests
  ${CMAKE_SOURCE_DIR}/tests/unit_catalog3d_test.cpp
  ${CMAKE_SOURCE_DIR}/tests/catalog_cases_3d.cpp
  ${CMAKE_SOURCE_DIR}/tests/unit_catalog2d_test.cpp
  ${CMAKE_SOURCE_DIR}/tests/catalog_cases_2d.cpp
  ${CMAKE_SOURCE_DIR}/tests/catalog_cases_operators.cpp
  ${CMAKE_SOURCE_DIR}/tests/catalog_harness_test.cpp
)
