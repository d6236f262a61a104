# Builds examples 01 and 03 against eigenskill found by find_package — an installed tree
# (CMAKE_PREFIX_PATH=PREFIX) or the build tree itself (CMAKE_PREFIX_PATH=build) — with whatever
# compiler flags the consumer chooses: the library's Eigen layout does not depend on them.
cmake_minimum_required(VERSION 3.25)
project(eigenskill_consumer CXX)
find_package(eigenskill REQUIRED)
add_executable(consumer ../01_eigenspace.cpp)
target_link_libraries(consumer PRIVATE eigenskill::eigenskill)
add_executable(consumer_sim ../03_grasp_servo.cpp)  # the simulated cell: eigenskill::sim
target_link_libraries(consumer_sim PRIVATE eigenskill::sim)
