cmake_minimum_required(VERSION 3.25)
project(imucap VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

option(IMUCAP_WERROR "Treat compiler warnings as errors" OFF)
option(IMUCAP_BUILD_TESTS "Build the unit and integration tests" ON)
option(IMUCAP_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
# The development tools: the BROAD and chain evaluation programs, the gesture template writer, the golden recording's
# writer. No test runs them; the sanitizer presets leave them out.
option(IMUCAP_BUILD_TOOLS "Build the development tools (libs/*/tools, the golden recording's writer)" ON)
# The ThreadSanitizer preset: single-threaded code gives it nothing to check.
option(IMUCAP_TESTS_THREADED_ONLY "Build only the tests of code that runs threads" OFF)
option(IMUCAP_BUILD_FUZZERS "Build the libFuzzer targets (needs clang)" OFF)
set(IMUCAP_SANITIZE "" CACHE STRING "Sanitizers to build with: '', 'address,undefined' or 'thread'")
# The data sets that the tests on real data read (BROAD in broad/, the motion clips in motion/: README, "Data
# sets"); a test whose data is absent is skipped.
set(IMUCAP_DATA_DIR "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH "The folder holding the data sets (broad/, motion/)")

# The suit daemon alone (the cross builds for the suit's ARM boards: cmake/toolchains, scripts/cross-suitd): only
# imucap-suitd and the libraries it links, with the header-only dependencies taken from the build machine.
option(IMUCAP_SUITD_ONLY "Build only the suit daemon (imucap-suitd) and the libraries it needs" OFF)
# The daemon's test under qemu-user against the armhf cross build (apps/suitd/CMakeLists.txt).
option(IMUCAP_SUITD_QEMU_TEST "Cross-build the armhf suit daemon and test it under qemu-arm" OFF)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(ImucapOptions)

if(IMUCAP_SUITD_ONLY)
  set(IMUCAP_BUILD_TESTS OFF)
  set(IMUCAP_BUILD_BENCHMARKS OFF)
  include(SuitdCrossDeps)
else()
  find_package(Eigen3 3.3 REQUIRED NO_MODULE)
  find_package(nlohmann_json 3 REQUIRED)
endif()
find_package(Threads REQUIRED)
if(NOT IMUCAP_SUITD_ONLY)
  # glTF export (libs/gltf) and its tests: Debian's libtinygltf-dev, a shared library there.
  find_package(TinyGLTF REQUIRED)
endif()

if(IMUCAP_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()
if(IMUCAP_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()

# In dependency order (docs/architecture.md). A folder joins the build once it has a CMakeLists.txt.
set(imucap_folders third_party/asio libs/core libs/protocol libs/body libs/fusion libs/link libs/sim
    libs/icm20948_emu libs/icm20948 hw/capture libs/interact libs/gltf libs/runtime api/c apps/imucap apps/suitd)
if(IMUCAP_SUITD_ONLY)
  set(imucap_folders third_party/asio libs/core libs/protocol libs/body libs/sim libs/icm20948_emu libs/icm20948
      apps/suitd)
endif()
foreach(dir ${imucap_folders})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
# The Blender add-on: its import goes through libimucap.so and its tests run the command line.
if(TARGET imucap AND TARGET imucap_cli)
  add_subdirectory(bindings/blender)
endif()
