# imucap::fusion: calibration, orientation filters, offline re-solve. Uses only imucap::core; no I/O, no threads.
imucap_add_library(fusion
  SOURCES
    src/metric.cpp
    src/paper_filter.cpp
    src/orientation_filter.cpp
    src/offline_solver.cpp
    src/batch.cpp
    src/calibration.cpp
    src/calibration_fit.cpp
    src/mag_disturbance.cpp
    src/hinge_axis.cpp
    src/chain.cpp
  PUBLIC_DEPS imucap::core)
# The per-sample paths call sqrt; the filters never read errno, so let the compiler inline it without the errno
# branch.
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(imucap_fusion PRIVATE -fno-math-errno)
  # The calibration fits and the filter are fixed-size Eigen algebra that runs about a hundred times slower
  # unoptimised: a debug or sanitizer build (-O0) would spend minutes in one Mag step. They are optimised in every
  # build; the sanitizers still check them.
  if(CMAKE_BUILD_TYPE STREQUAL "Debug")
    # The hinge fit and the chain estimator likewise (thousands of rate pairs per joint, at the end of every Mag step).
    set_source_files_properties(src/calibration_fit.cpp src/orientation_filter.cpp src/hinge_axis.cpp src/chain.cpp
                                PROPERTIES COMPILE_OPTIONS -O2)
  endif()
endif()

# imucap::fusion_eval: reading BROAD trials (HDF5) and scoring the filters on them (the I/O stays out of fusion).
# FindHDF5 probes its C wrapper with a C compile, so the C language must be on.
enable_language(C)
find_package(HDF5 COMPONENTS C)
if(HDF5_FOUND)
  add_library(imucap_fusion_eval STATIC eval/src/broad_reader.cpp eval/src/chain_trial.cpp)
  add_library(imucap::fusion_eval ALIAS imucap_fusion_eval)
  target_include_directories(imucap_fusion_eval PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/eval/include)
  target_include_directories(imucap_fusion_eval SYSTEM PRIVATE ${HDF5_INCLUDE_DIRS})
  target_link_libraries(imucap_fusion_eval PUBLIC imucap::fusion
    PRIVATE ${HDF5_C_LIBRARIES} nlohmann_json::nlohmann_json imucap::build_flags)
  target_compile_definitions(imucap_fusion_eval PRIVATE ${HDF5_DEFINITIONS})

  # Development tools, usable before the imucap command line builds: the evaluation table with parameter
  # overrides, a per-interval trace of the main filter, and an error-over-time view of any filter.
  if(IMUCAP_BUILD_TOOLS)
    add_executable(fusion_broad_eval tools/broad_eval_main.cpp)
    target_link_libraries(fusion_broad_eval PRIVATE imucap::fusion_eval imucap::build_flags)
    add_executable(fusion_broad_debug tools/broad_debug_main.cpp)
    target_link_libraries(fusion_broad_debug PRIVATE imucap::fusion_eval imucap::build_flags)
    add_executable(fusion_chain_eval tools/chain_eval_main.cpp)
    target_link_libraries(fusion_chain_eval PRIVATE imucap::fusion_eval imucap::build_flags)
    add_executable(fusion_peek tools/peek_main.cpp)
    target_link_libraries(fusion_peek PRIVATE imucap::fusion_eval imucap::build_flags)
  endif()
else()
  message(STATUS "imucap: HDF5 not found, the BROAD evaluation (imucap::fusion_eval) is not built")
endif()

set(fusion_test_sources
  tests/metric_test.cpp
  tests/fast_math_test.cpp
  tests/filter_test.cpp
  tests/calibration_test.cpp
  tests/hinge_axis_test.cpp
  tests/chain_test.cpp)
set(fusion_test_deps imucap::fusion)
if(TARGET imucap::fusion_eval)
  list(APPEND fusion_test_sources tests/broad_test.cpp tests/chain_data_test.cpp)
  list(APPEND fusion_test_deps imucap::fusion_eval)
endif()
imucap_add_test(fusion_tests SINGLE_THREADED SOURCES ${fusion_test_sources} DEPS ${fusion_test_deps})
if(TARGET fusion_tests AND TARGET imucap::fusion_eval)
  target_compile_definitions(fusion_tests PRIVATE IMUCAP_BROAD_DIR="${IMUCAP_DATA_DIR}/broad"
                                                IMUCAP_CHAIN_DIR="${IMUCAP_DATA_DIR}/chain")
  if(IMUCAP_SLOW_BUILD)
    target_compile_definitions(fusion_tests PRIVATE IMUCAP_SLOW_BUILD)  # the whole-chain runs are optimised only
  endif()
endif()

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/fusion_bench.cpp)
  imucap_add_benchmark(fusion_bench SOURCES bench/fusion_bench.cpp DEPS imucap::fusion)
endif()

imucap_add_fuzzer(fusion_calibration_fuzz SOURCES fuzz/calibration_fuzz.cpp DEPS imucap::fusion imucap::build_flags)
if(TARGET imucap::fusion_eval)
  imucap_add_fuzzer(fusion_chain_fuzz SOURCES fuzz/chain_fuzz.cpp DEPS imucap::fusion_eval imucap::build_flags)
endif()
