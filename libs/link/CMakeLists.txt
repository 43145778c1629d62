# imucap::link: the host side of the wire (discovery, claim, control connection, data stream, reconnect), on Asio.

imucap_add_library(link
  SOURCES
    src/naming.cpp
    src/selection.cpp
    src/sequence_tracker.cpp
    src/discovery.cpp
    src/data_receiver.cpp
    src/control_connection.cpp
    src/session.cpp
    src/claim.cpp
    src/suit_link.cpp
    src/calibration_calls.cpp
  PUBLIC_DEPS imucap::protocol imucap::core imucap::asio Threads::Threads)
# g++ warns that TSan does not model std::atomic_thread_fence, which Asio uses when it invokes a handler; handlers
# cross threads under Asio's scheduler mutex, which TSan does see (the same choice as libs/sim).
set(IMUCAP_LINK_NO_TSAN_WARNING "")
if(IMUCAP_SANITIZE MATCHES "thread" AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set(IMUCAP_LINK_NO_TSAN_WARNING -Wno-tsan)
endif()
target_compile_options(imucap_link PRIVATE ${IMUCAP_LINK_NO_TSAN_WARNING})

imucap_add_test(link_tests
  SOURCES
    tests/sequence_tracker_test.cpp
    tests/selection_test.cpp
    tests/link_scripted_test.cpp
  DEPS imucap::link
  LABELS link)
if(TARGET link_tests)
  # The tests reach the internal pieces (sequence tracker, selection) and the Asio wrapper.
  target_include_directories(link_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_compile_options(link_tests PRIVATE ${IMUCAP_LINK_NO_TSAN_WARNING})
  # End-to-end tests against the simulated suit (libs/sim joins the build after this folder).
  if(EXISTS ${PROJECT_SOURCE_DIR}/libs/sim/CMakeLists.txt)
    target_sources(link_tests PRIVATE tests/link_sim_test.cpp)
    target_link_libraries(link_tests PRIVATE imucap::sim)
  endif()
endif()
