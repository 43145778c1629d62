# imucap::runtime: the live session wiring link -> fusion -> body -> interact; recording, replay, export, outputs.
# May use every library but sim (docs/architecture.md).

# The session and the solver.
set(runtime_session_sources
  src/snapshot_channel.cpp
  src/solver.cpp
  src/solver_calibration.cpp
  src/solver_json.cpp
  src/subscribers.cpp
  src/calibration_writer.cpp
  src/session.cpp
  src/session_loop.cpp
)
# Recording, replay and export.
set(runtime_recording_sources
  src/recording_writer.cpp
  src/recording_reader.cpp
  src/replay.cpp
  src/export.cpp
  src/output_file.cpp
)
# Streaming out (VMC over OSC).
set(runtime_output_sources
  src/vmc_frame.cpp
  src/vmc_osc.cpp
  src/vmc_sender.cpp
)

set(runtime_sources ${runtime_session_sources} ${runtime_recording_sources} ${runtime_output_sources})
if(NOT runtime_sources)
  return()
endif()
# The session's frame queue is Boost.Lockfree's spsc_queue (header-only, Debian libboost-dev).
find_package(Boost 1.74 REQUIRED)
imucap_add_library(runtime
  SOURCES ${runtime_sources}
  PUBLIC_DEPS imucap::link imucap::fusion imucap::body imucap::interact imucap::protocol imucap::core
  PRIVATE_DEPS imucap::gltf nlohmann_json::nlohmann_json Boost::headers)

# Tests: one executable per part, each added by its part.
# The solver and the session (the simulated suit drives them; only tests link imucap::sim).
imucap_add_test(runtime_solver_tests
  SOURCES tests/snapshot_channel_test.cpp tests/subscribers_test.cpp tests/solver_test.cpp
    tests/hand_placement_test.cpp
  DEPS imucap::runtime imucap::sim nlohmann_json::nlohmann_json LABELS runtime)
# Gaps in the data against a solver that saw none: two solvers through the whole calibration routine per test, so
# not in the -O0 sanitizer build (six minutes each there, where the solver's own tests give the same paths their
# checks).
if(NOT IMUCAP_SLOW_BUILD)
  imucap_add_test(runtime_gap_tests SINGLE_THREADED SOURCES tests/data_gap_test.cpp
                  DEPS imucap::runtime imucap::sim LABELS runtime)
endif()
# The hinge constraints in a disturbed field: two solvers through the whole routine per test (optimised builds).
if(NOT IMUCAP_SLOW_BUILD)
  imucap_add_test(runtime_joint_tests SINGLE_THREADED SOURCES tests/joint_constraint_test.cpp
                  DEPS imucap::runtime imucap::sim LABELS runtime)
endif()
if(TARGET runtime_solver_tests)
  target_include_directories(runtime_solver_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)  # the consumer slots
endif()
imucap_add_test(runtime_session_tests SOURCES tests/session_test.cpp DEPS imucap::runtime imucap::sim LABELS runtime)
if(IMUCAP_BUILD_BENCHMARKS)
  # Solver::solve per frame (Google Benchmark, own main), and the end-to-end figures (a plain program).
  add_executable(runtime_solver_bench bench/solver_bench.cpp)
  target_link_libraries(runtime_solver_bench PRIVATE imucap::runtime imucap::sim benchmark::benchmark
                        imucap::build_flags)
  # It replaces operator new/delete to count allocations per frame; g++ then sees malloc'd memory freed by the
  # inlined delete and warns, wrongly (both sides are the replacements).
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    target_compile_options(runtime_solver_bench PRIVATE -Wno-mismatched-new-delete)
  endif()
  add_executable(runtime_session_bench bench/session_bench.cpp)
  target_link_libraries(runtime_session_bench PRIVATE imucap::runtime imucap::sim imucap::build_flags)
endif()
imucap_add_test(runtime_recording_tests
  SOURCES tests/recording_test.cpp tests/replay_test.cpp tests/export_test.cpp tests/golden_replay_test.cpp
  DEPS imucap::runtime imucap::sim nlohmann_json::nlohmann_json LABELS runtime)
if(TARGET runtime_recording_tests)
  # The committed recording and the digests of its replay (tests/data/README.md).
  target_compile_definitions(runtime_recording_tests PRIVATE
    IMUCAP_RUNTIME_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/tests/data")
  # Writes that recording again and prints its digests (not a test: its output is committed).
  if(IMUCAP_BUILD_TOOLS)
    add_executable(runtime_golden_recording tests/make_golden_recording.cpp)
    target_link_libraries(runtime_golden_recording PRIVATE imucap::runtime imucap::sim nlohmann_json::nlohmann_json
                          imucap::build_flags)
  endif()
endif()
# The glTF export read back with tinygltf (the files' own checks by the Khronos validator, Blender and three.js are
# in apps/imucap/tests/cli_gltf_test.cpp).
imucap_add_test(runtime_gltf_tests SOURCES tests/export_gltf_test.cpp
  DEPS imucap::runtime imucap::gltf imucap::sim TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json LABELS runtime)
imucap_add_fuzzer(runtime_recording_fuzz SOURCES fuzz/recording_fuzz.cpp DEPS imucap::runtime imucap::build_flags)
imucap_add_fuzzer(runtime_scene_fuzz SOURCES fuzz/scene_fuzz.cpp DEPS imucap::runtime imucap::build_flags)
imucap_add_fuzzer(runtime_solver_json_fuzz SOURCES fuzz/solver_json_fuzz.cpp
  DEPS imucap::runtime nlohmann_json::nlohmann_json imucap::build_flags)
imucap_add_test(runtime_vmc_tests SOURCES tests/vmc_test.cpp tests/vmc_stream_test.cpp DEPS imucap::runtime
  LABELS runtime)
