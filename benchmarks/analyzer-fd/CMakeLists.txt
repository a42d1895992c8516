# analyzer-fd benchmark: a seeded CAN FD candump log, parse + every metric with FD times.
add_executable(analyzer_fd_bench analyzer_fd_bench.cpp)
target_link_libraries(analyzer_fd_bench PRIVATE agv::analyzer agv_bench_common CLI11::CLI11 fmt::fmt agv_warnings)
