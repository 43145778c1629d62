# The FPGA capture core (rtl/, docs/suit.md): its test simulates it with Verilator, every MISO lane wired to an
# ICM-20948 emulator (libs/icm20948_emu) and the driver's init sequence (libs/icm20948) run through its command path.
# The simulation is single-threaded: the ThreadSanitizer build (IMUCAP_TESTS_THREADED_ONLY) has nothing to check.
if(NOT IMUCAP_BUILD_TESTS OR IMUCAP_TESTS_THREADED_ONLY
   OR NOT TARGET imucap::icm20948_emu OR NOT TARGET imucap::icm20948)
  return()
endif()

find_package(verilator QUIET HINTS $ENV{VERILATOR_ROOT})
if(NOT verilator_FOUND)
  message(STATUS "imucap: verilator not found: the capture core's simulation (capture_core_tests) is skipped; "
                 "scripts/bootstrap installs it")
  add_test(NAME CaptureCore.SkippedWithoutVerilator
           COMMAND sh -c "echo 'verilator is not installed (scripts/bootstrap installs it): the capture core is not \
simulated'; exit 77")
  set_tests_properties(CaptureCore.SkippedWithoutVerilator PROPERTIES SKIP_RETURN_CODE 77 LABELS capture)
  return()
endif()

# The model: 47 lanes on a 56 MHz clock, so that SCLK_HALF = 4 gives 7 MHz exactly. The generated code and
# Verilator's runtime are compiled without the project's warning flags; their headers are system headers to the
# test, so that its own code keeps every warning.
add_library(imucap_capture_model STATIC)
verilate(imucap_capture_model
  SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/rtl/imucap_capture.v
  TOP_MODULE imucap_capture
  PREFIX Vimucap_capture
  VERILATOR_ARGS -GN_LANES=47 -GCLK_HZ=56000000 -O3 --x-assign fast --x-initial fast)
get_target_property(imucap_capture_model_includes imucap_capture_model INTERFACE_INCLUDE_DIRECTORIES)
set_target_properties(imucap_capture_model PROPERTIES
  INTERFACE_SYSTEM_INCLUDE_DIRECTORIES "${imucap_capture_model_includes}")

imucap_add_test(capture_core_tests
  SOURCES tests/capture_core_test.cpp
  DEPS imucap_capture_model imucap::icm20948 imucap::icm20948_emu
  LABELS capture
  TIMEOUT 120)
