# The jishou CLI: one executable, one file per subcommand group (cmd_*.cpp), registered
# through tools/command_registry.hpp.
file(GLOB JISHOU_TOOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(jishou ${JISHOU_TOOL_SOURCES})
target_link_libraries(jishou PRIVATE jishou::synth jishou::scheduler jishou::roof jishou::detection jishou::kernels jishou::engine jishou::library embree
  CLI11::CLI11 TBB::tbb)
target_include_directories(jishou PRIVATE ${PROJECT_SOURCE_DIR})  # the CLI may include every room
set_target_properties(jishou PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
jishou_warnings(jishou)
