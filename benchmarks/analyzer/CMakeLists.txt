# analyzer benchmark: generates a seeded candump log and times parse + every metric.
add_executable(analyzer_bench analyzer_bench.cpp)
target_link_libraries(analyzer_bench PRIVATE agv::analyzer agv_bench_common CLI11::CLI11 fmt::fmt agv_warnings)
