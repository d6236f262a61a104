find_package(GTest REQUIRED)
include(GoogleTest)

# One test executable per test file; every TEST becomes one CTest.
function(eigenskill_test name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE eigenskill GTest::gtest GTest::gtest_main ${ARGN})
  target_compile_definitions(${name} PRIVATE EIGENSKILL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             EIGENSKILL_BINARY_DIR="${PROJECT_BINARY_DIR}")
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST PROPERTIES TIMEOUT 600)
endfunction()

eigenskill_test(image_test)
eigenskill_test(dataset_test)
eigenskill_test(preprocess_test)
eigenskill_test(eigenspace_test)
eigenskill_test(bspline_test)
eigenskill_test(skill_test)
