# softarm-valves: the valve-terminal bridge (SPEC 11, docs/VALVES.md): the
# softarm_valves library (config, profiles, limits, gate, loop) and the thin app.
# GLOBAL: the tests and the bench server link it too.
pkg_check_modules(MODBUS REQUIRED IMPORTED_TARGET GLOBAL libmodbus)

file(GLOB SOFTARM_VALVES_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM SOFTARM_VALVES_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
add_library(softarm_valves STATIC ${SOFTARM_VALVES_SOURCES})
# cpp/src for yaml_reader.hpp: the config is read with the core's strict reader.
target_include_directories(softarm_valves PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
  ${PROJECT_SOURCE_DIR}/cpp/src ${PROJECT_SOURCE_DIR}/cpp/apps)
target_link_libraries(softarm_valves PUBLIC softarm_apps_common softarm_core softarm_lcmtypes
  PkgConfig::MODBUS yaml-cpp)
add_dependencies(softarm_valves softarm_lcmtypes_gen)

add_executable(softarm-valves ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
target_link_libraries(softarm-valves PRIVATE softarm_valves CLI11::CLI11)
set_target_properties(softarm-valves PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

# ---- install: binary, example config, systemd unit (as the controller's) ----
install(TARGETS softarm-valves RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
softarm_install_config(${PROJECT_SOURCE_DIR}/config/valves.yaml)
softarm_install_unit(softarm-valves.service)
