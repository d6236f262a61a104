cmake_minimum_required(VERSION 3.25)
project(eigenskill VERSION 0.2.0 LANGUAGES C CXX
        DESCRIPTION "Learning manipulation skills by combining PCA and adaptive B-spline interpolation")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(EIGENSKILL_NATIVE "Optimise the library for this machine's CPU (-march=native)" ON)
option(EIGENSKILL_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(EIGENSKILL_TESTS "Build the tests" ON)
option(EIGENSKILL_BENCH "Build the benchmarks" ON)
option(EIGENSKILL_FUZZ "Build the libFuzzer targets (clang; see make fuzz)" OFF)
# Off: no MuJoCo/OSMesa at all — the library, the command without `sim` and `experiment` (servo
# and collect drive a robot program), the Python module without eigenskill.Cell, and their tests.
option(EIGENSKILL_SIM "Build the simulated robot cell (MuJoCo) and the paper's experiments" ON)

include(GNUInstallDirs)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)  # the eigenspace's large products run on several threads
find_package(PkgConfig REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json REQUIRED)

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
if(EIGENSKILL_FUZZ)  # coverage for libFuzzer everywhere; the fuzz targets add the fuzzer's main
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()
# Shared libraries find each other next to the executable, in the build and the installed tree.
set(CMAKE_INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
# The shared libraries export what the public headers mark EIGENSKILL_EXPORT (eigenskill/export.hpp)
# and nothing else: not detail::, not the private headers under src/, not Eigen's instantiations.
set(CMAKE_CXX_VISIBILITY_PRESET hidden)

# ---- the core library: image → dataset → preprocess → eigenspace → bspline → skill → servo.
# Eigen and the standard library only; libpng and libjpeg-turbo decode images, privately.
find_package(PNG REQUIRED)
pkg_check_modules(TURBOJPEG REQUIRED IMPORTED_TARGET libturbojpeg)
set(EIGENSKILL_IMAGE_LIBRARIES PNG::PNG PkgConfig::TURBOJPEG)
add_library(eigenskill_objects OBJECT
  src/util/files.cpp src/util/symmetric_eigen.cpp
  src/image/image.cpp src/image/image_io.cpp
  src/dataset/dataset.cpp src/dataset/collect.cpp
  src/preprocess/preprocess.cpp
  src/eigenspace/eigenspace.cpp src/eigenspace/halves.cpp src/eigenspace/exact.cpp src/eigenspace/randomized.cpp src/eigenspace/gha.cpp
  src/eigenspace/streaming.cpp
  src/bspline/knots.cpp src/bspline/controller.cpp src/bspline/fitting.cpp src/bspline/dual_solver.cpp
  src/bspline/knot_adaptation.cpp src/bspline/training.cpp
  src/skill/skill.cpp src/skill/controllers.cpp src/skill/model_file.cpp src/skill/crc32.cpp
  src/skill/options_table.cpp src/skill/novelty.cpp src/skill/nearest.cpp src/skill/projection.cpp src/skill/int8_dot.cpp
  src/servo/servo.cpp src/servo/trial.cpp src/servo/frame_files.cpp src/servo/robot_program.cpp
  src/json/json.cpp)
target_include_directories(eigenskill_objects PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(eigenskill_objects PRIVATE ${EIGENSKILL_IMAGE_LIBRARIES} nlohmann_json::nlohmann_json)  # src/json only, header-only
target_compile_features(eigenskill_objects PUBLIC cxx_std_20)
# Eigen's memory layout must not depend on the SIMD level, or a consumer compiled with other
# flags than the library frees Eigen's buffers the wrong way (a double free) or reads vectors at
# the wrong alignment. So every user of the library gets the same layout, whatever its -march:
# heap buffers aligned to 64 bytes by Eigen's own allocator, fixed-size objects to 16.
target_compile_definitions(eigenskill_objects PUBLIC EIGEN_MAX_ALIGN_BYTES=64 EIGEN_MAX_STATIC_ALIGN_BYTES=16)
target_link_libraries(eigenskill_objects PUBLIC Eigen3::Eigen Threads::Threads)
add_library(eigenskill SHARED $<TARGET_OBJECTS:eigenskill_objects>)
add_library(eigenskill::eigenskill ALIAS eigenskill)
target_include_directories(eigenskill PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(eigenskill PUBLIC cxx_std_20)
target_compile_definitions(eigenskill PUBLIC EIGEN_MAX_ALIGN_BYTES=64 EIGEN_MAX_STATIC_ALIGN_BYTES=16)
target_link_libraries(eigenskill PUBLIC Eigen3::Eigen Threads::Threads PRIVATE ${EIGENSKILL_IMAGE_LIBRARIES})
set_target_properties(eigenskill PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
                      SKIP_BUILD_RPATH ON INSTALL_RPATH "")  # needs no library of ours (see the command below)

if(EIGENSKILL_SIM)
# ---- the simulated robot cell (MuJoCo 2.2 offscreen through OSMesa)
# Debian's mujocoConfig.cmake names a qhull include folder that the package does not ship,
# so the library and header are found directly. Neither MuJoCo nor OSMesa is linked: the cell
# opens them with dlopen when the first one is made (src/sim/runtime.hpp), so commands and
# programs that do not simulate start without loading them.
find_library(MUJOCO_LIBRARY mujoco REQUIRED)
find_path(MUJOCO_INCLUDE_DIR mujoco/mujoco.h REQUIRED)
pkg_check_modules(OSMESA REQUIRED osmesa)
find_library(OSMESA_LIBRARY NAMES ${OSMESA_LIBRARIES} HINTS ${OSMESA_LIBRARY_DIRS} REQUIRED)
get_filename_component(MUJOCO_LIBRARY_REAL ${MUJOCO_LIBRARY} REALPATH)
get_filename_component(OSMESA_LIBRARY_REAL ${OSMESA_LIBRARY} REALPATH)
add_library(eigenskill_sim_objects OBJECT src/sim/sim.cpp src/sim/scenarios.cpp src/sim/runtime.cpp)
target_link_libraries(eigenskill_sim_objects PUBLIC eigenskill_objects)
target_include_directories(eigenskill_sim_objects PRIVATE ${MUJOCO_INCLUDE_DIR} ${OSMESA_INCLUDE_DIRS})
target_compile_definitions(eigenskill_sim_objects PRIVATE
  EIGENSKILL_MUJOCO_LIBRARY="${MUJOCO_LIBRARY_REAL}" EIGENSKILL_OSMESA_LIBRARY="${OSMESA_LIBRARY_REAL}"
  EIGENSKILL_SCENE_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data/scenes"
  EIGENSKILL_INSTALLED_SCENE_DIR="${CMAKE_INSTALL_FULL_DATADIR}/eigenskill/scenes")
add_library(eigenskill_sim SHARED $<TARGET_OBJECTS:eigenskill_sim_objects>)
add_library(eigenskill::sim ALIAS eigenskill_sim)
set_target_properties(eigenskill_sim PROPERTIES BUILD_WITH_INSTALL_RPATH ON INSTALL_RPATH "$ORIGIN" EXPORT_NAME sim VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
target_link_libraries(eigenskill_sim PUBLIC eigenskill PRIVATE ${CMAKE_DL_LIBS})

# ---- the paper's experiments (Table 1, grasp, Fig. 3) and the report
add_library(eigenskill_experiments_objects OBJECT
  src/experiments/workspace.cpp src/experiments/trial.cpp src/experiments/fig3.cpp src/experiments/table1.cpp
  src/experiments/grasp.cpp src/experiments/dof.cpp src/experiments/novelty.cpp src/experiments/json.cpp)
target_link_libraries(eigenskill_experiments_objects PUBLIC eigenskill_objects PRIVATE nlohmann_json::nlohmann_json)
add_library(eigenskill_experiments SHARED $<TARGET_OBJECTS:eigenskill_experiments_objects>)
add_library(eigenskill::experiments ALIAS eigenskill_experiments)
set_target_properties(eigenskill_experiments PROPERTIES BUILD_WITH_INSTALL_RPATH ON INSTALL_RPATH "$ORIGIN" EXPORT_NAME experiments VERSION ${PROJECT_VERSION}
                      SOVERSION ${PROJECT_VERSION_MAJOR})
target_link_libraries(eigenskill_experiments PUBLIC eigenskill_sim)
endif()

add_library(eigenskill_report_objects OBJECT src/report/report.cpp)
target_link_libraries(eigenskill_report_objects PUBLIC eigenskill_objects PRIVATE nlohmann_json::nlohmann_json)
target_compile_definitions(eigenskill_report_objects PRIVATE
  EIGENSKILL_REPORT_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/scripts/report.py"
  EIGENSKILL_INSTALLED_REPORT_SCRIPT="${CMAKE_INSTALL_FULL_DATADIR}/eigenskill/report.py")
add_library(eigenskill_report SHARED $<TARGET_OBJECTS:eigenskill_report_objects>)
add_library(eigenskill::report ALIAS eigenskill_report)
set_target_properties(eigenskill_report PROPERTIES BUILD_WITH_INSTALL_RPATH ON INSTALL_RPATH "$ORIGIN" EXPORT_NAME report VERSION ${PROJECT_VERSION}
                      SOVERSION ${PROJECT_VERSION_MAJOR})
target_link_libraries(eigenskill_report PUBLIC eigenskill)

# ---- the command
add_executable(eigenskill_cli
  src/cli/main.cpp src/cli/common.cpp src/cli/train.cpp src/cli/predict.cpp src/cli/evaluate.cpp
  src/cli/inspect.cpp src/cli/servo.cpp src/cli/report.cpp src/cli/serve.cpp src/cli/collect.cpp)
# No RUNPATH at all: the command loads no shared library of ours. (CMake's computed build RUNPATH
# for these targets held empty entries, i.e. the current folder: every start searched it first,
# and a library planted there would have been loaded.)
set_target_properties(eigenskill_cli PROPERTIES OUTPUT_NAME eigenskill SKIP_BUILD_RPATH ON INSTALL_RPATH "")
# The command links the library's objects directly: one executable with no libraries of ours to
# load and relocate at start-up (a one-shot `eigenskill predict` is dominated by start-up).
target_sources(eigenskill_cli PRIVATE $<TARGET_OBJECTS:eigenskill_objects> $<TARGET_OBJECTS:eigenskill_report_objects>)
if(EIGENSKILL_SIM)
  target_sources(eigenskill_cli PRIVATE src/cli/sim.cpp src/cli/experiment.cpp $<TARGET_OBJECTS:eigenskill_sim_objects>
                 $<TARGET_OBJECTS:eigenskill_experiments_objects>)
endif()
target_include_directories(eigenskill_cli PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_definitions(eigenskill_cli PRIVATE EIGEN_MAX_ALIGN_BYTES=64 EIGEN_MAX_STATIC_ALIGN_BYTES=16)
target_link_libraries(eigenskill_cli PRIVATE Eigen3::Eigen Threads::Threads ${EIGENSKILL_IMAGE_LIBRARIES} ${CMAKE_DL_LIBS}
                      CLI11::CLI11 fmt::fmt nlohmann_json::nlohmann_json)
target_compile_definitions(eigenskill_cli PRIVATE EIGENSKILL_VERSION="${PROJECT_VERSION}" EIGENSKILL_WITH_SIM=$<BOOL:${EIGENSKILL_SIM}>)

# ---- the Python module (pybind11 against Debian's /usr/bin/python3): build/python/eigenskill
option(EIGENSKILL_PYTHON "Build the Python module" ON)
if(EIGENSKILL_PYTHON)
  set(Python_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "the interpreter the module is built for")
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 CONFIG REQUIRED)
  set(EIGENSKILL_PYTHON_DIR ${CMAKE_CURRENT_BINARY_DIR}/python/eigenskill)
  pybind11_add_module(eigenskill_python NO_EXTRAS src/python/module.cpp)  # no LTO: GCC 12 warns falsely through it
  set_target_properties(eigenskill_python PROPERTIES OUTPUT_NAME _eigenskill LIBRARY_OUTPUT_DIRECTORY ${EIGENSKILL_PYTHON_DIR}
                        BUILD_WITH_INSTALL_RPATH ON  # the build tree's and the installed layout, one RUNPATH
                        INSTALL_RPATH "$ORIGIN/../..:$ORIGIN/../../../../${CMAKE_INSTALL_LIBDIR}")
  target_link_libraries(eigenskill_python PRIVATE eigenskill $<$<BOOL:${EIGENSKILL_SIM}>:eigenskill_sim>)
  target_compile_definitions(eigenskill_python PRIVATE EIGENSKILL_VERSION="${PROJECT_VERSION}" EIGENSKILL_WITH_SIM=$<BOOL:${EIGENSKILL_SIM}>)
  foreach(f __init__.py __init__.pyi py.typed)
    configure_file(python/eigenskill/${f} ${EIGENSKILL_PYTHON_DIR}/${f} COPYONLY)
  endforeach()
  # cmake --install puts the package beside the interpreter's own site packages under the prefix
  # (/usr/local/lib/python3.11/dist-packages for the default prefix, on Debian's sys.path).
  set(EIGENSKILL_PYTHON_INSTALL_DIR "lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/dist-packages"
      CACHE STRING "where cmake --install puts the Python package, relative to the prefix")
  install(TARGETS eigenskill_python LIBRARY DESTINATION ${EIGENSKILL_PYTHON_INSTALL_DIR}/eigenskill)
  install(FILES python/eigenskill/__init__.py python/eigenskill/__init__.pyi python/eigenskill/py.typed
          DESTINATION ${EIGENSKILL_PYTHON_INSTALL_DIR}/eigenskill)
endif()

# ---- install + export: find_package(eigenskill) gives eigenskill::eigenskill, ::sim, ::experiments, ::report
set(EIGENSKILL_LIBRARIES eigenskill eigenskill_report)
if(EIGENSKILL_SIM)
  list(APPEND EIGENSKILL_LIBRARIES eigenskill_sim eigenskill_experiments)
endif()
install(TARGETS ${EIGENSKILL_LIBRARIES} EXPORT eigenskillTargets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS eigenskill_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
set(EIGENSKILL_NO_SIM_HEADERS "")
if(NOT EIGENSKILL_SIM)
  set(EIGENSKILL_NO_SIM_HEADERS PATTERN sim.hpp EXCLUDE PATTERN experiments.hpp EXCLUDE)
endif()
install(DIRECTORY include/eigenskill DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} ${EIGENSKILL_NO_SIM_HEADERS})
if(EIGENSKILL_SIM)
  install(DIRECTORY data/scenes DESTINATION ${CMAKE_INSTALL_DATADIR}/eigenskill)
endif()
install(FILES scripts/report.py DESTINATION ${CMAKE_INSTALL_DATADIR}/eigenskill)
install(EXPORT eigenskillTargets NAMESPACE eigenskill:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/eigenskill)
# The same targets from the build tree: CMAKE_PREFIX_PATH=build finds them without installing.
export(EXPORT eigenskillTargets NAMESPACE eigenskill:: FILE ${CMAKE_CURRENT_BINARY_DIR}/eigenskillTargets.cmake)
include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/eigenskillConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/eigenskillConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/eigenskill)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/eigenskillConfigVersion.cmake COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/eigenskillConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/eigenskillConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/eigenskill)

if(EIGENSKILL_TESTS)
  enable_testing()  # before the examples, which are run as tests too
endif()
add_subdirectory(examples)
if(EIGENSKILL_TESTS)
  add_subdirectory(tests)
endif()
if(EIGENSKILL_BENCH AND NOT EIGENSKILL_SANITIZE)
  add_subdirectory(bench)
endif()
if(EIGENSKILL_FUZZ)
  add_subdirectory(fuzz)
endif()

