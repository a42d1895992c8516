add_executable(frame_length_bench frame_length_bench.cpp)
target_link_libraries(frame_length_bench PRIVATE agv_bench_common agv::can CLI11::CLI11 agv_warnings)
