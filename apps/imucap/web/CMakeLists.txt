# The viewer's server (HTTP + WebSocket on Boost.Beast), the snapshot encoding, and the build of the viewer itself
# (web/, three.js, built by npm + vite into the build tree).
if(NOT TARGET imucap::runtime)
  return()
endif()
find_package(Boost 1.74 REQUIRED)

# ---- the viewer (web/) ----------------------------------------------------------------------------------------
set(IMUCAP_VIEWER_SOURCE_DIR ${PROJECT_SOURCE_DIR}/web)
set(IMUCAP_VIEWER_DIR ${CMAKE_BINARY_DIR}/web/dist CACHE INTERNAL "the built viewer")
find_program(IMUCAP_NPM npm)
find_program(IMUCAP_NODE NAMES node nodejs)
if(IMUCAP_NPM AND IMUCAP_NODE)
  file(GLOB_RECURSE viewer_inputs CONFIGURE_DEPENDS ${IMUCAP_VIEWER_SOURCE_DIR}/src/*)
  list(APPEND viewer_inputs ${IMUCAP_VIEWER_SOURCE_DIR}/index.html ${IMUCAP_VIEWER_SOURCE_DIR}/package.json
       ${IMUCAP_VIEWER_SOURCE_DIR}/package-lock.json ${IMUCAP_VIEWER_SOURCE_DIR}/vite.config.js)
  add_custom_command(OUTPUT ${IMUCAP_VIEWER_DIR}/index.html
    COMMAND ${CMAKE_COMMAND} -DNPM=${IMUCAP_NPM} -DSOURCE_DIR=${IMUCAP_VIEWER_SOURCE_DIR}
            -DOUT_DIR=${IMUCAP_VIEWER_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/build_viewer.cmake
    DEPENDS ${viewer_inputs} ${CMAKE_CURRENT_SOURCE_DIR}/build_viewer.cmake
    COMMENT "Building the viewer (npm ci when the lock file changed, then vite build)"
    VERBATIM)
  add_custom_target(imucap_viewer ALL DEPENDS ${IMUCAP_VIEWER_DIR}/index.html)
else()
  message(WARNING "imucap: npm/node not found, the viewer is not built (scripts/bootstrap installs them)")
endif()

# ---- the server ----------------------------------------------------------------------------------------------
# web_server.cpp: the accept loop, start and stop; http_session.cpp: HTTP and the admission rules; viewer_session.cpp:
# the WebSocket viewers and the push timer; viewer_command.cpp: the viewer's command messages. Beast's headers are
# included by http_session.cpp and viewer_session.cpp alone (server_state.hpp, which all three share, is Asio only).
# boost_asio_beast.cpp: Boost.Asio's and Beast's compiled parts, built once (separate compilation, for every user of
# imucap::web).
add_library(imucap_web STATIC snapshot_codec.cpp static_files.cpp host_policy.cpp web_server.cpp http_session.cpp
  viewer_session.cpp viewer_command.cpp session_backend.cpp boost_asio_beast.cpp)
add_library(imucap::web ALIAS imucap_web)
target_include_directories(imucap_web PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(imucap_web PUBLIC imucap::runtime imucap::interact imucap::body nlohmann_json::nlohmann_json
  Boost::headers Threads::Threads PRIVATE imucap::build_flags)
target_compile_definitions(imucap_web
  PUBLIC BOOST_BEAST_USE_STD_STRING_VIEW BOOST_ASIO_SEPARATE_COMPILATION BOOST_BEAST_SEPARATE_COMPILATION
  PRIVATE IMUCAP_DEFAULT_WEB_DIR="${IMUCAP_VIEWER_DIR}")
# g++ 12 -O2 reports -Wnull-dereference inside Boost.Asio's scheduler (scheduler.ipp) once it is inlined: a false
# positive in a system header that the diagnostic pragmas cannot reach. Only the files that run an io_context, and
# the one that compiles the scheduler.
set_source_files_properties(web_server.cpp http_session.cpp viewer_session.cpp boost_asio_beast.cpp
  tests/web_server_test.cpp tests/session_backend_test.cpp tests/demo_test.cpp
  PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)

# What a viewer's connection sends: commands, request targets, Host and Origin headers (scripts/fuzz).
imucap_add_fuzzer(web_command_fuzz SOURCES fuzz/web_command_fuzz.cpp DEPS imucap::web imucap::build_flags)

# ---- tests ---------------------------------------------------------------------------------------------------
imucap_add_test(web_server_tests SOURCES tests/web_server_test.cpp tests/snapshot_codec_test.cpp
  DEPS imucap::web LABELS web)

# ---- the commands: imucap serve, and the scene of imucap demo ---------------------------------------------------
get_target_property(runtime_sources imucap_runtime SOURCES)
if(TARGET imucap_cli AND "src/session.cpp" IN_LIST runtime_sources)
  set(demo_scene_file ${PROJECT_SOURCE_DIR}/apps/imucap/scenes/demo.json)
  file(READ ${demo_scene_file} demo_scene_json)
  configure_file(demo_scene.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/demo_scene.cpp @ONLY)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${demo_scene_file})
  target_sources(imucap_cli PRIVATE ../cmd_serve.cpp live_server.cpp ${CMAKE_CURRENT_BINARY_DIR}/demo_scene.cpp)
  target_include_directories(imucap_cli PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(imucap_cli PRIVATE imucap::web imucap::runtime)
  if(TARGET imucap_viewer)
    add_dependencies(imucap_cli imucap_viewer)
  endif()

  # The viewer's commands against a live session and the simulated suit.
  imucap_add_test(web_session_tests SOURCES tests/session_backend_test.cpp
    DEPS imucap::web imucap::sim LABELS web)
  if(TARGET web_session_tests AND IMUCAP_SLOW_BUILD)
    target_compile_definitions(web_session_tests PRIVATE IMUCAP_SLOW_BUILD)
  endif()
  # imucap demo as a user runs it (the built binary): self-calibration around a recording, --config.
  imucap_add_test(demo_tests SOURCES tests/demo_test.cpp DEPS imucap::web imucap::sim LABELS web TIMEOUT 400)
  if(TARGET demo_tests)
    target_compile_definitions(demo_tests PRIVATE IMUCAP_CLI_PATH="$<TARGET_FILE:imucap_cli>")
    if(IMUCAP_SLOW_BUILD)
      target_compile_definitions(demo_tests PRIVATE IMUCAP_SLOW_BUILD)
    endif()
    target_include_directories(demo_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../tests)
    add_dependencies(demo_tests imucap_cli)
  endif()
  # The viewer in headless Chromium against `imucap demo` (docs/viewer.md, "Tests"): skipped (exit 77) without
  # Chromium or node. It keeps one core busy drawing in software and runs two demos in real time, so it takes both
  # of ctest's slots. Not in the -O0 sanitizer build: there the demo's solver falls seconds behind the suit
  # (the magnetometer step's end alone takes about 15 s, and the step fails); the server and page paths it drives
  # are checked there by web_server_tests, web_session_tests and demo_tests.
  if(IMUCAP_BUILD_TESTS AND NOT IMUCAP_SLOW_BUILD)
    if(TARGET imucap_viewer)
      add_test(NAME viewer_browser
        COMMAND ${IMUCAP_NODE} ${IMUCAP_VIEWER_SOURCE_DIR}/test/browser_test.mjs --imucap $<TARGET_FILE:imucap_cli>
                --out ${CMAKE_BINARY_DIR}/web/browser
        WORKING_DIRECTORY ${IMUCAP_VIEWER_SOURCE_DIR})
    else()
      set(no_viewer "SKIP: node/npm not found, so the viewer is not built (scripts/bootstrap installs them)")
      add_test(NAME viewer_browser COMMAND sh -c "echo '${no_viewer}'; exit 77")
    endif()
    set_tests_properties(viewer_browser PROPERTIES LABELS browser SKIP_RETURN_CODE 77 TIMEOUT 900 PROCESSORS 2)
  endif()
endif()
