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

# The sim lockstep's direct plant <-> controller link (sim_link.hpp): also in softarm-plant.
add_library(softarm_sim_link STATIC ${CMAKE_CURRENT_SOURCE_DIR}/sim_link.cpp)
target_include_directories(softarm_sim_link PUBLIC ${PROJECT_SOURCE_DIR}/cpp/apps)
target_link_libraries(softarm_apps_common PUBLIC softarm_sim_link)

add_library(softarm_alloc_preload MODULE ${CMAKE_CURRENT_SOURCE_DIR}/alloc_count_preload.cpp)
set_target_properties(softarm_alloc_preload PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

include(GNUInstallDirs)
set(SOFTARM_CONFIG_INSTALL_DIR "" CACHE STRING
  "where cmake --install puts the daemons' configs (empty: /etc/softarm for the prefix /usr, else PREFIX/etc/softarm)")
set(SOFTARM_SYSTEMD_UNIT_DIR "" CACHE STRING
  "where cmake --install puts the systemd units (empty: /lib/systemd/system for the prefix /usr, else PREFIX/lib/systemd/system)")

# The install directories, decided when the install runs (cmake/softarm_install_dirs.cmake.in).
configure_file(${PROJECT_SOURCE_DIR}/cmake/softarm_install_dirs.cmake.in
  ${PROJECT_BINARY_DIR}/softarm_install_dirs.cmake @ONLY)

# config/<unit> names the default install paths (/usr/local/bin,
# /usr/local/etc/softarm); at install time they become the actual ones.
function(softarm_install_unit unit)
  install(CODE "include(\"${PROJECT_BINARY_DIR}/softarm_install_dirs.cmake\")
    file(READ \"${PROJECT_SOURCE_DIR}/config/${unit}\" unit)
    string(REPLACE \"/usr/local/bin/\" \"\${bindir}/\" unit \"\${unit}\")
    string(REPLACE \"/usr/local/etc/softarm/\" \"\${configdir}/\" unit \"\${unit}\")
    file(WRITE \"${CMAKE_CURRENT_BINARY_DIR}/${unit}\" \"\${unit}\")
    file(INSTALL \"${CMAKE_CURRENT_BINARY_DIR}/${unit}\" DESTINATION \"\${unitdir}\")
  ")
endfunction()

# A config the lab edits is never overwritten by a later install: an
# unchanged one is left alone, an edited one is kept and the shipped version
# lands beside it as NAME.new (the .deb marks them conffiles: dpkg asks).
function(softarm_install_config)
  foreach(file ${ARGN})
    get_filename_component(name ${file} NAME)
    set_property(GLOBAL APPEND PROPERTY SOFTARM_CONFIG_FILES ${name})  # the .deb's conffiles
    install(CODE "include(\"${PROJECT_BINARY_DIR}/softarm_install_dirs.cmake\")
      set(dest \"\$ENV{DESTDIR}\${configdir}/${name}\")
      if(EXISTS \"\${dest}\")
        file(SHA256 \"\${dest}\" installed)
        file(SHA256 \"${file}\" shipped)
        if(installed STREQUAL shipped)
          message(STATUS \"Up-to-date: \${dest}\")
        else()
          file(COPY_FILE \"${file}\" \"\${dest}.new\")
          message(STATUS \"Kept edited: \${dest} (the shipped version is \${dest}.new)\")
        endif()
      else()
        file(INSTALL \"${file}\" DESTINATION \"\${configdir}\")
      endif()
    ")
  endforeach()
endfunction()

# What every softarm unit shares: the hardening drop-in (systemd applies
# softarm-.service.d/ to each softarm-*.service) and the user it runs as.
install(CODE "include(\"${PROJECT_BINARY_DIR}/softarm_install_dirs.cmake\")
  file(INSTALL \"${PROJECT_SOURCE_DIR}/config/softarm-.service.d/10-hardening.conf\"
       DESTINATION \"\${unitdir}/softarm-.service.d\")
  file(INSTALL \"${PROJECT_SOURCE_DIR}/config/sysusers.d/softarm.conf\"
       DESTINATION \"\${sysusersdir}\")
")
# softarm-mocap is the Python package's console script; its unit and config
# are installed with the daemons' (the unit expects the entry point in bindir).
softarm_install_config(${PROJECT_SOURCE_DIR}/config/mocap.yaml)
softarm_install_unit(softarm-mocap.service)
