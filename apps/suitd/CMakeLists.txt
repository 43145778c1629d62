# imucap-suitd, the suit daemon (docs/suit.md, "The suit daemon"): the driver over the spidev, FPGA or emulated
# backend, served through the simulated suit's device side of the wire.
if(NOT TARGET imucap::sim OR NOT TARGET imucap::icm20948 OR NOT TARGET imucap::icm20948_emu)
  return()
endif()

add_library(imucap_suitd_core STATIC
  config.cpp emulated_backend.cpp spidev_backend.cpp fpga_backend.cpp driver_source.cpp daemon.cpp)
target_include_directories(imucap_suitd_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(imucap_suitd_core
  PUBLIC imucap::sim imucap::icm20948 imucap::icm20948_emu imucap::body imucap::core
  PRIVATE imucap::build_flags)

add_executable(imucap_suitd main.cpp)
set_target_properties(imucap_suitd PROPERTIES OUTPUT_NAME imucap-suitd)
target_link_libraries(imucap_suitd PRIVATE imucap_suitd_core imucap::build_flags)

if(NOT IMUCAP_BUILD_TESTS OR NOT TARGET imucap::link)
  return()
endif()

imucap_add_test(suitd_tests
  SOURCES tests/config_test.cpp tests/fpga_backend_test.cpp tests/daemon_test.cpp tests/alloc_counter.cpp
  DEPS imucap_suitd_core imucap::link
  LABELS suitd
  TIMEOUT 120)
if(TARGET suitd_tests)
  add_dependencies(suitd_tests imucap_suitd)
  target_compile_definitions(suitd_tests PRIVATE IMUCAP_SUITD_BINARY="$<TARGET_FILE:imucap_suitd>")
endif()

# The armhf daemon under qemu-arm, streaming to the host library over loopback (IMUCAP_SUITD_QEMU_TEST; off by
# default: the cross build costs minutes of CPU, docs/suit.md "Cross builds"). The cross build is its own CMake
# build (scripts/cross-suitd armhf) below this build folder.
if(IMUCAP_SUITD_QEMU_TEST)
  find_program(IMUCAP_QEMU_ARM qemu-arm)
  find_program(IMUCAP_ARMHF_CXX arm-linux-gnueabihf-g++)
  if(IMUCAP_QEMU_ARM AND IMUCAP_ARMHF_CXX)
    set(armhf_dir ${CMAKE_BINARY_DIR}/cross-armhf)
    # Runs at every build; the cross build's own Ninja does nothing when the daemon's sources did not change.
    add_custom_target(imucap_suitd_armhf ALL
      COMMAND ${CMAKE_SOURCE_DIR}/scripts/cross-suitd armhf ${armhf_dir}
      BYPRODUCTS ${armhf_dir}/apps/suitd/imucap-suitd
      COMMENT "Cross-building imucap-suitd for armhf"
      USES_TERMINAL)
    add_executable(suitd_qemu_test tests/qemu_test.cpp)
    target_link_libraries(suitd_qemu_test PRIVATE imucap::link GTest::gtest GTest::gtest_main imucap::build_flags)
    add_dependencies(suitd_qemu_test imucap_suitd_armhf)
    target_compile_definitions(suitd_qemu_test PRIVATE
      IMUCAP_QEMU_ARM="${IMUCAP_QEMU_ARM}" IMUCAP_SUITD_ARMHF="${armhf_dir}/apps/suitd/imucap-suitd")
    gtest_discover_tests(suitd_qemu_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 180 LABELS "suitd;qemu")
  else()
    message(STATUS "imucap: IMUCAP_SUITD_QEMU_TEST is on, but qemu-arm or arm-linux-gnueabihf-g++ is missing: "
                   "the test is left out")
  endif()
endif()
