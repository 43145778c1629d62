imucap_add_library(body
  SOURCES
    src/topology.cpp
    src/sensor_map.cpp
    src/configuration.cpp
    src/profile.cpp
    src/skeleton.cpp
    src/kinematics.cpp
    src/finger_angles.cpp
    src/floor_contact.cpp
    src/alignment.cpp
    src/bvh.cpp
    src/bvh_export.cpp
    src/retarget.cpp
    src/retarget_map.cpp
  PUBLIC_DEPS imucap::core
  PRIVATE_DEPS nlohmann_json::nlohmann_json)

imucap_add_test(body_tests SINGLE_THREADED
  SOURCES
    tests/topology_test.cpp
    tests/configuration_test.cpp
    tests/kinematics_test.cpp
    tests/alignment_test.cpp
    tests/bvh_test.cpp
    tests/retarget_test.cpp
    tests/retarget_map_test.cpp
  DEPS imucap::body)
if(TARGET body_tests)
  target_compile_definitions(body_tests PRIVATE
    IMUCAP_MOTION_DATA_DIR="${IMUCAP_DATA_DIR}/motion")
endif()

imucap_add_benchmark(body_bench SOURCES bench/bvh_bench.cpp DEPS imucap::body)

imucap_add_fuzzer(body_bvh_fuzz SOURCES fuzz/bvh_fuzz.cpp DEPS imucap::body)
imucap_add_fuzzer(body_json_fuzz SOURCES fuzz/json_fuzz.cpp DEPS imucap::body imucap::build_flags)
