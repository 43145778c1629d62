#pragma once
// Where a suit's data frames and its board readings come from. The simulated suit builds its frames with its own
// FrameGenerator (the sensor model over a motion source); the suit daemon (apps/suitd) plugs its sensor backends in
// here, so both serve the host through the same device side of the wire (announce, claim, control, data, status,
// calibration store). Every call comes on the suit's thread.

#include "imucap/protocol/messages.hpp"

#include <cstdint>
#include <optional>

namespace imucap::sim {

class FrameSource {
 public:
  virtual ~FrameSource() = default;

  /// Streaming starts (again): the next frame carries a new magnetometer sample on every channel.
  virtual void restart() = 0;
  /// Fills `frame` with the sample taken at `device_time_us`: device_time_us, presence_mask (the channels of
  /// `present_mask` that delivered a sample), mag_new_mask and every channel's record (zero for absent ones).
  /// session_id and sequence are the caller's. `rate_hz` is the output data rate. Calls come in increasing
  /// device time. The sample path: it should not allocate.
  virtual void build(std::uint64_t device_time_us, std::uint64_t present_mask, double rate_hz,
                     protocol::DataFrame& frame) = 0;
  /// Channels whose reading saturated since the previous call.
  virtual std::uint64_t takeSaturatedMask() = 0;
  /// The health of a channel's sensor as the source sees it (Ok when it has nothing to report: the suit then
  /// reports dropouts and saturation as it counts them).
  virtual protocol::NodeHealth health(std::size_t /*channel*/) const { return protocol::NodeHealth::Ok; }
};

/// The board's own readings for Status; an empty field is taken from the simulated battery and board model.
struct BoardReadings {
  std::optional<std::uint8_t> battery_percent;
  std::optional<std::uint16_t> battery_mv;
  std::optional<std::int16_t> board_temp_cdeg;
  std::optional<bool> charging;
};

}  // namespace imucap::sim
