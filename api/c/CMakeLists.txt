# The C ABI (include/imucap/imucap.h) as the shared library libimucap.so, over the runtime and the built-in
# simulator (docs/architecture.md). It exports only the imucap_* functions (hidden visibility and a version script).
if(NOT TARGET imucap::runtime OR NOT TARGET imucap::sim)
  return()
endif()
enable_language(C)

add_library(imucap SHARED
  src/c_api.cpp
  src/session_handle.cpp
  src/frame_convert.cpp
  src/simulator.cpp
  src/log_queue.cpp
  src/replay_handle.cpp)
add_library(imucap::capi ALIAS imucap)
target_include_directories(imucap PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(imucap PRIVATE imucap::runtime imucap::sim imucap::build_flags)
target_compile_definitions(imucap PRIVATE IMUCAP_BUILDING_LIBRARY)
set(imucap_exports_map ${CMAKE_CURRENT_SOURCE_DIR}/src/exports.map)
set_target_properties(imucap PROPERTIES
  C_VISIBILITY_PRESET hidden
  CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON
  VERSION ${PROJECT_VERSION}
  SOVERSION ${PROJECT_VERSION_MAJOR}
  LINK_DEPENDS ${imucap_exports_map})
target_link_options(imucap PRIVATE "LINKER:--version-script=${imucap_exports_map}" "LINKER:--no-undefined")

# The Unity package with this library as its native plugin, and its tarball (target unity_package, docs/unity.md).
add_subdirectory(${PROJECT_SOURCE_DIR}/bindings/unity/Build~ ${CMAKE_CURRENT_BINARY_DIR}/bindings/unity)

if(NOT IMUCAP_BUILD_TESTS)
  return()
endif()

# The C test, compiled as C99 with every warning and -Wpadded: the header is C-clean and no struct has implicit
# padding (the C# and Python bindings copy the layout field by field).
add_executable(capi_c_test tests/c_api_test.c)
set_target_properties(capi_c_test PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(capi_c_test PRIVATE -Wall -Wextra -Wpedantic -Wpadded -Wconversion -Wstrict-prototypes
  -Werror)
target_link_libraries(capi_c_test PRIVATE imucap m)
add_test(NAME capi_c_test COMMAND capi_c_test)
set_tests_properties(capi_c_test PROPERTIES LABELS capi TIMEOUT 120)

# The C++ tests of the ABI (through the shared library only, like any user).
# NO_PCH: it sees only the C ABI (no Eigen, no fmt), so the tests' precompiled header does not fit its flags.
imucap_add_test(capi_tests NO_PCH SOURCES tests/capi_test.cpp tests/capi_session_test.cpp DEPS imucap LABELS capi)
if(TARGET capi_tests AND IMUCAP_SLOW_BUILD)
  target_compile_definitions(capi_tests PRIVATE IMUCAP_SLOW_BUILD)  # the gesture calibration runs optimised only
endif()
if(TARGET capi_tests)
  target_compile_definitions(capi_tests PRIVATE IMUCAP_PROJECT_VERSION="${PROJECT_VERSION}")
endif()

# The built-in simulator's held T-pose, from its source (its symbols are not exported).
imucap_add_test(capi_internal_tests SOURCES tests/simulator_test.cpp src/simulator.cpp DEPS imucap::sim LABELS capi)
if(TARGET capi_internal_tests)
  target_include_directories(capi_internal_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src
                                                         ${CMAKE_CURRENT_SOURCE_DIR}/include)
endif()

# Exactly the functions of imucap.h leave the library.
add_test(NAME capi_exports
  COMMAND ${CMAKE_COMMAND} -DNM=${CMAKE_NM} -DLIBRARY=$<TARGET_FILE:imucap>
          -DHEADER=${CMAKE_CURRENT_SOURCE_DIR}/include/imucap/imucap.h -P ${CMAKE_CURRENT_SOURCE_DIR}/tests/check_exports.cmake)
set_tests_properties(capi_exports PROPERTIES LABELS capi TIMEOUT 60)

# The bindings are tested against this library. Under sanitizers the interpreters (Mono, Python) are not
# instrumented, so the sanitizer runtimes are preloaded for them.
set(IMUCAP_SANITIZER_PRELOAD "")
foreach(pair "address;asan" "undefined;ubsan" "thread;tsan")
  list(GET pair 0 sanitizer)
  list(GET pair 1 runtime)
  if(IMUCAP_SANITIZE MATCHES "${sanitizer}")
    execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=lib${runtime}.so
                    OUTPUT_VARIABLE runtime_path OUTPUT_STRIP_TRAILING_WHITESPACE)
    if(IMUCAP_SANITIZER_PRELOAD)
      string(APPEND IMUCAP_SANITIZER_PRELOAD ":")
    endif()
    string(APPEND IMUCAP_SANITIZER_PRELOAD "${runtime_path}")
  endif()
endforeach()
add_subdirectory(${PROJECT_SOURCE_DIR}/bindings/unity/Tests~ ${CMAKE_CURRENT_BINARY_DIR}/bindings/unity/tests)
add_subdirectory(${PROJECT_SOURCE_DIR}/bindings/python ${CMAKE_CURRENT_BINARY_DIR}/bindings/python)
