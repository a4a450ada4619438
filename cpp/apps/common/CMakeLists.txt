# Pieces every daemon shares (softarm-controller, softarm-valves): the `lcm`
# config section, the LCM C-API bus, sd_notify, the allocation probe; the
# allocation-count preload library their tests run them under; and the
# install of a systemd unit with its paths rewritten to the install prefix.
add_library(softarm_apps_common STATIC
  ${CMAKE_CURRENT_SOURCE_DIR}/lcm_config.cpp ${CMAKE_CURRENT_SOURCE_DIR}/lcm_bus.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/sd_notify.cpp ${CMAKE_CURRENT_SOURCE_DIR}/allocation_probe.cpp)
# cpp/src for yaml_reader.hpp: the `lcm` section is read with the core's strict reader.
target_include_directories(softarm_apps_common PUBLIC ${PROJECT_SOURCE_DIR}/cpp/apps
  ${PROJECT_SOURCE_DIR}/cpp/src)
target_link_libraries(softarm_apps_common PUBLIC softarm_core PkgConfig::LCM yaml-cpp ${CMAKE_DL_LIBS})

add_library(softarm_alloc_preload MODULE ${CMAKE_CURRENT_SOURCE_DIR}/alloc_count_preload.cpp)
set_target_properties(softarm_alloc_preload PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

include(GNUInstallDirs)
set(SOFTARM_CONFIG_INSTALL_DIR ${CMAKE_INSTALL_SYSCONFDIR}/softarm CACHE STRING
  "where cmake --install puts the daemons' configs (relative: under the prefix)")
set(SOFTARM_SYSTEMD_UNIT_DIR lib/systemd/system CACHE STRING
  "where cmake --install puts the systemd units (relative: under the prefix)")

# config/<unit> names the default install paths (/usr/local/bin,
# /usr/local/etc/softarm); at install time they become the actual ones under
# the prefix given to cmake --install.
function(softarm_install_unit unit)
  install(CODE "
    set(bindir \"${CMAKE_INSTALL_BINDIR}\")
    set(configdir \"${SOFTARM_CONFIG_INSTALL_DIR}\")
    if(NOT IS_ABSOLUTE \"\${bindir}\")
      set(bindir \"\${CMAKE_INSTALL_PREFIX}/\${bindir}\")
    endif()
    if(NOT IS_ABSOLUTE \"\${configdir}\")
      set(configdir \"\${CMAKE_INSTALL_PREFIX}/\${configdir}\")
    endif()
    file(READ \"${PROJECT_SOURCE_DIR}/config/${unit}\" unit)
    string(REPLACE \"/usr/local/bin/\" \"\${bindir}/\" unit \"\${unit}\")
    string(REPLACE \"/usr/local/etc/softarm/\" \"\${configdir}/\" unit \"\${unit}\")
    file(WRITE \"${CMAKE_CURRENT_BINARY_DIR}/${unit}\" \"\${unit}\")
  ")
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/${unit} DESTINATION ${SOFTARM_SYSTEMD_UNIT_DIR})
endfunction()
