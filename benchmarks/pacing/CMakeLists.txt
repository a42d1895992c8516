# benchmarks/pacing: the real-time pacer's lateness (benchmarks/pacing/run). Needs the bench.
if(NOT TARGET agv::bench)
  return()
endif()
add_executable(pacing_bench pacing_bench.cpp)
target_link_libraries(pacing_bench PRIVATE agv_bench_io agv_bench_common CLI11::CLI11 fmt::fmt nlohmann_json::nlohmann_json agv_warnings)
