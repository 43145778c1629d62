# The simulated suit: the device side of the wire (sensor model, motion, flash, faults) over real sockets.
if(NOT TARGET imucap::protocol OR NOT TARGET imucap::body)
  return()
endif()

imucap_add_library(sim
  SOURCES
    src/motion.cpp
    src/builtin_tracks.cpp
    src/clip_track.cpp
    src/calibration_track.cpp
    src/demo_track.cpp
    src/hand_gestures.cpp
    src/performances.cpp
    src/body_motion.cpp
    src/magnetic_field.cpp
    src/sensor_model.cpp
    src/frame_generator.cpp
    src/truth_file.cpp
    src/flash_store.cpp
    src/fault_injector.cpp
    src/status_model.cpp
    src/params_check.cpp
    src/announcer.cpp
    src/data_streamer.cpp
    src/control_connection.cpp
    src/simulated_suit.cpp
    src/suit_requests.cpp
  PUBLIC_DEPS imucap::protocol imucap::body imucap::core imucap::asio
  PRIVATE_DEPS nlohmann_json::nlohmann_json Threads::Threads)
# Asio is standalone (Debian libasio-dev), its compiled parts in imucap::asio (third_party/asio).
target_link_libraries(imucap_sim PUBLIC Threads::Threads)
if(IMUCAP_SANITIZE MATCHES "thread" AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  # g++ warns that TSan does not model std::atomic_thread_fence, which Asio's handler invocation uses. Asio's
  # scheduler also hands handlers over under a mutex, which TSan does see, so the warning is noise here.
  target_compile_options(imucap_sim PRIVATE -Wno-tsan)
endif()

imucap_add_test(sim_tests
  SOURCES
    tests/sensor_model_test.cpp
    tests/body_motion_test.cpp
    tests/flash_store_test.cpp
    tests/fault_injector_test.cpp
    tests/test_host.cpp
    tests/suit_session_test.cpp
    tests/suit_faults_test.cpp
    tests/suit_configuration_test.cpp
    tests/suit_body_motion_test.cpp
    tests/performance_test.cpp
  DEPS imucap::sim
  LABELS sim
  TIMEOUT 60)
if(TARGET sim_tests)
  # The unit tests reach the suit's internal pieces (flash store, fault injector, status model, Asio wrapper).
  target_include_directories(sim_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(sim_tests PRIVATE nlohmann_json::nlohmann_json)
  target_compile_definitions(sim_tests PRIVATE IMUCAP_MOTION_DATA_DIR="${IMUCAP_DATA_DIR}/motion")
  if(IMUCAP_SANITIZE MATCHES "thread" AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    target_compile_options(sim_tests PRIVATE -Wno-tsan)  # the test host uses Asio too (see above)
  endif()
endif()
