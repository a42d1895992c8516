agv_add_test_folder(test_can agv::can ZLIB::ZLIB)

# Cross-check of bit timing against can-utils' can-calc-bit-timing (installed by
# scripts/setup with can-utils); tshark reads back our pcapng files.
find_program(AGV_CAN_CALC_BIT_TIMING can-calc-bit-timing)
find_program(AGV_TSHARK tshark)
if(AGV_CAN_CALC_BIT_TIMING)
  target_compile_definitions(test_can PRIVATE AGV_CAN_CALC_BIT_TIMING="${AGV_CAN_CALC_BIT_TIMING}")
endif()
if(AGV_TSHARK)
  target_compile_definitions(test_can PRIVATE AGV_TSHARK="${AGV_TSHARK}")
endif()

# Test helper for the cantools cross-check: our codec on the command line.
add_executable(dbc_crosscheck dbc_crosscheck.cpp)
target_link_libraries(dbc_crosscheck PRIVATE agv::can CLI11::CLI11 nlohmann_json::nlohmann_json agv_warnings)

if(AGV_PYTHON)
  # cantools decodes what we encode and the other way round; fails on any disagreement.
  add_test(NAME can.dbc_cantools_crosscheck
           COMMAND ${AGV_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/cantools_crosscheck.py
                   --tool $<TARGET_FILE:dbc_crosscheck>
                   --dbc ${PROJECT_SOURCE_DIR}/fixtures/agv.dbc
                   --dbc ${PROJECT_SOURCE_DIR}/fixtures/dbc/codec_mix.dbc
                   --seed 20261213 --per-message 200
                   --workdir ${CMAKE_CURRENT_BINARY_DIR}/cantools_crosscheck)
endif()

# CAN FD (and classical) frames in files python-can writes, read by python-can and by us.
add_executable(trace_dump trace_dump.cpp)
target_link_libraries(trace_dump PRIVATE agv::can agv_warnings)
if(AGV_PYTHON)
  add_test(NAME can.python_can_fd_crosscheck
           COMMAND ${AGV_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/python_can_fd_crosscheck.py
                   --tool $<TARGET_FILE:trace_dump> --workdir ${CMAKE_CURRENT_BINARY_DIR}/python_can_fd)
endif()

if(AGV_PYTHON)
  # The DBC corpus (fixtures/dbc/corpus: every construct and attribute type, extended
  # multiplexing, CAN FD, long names, a transmitter missing from BU_): cantools in strict
  # mode and ours read the same messages, ids, lengths, FD marks, senders, cycle times and
  # signals.
  file(GLOB agv_dbc_corpus ${PROJECT_SOURCE_DIR}/fixtures/dbc/corpus/*.dbc)
  set(agv_dbc_corpus_args)
  foreach(f ${agv_dbc_corpus})
    list(APPEND agv_dbc_corpus_args --dbc ${f})
  endforeach()
  add_test(NAME can.dbc_corpus_cantools
           COMMAND ${AGV_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/cantools_crosscheck.py --describe-only
                   --tool $<TARGET_FILE:dbc_crosscheck> --seed 1 ${agv_dbc_corpus_args}
                   --workdir ${CMAKE_CURRENT_BINARY_DIR}/dbc_corpus)
endif()

# Writes the pcapng fixtures (scripts/make-trace-fixtures).
add_executable(make_trace_fixtures make_trace_fixtures.cpp)
target_link_libraries(make_trace_fixtures PRIVATE agv::can agv_warnings)

# Test helper for the trace cross-checks against python-can and tshark: our readers'
# frames as JSON.
add_executable(trace_json trace_json.cpp)
target_link_libraries(trace_json PRIVATE agv::can nlohmann_json::nlohmann_json agv_warnings)

if(AGV_PYTHON)
  # Every frame and timestamp of seeded random BLF files (python-can's BLFWriter and the
  # script's own writer of Vector's variants) and of the BLF fixtures, against BLFReader.
  file(GLOB agv_blf_fixtures ${PROJECT_SOURCE_DIR}/fixtures/traces/*.blf)
  add_test(NAME can.blf_python_can_crosscheck
           COMMAND ${AGV_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/blf_crosscheck.py
                   --tool $<TARGET_FILE:trace_json> --seed 20261215
                   --workdir ${CMAKE_CURRENT_BINARY_DIR}/blf_crosscheck ${agv_blf_fixtures})
endif()

if(AGV_PYTHON)
  # PEAK TRC 1.0 to 2.1: seeded random files (python-can's TRCWriter and PEAK's layouts)
  # and the TRC fixtures, frame by frame against python-can's TRCReader.
  file(GLOB agv_trc_fixtures ${PROJECT_SOURCE_DIR}/fixtures/traces/*.trc)
  add_test(NAME can.trc_python_can_crosscheck
           COMMAND ${AGV_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/trc_crosscheck.py
                   --tool $<TARGET_FILE:trace_json> --seed 20261215
                   --workdir ${CMAKE_CURRENT_BINARY_DIR}/trc_crosscheck ${agv_trc_fixtures})
  # ... and it reports a frame whose data differs by one bit (frame_compare.py).
  add_test(NAME can.trc_crosscheck_tampered
           COMMAND ${AGV_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/trc_crosscheck.py
                   --tool ${CMAKE_CURRENT_SOURCE_DIR}/tampered_trace_json.py --seed 20261215
                   --workdir ${CMAKE_CURRENT_BINARY_DIR}/trc_crosscheck_tampered)
  set_tests_properties(can.trc_crosscheck_tampered PROPERTIES
                       ENVIRONMENT "TRACE_JSON=$<TARGET_FILE:trace_json>"
                       PASS_REGULAR_EXPRESSION "pycan-v2.1.trc: frame [0-9]+: data python-can '[0-9A-F]*', ours '[0-9A-F]*'")
endif()

if(AGV_PYTHON AND AGV_TSHARK)
  # Linux cooked captures (SLL, SLL2; pcap and pcapng) of CAN and CAN FD among other
  # protocols: every CAN frame as tshark dissects it.
  add_test(NAME can.sll_tshark_crosscheck
           COMMAND ${AGV_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/sll_crosscheck.py
                   --tool $<TARGET_FILE:trace_json> --tshark ${AGV_TSHARK} --seed 20261215
                   --workdir ${CMAKE_CURRENT_BINARY_DIR}/sll_crosscheck
                   ${PROJECT_SOURCE_DIR}/fixtures/traces/cooked-sll.pcap
                   ${PROJECT_SOURCE_DIR}/fixtures/traces/cooked-sll2-any.pcapng)
  # ... and it reports a frame whose data differs by one bit (frame_compare.py).
  add_test(NAME can.sll_crosscheck_tampered
           COMMAND ${AGV_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/sll_crosscheck.py
                   --tool ${CMAKE_CURRENT_SOURCE_DIR}/tampered_trace_json.py --tshark ${AGV_TSHARK}
                   --seed 20261215 --workdir ${CMAKE_CURRENT_BINARY_DIR}/sll_crosscheck_tampered)
  set_tests_properties(can.sll_crosscheck_tampered PROPERTIES
                       ENVIRONMENT "TRACE_JSON=$<TARGET_FILE:trace_json>"
                       PASS_REGULAR_EXPRESSION "sll.pcap: frame [0-9]+: data tshark '[0-9A-F]*', ours '[0-9A-F]*'")
endif()

find_program(AGV_LOG2LONG log2long)
if(AGV_PYTHON AND AGV_LOG2LONG)
  # candump's screen output (-ta, -tz, -td, -x) as can-utils' log2long prints a random
  # log, read back equal to the log; candump logs with 1 to 9 timestamp decimals.
  add_test(NAME can.candump_screen_log2long_crosscheck
           COMMAND ${AGV_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/candump_screen_crosscheck.py
                   --tool $<TARGET_FILE:trace_json> --log2long ${AGV_LOG2LONG} --seed 20261215
                   --workdir ${CMAKE_CURRENT_BINARY_DIR}/candump_screen_crosscheck)
endif()
