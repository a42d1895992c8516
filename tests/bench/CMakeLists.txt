# tests/bench mirrors src/bench: one GoogleTest executable per folder, each linked to the
# library of its folder (and what the tests themselves need), plus the scheduler's at the
# root and the command line's scripts.
agv_add_test_folder(test_bench_scheduler agv_bench_scheduler)
add_subdirectory(bus)
add_subdirectory(nodes)
add_subdirectory(io)
add_subdirectory(campaign)

# hilbench from the command line (bad campaign, shards and merge, pcapng through tshark).
add_test(NAME bench.hilbench_cli
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_hilbench_cli.sh $<TARGET_FILE:hilbench>
                 ${PROJECT_SOURCE_DIR}/fixtures)
set_tests_properties(bench.hilbench_cli PROPERTIES TIMEOUT 120)

# hilbench's real-time scheduling, obtained and refused (summary.json, stderr).
add_test(NAME bench.hilbench_realtime
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_hilbench_realtime.sh $<TARGET_FILE:hilbench>
                 ${PROJECT_SOURCE_DIR}/fixtures)
set_tests_properties(bench.hilbench_realtime PROPERTIES TIMEOUT 120)

# Every #include in src/bench keeps the rule of docs/architecture.md ("Inside the bench").
add_test(NAME bench.layout
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_layout.sh ${PROJECT_SOURCE_DIR}/src/bench)
# ... and the check fails on a tree that breaks it (nodes/ including the campaign).
add_test(NAME bench.layout_breach
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_layout.sh ${CMAKE_CURRENT_SOURCE_DIR}/layout_breach/bench)
set_tests_properties(bench.layout_breach PROPERTIES
                     PASS_REGULAR_EXPRESSION "breach.hpp:4: error: nodes/ may not include \"bench/campaign/campaign.hpp\"")

# hilbench under hostile conditions: a report set or a scenario's set in the way, two runs
# racing into one --out, a full disk (a small tmpfs), the umask's mode, path-like names in a
# summary.json, a partial merge over an earlier full one.
add_test(NAME bench.hostile
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/hostile_test.sh $<TARGET_FILE:hilbench> ${PROJECT_SOURCE_DIR})
set_tests_properties(bench.hostile PROPERTIES TIMEOUT 600)

# Soak: many short scenarios with -j 2, resident set and descriptors sampled (400 in CI,
# AGV_SOAK_BENCH=1 for 1000), judged by soak_bounds.py.
add_test(NAME bench.soak
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/soak_test.sh $<TARGET_FILE:hilbench> ${PROJECT_SOURCE_DIR})
set_tests_properties(bench.soak PROPERTIES TIMEOUT 3600)
# The soak's bounds (soak_bounds.py) on planted series: flat and kept-size growth pass,
# the growth and the end peak measured before the details were kept on disk fail.
add_test(NAME bench.soak_bounds COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/soak_bounds_test.py)

# The bench and the analyzer agree: every paper scenario's trace.bench, analysed by
# cananalyze with the requirements.yaml the bench wrote, gives the bench's pass/fail.
if(TARGET cananalyze)
  add_test(NAME bench.agreement
           COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/agreement_test.py $<TARGET_FILE:hilbench>
                   $<TARGET_FILE:cananalyze> ${PROJECT_SOURCE_DIR})
  set_tests_properties(bench.agreement PROPERTIES TIMEOUT 1200)
endif()

# The paper campaign as a Slurm array job of 3 shards (scripts/slurm/campaign.sbatch) on a
# one-node cluster started by the test, merged, against one process: equal verdicts,
# byte-identical traces. Skipped (with the reason) without slurm-wlm and munge.
add_test(NAME bench.slurm_campaign
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_slurm_campaign.sh $<TARGET_FILE:hilbench>
                 ${PROJECT_SOURCE_DIR}/fixtures ${PROJECT_SOURCE_DIR}/scripts/slurm/campaign.sbatch
                 ${CMAKE_CURRENT_BINARY_DIR}/slurm)
set_tests_properties(bench.slurm_campaign PROPERTIES TIMEOUT 480 SKIP_RETURN_CODE 77)

# The paper campaign across seeds (fixtures/campaigns/paper-seeds.yaml, generated from
# paper.yaml by the script): every verdict must PASS, and the fixture must be what
# paper.yaml gives. Its failing side: rough-floor at seed 35, which still misses its goal
# (docs/bench.md, "The paper campaign across seeds"; when it no longer does, the sweep's
# rough-floor seeds grow and this case moves to the next failing seed).
add_test(NAME bench.seed_sweep
         COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/seed_sweep_test.py $<TARGET_FILE:hilbench> ${PROJECT_SOURCE_DIR})
set_tests_properties(bench.seed_sweep PROPERTIES TIMEOUT 300)
add_test(NAME bench.seed_sweep_sees_a_failing_seed
         COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/seed_sweep_test.py $<TARGET_FILE:hilbench> ${PROJECT_SOURCE_DIR}
                 --only rough-floor:35)
set_tests_properties(bench.seed_sweep_sees_a_failing_seed PROPERTIES
                     PASS_REGULAR_EXPRESSION "rough-floor-s35: FAIL goal_reached")
