# can-parse benchmark: generates a seeded candump log and times CandumpReader over it.
add_executable(can_parse_bench can_parse_bench.cpp)
target_link_libraries(can_parse_bench PRIVATE agv_bench_common agv::can CLI11::CLI11 fmt::fmt agv_warnings)
