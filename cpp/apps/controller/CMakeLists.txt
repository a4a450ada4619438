# softarm-controller: the controller daemon (SPEC 6).
file(GLOB SOFTARM_CONTROLLER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)

add_executable(softarm-controller ${SOFTARM_CONTROLLER_SOURCES})
# cpp/src for yaml_reader.hpp: the `lcm` section is read with the core's strict reader.
target_include_directories(softarm-controller PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
  ${PROJECT_SOURCE_DIR}/cpp/src ${PROJECT_SOURCE_DIR}/cpp/apps)
target_link_libraries(softarm-controller PRIVATE softarm_apps_common softarm_loop softarm_core softarm_lcmtypes
  CLI11::CLI11 yaml-cpp ${CMAKE_DL_LIBS})
add_dependencies(softarm-controller softarm_lcmtypes_gen)
# The same binary the tests run, in the build tree next to softarm-plant.
set_target_properties(softarm-controller PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

# ---- install: binaries, configs, systemd unit ----
install(TARGETS softarm-controller RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
if(TARGET softarm-plant)
  install(TARGETS softarm-plant RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
softarm_install_config(${PROJECT_SOURCE_DIR}/config/controller.yaml ${PROJECT_SOURCE_DIR}/config/robot.yaml
  ${PROJECT_SOURCE_DIR}/config/plant.yaml)
softarm_install_unit(softarm-controller.service)
