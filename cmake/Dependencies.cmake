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
