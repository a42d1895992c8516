# Both HTML reports opened in a real browser: Debian's chromium, driven by chromium-driver
# through Selenium (python3-selenium, the system Python's), for a passing and a failing
# run each (report_browser_test.py says what is checked). Screenshots and printed PDFs
# stay in this folder of the build tree. ctest label: browser.
# Default preset only: under the sanitizers the paper campaign alone would pass the
# test's two minutes, and the pages do not depend on how the tools were compiled (the
# page tests of tests/analyzer and tests/bench/campaign run in both presets).
if(CMAKE_CXX_FLAGS MATCHES "-fsanitize")
  return()
endif()
# The system Python: python3-selenium is a Debian package, not in build/venv.
find_program(AGV_SYSTEM_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(AGV_SYSTEM_PYTHON)
  set(script ${CMAKE_CURRENT_SOURCE_DIR}/report_browser_test.py)
  if(TARGET cananalyze)
    add_test(NAME report_browser.analyzer
             COMMAND ${AGV_SYSTEM_PYTHON} ${script} analyzer $<TARGET_FILE:cananalyze> ${PROJECT_SOURCE_DIR}
                     ${CMAKE_CURRENT_BINARY_DIR}/analyzer)
    set_tests_properties(report_browser.analyzer PROPERTIES LABELS browser TIMEOUT 180)
  endif()
  if(TARGET hilbench)
    add_test(NAME report_browser.bench
             COMMAND ${AGV_SYSTEM_PYTHON} ${script} bench $<TARGET_FILE:hilbench> ${PROJECT_SOURCE_DIR}
                     ${CMAKE_CURRENT_BINARY_DIR}/bench)
    set_tests_properties(report_browser.bench PROPERTIES LABELS browser TIMEOUT 300)
  endif()
endif()
