add_executable(dbc_bench dbc_bench.cpp)
target_link_libraries(dbc_bench PRIVATE agv_bench_common agv::can fmt::fmt agv_warnings)
