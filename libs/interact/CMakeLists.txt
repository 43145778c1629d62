# Compiled-in default gesture templates (data/default_templates.json, written by `imucap gesture train --sim`).
set(IMUCAP_INTERACT_TEMPLATES ${CMAKE_CURRENT_SOURCE_DIR}/data/default_templates.json)
set(IMUCAP_INTERACT_TEMPLATES_CPP ${CMAKE_CURRENT_BINARY_DIR}/default_templates_data.cpp)
add_custom_command(OUTPUT ${IMUCAP_INTERACT_TEMPLATES_CPP}
  COMMAND ${CMAKE_COMMAND} -DIN=${IMUCAP_INTERACT_TEMPLATES} -DOUT=${IMUCAP_INTERACT_TEMPLATES_CPP}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed.cmake
  DEPENDS ${IMUCAP_INTERACT_TEMPLATES} ${CMAKE_CURRENT_SOURCE_DIR}/embed.cmake
  COMMENT "Embedding the default gesture templates")

imucap_add_library(interact
  SOURCES
    src/hand.cpp
    src/features.cpp
    src/population.cpp
    src/classifier.cpp
    src/model_io.cpp
    src/temporal.cpp
    src/sphere_set.cpp
    src/collision.cpp
    src/scene.cpp
    src/interaction.cpp
    src/evaluation.cpp
    src/real_hands.cpp
    ${IMUCAP_INTERACT_TEMPLATES_CPP}
  PUBLIC_DEPS imucap::body imucap::core
  PRIVATE_DEPS nlohmann_json::nlohmann_json)

# Regenerates data/default_templates.json:
#   interact_make_templates libs/interact/data/default_templates.json ../shared/data/hands/poses.json
if(IMUCAP_BUILD_TOOLS)
  add_executable(interact_make_templates tools/make_templates.cpp)
  target_link_libraries(interact_make_templates PRIVATE imucap::interact imucap::build_flags)
endif()

imucap_add_test(interact_tests SINGLE_THREADED
  SOURCES
    tests/gesture_test.cpp
    tests/collision_test.cpp
    tests/interaction_test.cpp
    tests/real_hands_test.cpp
  DEPS imucap::interact)
if(TARGET interact_tests)
  target_compile_definitions(interact_tests PRIVATE IMUCAP_HANDS_DATA_DIR="${IMUCAP_DATA_DIR}/hands")
  if(IMUCAP_SLOW_BUILD)
    target_compile_definitions(interact_tests PRIVATE IMUCAP_SLOW_BUILD)  # the held-out trainings run optimised only
  endif()
endif()

imucap_add_benchmark(interact_bench SOURCES bench/interact_bench.cpp DEPS imucap::interact)

imucap_add_fuzzer(interact_scene_fuzz SOURCES fuzz/scene_fuzz.cpp DEPS imucap::interact imucap::build_flags)
imucap_add_fuzzer(interact_obj_fuzz SOURCES fuzz/obj_fuzz.cpp DEPS imucap::interact imucap::build_flags)
imucap_add_fuzzer(interact_model_fuzz SOURCES fuzz/model_fuzz.cpp DEPS imucap::interact imucap::build_flags)
