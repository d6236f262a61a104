find_package(benchmark REQUIRED)
add_executable(eigenskill_bench bench_main.cpp)
target_link_libraries(eigenskill_bench PRIVATE eigenskill benchmark::benchmark)
# Optional: the same fits with OpenCV's cv::PCA for the comparison in the issue notes.
find_package(OpenCV QUIET COMPONENTS core)
if(OpenCV_FOUND)
  add_executable(eigenskill_bench_opencv opencv_pca.cpp)
  target_link_libraries(eigenskill_bench_opencv PRIVATE ${OpenCV_LIBS} benchmark::benchmark Eigen3::Eigen)
endif()
