#pragma once
// The simulated suit: the device side of the wire, over real sockets. It announces itself, accepts one claim,
// opens the control connection, streams 47-channel data frames, keeps calibration in a file that stands for the
// suit's flash, reports battery, temperature and node health, and injects faults on request.

#include "imucap/core/log.hpp"
#include "imucap/core/result.hpp"
#include "imucap/protocol/messages.hpp"
#include "imucap/sim/frame_source.hpp"
#include "imucap/sim/motion.hpp"
#include "imucap/sim/sensor_model.hpp"

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace imucap::sim {

/// A fitted channel that stops answering for a while (its presence bit clears, health NotResponding).
struct NodeDropout {
  std::uint8_t channel = 0;
  double start_s = 0.0;     ///< seconds after streaming started
  double duration_s = 1.0;  ///< seconds
};

/// Faults injected on the data stream and the session. Probabilities are per frame, in [0, 1].
struct NetworkCut {
  double start_s = 0.0;
  double duration_s = 0.0;
};

struct FaultParams {
  double loss = 0.0;       ///< frame not sent
  double reorder = 0.0;    ///< frame held back and sent right after the next one
  double duplicate = 0.0;  ///< frame sent twice
  double corrupt = 0.0;    ///< one byte of the datagram flipped (the host sees a CRC error)
  /// Burst loss: the probability per frame that a burst starts, and the mean burst length in frames (geometric);
  /// every frame of a burst is dropped (counted in frames_dropped).
  double burst = 0.0;
  double burst_frames = 20.0;
  std::vector<NodeDropout> dropouts;
  /// Network cuts: from `start_s` seconds after the suit first streams, for `duration_s`, nothing goes out (data,
  /// control, announces) and nothing that comes in is acted on; the suit keeps sampling meanwhile. Each cut
  /// happens once.
  std::vector<NetworkCut> cuts;
  /// Close the control connection and fall silent this many seconds after streaming starts, then come back
  /// (announce again) after `restart_delay_s`. Repeats every time a session reaches it.
  std::optional<double> disconnect_after_s;
  double restart_delay_s = 2.0;
};

enum class MotionKind {
  Still,         ///< every sensor at rest in its own fixed orientation
  SlowRotation,  ///< every sensor turns slowly about its own axis, at its own rate
};

/// One generated data frame (sent, or dropped by an injected fault), for keeping the ground truth beside the stream.
struct FrameEvent {
  std::uint32_t session_id = 0;
  std::uint32_t sequence = 0;
  std::uint64_t device_time_us = 0;  ///< the sampling instant; the motion was sampled at device_time_us * 1e-6 s
};

struct SuitParams {
  std::uint64_t device_id = 0x1A2B3C4D;
  std::string name = "imucap-sim";
  protocol::FirmwareVersion firmware{1, 0, 0};
  std::uint64_t fitted_mask = protocol::kAllChannelsMask;
  std::vector<std::uint16_t> sample_rates_hz{100, 200, 400, 500, 1000};
  std::uint16_t sample_rate_hz = 200;  ///< at start; the host may change it
  std::uint8_t mag_rate_hz = 100;
  protocol::SensorRanges ranges{16, 2000};
  /// Where the announce goes: "host:port" entries. Empty: 255.255.255.255 and 127.0.0.1 at discovery_port.
  std::vector<std::string> announce_targets;
  std::uint16_t discovery_port = protocol::kDefaultDiscoveryPort;
  bool broadcast = true;             ///< also send to 255.255.255.255 (off in tests)
  double announce_interval_s = 1.0;
  /// The calibration store ("flash"). Empty: kept in memory only.
  std::filesystem::path flash_file;
  MotionKind motion = MotionKind::SlowRotation;
  /// When set, drives every channel instead of `motion` (e.g. a BodyMotion); shared read-only with the suit's
  /// thread, so its kinematics() must be safe to call from there (BodyMotion's const methods are).
  std::shared_ptr<const MotionSource> motion_source;
  /// The sensor model of every channel (its `ranges` are replaced by the suit's `ranges` above).
  Icm20948Params sensor;
  /// When set, the frames come from here instead of the sensor model over the motion (the suit daemon's sensor
  /// backends); `motion`, `motion_source` and `sensor` are then unused. Used on the suit's thread only.
  std::shared_ptr<FrameSource> frame_source;
  /// When set, called on the suit's thread for every Status: the board's battery and temperature (what it leaves
  /// empty comes from the simulated battery and board).
  std::function<BoardReadings()> board_readings;
  /// Called on the suit's thread for every generated data frame; keep it short (hand the event to another thread).
  std::function<void(const FrameEvent&)> on_frame;
  std::uint64_t seed = 1;
  FaultParams faults;

  /// Local UDP port of the device socket (announce source, claim target, data source); 0: an ephemeral port.
  std::uint16_t device_port = 0;
  /// Local IPv4 address of the device socket: "0.0.0.0" (every interface, as a suit on the network) or one
  /// address, such as "127.0.0.1" for a suit that only this machine can reach (no broadcast then).
  std::string bind_address = "0.0.0.0";
  double connect_timeout_s = 2.0;     ///< after a claim, back to Idle when the control connection is not up by then
  double keepalive_interval_s = 0.5;  ///< Ping period on the control connection
  double link_timeout_s = 3.0;        ///< control-connection silence after which the session is lost
  double status_interval_s = 1.0;     ///< Status period (a Status also follows every state change)
};

/// What the suit did, for comparing with what the host counted.
struct SuitCounters {
  std::uint64_t sessions = 0;          ///< claims accepted
  std::uint64_t frames_generated = 0;  ///< sequence numbers used, over all sessions
  std::uint64_t datagrams_sent = 0;    ///< data datagrams handed to the socket (duplicates included)
  std::uint64_t frames_dropped = 0;    ///< injected loss
  std::uint64_t frames_duplicated = 0;
  std::uint64_t frames_reordered = 0;
  std::uint64_t frames_corrupted = 0;
  std::uint64_t disconnects = 0;       ///< injected disconnects
  std::uint64_t frames_cut = 0;        ///< frames generated during a network cut (never sent)
  std::uint64_t cuts = 0;              ///< network cuts begun
  std::uint64_t calibration_writes = 0;
  /// Times the streamer fell more than a few frames behind its schedule and skipped sampling instants (the skipped
  /// instants use no sequence number; the device time jumps).
  std::uint64_t timing_slips = 0;
};
// Exact meaning of the fault counters: every generated frame gets at most one fault. A dropped frame is never
// sent; a duplicated one is sent twice back to back; a corrupted one is sent once with one payload byte flipped
// (so its CRC fails); a reordered one is sent right after its successor (it is only held when that successor is
// itself clean, and a frame still held when streaming stops is sent in order and not counted as reordered).
// A frame generated during a network cut is counted in frames_cut only (its fault draw is still made).
// So the host decodes frames_generated - frames_dropped - frames_corrupted - frames_cut distinct sequence numbers
// (less any the host gave up on as late), and datagrams_sent = frames_generated - frames_dropped - frames_cut +
// frames_duplicated (failed sends excepted).

/// Checks everything start() checks before it touches a socket or a file: rates, probabilities, channels,
/// announce targets ("host:port"), intervals. The message says what is wrong and what is allowed.
Status validateParams(const SuitParams& params);

class SimulatedSuit {
 public:
  SimulatedSuit(SuitParams params, Logger logger);
  ~SimulatedSuit();
  SimulatedSuit(const SimulatedSuit&) = delete;
  SimulatedSuit& operator=(const SimulatedSuit&) = delete;

  /// Binds the device socket and starts the suit's own thread. Fails with a clear error on bad params
  /// (unknown rate, a flash file that cannot be read) or when a socket cannot be opened.
  Status start();
  /// Ends the session (Goodbye) and joins the thread; safe to call twice.
  void stop();

  /// The local UDP port of the device socket (announce source, claim target); 0 before start().
  std::uint16_t devicePort() const;
  /// The local address the device socket is bound to ("0.0.0.0", "127.0.0.1"); empty before start().
  std::string deviceAddress() const;
  protocol::DeviceState state() const;
  SuitCounters counters() const;
  const SuitParams& params() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace imucap::sim
