// libFuzzer target: the BVH reader must never crash or hang on any input, and whatever it accepts must format
// and read back.
#include "imucap/body/bvh.hpp"

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto clip = imucap::body::parseBvh(text);
  if (!clip) return 0;
  if (clip->frame_count > 0) (void)imucap::body::decodeFrame(*clip, 0);
  auto formatted = imucap::body::formatBvh(*clip);
  if (!formatted) std::abort();
  auto again = imucap::body::parseBvh(*formatted);
  if (!again || again->joints.size() != clip->joints.size()) std::abort();
  return 0;
}
