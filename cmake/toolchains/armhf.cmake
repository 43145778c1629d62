# Cross build for armhf with Debian's cross compiler (arm-linux-gnueabihf-g++, package g++-arm-linux-gnueabihf):
# the suit daemon only (scripts/cross-suitd), linked statically so that the board needs none of our libraries.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR arm)
set(CMAKE_CXX_COMPILER arm-linux-gnueabihf-g++)
set(CMAKE_C_COMPILER arm-linux-gnueabihf-gcc)
set(CMAKE_FIND_ROOT_PATH /usr/arm-linux-gnueabihf)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
set(CMAKE_EXE_LINKER_FLAGS_INIT "-static")
set(CMAKE_POSITION_INDEPENDENT_CODE OFF)
# GCC notes that the ARM parameter passing of some std::map iterators changed in GCC 7.1: noise for a static binary.
# GCC 12 also sees overlapping memcpy in std::string at -O2 on 32-bit targets (GCC bug 105651): a false report.
set(CMAKE_CXX_FLAGS_INIT "-Wno-psabi -Wno-restrict")
set(IMUCAP_SUITD_ONLY ON CACHE BOOL "" FORCE)
