# Compiler flags shared by every imucap target, applied through imucap_target_defaults().

add_library(imucap_build_flags INTERFACE)
add_library(imucap::build_flags ALIAS imucap_build_flags)

# With ThreadSanitizer, GCC warns that the tool does not model std::atomic_thread_fence (Asio's executors use it),
# and the instrumentation changes what it inlines so that it sees a "potential null pointer dereference" inside
# libstdc++'s std::string as CLI11 uses it. The tsan preset builds at -O1 (a third faster to compile than -O2),
# where GCC 12's flow analysis reports a std::optional that is tested before each use as "maybe uninitialized".
# All three are about the tool and that optimisation level, not our code: that build leaves them out, every other
# build keeps -Wnull-dereference and -Wmaybe-uninitialized.
set(imucap_tool_sensitive_warnings -Wnull-dereference)
if(IMUCAP_SANITIZE MATCHES "thread" AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set(imucap_tool_sensitive_warnings -Wno-tsan -Wno-maybe-uninitialized)
endif()

if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(imucap_build_flags INTERFACE
    -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wsign-conversion
    -Wnon-virtual-dtor -Wold-style-cast -Wcast-align -Wunused -Woverloaded-virtual
    ${imucap_tool_sensitive_warnings} -Wdouble-promotion -Wformat=2 -Wimplicit-fallthrough)
  if(IMUCAP_WERROR)
    target_compile_options(imucap_build_flags INTERFACE -Werror)
  endif()
endif()

# The address and undefined-behaviour sanitizers build at -O0 (asan preset) with a check on every access: the
# tests that run a whole calibration routine against the clock, or a browser against a real-time demo, fall
# behind there. IMUCAP_SLOW_BUILD leaves those tests out; the optimised builds and ThreadSanitizer's (-O1) run them.
set(IMUCAP_SLOW_BUILD OFF)
if(IMUCAP_SANITIZE MATCHES "address|undefined")
  set(IMUCAP_SLOW_BUILD ON)
endif()

if(IMUCAP_SANITIZE)
  message(STATUS "imucap: sanitizers ${IMUCAP_SANITIZE}")
  add_compile_options(-fsanitize=${IMUCAP_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${IMUCAP_SANITIZE})
endif()

if(IMUCAP_BUILD_FUZZERS)
  # Coverage instrumentation for everything the fuzzers link; the fuzzer executables add the libFuzzer main.
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

find_program(IMUCAP_CCACHE ccache)
if(IMUCAP_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  # Paths inside the source tree are hashed relative to it, and the build folder is left out of the hash, so that
  # every clone of the repository (CI's fresh one included) shares the same cache entries. The tests' precompiled
  # header (below) needs the sloppiness pch_defines,time_macros, or ccache compiles every file that uses it without
  # caching the result (no source uses __DATE__ or __TIME__).
  set(CMAKE_CXX_COMPILER_LAUNCHER
      ${CMAKE_COMMAND} -E env CCACHE_BASEDIR=${CMAKE_SOURCE_DIR} CCACHE_NOHASHDIR=1
      CCACHE_SLOPPINESS=pch_defines,time_macros ${IMUCAP_CCACHE})
endif()

# The tests' precompiled header (GCC): GoogleTest, Eigen, fmt and the standard headers that most test files include,
# parsed once per build instead of once per file (about a second of the compile of each of the ~70 test files). One
# header, compiled for the first test executable and reused by every other (REUSE_FROM), so every test target must
# compile with the flags that change what these headers define (they all do: the same options, -fPIE, NDEBUG,
# GTEST_HAS_PTHREAD, FMT_SHARED; -Winvalid-pch with -Werror stops the build where one does not). The libraries and
# the command line get none: for them loading the ~180 MB header costs what it saves. Clang (the fuzz preset)
# builds no tests. -DCMAKE_DISABLE_PRECOMPILE_HEADERS=ON builds without it, which also shows a test file that
# misses one of these includes; the ThreadSanitizer preset does so, because it leaves out the single-threaded tests
# and its first test would be one that links Asio, whose definitions the other tests do not share.
set(IMUCAP_TEST_PCH OFF)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND NOT CMAKE_DISABLE_PRECOMPILE_HEADERS)
  set(IMUCAP_TEST_PCH ON)
endif()
set(IMUCAP_TEST_PCH_HEADERS
  <algorithm> <array> <chrono> <cmath> <cstdint> <functional> <map> <memory> <optional> <string> <string_view>
  <thread> <vector> <Eigen/Core> <Eigen/Geometry> <fmt/format.h> <gtest/gtest.h>)

# imucap_add_library(NAME ALIAS SOURCES... DEPS...)
#   Builds libs/<x> as imucap::<x> with public include/ and our warning flags.
function(imucap_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(imucap_${name} STATIC ${ARG_SOURCES})
  add_library(imucap::${name} ALIAS imucap_${name})
  target_include_directories(imucap_${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(imucap_${name} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE imucap::build_flags ${ARG_PRIVATE_DEPS})
endfunction()

# imucap_add_test(NAME [NO_PCH] [SINGLE_THREADED] SOURCES... DEPS...)
#   A GoogleTest executable registered with CTest (one CTest entry per TEST()). NO_PCH: without the tests'
#   precompiled header (a test that does not link imucap::core, whose flags differ). SINGLE_THREADED: neither the
#   test nor the code it tests starts a thread, so the ThreadSanitizer build (IMUCAP_TESTS_THREADED_ONLY) leaves it
#   out; the code it covers runs under ThreadSanitizer inside the tests of its threaded users.
function(imucap_add_test name)
  if(NOT IMUCAP_BUILD_TESTS)
    return()
  endif()
  cmake_parse_arguments(ARG "NO_PCH;SINGLE_THREADED" "TIMEOUT" "SOURCES;DEPS;LABELS" ${ARGN})
  if(ARG_SINGLE_THREADED AND IMUCAP_TESTS_THREADED_ONLY)
    return()
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main GTest::gmock imucap::build_flags)
  if(IMUCAP_TEST_PCH AND NOT ARG_NO_PCH)
    # -fpch-preprocess: ccache's preprocessor mode then hashes the header's .gch instead of expanding it.
    target_compile_options(${name} PRIVATE -fpch-preprocess)
    get_property(pch_host GLOBAL PROPERTY IMUCAP_TEST_PCH_HOST)
    if(pch_host)
      target_precompile_headers(${name} REUSE_FROM ${pch_host})
    else()
      target_precompile_headers(${name} PRIVATE ${IMUCAP_TEST_PCH_HEADERS})
      set_property(GLOBAL PROPERTY IMUCAP_TEST_PCH_HOST ${name})
    endif()
  endif()
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 120)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
    PROPERTIES TIMEOUT ${ARG_TIMEOUT} LABELS "${ARG_LABELS}")
endfunction()

# imucap_add_benchmark(NAME SOURCES... DEPS...)
function(imucap_add_benchmark name)
  if(NOT IMUCAP_BUILD_BENCHMARKS)
    return()
  endif()
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} benchmark::benchmark benchmark::benchmark_main imucap::build_flags)
endfunction()

# imucap_add_fuzzer(NAME SOURCES... DEPS...)
#   A libFuzzer target; only built in the 'fuzz' preset (clang).
function(imucap_add_fuzzer name)
  if(NOT IMUCAP_BUILD_FUZZERS)
    return()
  endif()
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  # `imucap_fuzzers` builds every fuzzer and only what they link.
  if(NOT TARGET imucap_fuzzers)
    add_custom_target(imucap_fuzzers)
  endif()
  add_dependencies(imucap_fuzzers ${name})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(${name} PRIVATE ${ARG_DEPS})
endfunction()
