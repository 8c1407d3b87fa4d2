# The core unit and property suite (tests/unit_*.cpp): primitives and operators at
# hand-computed points, rapidcheck properties (eikonal, rigid motions, tape == direct), the
# gradient evaluator, the tape passes, materials, the .vm import against prospero.vm,
# and the CSG-JSON import against molecule.json and trees.json.
sdfray_test(sdfray_unit_tests
  ${CMAKE_SOURCE_DIR}/tests/unit_shapes_test.cpp
  ${CMAKE_SOURCE_DIR}/tests/unit_properties_test.cpp
  ${CMAKE_SOURCE_DIR}/tests/unit_tape_test.cpp
  ${CMAKE_SOURCE_DIR}/tests/unit_vm_test.cpp
  ${CMAKE_SOURCE_DIR}/tests/unit_csg_import_test.cpp
)

# Evaluator conformance over every opcode (batch, gradient and interval against the point
# evaluator) and the tape simplifier's agreement inside its boxes.
sdfray_test(sdfray_conformance_tests
  ${CMAKE_SOURCE_DIR}/tests/conformance_test.cpp
)
