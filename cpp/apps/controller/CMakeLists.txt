# softarm-controller: the controller daemon (SPEC 6), and the allocation-count
# preload library its tests run it under.
file(GLOB SOFTARM_CONTROLLER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM SOFTARM_CONTROLLER_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/alloc_count_preload.cpp)

add_executable(softarm-controller ${SOFTARM_CONTROLLER_SOURCES})
# cpp/src for yaml_reader.hpp: the `lcm` section is read with the core's strict reader.
target_include_directories(softarm-controller PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
  ${PROJECT_SOURCE_DIR}/cpp/src ${PROJECT_SOURCE_DIR}/cpp/apps)
target_link_libraries(softarm-controller PRIVATE softarm_core softarm_lcmtypes CLI11::CLI11
  yaml-cpp ${CMAKE_DL_LIBS})
add_dependencies(softarm-controller softarm_lcmtypes_gen)
# The same binary the tests run, in the build tree next to softarm-plant.
set_target_properties(softarm-controller PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

add_library(softarm_alloc_preload MODULE ${CMAKE_CURRENT_SOURCE_DIR}/alloc_count_preload.cpp)
set_target_properties(softarm_alloc_preload PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

# ---- install: binaries, configs, systemd unit ----
include(GNUInstallDirs)
set(SOFTARM_CONFIG_INSTALL_DIR ${CMAKE_INSTALL_SYSCONFDIR}/softarm CACHE STRING
  "where cmake --install puts controller.yaml and robot.yaml (relative: under the prefix)")
set(SOFTARM_SYSTEMD_UNIT_DIR lib/systemd/system CACHE STRING
  "where cmake --install puts softarm-controller.service (relative: under the prefix)")
install(TARGETS softarm-controller RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
if(TARGET softarm-plant)
  install(TARGETS softarm-plant RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
install(FILES ${PROJECT_SOURCE_DIR}/config/controller.yaml ${PROJECT_SOURCE_DIR}/config/robot.yaml
  ${PROJECT_SOURCE_DIR}/config/plant.yaml
  DESTINATION ${SOFTARM_CONFIG_INSTALL_DIR})
# config/softarm-controller.service names the default install paths
# (/usr/local/bin, /usr/local/etc/softarm); at install time they become the
# actual ones under the prefix given to cmake --install.
install(CODE "
  set(bindir \"${CMAKE_INSTALL_BINDIR}\")
  set(configdir \"${SOFTARM_CONFIG_INSTALL_DIR}\")
  if(NOT IS_ABSOLUTE \"\${bindir}\")
    set(bindir \"\${CMAKE_INSTALL_PREFIX}/\${bindir}\")
  endif()
  if(NOT IS_ABSOLUTE \"\${configdir}\")
    set(configdir \"\${CMAKE_INSTALL_PREFIX}/\${configdir}\")
  endif()
  file(READ \"${PROJECT_SOURCE_DIR}/config/softarm-controller.service\" unit)
  string(REPLACE \"/usr/local/bin/\" \"\${bindir}/\" unit \"\${unit}\")
  string(REPLACE \"/usr/local/etc/softarm/\" \"\${configdir}/\" unit \"\${unit}\")
  file(WRITE \"${CMAKE_CURRENT_BINARY_DIR}/softarm-controller.service\" \"\${unit}\")
")
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/softarm-controller.service
  DESTINATION ${SOFTARM_SYSTEMD_UNIT_DIR})
