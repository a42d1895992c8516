# Shared timing and statistics of the benchmark programs (header only).
add_library(agv_bench_common INTERFACE)
target_include_directories(agv_bench_common INTERFACE ${PROJECT_SOURCE_DIR}/benchmarks)
