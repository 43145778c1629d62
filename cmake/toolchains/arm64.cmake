# Cross build for arm64 with Debian's cross compiler (aarch64-linux-gnu-g++, package g++-aarch64-linux-gnu):
# the suit daemon only (scripts/cross-suitd), linked statically so that the board needs none of our libraries.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)
set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_FIND_ROOT_PATH /usr/aarch64-linux-gnu)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
set(CMAKE_EXE_LINKER_FLAGS_INIT "-static")
set(CMAKE_POSITION_INDEPENDENT_CODE OFF)
# GCC 12 sees overlapping memcpy in std::string where there is none (GCC bug 105651).
set(CMAKE_CXX_FLAGS_INIT "-Wno-restrict")
set(IMUCAP_SUITD_ONLY ON CACHE BOOL "" FORCE)
