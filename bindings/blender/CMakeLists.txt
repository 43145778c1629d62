# The Blender add-on as an installable zip (imucap_blender.zip in the build folder: the add-on's modules and a copy
# of the Python binding bindings/python/imucap.py), and its tests in headless Blender (docs/blender.md, "Tests").
# Included from the top level once libimucap.so and the command line are targets.
set(addon_dir ${CMAKE_CURRENT_SOURCE_DIR}/imucap_blender)
set(addon_sources
  ${addon_dir}/__init__.py ${addon_dir}/figure.py ${addon_dir}/live.py ${addon_dir}/protocol.py
  ${addon_dir}/recording.py ${addon_dir}/rig.py ${addon_dir}/websocket.py
  ${PROJECT_SOURCE_DIR}/bindings/python/imucap.py)
set(addon_stage ${CMAKE_CURRENT_BINARY_DIR}/stage)
set(IMUCAP_BLENDER_ZIP ${CMAKE_BINARY_DIR}/imucap_blender.zip)
add_custom_command(OUTPUT ${IMUCAP_BLENDER_ZIP}
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${addon_stage}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${addon_stage}/imucap_blender
  COMMAND ${CMAKE_COMMAND} -E copy ${addon_sources} ${addon_stage}/imucap_blender/
  COMMAND ${CMAKE_COMMAND} -E rm -f ${IMUCAP_BLENDER_ZIP}
  COMMAND ${CMAKE_COMMAND} -E chdir ${addon_stage} ${CMAKE_COMMAND} -E tar cf ${IMUCAP_BLENDER_ZIP} --format=zip
          imucap_blender
  DEPENDS ${addon_sources}
  COMMENT "Packing the Blender add-on into imucap_blender.zip"
  VERBATIM)
add_custom_target(imucap_blender_zip ALL DEPENDS ${IMUCAP_BLENDER_ZIP})

if(IMUCAP_BUILD_TESTS AND IMUCAP_PYTHON3)
  # The add-on's WebSocket client against a scripted server (plain python3, no Blender).
  add_test(NAME blender_websocket COMMAND ${IMUCAP_PYTHON3} -B ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_websocket.py -v)
  set_tests_properties(blender_websocket PROPERTIES LABELS blender TIMEOUT 60)
endif()
if(NOT IMUCAP_BUILD_TESTS OR IMUCAP_SLOW_BUILD OR IMUCAP_SANITIZE)
  # The live test runs `imucap demo` in real time: in the -O0 sanitizer builds its solver falls seconds behind the
  # suit (docs/viewer.md, "Tests"), and Blender's Python is not instrumented for the sanitizers.
  return()
endif()
find_program(IMUCAP_BLENDER blender)
set(blender_test ${CMAKE_CURRENT_SOURCE_DIR}/tests/blender_test.py)
foreach(mode live import)
  if(IMUCAP_PYTHON3)
    add_test(NAME blender_addon_${mode}
      COMMAND ${IMUCAP_PYTHON3} -B ${blender_test} --mode ${mode} --blender "${IMUCAP_BLENDER}"
              --imucap $<TARGET_FILE:imucap_cli> --library $<TARGET_FILE:imucap> --zip ${IMUCAP_BLENDER_ZIP}
              --out ${CMAKE_BINARY_DIR}/blender)
  else()
    add_test(NAME blender_addon_${mode} COMMAND sh -c "echo 'SKIP: python3 not found (scripts/bootstrap installs it)'; exit 77")
  endif()
  set_tests_properties(blender_addon_${mode} PROPERTIES LABELS blender SKIP_RETURN_CODE 77 TIMEOUT 300)
endforeach()
# The live test runs the demo in real time next to Blender, whose render takes two threads.
set_tests_properties(blender_addon_live PROPERTIES PROCESSORS 2)
