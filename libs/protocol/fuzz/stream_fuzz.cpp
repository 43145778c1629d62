// libFuzzer target: the StreamDecoder fed the input in chunks whose sizes come from the input.
// Input layout: byte 0 = n (number of chunk sizes, 1..16 after reduction), then n bytes of sizes (chunk = b + 1),
// then the stream bytes; the sizes are used in turn, cycling. Aborts when:
// - the chunked decoder's sequence of results differs from a decoder fed the whole stream at once;
// - a decoded message does not re-encode to an equal message;
// - the buffer holds more than the bound the framer promises.

#include "imucap/protocol/codec.hpp"

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <span>
#include <vector>

namespace {

using namespace imucap::protocol;

struct Outcome {
  std::vector<DecodeError> results;
  std::vector<Message> messages;
  DecodeError broken = DecodeError::None;
};

void drain(StreamDecoder& d, Outcome& out) {
  Message m;
  while (const auto r = d.next(m)) {
    out.results.push_back(*r);
    if (*r != DecodeError::None) continue;
    Message back;
    if (decode(encode(m), back) != DecodeError::None || back != m) std::abort();
    out.messages.push_back(m);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::size_t n_sizes = std::min<std::size_t>(1 + data[0] % 16, size - 1);
  if (n_sizes == 0) return 0;
  const std::span<const std::uint8_t> sizes(data + 1, n_sizes);
  const std::span<const std::uint8_t> stream(data + 1 + n_sizes, size - 1 - n_sizes);

  StreamDecoder chunked;
  Outcome a;
  std::size_t pos = 0;
  for (std::size_t i = 0; pos < stream.size(); ++i) {
    const std::size_t chunk = std::min<std::size_t>(std::size_t{sizes[i % sizes.size()]} + 1, stream.size() - pos);
    chunked.feed(stream.subspan(pos, chunk));
    pos += chunk;
    drain(chunked, a);
    // One partial message (at most header + kMaxControlMessageSize + CRC) twice over, plus one chunk.
    if (chunked.storedBytes() > 2 * (kMaxControlMessageSize + kHeaderSize + kCrcSize) + 256) std::abort();
    if (chunked.buffered() > chunked.storedBytes()) std::abort();
  }
  a.broken = chunked.brokenReason();

  StreamDecoder whole;
  Outcome b;
  whole.feed(stream);
  drain(whole, b);
  b.broken = whole.brokenReason();

  if (a.results != b.results || a.messages != b.messages || a.broken != b.broken) std::abort();
  if (chunked.buffered() != whole.buffered()) std::abort();
  return 0;
}
