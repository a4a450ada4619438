# softarm-recorder: the bus into an LCM log, part of the sim lockstep (acks).
include(GNUInstallDirs)
add_executable(softarm-recorder ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp ${CMAKE_CURRENT_SOURCE_DIR}/recorder.cpp)
target_link_libraries(softarm-recorder PRIVATE softarm_lcmtypes softarm_sim_link CLI11::CLI11)
target_include_directories(softarm-recorder PRIVATE ${PROJECT_SOURCE_DIR}/cpp/apps)
add_dependencies(softarm-recorder softarm_lcmtypes_gen)
set_target_properties(softarm-recorder PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
install(TARGETS softarm-recorder RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
