# libFuzzer targets (clang + libFuzzer, ASan + UBSan): `make fuzz` builds them in build-fuzz/ and
# runs each briefly over its seed corpus in fuzz/corpus/. The core library's sources are compiled
# into each target with the fuzzer's coverage instrumentation.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "EIGENSKILL_FUZZ needs clang (make fuzz sets CC=clang-16 CXX=clang++-16)")
endif()
foreach(target model image csv)
  add_executable(fuzz_${target} fuzz_${target}.cpp $<TARGET_OBJECTS:eigenskill_objects>)
  target_link_libraries(fuzz_${target} PRIVATE eigenskill_objects ${EIGENSKILL_IMAGE_LIBRARIES})
  target_compile_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
endforeach()
