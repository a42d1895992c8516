# src/analyzer: metrics over CAN traces, response-time analysis, requirement checks,
# reports, and the `cananalyze` command. Uses src/can only (builds without Bullet).
file(GLOB agv_analyzer_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER agv_analyzer_sources EXCLUDE REGEX ".*/cananalyze_main\\.cpp$")
add_library(agv_analyzer STATIC ${agv_analyzer_sources})
add_library(agv::analyzer ALIAS agv_analyzer)
target_include_directories(agv_analyzer PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(agv_analyzer PUBLIC agv::can fmt::fmt nlohmann_json::nlohmann_json yaml-cpp agv::yaml_input Threads::Threads
                      PRIVATE agv_warnings)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cananalyze_main.cpp)
  add_executable(cananalyze cananalyze_main.cpp)
  target_link_libraries(cananalyze PRIVATE agv::analyzer CLI11::CLI11 agv_warnings)
endif()
