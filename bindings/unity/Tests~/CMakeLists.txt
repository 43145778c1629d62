# The tests of the Unity package (bindings/unity) and of its C# binding, under Debian's Mono (mono-mcs, mono-runtime);
# included from api/c. None of them is Unity: Tests~/UnityEngine.cs stands in for the few UnityEngine types the
# Humanoid sample uses (docs/unity.md).
#   csharp_binding        Runtime/Imucap.cs against the real libimucap.so (ImucapTest.cs)
#   unity_sample          the Humanoid sample compiled against the stand-in; the coordinate conversion in Unity's
#                         terms and the sample's bone table against the library's node names (UnitySampleTest.cs)
#   unity_package_check   package.json, every assembly definition (each compiled with exactly its references),
#                         the .meta files, and the tarball with the native plugin (check_package.py)
set(unity_source ${PROJECT_SOURCE_DIR}/bindings/unity)
find_program(IMUCAP_MCS mcs)
find_program(IMUCAP_MONO mono)
find_program(IMUCAP_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
find_program(IMUCAP_PYTHON3 python3)
if(NOT IMUCAP_MCS OR NOT IMUCAP_MONO OR NOT IMUCAP_PYTHON3)
  foreach(test csharp_binding unity_sample unity_package_check)
    add_test(NAME ${test} COMMAND sh -c "echo 'mcs/mono/python3 not found: run scripts/bootstrap (mono-mcs, mono-runtime, python3)'; exit 1")
    set_tests_properties(${test} PROPERTIES LABELS bindings)
  endforeach()
  return()
endif()

set(csharp_env "LD_LIBRARY_PATH=$<TARGET_FILE_DIR:imucap>")
if(IMUCAP_SANITIZE)
  # The library is instrumented: the sanitizer runtimes must be loaded before it (Mono itself is not instrumented).
  list(APPEND csharp_env "LD_PRELOAD=${IMUCAP_SANITIZER_PRELOAD}" "ASAN_OPTIONS=detect_leaks=0:handle_segv=0"
                         "UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1")
endif()
set(mcs_flags -nologo -warn:4 -warnaserror -debug)

# csharp_binding: the binding alone against the library.
set(csharp_test_exe ${CMAKE_CURRENT_BINARY_DIR}/ImucapTest.exe)
set(csharp_sources ${unity_source}/Runtime/Imucap.cs ${CMAKE_CURRENT_SOURCE_DIR}/ImucapTest.cs)
add_custom_command(OUTPUT ${csharp_test_exe}
  COMMAND ${IMUCAP_MCS} ${mcs_flags} -unsafe -out:${csharp_test_exe} ${csharp_sources}
  DEPENDS ${csharp_sources}
  COMMENT "Compiling the C# binding test (mcs)")

# unity_sample: one assembly per assembly definition, as Unity builds them, plus the stand-in and the test.
set(unity_bin ${CMAKE_CURRENT_BINARY_DIR}/sample)
set(unity_engine_dll ${unity_bin}/UnityEngine.dll)
set(unity_runtime_dll ${unity_bin}/Imucap.Runtime.dll)
set(unity_humanoid_dll ${unity_bin}/Imucap.Samples.Humanoid.dll)
set(unity_sample_exe ${unity_bin}/UnitySampleTest.exe)
add_custom_command(OUTPUT ${unity_engine_dll} ${unity_runtime_dll} ${unity_humanoid_dll} ${unity_sample_exe}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${unity_bin}
  COMMAND ${IMUCAP_MCS} ${mcs_flags} -target:library -out:${unity_engine_dll} ${CMAKE_CURRENT_SOURCE_DIR}/UnityEngine.cs
  COMMAND ${IMUCAP_MCS} ${mcs_flags} -target:library -unsafe -out:${unity_runtime_dll} ${unity_source}/Runtime/Imucap.cs
  COMMAND ${IMUCAP_MCS} ${mcs_flags} -target:library -r:${unity_runtime_dll} -r:${unity_engine_dll}
          -out:${unity_humanoid_dll} ${unity_source}/Samples~/Humanoid/ImucapHumanoid.cs
  COMMAND ${IMUCAP_MCS} ${mcs_flags} -r:${unity_runtime_dll} -r:${unity_engine_dll} -r:${unity_humanoid_dll}
          -out:${unity_sample_exe} ${CMAKE_CURRENT_SOURCE_DIR}/UnitySampleTest.cs
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/UnityEngine.cs ${unity_source}/Runtime/Imucap.cs
          ${unity_source}/Samples~/Humanoid/ImucapHumanoid.cs ${CMAKE_CURRENT_SOURCE_DIR}/UnitySampleTest.cs
  COMMENT "Compiling the Unity sample against the UnityEngine stand-in (mcs)")
add_custom_target(csharp_binding_test ALL DEPENDS ${csharp_test_exe} ${unity_sample_exe})

add_test(NAME csharp_binding COMMAND ${IMUCAP_MONO} --debug ${csharp_test_exe})
set_tests_properties(csharp_binding PROPERTIES LABELS bindings TIMEOUT 180 ENVIRONMENT "${csharp_env}")
add_test(NAME unity_sample COMMAND ${IMUCAP_MONO} --debug ${unity_sample_exe} WORKING_DIRECTORY ${unity_bin})
set_tests_properties(unity_sample PROPERTIES LABELS bindings TIMEOUT 120 ENVIRONMENT "${csharp_env}")

set(check_args --package ${unity_source} --mcs ${IMUCAP_MCS} --stand-in ${CMAKE_CURRENT_SOURCE_DIR}/UnityEngine.cs
               --work ${CMAKE_CURRENT_BINARY_DIR}/check --version ${PROJECT_VERSION})
if(IMUCAP_UNITY_TARBALL)
  list(APPEND check_args --tarball ${IMUCAP_UNITY_TARBALL})
endif()
add_test(NAME unity_package_check COMMAND ${IMUCAP_PYTHON3} -B ${CMAKE_CURRENT_SOURCE_DIR}/check_package.py ${check_args})
set_tests_properties(unity_package_check PROPERTIES LABELS bindings TIMEOUT 120)
