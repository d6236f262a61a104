cmake_minimum_required(VERSION 3.25)
project(eigenskill VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "Learning manipulation skills by combining PCA and adaptive B-spline interpolation")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(EIGENSKILL_NATIVE "Optimise for this machine's CPU (-march=native)" ON)
option(EIGENSKILL_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(EIGENSKILL_SIM "Build the MuJoCo robot cell" ON)
option(EIGENSKILL_TESTS "Build the tests" ON)
option(EIGENSKILL_BENCH "Build the benchmarks" ON)

include(GNUInstallDirs)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)  # the eigenspace's large products run on several threads
find_package(PkgConfig REQUIRED)

add_compile_options(-Wall -Wextra)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  # GCC 12 false positives: -Wrestrict on std::string concatenation (GCC bug 105651) and
  # -Wmaybe-uninitialized inside its own AVX-512 intrinsics when Eigen is inlined.
  add_compile_options(-Wno-restrict -Wno-maybe-uninitialized)
endif()
if(CMAKE_BUILD_TYPE STREQUAL "Release")
  add_compile_options(-O3)
  if(EIGENSKILL_NATIVE)
    add_compile_options(-march=native)
  endif()
endif()
if(EIGENSKILL_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# ---- the library: image → preprocess → eigenspace → skill, bspline, dataset, servo
add_library(eigenskill
  src/image/image.cpp src/image/image_io.cpp
  src/dataset/dataset.cpp
  src/preprocess/preprocess.cpp
  src/eigenspace/eigenspace.cpp
  src/bspline/knots.cpp src/bspline/controller.cpp src/bspline/training.cpp
  src/skill/skill.cpp src/skill/controllers.cpp src/skill/model_file.cpp
  src/servo/servo.cpp)
add_library(eigenskill::eigenskill ALIAS eigenskill)
target_include_directories(eigenskill PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(eigenskill PUBLIC Eigen3::Eigen Threads::Threads PRIVATE stb)
target_compile_features(eigenskill PUBLIC cxx_std_20)
if(EIGENSKILL_NATIVE AND CMAKE_BUILD_TYPE STREQUAL "Release")
  # Eigen's data layout depends on the SIMD level, so code linking the library must be compiled
  # for the same CPU: consumers of the exported target inherit -march=native. Configure with
  # -DEIGENSKILL_NATIVE=OFF for a portable package.
  target_compile_options(eigenskill PUBLIC -march=native)
endif()
set_target_properties(eigenskill PROPERTIES POSITION_INDEPENDENT_CODE ON)

# ---- the simulated robot cell (MuJoCo 2.2 offscreen through OSMesa)
if(EIGENSKILL_SIM)
  # Debian's mujocoConfig.cmake names a qhull include folder that the package does not ship,
  # so the library and header are found directly.
  find_library(MUJOCO_LIBRARY mujoco REQUIRED)
  find_path(MUJOCO_INCLUDE_DIR mujoco/mujoco.h REQUIRED)
  pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
  add_library(eigenskill_sim src/sim/sim.cpp src/sim/scenarios.cpp)
  add_library(eigenskill::sim ALIAS eigenskill_sim)
  target_link_libraries(eigenskill_sim PUBLIC eigenskill PRIVATE ${MUJOCO_LIBRARY} PkgConfig::OSMESA)
  target_include_directories(eigenskill_sim PRIVATE ${MUJOCO_INCLUDE_DIR})
  target_compile_definitions(eigenskill_sim PRIVATE
    EIGENSKILL_SCENE_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data/scenes"
    EIGENSKILL_INSTALLED_SCENE_DIR="${CMAKE_INSTALL_FULL_DATADIR}/eigenskill/scenes")
endif()

# ---- the command
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json REQUIRED)
if(NOT EIGENSKILL_SIM)
  message(FATAL_ERROR "the eigenskill command needs the simulated cell (EIGENSKILL_SIM=ON)")
endif()
add_executable(eigenskill_cli src/cli/main.cpp src/cli/experiments.cpp src/cli/sim_commands.cpp src/report/report.cpp)
set_target_properties(eigenskill_cli PROPERTIES OUTPUT_NAME eigenskill)
target_link_libraries(eigenskill_cli PRIVATE eigenskill CLI11::CLI11 fmt::fmt nlohmann_json::nlohmann_json)
target_compile_definitions(eigenskill_cli PRIVATE EIGENSKILL_VERSION="${PROJECT_VERSION}"
  EIGENSKILL_REPORT_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/scripts/report.py"
  EIGENSKILL_INSTALLED_REPORT_SCRIPT="${CMAKE_INSTALL_FULL_DATADIR}/eigenskill/report.py")
target_link_libraries(eigenskill_cli PRIVATE eigenskill_sim)
target_include_directories(eigenskill_cli PRIVATE src/cli src/report)

# ---- install + export: find_package(eigenskill) gives eigenskill::eigenskill
install(TARGETS eigenskill EXPORT eigenskillTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS eigenskill_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/eigenskill DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY data/scenes DESTINATION ${CMAKE_INSTALL_DATADIR}/eigenskill)
install(FILES scripts/report.py DESTINATION ${CMAKE_INSTALL_DATADIR}/eigenskill)
install(EXPORT eigenskillTargets NAMESPACE eigenskill:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/eigenskill)
include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/eigenskillConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/eigenskillConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/eigenskill)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/eigenskillConfigVersion.cmake COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/eigenskillConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/eigenskillConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/eigenskill)

add_subdirectory(examples)
if(EIGENSKILL_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(EIGENSKILL_BENCH AND NOT EIGENSKILL_SANITIZE)
  add_subdirectory(bench)
endif()
