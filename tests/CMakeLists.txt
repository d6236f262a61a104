find_package(GTest REQUIRED)
include(GoogleTest)

# One test executable per test file; every TEST becomes one CTest. A test links the shared library,
# its public face; a white-box test (INTERNAL: it includes headers under src/) links the objects.
function(eigenskill_test name)
  cmake_parse_arguments(PARSE_ARGV 1 T "INTERNAL" "" "")
  add_executable(${name} ${name}.cpp)
  if(T_INTERNAL)
    target_link_libraries(${name} PRIVATE eigenskill_objects ${EIGENSKILL_IMAGE_LIBRARIES})
  else()
    target_link_libraries(${name} PRIVATE eigenskill)
  endif()
  target_link_libraries(${name} PRIVATE GTest::gtest GTest::gtest_main ${T_UNPARSED_ARGUMENTS})
  target_compile_definitions(${name} PRIVATE EIGENSKILL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             EIGENSKILL_BINARY_DIR="${PROJECT_BINARY_DIR}")
  set(env "")
  if(EIGENSKILL_SANITIZE AND name STREQUAL "sim_test")
    # LeakSanitizer's stop-the-world tracer can crash at exit while Mesa's llvmpipe threads wind
    # down ("Tracer caught signal 11", a failure of the sanitizer, not a leak): the simulator's
    # tests keep AddressSanitizer's checks and skip the leak check; every other test keeps both.
    set(env ENVIRONMENT "ASAN_OPTIONS=detect_leaks=0")
  endif()
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST PROPERTIES TIMEOUT 600 ${env})
endfunction()

eigenskill_test(image_test)
eigenskill_test(dataset_test)
eigenskill_test(collect_test)
eigenskill_test(preprocess_test)
eigenskill_test(eigenspace_test INTERNAL)
eigenskill_test(bspline_test)
eigenskill_test(skill_test INTERNAL)
eigenskill_test(nearest_test INTERNAL)
eigenskill_test(noalloc_test)
eigenskill_test(int8_dot_test INTERNAL)
eigenskill_test(hostile_test)
if(EIGENSKILL_SIM)
  eigenskill_test(sim_test eigenskill_sim)
endif()

# The command end to end (shell + Debian's python3 for JSON checks).
set(cli_cases help numeric_csv)
if(EIGENSKILL_SIM)
  list(APPEND cli_cases bad_usage fig3 model_numpy table1_quick grasp_quick dof_quick servo_grasp servo_depth)
  if(EIGENSKILL_PYTHON)
    list(APPEND cli_cases robot_adapter)  # the adapter example is a Python program
  endif()
endif()
foreach(case ${cli_cases})
  add_test(NAME cli.${case} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR} ${case})
  set_tests_properties(cli.${case} PROPERTIES TIMEOUT 600)
endforeach()
if(EIGENSKILL_SIM)  # from here to the Python module: the simulated cell
  set_tests_properties(cli.table1_quick cli.servo_grasp cli.servo_depth PROPERTIES LABELS slow)

  # The long-running predictor over stdin and sockets, and the fast-start path.
  foreach(case stdin socket fast_start)
    add_test(NAME serve.${case} COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/serve_test.py ${PROJECT_BINARY_DIR} ${case})
    set_tests_properties(serve.${case} PROPERTIES TIMEOUT 300)
  endforeach()

  # The second hostile review's faults against the command (issue 31): serve, the robot adapter, files.
  foreach(case serve_utf8 serve_long_line serve_slow_client serve_memory serve_emfile robot_no_read robot_closed_stdin
               robot_orphan files servo_limits robot_session)
    add_test(NAME hostile_cli.${case} COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/hostile_cli_test.py ${PROJECT_BINARY_DIR} ${case})
    set_tests_properties(hostile_cli.${case} PROPERTIES TIMEOUT 300)
  endforeach()

  # The novelty tests against frames no training frame resembles, in both scenarios.
  foreach(scenario grasp hole)
    add_test(NAME novelty.${scenario} COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/novelty_test.py ${PROJECT_BINARY_DIR} ${scenario})
    set_tests_properties(novelty.${scenario} PROPERTIES TIMEOUT 600 LABELS slow)
  endforeach()

  # Install into a temporary prefix and build an example against it with find_package(eigenskill).
  add_test(NAME install.find_package COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
  set_tests_properties(install.find_package PROPERTIES TIMEOUT 600 LABELS slow)

  # Every code block of the API reference, compiled and run.
  if(EIGENSKILL_PYTHON)
    add_test(NAME docs.api COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/docs_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
    set_tests_properties(docs.api PROPERTIES TIMEOUT 300 LABELS slow)
  endif()

  # The HTML report in a real browser (headless Chromium).
  add_test(NAME report.browser COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/browser_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
  set_tests_properties(report.browser PROPERTIES TIMEOUT 300 LABELS slow)
endif()

# The Python module (pytest from Debian's python3-pytest, against the build tree).
if(EIGENSKILL_PYTHON)
  add_test(NAME python.module COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(python.module PROPERTIES TIMEOUT 600
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;EIGENSKILL_BUILD=${PROJECT_BINARY_DIR}")
endif()

# collect --robot (issue 30): through the adapter equals sim collect; 20 interrupted collections resumed.
set(collect_cases resume faults)
if(EIGENSKILL_PYTHON AND EIGENSKILL_SIM)
  list(APPEND collect_cases identity)  # the simulated cell behind the adapter is a Python program
endif()
foreach(case ${collect_cases})
  add_test(NAME collect.${case} COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/collect_test.py ${PROJECT_BINARY_DIR} ${case})
  set_tests_properties(collect.${case} PROPERTIES TIMEOUT 600)
endforeach()

# examples/06_camera_adapter.py: a video as the camera, an operator as the arm (python3-opencv).
add_test(NAME examples.camera_adapter COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/camera_adapter_test.py ${PROJECT_BINARY_DIR})
set_tests_properties(examples.camera_adapter PROPERTIES TIMEOUT 300)

# docs/robot-adapter.md's five commands as written: collect → train → inspect → servo --dry-run → servo.
if(EIGENSKILL_PYTHON AND EIGENSKILL_SIM)
  add_test(NAME docs.robot_guide COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/guide_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
  set_tests_properties(docs.robot_guide PROPERTIES TIMEOUT 600)
endif()
