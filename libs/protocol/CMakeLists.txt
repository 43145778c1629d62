imucap_add_library(protocol
  SOURCES src/messages.cpp src/encode.cpp src/decode.cpp src/stream_decoder.cpp
  PUBLIC_DEPS imucap::core)

imucap_add_test(protocol_tests SINGLE_THREADED
  SOURCES tests/codec_roundtrip_test.cpp tests/decode_reject_test.cpp
          tests/stream_decoder_test.cpp
  DEPS imucap::protocol
  LABELS protocol)

# libFuzzer targets (fuzz preset: clang, coverage and sanitizers on everything). Seeds: fuzz/corpus/<target>/,
# regenerated with: protocol_fuzz_corpus libs/protocol/fuzz/corpus
imucap_add_fuzzer(protocol_decode_fuzz SOURCES fuzz/decode_fuzz.cpp DEPS imucap::protocol imucap::build_flags)
imucap_add_fuzzer(protocol_stream_fuzz SOURCES fuzz/stream_fuzz.cpp DEPS imucap::protocol imucap::build_flags)
if(IMUCAP_BUILD_FUZZERS)
  add_executable(protocol_fuzz_corpus fuzz/make_corpus.cpp)
  target_link_libraries(protocol_fuzz_corpus PRIVATE imucap::protocol imucap::build_flags)
endif()

imucap_add_benchmark(protocol_bench SOURCES bench/codec_bench.cpp DEPS imucap::protocol)
