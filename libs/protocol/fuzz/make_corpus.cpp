// Writes the fuzz seed corpus in the layout scripts/fuzz reads: <dir>/protocol_decode_fuzz/ gets one file per
// sample message, <dir>/protocol_stream_fuzz/ a few chunked streams.  Usage: protocol_fuzz_corpus <dir>
// (the committed seeds in libs/protocol/fuzz/corpus/ were made with it).

#include "../tests/test_messages.hpp"
#include "imucap/protocol/codec.hpp"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace {

bool writeFile(const std::filesystem::path& path, const std::vector<std::uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  return static_cast<bool>(out);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace imucap::protocol;
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s <corpus dir>\n", argv[0]);
    return 2;
  }
  const std::filesystem::path root = argv[1];
  std::filesystem::create_directories(root / "protocol_decode_fuzz");
  std::filesystem::create_directories(root / "protocol_stream_fuzz");

  const std::vector<Message> messages = testing::sampleMessages();
  std::vector<std::uint8_t> stream;
  bool ok = true;
  for (const Message& m : messages) {
    const std::vector<std::uint8_t> bytes = encode(m);
    char name[32];
    std::snprintf(name, sizeof name, "type_%02x", static_cast<unsigned>(typeOf(m)));
    ok = writeFile(root / "protocol_decode_fuzz" / name, bytes) && ok;
    if (typeOf(m) != MessageType::DataFrame && typeOf(m) != MessageType::WriteCalibration) {
      stream.insert(stream.end(), bytes.begin(), bytes.end());
    }
  }
  ok = writeFile(root / "protocol_decode_fuzz" / "frame_none", encode(Message{testing::sampleDataFrame(0)})) && ok;
  ok = writeFile(root / "protocol_decode_fuzz" / "frame_one", encode(Message{testing::sampleDataFrame(1)})) && ok;

  // Stream seeds: [n][n chunk sizes][stream].
  const std::vector<std::vector<std::uint8_t>> prefixes = {{0, 0}, {2, 6, 40, 200}, {0, 255}};
  int index = 0;
  for (const auto& prefix : prefixes) {
    std::vector<std::uint8_t> seed = prefix;
    seed.insert(seed.end(), stream.begin(), stream.end());
    ok = writeFile(root / "protocol_stream_fuzz" / ("chunks_" + std::to_string(index++)), seed) && ok;
  }
  return ok ? 0 : 1;
}
