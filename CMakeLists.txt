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

# ---- tests ----
if(SOFTARM_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  file(GLOB SOFTARM_CPP_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/cpp/*_test.cpp)
  add_executable(softarm_tests ${SOFTARM_CPP_TESTS})
  target_include_directories(softarm_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/tests/cpp)
  target_link_libraries(softarm_tests PRIVATE softarm_core GTest::gtest_main)
  target_compile_definitions(softarm_tests PRIVATE
    SOFTARM_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  gtest_discover_tests(softarm_tests DISCOVERY_TIMEOUT 60)
endif()

# ---- benchmarks ----
if(SOFTARM_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  file(GLOB SOFTARM_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/bench/*.cpp)
  add_executable(softarm_bench ${SOFTARM_BENCH_SOURCES})
  target_link_libraries(softarm_bench PRIVATE softarm_core benchmark::benchmark)
endif()

# ---- Python module (pip install . drives this through scikit-build-core) ----
if(SOFTARM_BUILD_PYTHON)
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 CONFIG REQUIRED)
  file(GLOB SOFTARM_BINDING_SOURCES CONFIGURE_DEPENDS
    ${CMAKE_CURRENT_SOURCE_DIR}/python/harness/bindings/*.cpp)
  pybind11_add_module(_core ${SOFTARM_BINDING_SOURCES})
  target_link_libraries(_core PRIVATE softarm_core)
  install(TARGETS _core LIBRARY DESTINATION softarm)
endif()
