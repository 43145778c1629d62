# The suit daemon's header-only dependencies (Eigen, fmt, nlohmann-json, Asio) for a cross build: the build
# machine's Debian headers, each through a folder of its own, so that no other header of the build machine's
# /usr/include (its C library's) reaches the cross compiler. fmt is used header-only (FMT_HEADER_ONLY): the
# cross sysroot has no libfmt.

set(imucap_host_headers ${CMAKE_BINARY_DIR}/host-headers)
file(MAKE_DIRECTORY ${imucap_host_headers})
foreach(entry fmt nlohmann asio asio.hpp)
  if(NOT EXISTS /usr/include/${entry})
    message(FATAL_ERROR "imucap: /usr/include/${entry} is missing (scripts/bootstrap installs libfmt-dev, "
                        "nlohmann-json3-dev and libasio-dev)")
  endif()
  file(CREATE_LINK /usr/include/${entry} ${imucap_host_headers}/${entry} SYMBOLIC)
endforeach()
if(NOT EXISTS /usr/include/eigen3/Eigen)
  message(FATAL_ERROR "imucap: /usr/include/eigen3 is missing (scripts/bootstrap installs libeigen3-dev)")
endif()

add_library(imucap_host_fmt INTERFACE)
target_include_directories(imucap_host_fmt SYSTEM INTERFACE ${imucap_host_headers})
target_compile_definitions(imucap_host_fmt INTERFACE FMT_HEADER_ONLY=1)
add_library(fmt::fmt ALIAS imucap_host_fmt)

add_library(imucap_host_json INTERFACE)
target_include_directories(imucap_host_json SYSTEM INTERFACE ${imucap_host_headers})
add_library(nlohmann_json::nlohmann_json ALIAS imucap_host_json)

add_library(imucap_host_eigen INTERFACE)
target_include_directories(imucap_host_eigen SYSTEM INTERFACE /usr/include/eigen3)
add_library(Eigen3::Eigen ALIAS imucap_host_eigen)

# Asio is included by path (<asio.hpp>) from libs/sim.
include_directories(SYSTEM ${imucap_host_headers})
