cmake_minimum_required(VERSION 3.22)
project(softarm VERSION 0.1.0 DESCRIPTION "Controller stack for a planar PCC soft arm" LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(SOFTARM_BUILD_TESTS "GoogleTest suite" ON)
option(SOFTARM_BUILD_BENCHMARKS "Google Benchmark binary" ON)
option(SOFTARM_BUILD_PYTHON "pybind11 module (built by pip through scikit-build-core)" OFF)
option(SOFTARM_BUILD_APPS "softarm-plant (and the other daemons)" ON)
option(SOFTARM_BUILD_LCM_JAVA "Java LCM types jar for lcm-spy (needs a JDK)" ON)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)

add_compile_options(-Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor)

# ---- core library: all the math, once ----
file(GLOB SOFTARM_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/src/*.cpp)
add_library(softarm_core STATIC ${SOFTARM_CORE_SOURCES})
target_include_directories(softarm_core
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/cpp/include>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/cpp/src)
target_link_libraries(softarm_core PUBLIC Eigen3::Eigen PRIVATE yaml-cpp)

# ---- LCM message types: lcmtypes/*.lcm -> C++ headers, Python modules, Java jar ----
# Debian's liblcm-dev 1.3.1 ships no CMake package: pkg-config (needs glib).
find_package(PkgConfig REQUIRED)
pkg_check_modules(LCM REQUIRED IMPORTED_TARGET lcm)
find_program(LCM_GEN_EXECUTABLE lcm-gen REQUIRED)
file(GLOB SOFTARM_LCM_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/lcmtypes/*.lcm)
set(SOFTARM_LCM_OUT ${CMAKE_CURRENT_BINARY_DIR}/lcmtypes)
set(SOFTARM_LCM_CPP "")
set(SOFTARM_LCM_PY "")
set(SOFTARM_LCM_JAVA_SRC "")
foreach(lcm_file ${SOFTARM_LCM_FILES})
  get_filename_component(lcm_name ${lcm_file} NAME_WE)  # one struct per file, named as the file
  list(APPEND SOFTARM_LCM_CPP ${SOFTARM_LCM_OUT}/cpp/softarm/${lcm_name}.hpp)
  list(APPEND SOFTARM_LCM_PY ${SOFTARM_LCM_OUT}/python/softarm/${lcm_name}.py)
  list(APPEND SOFTARM_LCM_JAVA_SRC ${SOFTARM_LCM_OUT}/java/softarm/${lcm_name}.java)
endforeach()
add_custom_command(
  OUTPUT ${SOFTARM_LCM_CPP} ${SOFTARM_LCM_PY} ${SOFTARM_LCM_JAVA_SRC}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${SOFTARM_LCM_OUT}/cpp ${SOFTARM_LCM_OUT}/python
          ${SOFTARM_LCM_OUT}/java
  COMMAND ${LCM_GEN_EXECUTABLE} --cpp --cpp-std c++11 --cpp-hpath ${SOFTARM_LCM_OUT}/cpp
          --python --ppath ${SOFTARM_LCM_OUT}/python --java --jpath ${SOFTARM_LCM_OUT}/java
          ${SOFTARM_LCM_FILES}
  DEPENDS ${SOFTARM_LCM_FILES}
  COMMENT "lcm-gen: softarm message types (C++, Python, Java)"
  VERBATIM)
add_custom_target(softarm_lcmtypes_gen ALL DEPENDS ${SOFTARM_LCM_CPP} ${SOFTARM_LCM_PY})
# Consumers: target_link_libraries(x softarm_lcmtypes) + add_dependencies(x softarm_lcmtypes_gen).
add_library(softarm_lcmtypes INTERFACE)
# SYSTEM: the generated code is not ours to keep -Wpedantic clean.
target_include_directories(softarm_lcmtypes SYSTEM INTERFACE ${SOFTARM_LCM_OUT}/cpp)
target_link_libraries(softarm_lcmtypes INTERFACE PkgConfig::LCM)
add_dependencies(softarm_lcmtypes softarm_lcmtypes_gen)

if(SOFTARM_BUILD_LCM_JAVA)
  find_package(Java 1.8 REQUIRED COMPONENTS Development)
  find_file(LCM_JAR lcm.jar PATHS /usr/share/java /usr/local/share/java REQUIRED)
  set(SOFTARM_LCM_JAR ${SOFTARM_LCM_OUT}/softarm_lcmtypes.jar)
  add_custom_command(
    OUTPUT ${SOFTARM_LCM_JAR}
    COMMAND ${CMAKE_COMMAND} -E rm -rf ${SOFTARM_LCM_OUT}/java_classes
    COMMAND ${CMAKE_COMMAND} -E make_directory ${SOFTARM_LCM_OUT}/java_classes
    COMMAND ${Java_JAVAC_EXECUTABLE} -nowarn --release 8 -cp ${LCM_JAR}
            -d ${SOFTARM_LCM_OUT}/java_classes ${SOFTARM_LCM_JAVA_SRC}
    COMMAND ${Java_JAR_EXECUTABLE} cf ${SOFTARM_LCM_JAR} -C ${SOFTARM_LCM_OUT}/java_classes .
    DEPENDS ${SOFTARM_LCM_JAVA_SRC}
    COMMENT "javac: softarm_lcmtypes.jar (for lcm-spy)"
    VERBATIM)
  add_custom_target(softarm_lcmtypes_java ALL DEPENDS ${SOFTARM_LCM_JAR})
endif()

# ---- plant simulator engine (SUNDIALS CVODE over the core's model) ----
find_package(SUNDIALS 6 CONFIG REQUIRED COMPONENTS cvode nvecserial sunlinsoldense sunmatrixdense)
file(GLOB SOFTARM_PLANT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/src/plant/*.cpp)
add_library(softarm_plant STATIC ${SOFTARM_PLANT_SOURCES})
target_include_directories(softarm_plant
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/cpp/include>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/cpp/src)
target_link_libraries(softarm_plant PUBLIC softarm_core PRIVATE yaml-cpp
  SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared SUNDIALS::sunlinsoldense_shared
  SUNDIALS::sunmatrixdense_shared)

# ---- the loop's shared pieces: what the daemon and the plant do per tick
# (their binaries and the in-process closed loop of the bindings run them) ----
file(GLOB SOFTARM_LOOP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/src/loop/*.cpp)
add_library(softarm_loop STATIC ${SOFTARM_LOOP_SOURCES})
target_include_directories(softarm_loop PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/cpp/src/loop>)
# The generated types only (header-only), not liblcm: the library is linked into
# the Python module too, beside the PyPI lcm runtime. Their <lcm/lcm_coretypes.h>
# must be lcm-gen's own version: where lcm-gen comes with its headers (the PyPI
# wheel's, which a pip build finds first), those.
get_filename_component(SOFTARM_LCM_GEN_ROOT "${LCM_GEN_EXECUTABLE}" DIRECTORY)
get_filename_component(SOFTARM_LCM_GEN_ROOT "${SOFTARM_LCM_GEN_ROOT}" DIRECTORY)
if(EXISTS "${SOFTARM_LCM_GEN_ROOT}/include/lcm/lcm_coretypes.h" AND NOT SOFTARM_LCM_GEN_ROOT STREQUAL "/usr")
  target_include_directories(softarm_loop SYSTEM BEFORE PUBLIC ${SOFTARM_LCM_GEN_ROOT}/include)
endif()
target_include_directories(softarm_loop SYSTEM PUBLIC ${SOFTARM_LCM_OUT}/cpp)
target_link_libraries(softarm_loop PUBLIC softarm_plant softarm_core)
add_dependencies(softarm_loop softarm_lcmtypes_gen)

# ---- daemons ----
if(SOFTARM_BUILD_APPS)
  find_package(CLI11 REQUIRED)
  # softarm_version.hpp: the project version for every binary's --version.
  configure_file(${CMAKE_CURRENT_SOURCE_DIR}/cpp/apps/common/version.hpp.in
    ${CMAKE_CURRENT_BINARY_DIR}/generated/softarm_version.hpp @ONLY)
  include_directories(${CMAKE_CURRENT_BINARY_DIR}/generated)
  file(GLOB SOFTARM_PLANT_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/apps/plant/*.cpp)
  add_executable(softarm-plant ${CMAKE_CURRENT_SOURCE_DIR}/cpp/apps/softarm_plant_main.cpp
    ${SOFTARM_PLANT_APP_SOURCES})
  target_include_directories(softarm-plant PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/cpp/apps)
  find_package(Threads REQUIRED)  # the plant's bus publisher thread (cpp/apps/plant/bus_publisher.hpp)
  target_link_libraries(softarm-plant PRIVATE softarm_loop softarm_plant softarm_core softarm_lcmtypes
    softarm_sim_link CLI11::CLI11 Threads::Threads)
  add_dependencies(softarm-plant softarm_lcmtypes_gen)
  add_subdirectory(cpp/apps/common)
  add_subdirectory(cpp/apps/controller)
  add_subdirectory(cpp/apps/recorder)
  add_subdirectory(cpp/apps/valves)
endif()

# ---- install (not the Python wheel's): the LCM types, for other lab programs
# to speak our messages; the Debian package (bash scripts/package.sh) ----
if(SOFTARM_BUILD_APPS AND NOT SOFTARM_BUILD_PYTHON)
  include(GNUInstallDirs)
  install(FILES ${SOFTARM_LCM_CPP} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/softarm)
  install(FILES ${SOFTARM_LCM_FILES} DESTINATION ${CMAKE_INSTALL_DATADIR}/softarm/lcmtypes)
  if(SOFTARM_BUILD_LCM_JAVA)
    install(FILES ${SOFTARM_LCM_JAR} DESTINATION ${CMAKE_INSTALL_DATADIR}/softarm)
  endif()
  include(${CMAKE_CURRENT_SOURCE_DIR}/cmake/debian.cmake)  # says why CPack
endif()

# ---- tests ----
if(SOFTARM_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  file(GLOB SOFTARM_CPP_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/cpp/*_test.cpp)
  # The valve bridge's tests need its library (built with the apps) and their
  # in-process Modbus server.
  file(GLOB SOFTARM_VALVES_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/cpp/valves_*_test.cpp)
  if(SOFTARM_BUILD_APPS)
    # The daemon's wall-loop phase lock is a pure unit of the app, tested alone
    # (its timing histogram is in softarm_loop, linked below).
    list(APPEND SOFTARM_CPP_TESTS ${CMAKE_CURRENT_SOURCE_DIR}/tests/cpp/modbus_test_server.cpp
      ${CMAKE_CURRENT_SOURCE_DIR}/cpp/apps/controller/phase_lock.cpp
      ${CMAKE_CURRENT_SOURCE_DIR}/cpp/apps/plant/bus_publisher.cpp)
  else()
    list(REMOVE_ITEM SOFTARM_CPP_TESTS ${SOFTARM_VALVES_TESTS}
      ${CMAKE_CURRENT_SOURCE_DIR}/tests/cpp/phase_lock_test.cpp
      ${CMAKE_CURRENT_SOURCE_DIR}/tests/cpp/sim_link_test.cpp
      ${CMAKE_CURRENT_SOURCE_DIR}/tests/cpp/bus_publisher_test.cpp)
  endif()
  add_executable(softarm_tests ${SOFTARM_CPP_TESTS} ${CMAKE_CURRENT_SOURCE_DIR}/tests/cpp/alloc_counter.cpp)
  # cpp/src too: the plant's private units (e.g. its CVODE linear solver) have
  # tests of their own, against SUNDIALS' dense solver as the reference.
  target_include_directories(softarm_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/tests/cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/cpp/src)
  target_link_libraries(softarm_tests PRIVATE softarm_loop softarm_plant softarm_core GTest::gtest_main
    SUNDIALS::sunlinsoldense_shared SUNDIALS::sunmatrixdense_shared SUNDIALS::nvecserial_shared)
  if(SOFTARM_BUILD_APPS)
    target_link_libraries(softarm_tests PRIVATE softarm_valves softarm_sim_link)
  endif()
  target_compile_definitions(softarm_tests PRIVATE
    SOFTARM_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  gtest_discover_tests(softarm_tests DISCOVERY_TIMEOUT 60)
endif()

# ---- benchmarks ----
if(SOFTARM_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  file(GLOB SOFTARM_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/bench/*.cpp)
  add_executable(softarm_bench ${SOFTARM_BENCH_SOURCES})
  target_link_libraries(softarm_bench PRIVATE softarm_plant softarm_core benchmark::benchmark)
  target_compile_definitions(softarm_bench PRIVATE SOFTARM_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  # The valve bridge's benchmark server (libmodbus' server API; softarm bench --valves).
  if(SOFTARM_BUILD_APPS)
    add_executable(softarm-modbus-bench-server ${CMAKE_CURRENT_SOURCE_DIR}/cpp/bench/valves/modbus_bench_server.cpp)
    target_link_libraries(softarm-modbus-bench-server PRIVATE PkgConfig::MODBUS)
    set_target_properties(softarm-modbus-bench-server PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
  endif()
  # Optional: softarm_pinocchio_bench when the pin wheel is installed (says so when not).
  include(${CMAKE_CURRENT_SOURCE_DIR}/cmake/pinocchio_reference.cmake)
endif()

# ---- Python module (pip install . drives this through scikit-build-core) ----
if(SOFTARM_BUILD_PYTHON)
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 CONFIG REQUIRED)
  file(GLOB SOFTARM_BINDING_SOURCES CONFIGURE_DEPENDS
    ${CMAKE_CURRENT_SOURCE_DIR}/python/harness/bindings/*.cpp)
  pybind11_add_module(_core ${SOFTARM_BINDING_SOURCES})
  target_link_libraries(_core PRIVATE softarm_loop softarm_plant softarm_core)
  install(TARGETS _core LIBRARY DESTINATION softarm)
  # The generated LCM types are modules of the softarm package itself
  # (they `import softarm.mocap_body_t`); lcm-gen's own __init__.py is not
  # installed, python/harness/softarm/lcmtypes.py re-exports the classes.
  install(FILES ${SOFTARM_LCM_PY} DESTINATION softarm)
  if(SOFTARM_BUILD_LCM_JAVA)
    install(FILES ${SOFTARM_LCM_JAR} DESTINATION softarm/share)
  endif()
endif()
