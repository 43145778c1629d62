# The ICM-20948 driver over a small SPI bus interface (docs/suit.md). Its tests and benchmark run it against the
# register-level emulator (libs/icm20948_emu).
if(NOT TARGET imucap::core)
  return()
endif()

imucap_add_library(icm20948
  SOURCES src/driver.cpp src/health.cpp
  PUBLIC_DEPS imucap::core)

if(TARGET imucap::icm20948_emu)
  imucap_add_test(icm20948_tests SINGLE_THREADED
    SOURCES tests/driver_test.cpp
    DEPS imucap::icm20948 imucap::icm20948_emu
    LABELS icm20948
    TIMEOUT 60)
  imucap_add_benchmark(icm20948_bench
    SOURCES bench/suit_bench.cpp
    DEPS imucap::icm20948 imucap::icm20948_emu)
endif()
