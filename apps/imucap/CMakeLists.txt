# The command line needs the host link and the simulator; it joins the build once both exist.
if(NOT TARGET imucap::link OR NOT TARGET imucap::sim OR NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_sim.cpp
   OR NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_link.cpp)
  return()
endif()
find_package(CLI11 REQUIRED)

add_executable(imucap_cli
  main.cpp
  cmd_sim.cpp
  cmd_link.cpp
  cmd_demo.cpp
  live_status.cpp
  cmd_fusion.cpp
  cmd_interact.cpp
  cmd_eval_noise.cpp)
set_target_properties(imucap_cli PROPERTIES OUTPUT_NAME imucap)
# g++ 12 -O2 reports -Wnull-dereference inside CLI11's CLI::detail::split once it is inlined into main.cpp (a false
# positive in a system header that the diagnostic pragmas cannot reach).
set_source_files_properties(main.cpp PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)
target_link_libraries(imucap_cli PRIVATE imucap::link imucap::sim CLI11::CLI11 nlohmann_json::nlohmann_json
  imucap::build_flags)
target_link_libraries(imucap_cli PRIVATE imucap::fusion_eval)
target_link_libraries(imucap_cli PRIVATE imucap::interact)
if(TARGET imucap::runtime)
  target_sources(imucap_cli PRIVATE cmd_record.cpp cmd_replay.cpp cmd_export.cpp cmd_recover.cpp cmd_soak.cpp
                                    cmd_chain.cpp)
  target_sources(imucap_cli PRIVATE cmd_eval_sim.cpp)
  target_link_libraries(imucap_cli PRIVATE imucap::runtime)
  # The evaluation of `eval sim` (sim_eval.cpp), compiled once for the command and for its tests.
  add_library(imucap_sim_eval STATIC sim_eval.cpp)
  target_include_directories(imucap_sim_eval PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(imucap_sim_eval PUBLIC imucap::runtime imucap::sim PRIVATE imucap::build_flags)
  target_link_libraries(imucap_cli PRIVATE imucap_sim_eval)
endif()

# The viewer's server, the viewer build and their tests.
add_subdirectory(web)

# Two-process tests: the built binary as the suit (imucap sim) and as the host (imucap run, discover).
# The numeric options of every command (cli_options_test.cpp, which also checks options.hpp itself); eval broad and
# fusion on small trials that the test writes (cli_fusion_test.cpp); input files from elsewhere (cli_input_test.cpp);
# export's file handling and damaged recordings (cli_recording_test.cpp).
# Each starts imucap processes; an -O0 sanitizer build's start takes half a second, hence the longer limit there.
if(IMUCAP_SLOW_BUILD)
  set(cli_timeout 300)
else()
  set(cli_timeout 120)
endif()
imucap_add_test(cli_tests SOURCES tests/cli_link_test.cpp tests/cli_recover_test.cpp tests/cli_options_test.cpp
                tests/cli_input_test.cpp tests/cli_recording_test.cpp tests/cli_motion_test.cpp
                DEPS nlohmann_json::nlohmann_json CLI11::CLI11 imucap::core LABELS cli TIMEOUT ${cli_timeout})
if(TARGET cli_tests)
  target_compile_definitions(cli_tests PRIVATE IMUCAP_CLI_PATH="$<TARGET_FILE:imucap_cli>")
  if(IMUCAP_SLOW_BUILD)
    target_compile_definitions(cli_tests PRIVATE IMUCAP_SLOW_BUILD)
  endif()
  add_dependencies(cli_tests imucap_cli)
  target_sources(cli_tests PRIVATE tests/cli_gesture_test.cpp)
  target_link_libraries(cli_tests PRIVATE imucap::interact)
  if(TARGET imucap::fusion_eval)
    target_sources(cli_tests PRIVATE tests/cli_fusion_test.cpp tests/cli_chain_test.cpp)
    target_link_libraries(cli_tests PRIVATE imucap::fusion_eval)
  endif()
endif()

# imucap export --gltf checked by the Khronos validator (npm gltf-validator in web/'s packages), headless Blender
# (tests/gltf_blender_import.py) and three.js's GLTFLoader in headless Chromium (web/test/gltf_three.mjs); each
# check is skipped with its reason where its tool is absent.
if(TARGET imucap::runtime)
  imucap_add_test(cli_gltf_tests SOURCES tests/cli_gltf_test.cpp
                  DEPS nlohmann_json::nlohmann_json imucap::body LABELS cli TIMEOUT ${cli_timeout})
  if(TARGET cli_gltf_tests)
    target_compile_definitions(cli_gltf_tests PRIVATE IMUCAP_CLI_PATH="$<TARGET_FILE:imucap_cli>"
      IMUCAP_WEB_DIR="${PROJECT_SOURCE_DIR}/web"
      IMUCAP_GLTF_BLENDER_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/tests/gltf_blender_import.py")
    add_dependencies(cli_gltf_tests imucap_cli)
    if(TARGET imucap_viewer)
      add_dependencies(cli_gltf_tests imucap_viewer)  # its build installs web/'s npm packages
    endif()
  endif()
endif()

# Suit configurations end to end through the evaluation's path (sim_eval.cpp, in process). Accuracy checks: not in
# the -O0 sanitizer build (each runs the whole calibration routine and scores it; minutes there, where the solver's
# own tests and the CLI tests give these paths their checks).
if(TARGET imucap::runtime AND NOT IMUCAP_SLOW_BUILD)
  imucap_add_test(sim_eval_tests SINGLE_THREADED SOURCES tests/sim_eval_config_test.cpp
                  DEPS imucap_sim_eval LABELS sim TIMEOUT 600)
  if(TARGET sim_eval_tests)
    target_compile_definitions(sim_eval_tests PRIVATE
      IMUCAP_MOTION_DATA_DIR="${IMUCAP_DATA_DIR}/motion")
  endif()
endif()

# The accuracy targets on the CMU walk clip (docs/body.md), two seeds of mountings and sensor errors.
if(IMUCAP_BUILD_TESTS AND NOT IMUCAP_SLOW_BUILD AND NOT IMUCAP_TESTS_THREADED_ONLY AND TARGET imucap::runtime
   AND EXISTS ${IMUCAP_DATA_DIR}/motion/cmu_01_01_walk.bvh)
  foreach(seed 1 2)
    add_test(NAME eval_sim_walk_seed${seed}
             COMMAND imucap_cli eval sim --motion ${IMUCAP_DATA_DIR}/motion/cmu_01_01_walk.bvh
                     --seed ${seed} --check)
    set_tests_properties(eval_sim_walk_seed${seed} PROPERTIES LABELS accuracy TIMEOUT 600)
  endforeach()
endif()

# The soak's CI version: two minutes at 47 nodes x 1000 Hz with 2 % loss (memory flat, nothing lost inside the host,
# the host's loss count equal to the injected loss). Optimised builds only: a sanitizer build cannot hold the rate.
if(IMUCAP_BUILD_TESTS AND NOT IMUCAP_SANITIZE AND TARGET imucap::runtime)
  add_test(NAME soak_2min COMMAND imucap_cli soak --duration 120 --warmup 20 --max-growth 4)
  set_tests_properties(soak_2min PROPERTIES LABELS soak TIMEOUT 300)
endif()
