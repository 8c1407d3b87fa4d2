# The language's error messages, deep nesting and valid-input sanity (tests/lang_errors_test.cpp).
sdfray_test(sdfray_lang_tests ${CMAKE_SOURCE_DIR}/tests/lang_errors_test.cpp)
