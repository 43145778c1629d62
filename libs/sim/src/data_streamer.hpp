#pragma once
// The data stream of one session: samples every fitted channel at the sampling instants, applies the injected
// faults and sends each frame as one UDP datagram to the host.
//
// Timing: absolute deadlines on the suit's steady clock (next += period, so no drift). A late wake-up sends the
// overdue frames without sleeping, at most kMaxBurst at once; beyond that the missed instants are skipped (counted
// as a timing slip). Device time in a frame is its sampling instant in microseconds since the suit booted.
// The frames themselves come from SuitParams::frame_source, else from FrameGenerator (the magnetometer on its own schedule, mag_rate_hz; in between,
// frames repeat the last value with the channel's mag_new bit clear).

#include "counter_board.hpp"
#include "fault_injector.hpp"
#include "imucap/core/log.hpp"
#include "imucap/core/time.hpp"
#include "imucap/protocol/messages.hpp"
#include "imucap/sim/frame_generator.hpp"
#include "imucap/sim/simulated_suit.hpp"
#include "network_gate.hpp"

#include "sim_asio.hpp"

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <vector>

namespace imucap::sim {

class DataStreamer {
 public:
  static constexpr int kMaxBurst = 4;

  DataStreamer(asio::io_context& io, asio::ip::udp::socket& socket, const SuitParams& params,
               CounterBoard& counters, Logger logger, SteadyTime boot, const NetworkGate& gate);

  /// A new session: frames go to `destination` with `session_id`, sequence numbers start again at 0.
  void beginSession(const asio::ip::udp::endpoint& destination, std::uint32_t session_id);
  /// Starts sampling at `rate_hz` now (the first frame goes out at once); no-op when already streaming.
  void start(std::uint16_t rate_hz);
  /// Changes the rate from the next sampling instant on.
  void setRate(std::uint16_t rate_hz);
  /// Stops sampling; a frame held for reordering is sent first (in order).
  void stop();
  /// stop() and forget the session.
  void endSession();

  bool streaming() const { return streaming_; }
  /// Sequence numbers used in this session.
  std::uint64_t framesThisSession() const { return session_frames_; }
  /// Channels in a dropout at `now` (none before streaming first started in this session).
  std::uint64_t dropoutMask(SteadyTime now) const;
  /// Channels whose reading saturated since the previous call.
  std::uint64_t takeSaturatedMask();
  /// Where the frames come from (for the sensors' health in Status).
  const FrameSource& source() const { return *source_; }

 private:
  void arm();
  void onTimer(std::uint64_t generation, const std::error_code& ec);
  void emitFrame(SteadyTime instant);
  void send(std::span<const std::uint8_t> datagram);
  void flushHeld();

  asio::ip::udp::socket& socket_;
  asio::steady_timer timer_;
  const SuitParams& params_;
  CounterBoard& counters_;
  Logger log_;
  SteadyTime boot_;
  const NetworkGate& gate_;

  std::shared_ptr<FrameSource> source_;  ///< params.frame_source, else a FrameGenerator over the sensor model
  FaultInjector faults_;

  asio::ip::udp::endpoint destination_;
  std::uint32_t session_id_ = 0;
  std::uint32_t sequence_ = 0;
  std::uint64_t session_frames_ = 0;
  bool streaming_ = false;
  std::uint64_t generation_ = 0;
  std::uint16_t rate_hz_ = 0;
  Duration period_{};
  SteadyTime next_{};
  std::optional<SteadyTime> last_instant_;  ///< of the last frame since start()
  std::optional<SteadyTime> stream_start_;   ///< first start() of the session; dropouts count from here
  bool send_error_logged_ = false;

  protocol::DataFrame frame_{};
  std::array<std::uint8_t, protocol::kMaxDatagramSize> buffer_{};
  std::array<std::uint8_t, protocol::kMaxDatagramSize> held_{};
  std::size_t held_size_ = 0;
};

}  // namespace imucap::sim
