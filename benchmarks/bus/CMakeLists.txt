# benchmarks/bus: the saturated virtual bus (benchmarks/bus/run). Needs the bench.
if(NOT TARGET agv::bench)
  return()
endif()
add_executable(bus_bench bus_bench.cpp)
target_link_libraries(bus_bench PRIVATE agv_bench_common agv::bench CLI11::CLI11 fmt::fmt agv_warnings)
