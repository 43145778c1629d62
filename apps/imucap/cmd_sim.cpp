// imucap sim: the simulated suit (device side of the wire) as a command, with fault injection.

#include "app_context.hpp"
#include "field_options.hpp"
#include "retarget_option.hpp"

#include "imucap/body/configuration.hpp"
#include "imucap/body/sensor_map.hpp"
#include "imucap/sim/body_motion.hpp"
#include "imucap/sim/simulated_suit.hpp"
#include "imucap/sim/truth_file.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <mutex>
#include <string>
#include <unistd.h>
#include <vector>

namespace imucap::app {
namespace {

constexpr const char* kDefaultFlashFile = "imucap-sim-flash.json";

struct SimOptions {
  std::string id = fmt::format("0x{:X}", sim::SuitParams{}.device_id);
  std::string name = sim::SuitParams{}.name;
  unsigned rate_hz = sim::SuitParams{}.sample_rate_hz;
  unsigned mag_rate_hz = sim::SuitParams{}.mag_rate_hz;
  unsigned discovery_port = protocol::kDefaultDiscoveryPort;
  std::vector<std::string> announce;
  bool no_broadcast = false;
  std::string flash = kDefaultFlashFile;
  bool no_flash = false;
  std::string motion = "slow-rotation";
  std::string retarget_map;          ///< --retarget-map FILE, empty: none
  double height_m = sim::BodyMotionParams{}.height_m;
  std::uint64_t seed = 1;
  double loss = 0.0;
  double reorder = 0.0;
  double duplicate = 0.0;
  double corrupt = 0.0;
  double burst = 0.0;
  double burst_frames = sim::FaultParams{}.burst_frames;
  std::vector<std::string> dropouts;
  std::vector<std::string> cuts;  ///< START:DURATION
  double disconnect_after_s = 0.0;
  bool disconnect = false;
  double restart_delay_s = sim::FaultParams{}.restart_delay_s;
  double duration_s = 0.0;
  bool json = false;
  std::string truth;                 ///< ground-truth file, empty: none
  std::string error_model = "default";
  bool calibration = false;          ///< the calibration routine in front of the motion
  FieldOptions field;                ///< --magnet, --field-gradient
  std::string config = "full";       ///< suit configuration: a name or a node list (body/configuration.hpp)
};

/// Writes the ground truth of every generated frame: the suit's thread queues the frame events, the command's
/// thread computes the truth and writes the lines (so the stream's timing does not wait for the file).
class TruthWriter {
 public:
  static Result<std::unique_ptr<TruthWriter>> open(const std::string& path, const sim::TruthHeader& header,
                                                   std::shared_ptr<const sim::BodyMotion> motion) {
    auto w = std::unique_ptr<TruthWriter>(new TruthWriter(std::move(motion)));
    w->out_.open(path, std::ios::binary | std::ios::trunc);
    if (!w->out_) return makeError(ErrorCode::Io, "cannot write the truth file '" + path + "'");
    w->path_ = path;
    w->out_ << sim::truthHeaderLine(header, *w->motion_);
    return w;
  }
  /// On the suit's thread.
  void push(const sim::FrameEvent& e) {
    const std::lock_guard<std::mutex> lock(mutex_);
    pending_.push_back(e);
  }
  /// On the command's thread: writes what is queued. False once a write failed.
  bool drain() {
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      work_.swap(pending_);
    }
    line_.clear();
    for (const sim::FrameEvent& e : work_) {
      sim::appendTruthLine(line_, e, motion_->truth(static_cast<double>(e.device_time_us) * 1e-6));
    }
    work_.clear();
    out_ << line_;
    out_.flush();
    return static_cast<bool>(out_);
  }
  const std::string& path() const { return path_; }

 private:
  explicit TruthWriter(std::shared_ptr<const sim::BodyMotion> motion) : motion_(std::move(motion)) {}
  std::shared_ptr<const sim::BodyMotion> motion_;
  std::ofstream out_;
  std::string path_;
  std::mutex mutex_;
  std::vector<sim::FrameEvent> pending_;
  std::vector<sim::FrameEvent> work_;
  std::string line_;
};

/// A decimal id, or hex with a 0x prefix.
bool parseDeviceId(const std::string& text, std::uint64_t& out) {
  int base = 10;
  std::string_view digits = text;
  if (digits.size() > 2 && digits[0] == '0' && (digits[1] == 'x' || digits[1] == 'X')) {
    base = 16;
    digits.remove_prefix(2);
  }
  const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), out, base);
  return ec == std::errc{} && end == digits.data() + digits.size() && !digits.empty();
}

template <typename T>
bool parseNumber(std::string_view text, T& out) {
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), out);
  return ec == std::errc{} && end == text.data() + text.size() && !text.empty();
}

std::string startRangeText() {
  return "the start must be a number of seconds in [0, " + detail::numberText(kMaxSeconds) + "]";
}
std::string durationRangeText() {
  return "the duration must be a number of seconds in (0, " + detail::numberText(kMaxSeconds) + "]";
}

/// "CH:START:DURATION", channel 0..46, start in [0, kMaxSeconds] s, duration in (0, kMaxSeconds] s.
std::string parseDropout(const std::string& text, sim::NodeDropout& out) {
  const auto first = text.find(':');
  const auto second = first == std::string::npos ? first : text.find(':', first + 1);
  if (second == std::string::npos) return "expected CH:START:DURATION, e.g. 3:2.5:1";
  const std::string_view all = text;
  unsigned channel = 0;
  double start_s = 0.0;
  double duration_s = 0.0;
  if (!parseNumber(all.substr(0, first), channel) || channel >= protocol::kChannelCount) {
    return "the channel must be a number in 0..46";
  }
  if (!parseNumber(all.substr(first + 1, second - first - 1), start_s) ||
      !(start_s >= 0.0 && start_s <= kMaxSeconds)) {
    return startRangeText();
  }
  if (!parseNumber(all.substr(second + 1), duration_s) || !(duration_s > 0.0 && duration_s <= kMaxSeconds)) {
    return durationRangeText();
  }
  out = sim::NodeDropout{static_cast<std::uint8_t>(channel), start_s, duration_s};
  return {};
}

/// "START:DURATION" seconds (ranges as for --dropout), for --cut; an error text, or "" when it parses.
std::string parseCut(const std::string& text, sim::NetworkCut& out) {
  const auto colon = text.find(':');
  if (colon == std::string::npos) return "expected START:DURATION in seconds, e.g. 10:5";
  const std::string_view all = text;
  double start_s = 0.0;
  double duration_s = 0.0;
  if (!parseNumber(all.substr(0, colon), start_s) || !(start_s >= 0.0 && start_s <= kMaxSeconds)) {
    return startRangeText();
  }
  if (!parseNumber(all.substr(colon + 1), duration_s) || !(duration_s > 0.0 && duration_s <= kMaxSeconds)) {
    return durationRangeText();
  }
  out = sim::NetworkCut{start_s, duration_s};
  return {};
}

std::string ratesText(const std::vector<std::uint16_t>& rates) {
  std::string text;
  for (const auto r : rates) text += (text.empty() ? "" : ", ") + std::to_string(r);
  return text;
}

const char* stateText(protocol::DeviceState state) {
  switch (state) {
    case protocol::DeviceState::Idle: return "idle";
    case protocol::DeviceState::Claimed: return "claimed";
    case protocol::DeviceState::Streaming: return "streaming";
  }
  return "?";
}

sim::SuitParams toParams(const SimOptions& o) {
  sim::SuitParams p;
  parseDeviceId(o.id, p.device_id);  // checked by the option's validator
  p.name = o.name;
  p.sample_rate_hz = static_cast<std::uint16_t>(o.rate_hz);
  p.mag_rate_hz = static_cast<std::uint8_t>(o.mag_rate_hz);
  p.discovery_port = static_cast<std::uint16_t>(o.discovery_port);
  p.announce_targets = o.announce;
  p.broadcast = !o.no_broadcast;
  if (!o.no_flash) p.flash_file = o.flash;
  p.motion = o.motion == "still" ? sim::MotionKind::Still : sim::MotionKind::SlowRotation;
  p.seed = o.seed;
  p.faults.loss = o.loss;
  p.faults.reorder = o.reorder;
  p.faults.duplicate = o.duplicate;
  p.faults.corrupt = o.corrupt;
  p.faults.burst = o.burst;
  p.faults.burst_frames = o.burst_frames;
  for (const auto& text : o.cuts) {
    sim::NetworkCut cut;
    parseCut(text, cut);  // checked by the option's validator
    p.faults.cuts.push_back(cut);
  }
  for (const auto& text : o.dropouts) {
    sim::NodeDropout d;
    parseDropout(text, d);  // checked by the option's validator
    p.faults.dropouts.push_back(d);
  }
  if (o.disconnect) p.faults.disconnect_after_s = o.disconnect_after_s;
  p.faults.restart_delay_s = o.restart_delay_s;
  p.sensor.error_model = o.error_model == "off" ? sim::ErrorModel::Off : sim::ErrorModel::Default;
  // The fitted channels: the configuration's nodes through the suit's wiring (checked by the option's validator).
  if (auto nodes = body::parseSuitConfiguration(o.config)) {
    p.fitted_mask = body::SensorMap::defaultMap().channelMask(*nodes);
  }
  return p;
}

std::string statusLine(const sim::SimulatedSuit& suit, double elapsed_s) {
  const sim::SuitCounters c = suit.counters();
  std::string line = fmt::format("sim {:>7.1f} s  {:<9}  sessions {}  frames {}  datagrams {}", elapsed_s,
                                 stateText(suit.state()), c.sessions, c.frames_generated, c.datagrams_sent);
  const std::uint64_t faults = c.frames_dropped + c.frames_duplicated + c.frames_reordered + c.frames_corrupted;
  if (faults != 0 || c.disconnects != 0 || c.cuts != 0) {
    line += fmt::format("  lost {} dup {} reord {} corrupt {} disc {}", c.frames_dropped, c.frames_duplicated,
                        c.frames_reordered, c.frames_corrupted, c.disconnects);
  }
  if (c.cuts != 0) line += fmt::format(" cut {} ({} frames)", c.cuts, c.frames_cut);
  return line;
}

void printCounters(const sim::SuitCounters& c, bool json) {
  const std::vector<std::pair<const char*, std::uint64_t>> fields{
      {"sessions", c.sessions},
      {"frames_generated", c.frames_generated},
      {"datagrams_sent", c.datagrams_sent},
      {"frames_dropped", c.frames_dropped},
      {"frames_duplicated", c.frames_duplicated},
      {"frames_reordered", c.frames_reordered},
      {"frames_corrupted", c.frames_corrupted},
      {"disconnects", c.disconnects},
      {"cuts", c.cuts},
      {"frames_cut", c.frames_cut},
      {"calibration_writes", c.calibration_writes},
      {"timing_slips", c.timing_slips},
  };
  if (json) {
    nlohmann::ordered_json out = nlohmann::ordered_json::object();
    for (const auto& [key, value] : fields) out[key] = value;
    std::printf("%s\n", out.dump().c_str());
  } else {
    for (const auto& [key, value] : fields) std::printf("%-19s %llu\n", key, static_cast<unsigned long long>(value));
  }
  std::fflush(stdout);
}

/// still / slow-rotation: no body (empty); builtin:NAME or a BVH file: the body motion, or a message.
Result<std::shared_ptr<const sim::BodyMotion>> bodyMotionOf(const SimOptions& o, const std::atomic<bool>* stop) {
  auto map = readRetargetMap(o.retarget_map, o.motion);
  if (!map) return map.error();
  if (o.motion == "still" || o.motion == "slow-rotation") {
    if (!o.truth.empty() || o.calibration || disturbsField(o.field)) {
      return makeError(ErrorCode::InvalidArgument, "--truth, --calibration, --magnet and --field-gradient need a "
                                                   "body motion (FILE.bvh or builtin:NAME), not --motion " +
                                                       o.motion);
    }
    return std::shared_ptr<const sim::BodyMotion>{};
  }
  sim::BodyMotionParams body;
  body.height_m = o.height_m;
  body.seed = o.seed;
  body.calibration_routine = o.calibration;
  body.retarget_map = *map;
  applyFieldOptions(o.field, body.magnetic);
  auto motion = sim::BodyMotion::fromSpec(o.motion, body, stop);
  if (!motion) return motion.error();
  return std::make_shared<const sim::BodyMotion>(std::move(motion).value());
}

int runSim(AppContext& ctx, const SimOptions& options) {
  sim::SuitParams params = toParams(options);
  auto body_motion = bodyMotionOf(options, &ctx.stop_requested);
  if (!body_motion) {
    // The message names the file or the builtin motion.
    std::fprintf(stderr, "imucap sim: %s\n", body_motion.error().message.c_str());
    return body_motion.error().code == ErrorCode::Io ? kExitFailure : kExitUsage;
  }
  params.motion_source = *body_motion;
  if (Status s = sim::validateParams(params); !s) {
    std::fprintf(stderr, "imucap sim: %s\n", s.error().message.c_str());
    return kExitUsage;
  }
  std::unique_ptr<TruthWriter> truth;
  if (!options.truth.empty()) {
    sim::TruthHeader header{options.motion, options.seed, options.height_m, params.sample_rate_hz,
                            options.error_model};
    auto writer = TruthWriter::open(options.truth, header, *body_motion);
    if (!writer) {
      std::fprintf(stderr, "imucap sim: %s\n", writer.error().message.c_str());
      return kExitFailure;
    }
    truth = std::move(writer).value();
    params.on_frame = [w = truth.get()](const sim::FrameEvent& e) { w->push(e); };
  }
  sim::SimulatedSuit suit(params, ctx.logger("sim"));
  if (Status s = suit.start(); !s) {
    std::fprintf(stderr, "imucap sim: %s\n", s.error().describe().c_str());
    return s.error().code == ErrorCode::InvalidArgument ? kExitUsage : kExitFailure;
  }
  std::fprintf(stderr,
               "imucap sim: suit 0x%llX \"%s\" on UDP port %u, %u Hz, motion %s, configuration %s (%d nodes), "
               "flash %s; Ctrl-C to stop\n",
               static_cast<unsigned long long>(params.device_id), params.name.c_str(), suit.devicePort(),
               options.rate_hz, options.motion.c_str(), options.config.c_str(), std::popcount(params.fitted_mask),
               params.flash_file.empty() ? "in memory" : params.flash_file.c_str());

  const bool tty = ::isatty(STDERR_FILENO) == 1;
  const Duration line_every = tty ? Duration(std::chrono::seconds(1)) : Duration(std::chrono::seconds(10));
  const SteadyTime start = ctx.clock.now();
  const Duration limit = durationOf(options.duration_s);
  SteadyTime next_line = start + line_every;
  bool truth_failed = false;
  const auto drainTruth = [&] {
    if (truth && !truth_failed && !truth->drain()) {
      std::fprintf(stderr, "\nimucap sim: cannot write the truth file '%s'; stopping\n", truth->path().c_str());
      truth_failed = true;
    }
  };
  while (!ctx.stop_requested.load() && !truth_failed) {
    const SteadyTime now = ctx.clock.now();
    if (options.duration_s > 0.0 && now - start >= limit) break;
    SteadyTime wake = next_line;
    if (options.duration_s > 0.0) wake = std::min(wake, start + limit);
    if (truth) wake = std::min(wake, now + std::chrono::milliseconds(100));
    if (!ctx.sleepFor(wake - now)) break;
    drainTruth();
    if (ctx.clock.now() >= next_line) {
      const std::string line = statusLine(suit, toSeconds(ctx.clock.now() - start));
      if (tty) {
        std::fprintf(stderr, "\r%-110s", line.c_str());
      } else {
        std::fprintf(stderr, "%s\n", line.c_str());
      }
      next_line += line_every;
    }
  }
  if (tty) std::fprintf(stderr, "\r%-110s\r", "");
  suit.stop();
  drainTruth();
  printCounters(suit.counters(), options.json);
  return truth_failed ? kExitFailure : kExitOk;
}

}  // namespace

CLI::Validator suitConfigurationValidator() {
  return CLI::Validator(
      [](std::string& text) {
        auto nodes = body::parseSuitConfiguration(text);
        return nodes ? std::string{} : nodes.error().message;
      },
      "NAME|NODES");
}

void addSimCommand(CLI::App& app, AppContext& ctx) {
  auto options = std::make_shared<SimOptions>();
  const sim::SuitParams defaults;
  auto* cmd = app.add_subcommand("sim", "Run a simulated suit: announces itself, accepts a host's claim, streams "
                                        "47-channel raw frames, keeps calibration in a flash file, injects faults");

  cmd->add_option("--id", options->id, "Device id, decimal or 0x-hex")
      ->capture_default_str()
      ->check(CLI::Validator(
          [](std::string& text) {
            std::uint64_t id = 0;
            return parseDeviceId(text, id) ? std::string{} : "expected a decimal or 0x-hex device id";
          },
          "ID"));
  cmd->add_option("--name", options->name, "Suit name shown by discover (at most 32 bytes)")->capture_default_str();
  cmd->add_option("--rate", options->rate_hz, "Sample rate at start, Hz: one of " + ratesText(defaults.sample_rates_hz))
      ->capture_default_str()
      ->check(CLI::Validator(
          [rates = defaults.sample_rates_hz](std::string& text) {
            unsigned r = 0;
            if (parseNumber(std::string_view(text), r) && std::find(rates.begin(), rates.end(), r) != rates.end()) {
              return std::string{};
            }
            return "the rate must be one of " + ratesText(rates) + " Hz";
          },
          "HZ"));
  cmd->add_option("--mag-rate", options->mag_rate_hz, "Magnetometer rate, Hz: 10, 20, 50 or 100")
      ->capture_default_str()
      ->check(CLI::IsMember({"10", "20", "50", "100"}));
  cmd->add_option("--discovery-port", options->discovery_port, "UDP port the announce goes to")
      ->capture_default_str()
      ->check(portIn(1));
  cmd->add_option("--announce", options->announce,
                  "Announce to HOST:PORT instead of 127.0.0.1:<discovery port> (repeatable; the broadcast goes on "
                  "unless --no-broadcast)")
      ->check(CLI::Validator(
          [](std::string& text) {
            const auto colon = text.rfind(':');
            unsigned port = 0;
            if (colon == std::string::npos || colon == 0 ||
                !parseNumber(std::string_view(text).substr(colon + 1), port) || port == 0 || port > 65535) {
              return std::string("expected HOST:PORT with a port in 1..65535");
            }
            return std::string{};
          },
          "HOST:PORT"));
  cmd->add_flag("--no-broadcast", options->no_broadcast, "Do not also announce to 255.255.255.255");
  cmd->add_option("--flash", options->flash,
                  "Calibration flash file (default ./imucap-sim-flash.json in the current directory; created on "
                  "the first write, read back on the next run)");
  cmd->add_flag("--no-flash", options->no_flash, "Keep calibration in memory only");
  cmd->add_option("--motion", options->motion,
                  "Sensor motion: still, slow-rotation (every sensor on its own), or a body motion that moves "
                  "all sensors on one skeleton: a BVH file (retargeted, looping; fingers procedural) or "
                  "builtin:tpose, builtin:idle, builtin:spin, builtin:calibration, builtin:demo")
      ->capture_default_str()
      ->check(CLI::Validator(
          [](std::string& text) {
            return text.empty() ? std::string("expected still, slow-rotation, FILE.bvh or builtin:NAME")
                                : std::string{};
          },
          "MOTION"));
  cmd->add_option("--retarget-map", options->retarget_map, kRetargetMapHelp);
  cmd->add_option("--height", options->height_m, "Performer height for a body motion, metres (body profile)")
      ->capture_default_str()
      ->check(numberIn(0.5, 2.5));
  cmd->add_option("--seed", options->seed, "Seed of every random choice (orientations, noise, faults)")
      ->capture_default_str()
      ->check(anyUnsigned<std::uint64_t>());
  cmd->add_option("--loss", options->loss, "Probability that a frame is not sent")->check(numberIn(0.0, 1.0));
  cmd->add_option("--reorder", options->reorder, "Probability that a frame is sent after the next one")
      ->check(numberIn(0.0, 1.0));
  cmd->add_option("--duplicate", options->duplicate, "Probability that a frame is sent twice")
      ->check(numberIn(0.0, 1.0));
  cmd->add_option("--corrupt", options->corrupt, "Probability that a frame has a byte flipped (CRC error)")
      ->check(numberIn(0.0, 1.0));
  cmd->add_option("--burst", options->burst,
                  "Probability per frame that a burst of lost frames starts (mean length: --burst-frames)")
      ->check(numberIn(0.0, 1.0));
  cmd->add_option("--burst-frames", options->burst_frames, "Mean length of a loss burst, frames")
      ->capture_default_str()
      ->check(numberIn(1.0, 1e6));
  cmd->add_option("--cut", options->cuts,
                  "Network cut: START s after the suit first streams, for DURATION s nothing goes out or comes in "
                  "(repeatable)")
      ->check(CLI::Validator(
          [](std::string& text) {
            sim::NetworkCut cut;
            return parseCut(text, cut);
          },
          "START:DURATION"));
  cmd->add_option("--dropout", options->dropouts,
                  "Channel CH stops answering START s after streaming starts, for DURATION s (repeatable)")
      ->check(CLI::Validator(
          [](std::string& text) {
            sim::NodeDropout d;
            return parseDropout(text, d);
          },
          "CH:START:DURATION"));
  cmd->add_option("--disconnect-after", options->disconnect_after_s,
                  "Drop the session (no Goodbye) and fall silent S seconds after streaming starts")
      ->check(secondsIn())
      ->each([options](const std::string&) { options->disconnect = true; });
  cmd->add_option("--restart-delay", options->restart_delay_s, "Seconds of silence after an injected disconnect")
      ->capture_default_str()
      ->check(secondsIn(Lowest::Included));
  cmd->add_option("--duration", options->duration_s, "Stop after S seconds (default, or 0: run until Ctrl-C)")
      ->check(secondsIn(Lowest::Included));
  cmd->add_flag("--json", options->json, "Print the counters on exit as one JSON object");
  cmd->add_option("--truth", options->truth,
                  "Write the ground truth of every generated frame to FILE (JSON lines: segment orientations, joint "
                  "positions, end sites, gestures; docs/sim.md)");
  cmd->add_option("--error-model", options->error_model,
                  "Sensor errors: default (ICM-20948 datasheet figures: noise, biases, bias walk, scale, cross-axis, "
                  "hard and soft iron) or off (an ideal chip: ranges and 16-bit quantisation only)")
      ->capture_default_str()
      ->check(CLI::IsMember({"default", "off"}));
  cmd->add_flag("--calibration", options->calibration,
                "Put the calibration routine (T-pose still, magnetometer moves, T-pose) in front of the motion");
  addFieldOptions(cmd, options->field);

  cmd->add_option("--config", options->config,
                  "Suit configuration: full, upper, lower, hands, left-hand, right-hand, or a comma-separated list "
                  "of node names (docs/body.md); only those sensors are fitted (announce, status, frames)")
      ->capture_default_str()
      ->check(suitConfigurationValidator());

  cmd->callback([&ctx, options] { ctx.action = [&ctx, options] { return runSim(ctx, *options); }; });
}

}  // namespace imucap::app
