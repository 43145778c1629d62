# The ICM-20948 + AK09916 register-level emulator: the device side of one sensor's SPI lane, driven by the
# simulator's motion and sensor model (docs/suit.md).
if(NOT TARGET imucap::sim)
  return()
endif()

imucap_add_library(icm20948_emu
  SOURCES src/emulator.cpp
  PUBLIC_DEPS imucap::sim imucap::core)

imucap_add_test(icm20948_emu_tests SINGLE_THREADED
  SOURCES tests/emulator_test.cpp
  DEPS imucap::icm20948_emu
  LABELS icm20948
  TIMEOUT 60)
