# Builds example 01 against an installed eigenskill: find_package(eigenskill) → eigenskill::eigenskill.
cmake_minimum_required(VERSION 3.25)
project(eigenskill_consumer CXX)
find_package(eigenskill REQUIRED)
add_executable(consumer ../01_eigenspace.cpp)
target_link_libraries(consumer PRIVATE eigenskill::eigenskill)
