add_executable(rta_bench rta_bench.cpp)
target_link_libraries(rta_bench PRIVATE agv_bench_common agv::can CLI11::CLI11 fmt::fmt agv_warnings)
