# One test executable per source folder; each tests/X/test_Y.cpp mirrors src/X/Y.cpp.
# agv_add_test_folder(NAME LIBS...) builds every test_*.cpp of the calling folder into
# one GoogleTest executable and registers each test case with ctest.
function(agv_add_test_folder name)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
  if(NOT sources)
    return()
  endif()
  add_executable(${name} ${sources})
  target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main agv_warnings)
  target_compile_definitions(${name} PRIVATE
    AGV_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    AGV_FIXTURES_DIR="${PROJECT_SOURCE_DIR}/fixtures")
  gtest_discover_tests(${name} WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR} DISCOVERY_TIMEOUT 60
    PROPERTIES ${AGV_TEST_PROPERTIES})
endfunction()

add_subdirectory(yaml_input)
add_subdirectory(can)
add_subdirectory(qemu)
add_subdirectory(analyzer)
if(NOT AGV_BUILD_ANALYZER_ONLY)
  add_subdirectory(plant)
  add_subdirectory(bench)
  add_subdirectory(bad_inputs)
  add_subdirectory(firmware)
  add_subdirectory(crash)
endif()
add_subdirectory(report_browser)
