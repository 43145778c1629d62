if(NOT TARGET fmt::fmt)
  find_package(fmt REQUIRED)
endif()

imucap_add_library(core
  SOURCES src/result.cpp src/math.cpp src/log.cpp src/crc.cpp
  PUBLIC_DEPS Eigen3::Eigen fmt::fmt Threads::Threads)

imucap_add_test(core_tests SINGLE_THREADED
  SOURCES tests/math_test.cpp tests/result_test.cpp tests/log_test.cpp tests/bytes_test.cpp tests/crc_test.cpp
  DEPS imucap::core)
