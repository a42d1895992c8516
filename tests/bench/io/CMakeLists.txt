agv_add_test_folder(test_bench_io agv_bench_io)
# It decodes LCM telemetry: no strict aliasing (src/bench/CMakeLists.txt, lcm-gen).
set_source_files_properties(test_telemetry.cpp PROPERTIES COMPILE_OPTIONS -fno-strict-aliasing)

# The bridge against a real socketcand client: python-can.
add_executable(socketcand_peer_node socketcand_peer_node.cpp)
target_link_libraries(socketcand_peer_node PRIVATE agv_bench_io agv_warnings)
if(AGV_PYTHON)
  add_test(NAME bench.python_can_socketcand
           COMMAND ${AGV_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_python_can_socketcand.py
                   $<TARGET_FILE:socketcand_peer_node>)
  set_tests_properties(bench.python_can_socketcand PROPERTIES TIMEOUT 60)
endif()

# The telemetry types for Python (always) and Java (agvlcm.jar, when built): every
# message of a run's logs decodes with them (lcm-spy's own type lookup for Java).
set(agv_java_check)
if(AGV_LCM_TYPES_JAR)
  set(agv_java_check ${Java_JAVA_EXECUTABLE} ${Java_JAVAC_EXECUTABLE} ${AGV_LCM_TYPES_JAR} ${AGV_LCM_JAR})
endif()
add_test(NAME bench.telemetry_types
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_telemetry_types.sh $<TARGET_FILE:hilbench> ${AGV_LCM_PYTHON_DIR}
                 ${PROJECT_SOURCE_DIR}/fixtures ${agv_java_check})
set_tests_properties(bench.telemetry_types PROPERTIES TIMEOUT 120)
