find_package(benchmark REQUIRED)
add_executable(eigenskill_bench bench_main.cpp)
target_link_libraries(eigenskill_bench PRIVATE eigenskill_objects ${EIGENSKILL_IMAGE_LIBRARIES} benchmark::benchmark)  # it times internals too
# Optional: the same fits with OpenCV's cv::PCA for the comparison in the issue notes.
# (Debian's libopencv-core-dev ships no CMake config, so the library is found directly.)
find_library(OPENCV_CORE opencv_core)
find_path(OPENCV_INCLUDE opencv2/core.hpp PATH_SUFFIXES opencv4)
if(OPENCV_CORE AND OPENCV_INCLUDE)
  add_executable(eigenskill_bench_opencv opencv_pca.cpp)
  target_include_directories(eigenskill_bench_opencv SYSTEM PRIVATE ${OPENCV_INCLUDE})
  target_link_libraries(eigenskill_bench_opencv PRIVATE ${OPENCV_CORE} benchmark::benchmark Eigen3::Eigen)
endif()
# The served round trip as a client sees it (run: serve_roundtrip build/eigenskill).
add_executable(serve_roundtrip serve_roundtrip.cpp)
target_link_libraries(serve_roundtrip PRIVATE eigenskill)
