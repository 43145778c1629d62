// imucap sim: the simulated suit (device side of the wire) as a command, with fault injection.

#include "app_context.hpp"

#include "imucap/sim/body_motion.hpp"
#include "imucap/sim/simulated_suit.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <memory>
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
  double height_m = sim::BodyMotionParams{}.height_m;
  std::uint64_t seed = 1;
  double loss = 0.0;
  double reorder = 0.0;
  double duplicate = 0.0;
  double corrupt = 0.0;
  std::vector<std::string> dropouts;
  double disconnect_after_s = 0.0;
  bool disconnect = false;
  double restart_delay_s = sim::FaultParams{}.restart_delay_s;
  double duration_s = 0.0;
  bool json = false;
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

/// "CH:START:DURATION", channel 0..46, start >= 0 s, duration > 0 s.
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
  if (!parseNumber(all.substr(first + 1, second - first - 1), start_s) || !(start_s >= 0.0)) {
    return "the start must be a number of seconds >= 0";
  }
  if (!parseNumber(all.substr(second + 1), duration_s) || !(duration_s > 0.0)) {
    return "the duration must be a number of seconds > 0";
  }
  out = sim::NodeDropout{static_cast<std::uint8_t>(channel), start_s, duration_s};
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
  for (const auto& text : o.dropouts) {
    sim::NodeDropout d;
    parseDropout(text, d);  // checked by the option's validator
    p.faults.dropouts.push_back(d);
  }
  if (o.disconnect) p.faults.disconnect_after_s = o.disconnect_after_s;
  p.faults.restart_delay_s = o.restart_delay_s;
  return p;
}

std::string statusLine(const sim::SimulatedSuit& suit, double elapsed_s) {
  const sim::SuitCounters c = suit.counters();
  std::string line = fmt::format("sim {:>7.1f} s  {:<9}  sessions {}  frames {}  datagrams {}", elapsed_s,
                                 stateText(suit.state()), c.sessions, c.frames_generated, c.datagrams_sent);
  const std::uint64_t faults = c.frames_dropped + c.frames_duplicated + c.frames_reordered + c.frames_corrupted;
  if (faults != 0 || c.disconnects != 0) {
    line += fmt::format("  lost {} dup {} reord {} corrupt {} disc {}", c.frames_dropped, c.frames_duplicated,
                        c.frames_reordered, c.frames_corrupted, c.disconnects);
  }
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
Result<std::shared_ptr<const sim::MotionSource>> bodyMotionOf(const SimOptions& o) {
  if (o.motion == "still" || o.motion == "slow-rotation") return std::shared_ptr<const sim::MotionSource>{};
  sim::BodyMotionParams body;
  body.height_m = o.height_m;
  body.seed = o.seed;
  auto motion = sim::BodyMotion::fromSpec(o.motion, body);
  if (!motion) return motion.error();
  return std::shared_ptr<const sim::MotionSource>(std::make_shared<const sim::BodyMotion>(std::move(motion).value()));
}

int runSim(AppContext& ctx, const SimOptions& options) {
  sim::SuitParams params = toParams(options);
  auto body_motion = bodyMotionOf(options);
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
  sim::SimulatedSuit suit(params, ctx.logger("sim"));
  if (Status s = suit.start(); !s) {
    std::fprintf(stderr, "imucap sim: %s\n", s.error().describe().c_str());
    return s.error().code == ErrorCode::InvalidArgument ? kExitUsage : kExitFailure;
  }
  std::fprintf(stderr, "imucap sim: suit 0x%llX \"%s\" on UDP port %u, %u Hz, motion %s, flash %s; Ctrl-C to stop\n",
               static_cast<unsigned long long>(params.device_id), params.name.c_str(), suit.devicePort(),
               options.rate_hz, options.motion.c_str(),
               params.flash_file.empty() ? "in memory" : params.flash_file.c_str());

  const bool tty = ::isatty(STDERR_FILENO) == 1;
  const Duration line_every = tty ? Duration(std::chrono::seconds(1)) : Duration(std::chrono::seconds(10));
  const SteadyTime start = ctx.clock.now();
  const auto limit = std::chrono::duration_cast<Duration>(std::chrono::duration<double>(options.duration_s));
  SteadyTime next_line = start + line_every;
  while (!ctx.stop_requested.load()) {
    const SteadyTime now = ctx.clock.now();
    if (options.duration_s > 0.0 && now - start >= limit) break;
    SteadyTime wake = next_line;
    if (options.duration_s > 0.0) wake = std::min(wake, start + limit);
    if (!ctx.sleepFor(wake - now)) break;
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
  printCounters(suit.counters(), options.json);
  return kExitOk;
}

}  // namespace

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
      ->check(CLI::Range(1u, 65535u));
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
                  "builtin:tpose, builtin:idle, builtin:spin")
      ->capture_default_str()
      ->check(CLI::Validator(
          [](std::string& text) {
            return text.empty() ? std::string("expected still, slow-rotation, FILE.bvh or builtin:NAME")
                                : std::string{};
          },
          "MOTION"));
  cmd->add_option("--height", options->height_m, "Performer height for a body motion, metres (body profile)")
      ->capture_default_str()
      ->check(CLI::Range(0.5, 2.5));
  cmd->add_option("--seed", options->seed, "Seed of every random choice (orientations, noise, faults)")
      ->capture_default_str();
  cmd->add_option("--loss", options->loss, "Probability that a frame is not sent")->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--reorder", options->reorder, "Probability that a frame is sent after the next one")
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--duplicate", options->duplicate, "Probability that a frame is sent twice")
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--corrupt", options->corrupt, "Probability that a frame has a byte flipped (CRC error)")
      ->check(CLI::Range(0.0, 1.0));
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
      ->check(CLI::PositiveNumber)
      ->each([options](const std::string&) { options->disconnect = true; });
  cmd->add_option("--restart-delay", options->restart_delay_s, "Seconds of silence after an injected disconnect")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--duration", options->duration_s, "Stop after S seconds (default: run until Ctrl-C)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_flag("--json", options->json, "Print the counters on exit as one JSON object");

  cmd->callback([&ctx, options] { ctx.action = [&ctx, options] { return runSim(ctx, *options); }; });
}

}  // namespace imucap::app
