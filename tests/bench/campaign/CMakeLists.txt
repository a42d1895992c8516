agv_add_test_folder(test_bench_campaign agv_bench_campaign)
# It decodes LCM telemetry: no strict aliasing (src/bench/CMakeLists.txt, lcm-gen).
set_source_files_properties(test_runner.cpp PROPERTIES COMPILE_OPTIONS -fno-strict-aliasing)

# hilbench certify against the sample firmware builds (real time, so run alone).
add_test(NAME bench.certify
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_certify.sh $<TARGET_FILE:hilbench>
                 $<TARGET_FILE:wheel_node> $<TARGET_FILE:wheel_node_drift>
                 ${PROJECT_SOURCE_DIR}/fixtures/campaigns/certify-wheel.yaml)
set_tests_properties(bench.certify PROPERTIES TIMEOUT 180 RUN_SERIAL TRUE)
