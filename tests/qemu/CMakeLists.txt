# Tests on a real Linux CAN stack, in a Debian kernel booted under QEMU (boot-guest).
add_executable(socketcan_probe socketcan_probe.cpp)
target_link_libraries(socketcan_probe PRIVATE agv::can agv_warnings)
add_test(NAME qemu.socketcan COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_socketcan.sh $<TARGET_FILE:socketcan_probe>)
set_tests_properties(qemu.socketcan PROPERTIES TIMEOUT 400 RESOURCE_LOCK qemu)

# can-utils' canbusload in its three modes against canbusload_frame_bits().
add_executable(canbusload_frames canbusload_frames.cpp)
target_link_libraries(canbusload_frames PRIVATE agv::can agv_warnings)
add_test(NAME qemu.canbusload COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_canbusload.sh $<TARGET_FILE:canbusload_frames>)
set_tests_properties(qemu.canbusload PROPERTIES TIMEOUT 400 RESOURCE_LOCK qemu)

# cananalyze's live SocketCAN input against candump on the same traffic.
add_test(NAME qemu.cananalyze_live COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_cananalyze_live.sh $<TARGET_FILE:cananalyze>)
set_tests_properties(qemu.cananalyze_live PROPERTIES TIMEOUT 400 RESOURCE_LOCK qemu)

# CAN FD on vcan (mtu 72): live and logged figures agree, candump's log round-trips.
add_executable(fd_roundtrip fd_roundtrip.cpp)
target_link_libraries(fd_roundtrip PRIVATE agv::can agv_warnings)
add_test(NAME qemu.canfd COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_canfd.sh $<TARGET_FILE:cananalyze> $<TARGET_FILE:fd_roundtrip>)
set_tests_properties(qemu.canfd PROPERTIES TIMEOUT 400 RESOURCE_LOCK qemu)

# The bench itself over SocketCAN, the sample firmware as node 2 on the other controller.
if(NOT AGV_BUILD_ANALYZER_ONLY)
  add_test(NAME qemu.bench_socketcan
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_bench.sh $<TARGET_FILE:hilbench> $<TARGET_FILE:wheel_node>
                   $<TARGET_FILE:cananalyze> ${PROJECT_SOURCE_DIR}/fixtures/agv.dbc
                   ${PROJECT_SOURCE_DIR}/fixtures/campaigns/socketcan-wheel.yaml)
  if(CMAKE_CXX_FLAGS MATCHES "-fsanitize")
    # Sanitized bench, firmware and analyzer on an emulated CPU: on a loaded 2-core host the
    # guest took more than the default 300 s to finish its script.
    set_tests_properties(qemu.bench_socketcan PROPERTIES TIMEOUT 800 RESOURCE_LOCK qemu
                         ENVIRONMENT AGV_QEMU_TIMEOUT=700)
  else()
    set_tests_properties(qemu.bench_socketcan PROPERTIES TIMEOUT 400 RESOURCE_LOCK qemu)
  endif()

  # Two real wheel nodes on one interface: two sample firmwares as nodes 2 and 3 on can1.
  # Not under the sanitizers: there the bench ran 165 s behind real time on an emulated
  # CPU with three sanitized processes, and a run that far behind judges nothing.
  if(NOT CMAKE_CXX_FLAGS MATCHES "-fsanitize")
  add_test(NAME qemu.bench_two_real_nodes
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_bench_two.sh $<TARGET_FILE:hilbench> $<TARGET_FILE:wheel_node>
                   $<TARGET_FILE:cananalyze> ${PROJECT_SOURCE_DIR}/fixtures/agv.dbc
                   ${PROJECT_SOURCE_DIR}/fixtures/campaigns/socketcan-two-wheels.yaml)
  set_tests_properties(qemu.bench_two_real_nodes PROPERTIES TIMEOUT 400 RESOURCE_LOCK qemu)
  endif()
endif()
