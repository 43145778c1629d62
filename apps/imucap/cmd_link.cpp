// imucap discover / imucap run: the host side of the wire from the command line.

#include "app_context.hpp"

#include "imucap/link/suit_link.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <bit>
#include <cstdio>
#include <memory>
#include <string>
#include <unistd.h>

namespace imucap::app {
namespace {

struct DiscoverOptions {
  double timeout_s = 2.0;
  bool json = false;
  std::uint16_t discovery_port = protocol::kDefaultDiscoveryPort;
  std::string bind_address = "0.0.0.0";
};

struct RunOptions {
  std::string device = "auto";
  double duration_s = 0.0;  // 0: until Ctrl-C
  double find_timeout_s = 5.0;
  std::uint16_t rate_hz = 0;
  bool json = false;
  std::uint16_t discovery_port = protocol::kDefaultDiscoveryPort;
  std::string bind_address = "0.0.0.0";
  bool no_reconnect = false;
};

std::string firmwareText(const protocol::FirmwareVersion& f) {
  return fmt::format("{}.{}.{}", f.major, f.minor, f.patch);
}

std::string ratesText(const std::vector<std::uint16_t>& rates) {
  std::string text;
  for (const std::uint16_t r : rates) text += (text.empty() ? "" : ",") + std::to_string(r);
  return text;
}

int fittedCount(const protocol::Announce& a) { return std::popcount(a.fitted_mask); }

nlohmann::json suitJson(const link::DiscoveredSuit& suit) {
  const protocol::Announce& a = suit.announce;
  return {{"device_id", a.device_id},
          {"device_id_hex", link::formatDeviceId(a.device_id)},
          {"name", a.name},
          {"firmware", firmwareText(a.firmware)},
          {"channel_count", a.channel_count},
          {"nodes_fitted", fittedCount(a)},
          {"sample_rates_hz", a.sample_rates_hz},
          {"state", std::string(link::toString(a.state))},
          {"address", suit.address}};
}

int runDiscover(AppContext& ctx, const DiscoverOptions& options) {
  link::DiscoveryParams params{options.bind_address, options.discovery_port};
  const auto timeout = std::chrono::duration_cast<Duration>(std::chrono::duration<double>(options.timeout_s));
  auto suits = link::discover(params, timeout, ctx.clock, ctx.logger("discover"));
  if (!suits) {
    std::fprintf(stderr, "imucap discover: %s\n", suits.error().describe().c_str());
    return kExitFailure;
  }
  if (options.json) {
    nlohmann::json list = nlohmann::json::array();
    for (const auto& suit : *suits) list.push_back(suitJson(suit));
    std::printf("%s\n", list.dump(2).c_str());
  } else if (!suits->empty()) {
    std::printf("%-18s  %-20s  %-8s  %-5s  %-24s  %-9s  %s\n", "ID", "NAME", "FIRMWARE", "NODES", "RATES (Hz)",
                "STATE", "ADDRESS");
    for (const auto& suit : *suits) {
      const protocol::Announce& a = suit.announce;
      std::printf("%-18s  %-20s  %-8s  %-5s  %-24s  %-9s  %s\n", link::formatDeviceId(a.device_id).c_str(),
                  a.name.c_str(), firmwareText(a.firmware).c_str(),
                  fmt::format("{}/{}", fittedCount(a), a.channel_count).c_str(), ratesText(a.sample_rates_hz).c_str(),
                  std::string(link::toString(a.state)).c_str(), suit.address.c_str());
    }
  }
  if (suits->empty()) {
    std::fprintf(stderr, "imucap discover: no suit heard on UDP port %u within %g s\n", options.discovery_port,
                 options.timeout_s);
    return kExitFailure;
  }
  return kExitOk;
}

double lossPercent(const link::LinkCounters& c) {
  const double total = static_cast<double>(c.frames_received + c.frames_lost);
  return total > 0.0 ? 100.0 * static_cast<double>(c.frames_lost) / total : 0.0;
}

std::string statusLine(const link::SuitLink& suit_link) {
  const link::LinkCounters c = suit_link.counters();
  const auto hw = suit_link.hardwareStatus();
  std::string line = fmt::format("{:<12} {:7.1f} Hz  frames {:<9} loss {:5.2f}%", link::toString(suit_link.state()),
                                 suit_link.frameRateHz(), c.frames_received, lossPercent(c));
  if (hw) {
    line += fmt::format("  nodes OK {:2}/{}  battery {:3}%  rtt {:.1f} ms", link::nodesOk(*hw),
                        protocol::kChannelCount, hw->status.battery_percent, hw->rtt_ms);
  }
  if (c.reconnects > 0) line += fmt::format("  reconnects {}", c.reconnects);
  return line;
}

/// Calls link.stop() when Ctrl-C arrives while start() is still searching.
class StopWatch {
 public:
  StopWatch(AppContext& ctx, link::SuitLink& suit_link)
      : thread_([this, &ctx, &suit_link] {
          while (!done_.load()) {
            if (ctx.stop_requested.load()) {
              suit_link.stop();
              return;
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(50));
          }
        }) {}
  ~StopWatch() {
    done_.store(true);
    thread_.join();
  }
  StopWatch(const StopWatch&) = delete;
  StopWatch& operator=(const StopWatch&) = delete;

 private:
  std::atomic<bool> done_{false};
  std::thread thread_;
};

int runLink(AppContext& ctx, const RunOptions& options) {
  auto selector = link::parseDeviceSelector(options.device);
  if (!selector) {
    std::fprintf(stderr, "imucap run: %s\n", selector.error().message.c_str());
    return kExitUsage;
  }
  link::LinkParams params;
  params.device = *selector;
  params.discovery = {options.bind_address, options.discovery_port};
  params.sample_rate_hz = options.rate_hz;
  params.reconnect = !options.no_reconnect;
  params.find_timeout = std::chrono::duration_cast<Duration>(std::chrono::duration<double>(options.find_timeout_s));
  link::SuitLink suit_link(params, ctx.clock, ctx.logger("link"));

  Status started = ok();
  {
    const StopWatch watch(ctx, suit_link);
    started = suit_link.start();
  }
  if (!started) {
    std::fprintf(stderr, "imucap run: %s\n", started.error().describe().c_str());
    return kExitFailure;
  }

  const bool tty = ::isatty(::fileno(stderr)) == 1;
  const Duration refresh = tty ? Duration(std::chrono::milliseconds(250)) : Duration(std::chrono::seconds(1));
  const SteadyTime began = ctx.clock.now();
  const auto duration = std::chrono::duration_cast<Duration>(std::chrono::duration<double>(options.duration_s));
  while (!ctx.stop_requested.load() && suit_link.state() != link::LinkState::Failed) {
    const Duration elapsed = ctx.clock.now() - began;
    if (options.duration_s > 0.0 && elapsed >= duration) break;
    Duration step = refresh;
    if (options.duration_s > 0.0) step = std::min(step, duration - elapsed);
    if (!ctx.sleepFor(step)) break;
    if (tty) {
      std::fprintf(stderr, "\r%s\x1b[K", statusLine(suit_link).c_str());
    } else {
      std::fprintf(stderr, "%s\n", statusLine(suit_link).c_str());
    }
    std::fflush(stderr);
  }
  if (tty) std::fprintf(stderr, "\n");

  const double rate_hz = suit_link.frameRateHz();
  const auto hw = suit_link.hardwareStatus();
  const std::size_t nodes_ok = hw ? link::nodesOk(*hw) : 0;
  const bool failed = suit_link.state() == link::LinkState::Failed;
  const double ran_s = toSeconds(ctx.clock.now() - began);
  suit_link.stop();
  const link::LinkCounters c = suit_link.counters();

  if (failed) std::fprintf(stderr, "imucap run: the session with the suit was lost (reconnect is off)\n");
  if (options.json) {
    nlohmann::json out = {{"frames_received", c.frames_received},
                          {"frames_lost", c.frames_lost},
                          {"duplicates", c.duplicates},
                          {"reordered", c.reordered},
                          {"late", c.late},
                          {"crc_errors", c.crc_errors},
                          {"wrong_session", c.wrong_session},
                          {"bad_version", c.bad_version},
                          {"malformed", c.malformed},
                          {"control_errors", c.control_errors},
                          {"discovery_errors", c.discovery_errors},
                          {"reconnects", c.reconnects},
                          {"loss_percent", lossPercent(c)},
                          {"nodes_ok", nodes_ok},
                          {"rate_hz", rate_hz},
                          {"duration_s", ran_s},
                          {"state", failed ? "Failed" : "Stopped"}};
    if (hw) {
      out["device_id"] = hw->hello.device_id;
      out["device_id_hex"] = link::formatDeviceId(hw->hello.device_id);
      out["name"] = hw->hello.name;
      out["firmware"] = firmwareText(hw->hello.firmware);
      out["sample_rate_hz"] = hw->hello.sample_rate_hz;
      out["battery_percent"] = hw->status.battery_percent;
      out["battery_mv"] = hw->status.battery_mv;
      out["charging"] = hw->status.charging != 0;
      out["rtt_ms"] = hw->rtt_ms;
    }
    std::printf("%s\n", out.dump(2).c_str());
  }
  return failed ? kExitFailure : kExitOk;
}

CLI::Validator deviceValidator() {
  return CLI::Validator(
      [](std::string& text) {
        auto parsed = link::parseDeviceSelector(text);
        return parsed ? std::string() : parsed.error().message;
      },
      "ID|auto");
}

}  // namespace

void addLinkCommands(CLI::App& app, AppContext& ctx) {
  auto discover_options = std::make_shared<DiscoverOptions>();
  auto* discover = app.add_subcommand("discover", "List the suits that announce themselves on the network");
  discover->add_option("--timeout", discover_options->timeout_s, "Seconds to listen")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  discover->add_flag("--json", discover_options->json, "Print a JSON array instead of a table");
  discover->add_option("--discovery-port", discover_options->discovery_port, "UDP port the suits announce to")
      ->check(CLI::Range(1, 65535))
      ->capture_default_str();
  discover->add_option("--bind", discover_options->bind_address, "Local address to listen on")
      ->capture_default_str();
  discover->callback([&ctx, discover_options] {
    ctx.action = [&ctx, discover_options] { return runDiscover(ctx, *discover_options); };
  });

  auto run_options = std::make_shared<RunOptions>();
  auto* run = app.add_subcommand("run", "Claim a suit and stream from it, with a live status line");
  run->add_option("--device", run_options->device,
                  "The suit: its id (decimal or 0x hex), or 'auto' when exactly one suit is on the network")
      ->check(deviceValidator())
      ->capture_default_str();
  run->add_option("--duration", run_options->duration_s, "Seconds to stream (default: until Ctrl-C)")
      ->check(CLI::PositiveNumber);
  run->add_option("--rate", run_options->rate_hz, "Sample rate to ask the suit for, Hz (default: the suit's)")
      ->check(CLI::Range(1, 65535));
  run->add_option("--find-timeout", run_options->find_timeout_s, "Seconds to wait for the suit to be heard")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  run->add_flag("--json", run_options->json, "On exit, print the counters as one JSON object on stdout");
  run->add_option("--discovery-port", run_options->discovery_port, "UDP port the suits announce to")
      ->check(CLI::Range(1, 65535))
      ->capture_default_str();
  run->add_option("--bind", run_options->bind_address, "Local address for the discovery, data and control ports")
      ->capture_default_str();
  run->add_flag("--no-reconnect", run_options->no_reconnect, "End (exit 1) when the session is lost");
  run->callback([&ctx, run_options] { ctx.action = [&ctx, run_options] { return runLink(ctx, *run_options); }; });
}

}  // namespace imucap::app
