# The Pinocchio reference of `softarm bench` (issue 15): softarm_pinocchio_bench,
# built only when the PyPI `pin` wheel is installed in the project's Python
# (python/requirements-pinocchio.txt). Nothing else depends on it: without the
# wheel this says so and every other target builds as before.
#
# The wheel is a cmeel package: headers, libraries and CMake configs of
# Pinocchio and its dependencies (Boost, coal, urdfdom, ...) under
# site-packages/cmeel.prefix, which `python -m cmeel cmake` prints. That prefix
# is searched only inside this function, so the rest of the build never picks
# up the wheel's Boost or anything else from it. Eigen comes from the system,
# the one softarm_core is built with (the wheel ships none).
set(SOFTARM_PINOCCHIO_PYTHON "" CACHE FILEPATH
    "Python with the pin wheel (default: the checkout's .venv/bin/python, else python3)")

function(softarm_pinocchio_reference)
  set(how "install it with `.venv/bin/python -m pip install -r python/requirements-pinocchio.txt`, then re-run cmake (or run `SOFTARM_WITH_PINOCCHIO=1 bash scripts/setup.sh`)")
  set(python "${SOFTARM_PINOCCHIO_PYTHON}")
  if(NOT python AND EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/.venv/bin/python")
    set(python "${CMAKE_CURRENT_SOURCE_DIR}/.venv/bin/python")
  endif()
  if(NOT python)
    find_program(python NAMES python3)
  endif()
  set(prefix "")
  if(python)
    execute_process(COMMAND "${python}" -m cmeel cmake
      OUTPUT_VARIABLE prefix ERROR_QUIET RESULT_VARIABLE status OUTPUT_STRIP_TRAILING_WHITESPACE)
    if(NOT status EQUAL 0)
      set(prefix "")
    endif()
  endif()
  if(NOT prefix OR NOT EXISTS "${prefix}/lib/cmake/pinocchio/pinocchioConfig.cmake")
    message(STATUS "Pinocchio reference benchmark: skipped, no pin wheel found through "
                   "${python}; ${how}")
    set(SOFTARM_PINOCCHIO_FOUND OFF CACHE INTERNAL "")
    return()
  endif()
  list(PREPEND CMAKE_PREFIX_PATH "${prefix}")
  set(Boost_NO_WARN_NEW_VERSIONS ON)  # the wheel's Boost is newer than this CMake's FindBoost
  # Pinocchio's config finds these with REQUIRED, which would stop the whole
  # configure if one were missing: look for them first, quietly, and skip.
  find_package(OpenMP QUIET)
  foreach(dep urdfdom_headers urdfdom coal)
    find_package(${dep} CONFIG QUIET)
  endforeach()
  foreach(dep OpenMP urdfdom_headers urdfdom coal)
    if(NOT ${dep}_FOUND)
      message(STATUS "Pinocchio reference benchmark: skipped, Pinocchio's dependency ${dep} is "
                     "not in ${prefix}; ${how}")
      set(SOFTARM_PINOCCHIO_FOUND OFF CACHE INTERNAL "")
      return()
    endif()
  endforeach()
  find_package(pinocchio CONFIG QUIET PATHS "${prefix}" NO_DEFAULT_PATH)
  if(NOT pinocchio_FOUND OR NOT TARGET pinocchio::pinocchio_default)
    message(STATUS "Pinocchio reference benchmark: skipped, ${prefix} has Pinocchio's CMake "
                   "config but it did not load (${pinocchio_NOT_FOUND_MESSAGE}); ${how}")
    set(SOFTARM_PINOCCHIO_FOUND OFF CACHE INTERNAL "")
    return()
  endif()
  message(STATUS "Pinocchio reference benchmark: Pinocchio ${pinocchio_VERSION} from ${prefix}")
  set(SOFTARM_PINOCCHIO_FOUND ON CACHE INTERNAL "")
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cpp/bench/pinocchio/*.cpp)
  add_executable(softarm_pinocchio_bench ${sources})
  target_link_libraries(softarm_pinocchio_bench PRIVATE softarm_core pinocchio::pinocchio_default)
endfunction()

softarm_pinocchio_reference()
