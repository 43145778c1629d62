// imucap demo: a simulated suit and the live host in one process, over real loopback sockets.

#include "app_context.hpp"
#include "live_status.hpp"

#include "imucap/sim/simulated_suit.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>

namespace imucap::app {
namespace {

struct DemoOptions {
  std::uint16_t rate_hz = 200;
  double duration_s = 0.0;
  bool json = false;
  std::string motion = "slow-rotation";
};

/// A UDP port on 127.0.0.1 that nothing is bound to right now, so the demo never meets a real suit on the LAN.
Result<std::uint16_t> freeLoopbackPort() {
  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  if (fd < 0) return makeError(ErrorCode::Io, std::string("cannot open a UDP socket: ") + std::strerror(errno));
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = 0;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof(addr);
  const bool bound = ::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) == 0 &&
                     ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0;
  const int err = errno;
  ::close(fd);
  if (!bound) return makeError(ErrorCode::Io, std::string("cannot bind a loopback UDP port: ") + std::strerror(err));
  return static_cast<std::uint16_t>(ntohs(addr.sin_port));
}

int runDemo(AppContext& ctx, const DemoOptions& options) {
  auto port = freeLoopbackPort();
  if (!port) {
    std::fprintf(stderr, "imucap demo: %s\n", port.error().describe().c_str());
    return kExitFailure;
  }
  sim::SuitParams suit_params;
  suit_params.name = "imucap-demo-suit";
  suit_params.broadcast = false;
  suit_params.discovery_port = *port;
  suit_params.announce_targets = {"127.0.0.1:" + std::to_string(*port)};
  suit_params.announce_interval_s = 0.25;
  suit_params.motion = options.motion == "still" ? sim::MotionKind::Still : sim::MotionKind::SlowRotation;
  sim::SimulatedSuit suit(suit_params, ctx.logger("sim"));
  if (Status s = suit.start(); !s) {
    std::fprintf(stderr, "imucap demo: the simulated suit did not start: %s\n", s.error().describe().c_str());
    return kExitFailure;
  }

  link::LinkParams link_params;
  link_params.device.automatic = false;
  link_params.device.device_id = suit_params.device_id;
  link_params.discovery = {"127.0.0.1", *port};
  link_params.sample_rate_hz = options.rate_hz;
  link_params.discovery_window = std::chrono::milliseconds(300);
  link::SuitLink suit_link(link_params, ctx.clock, ctx.logger("link"));
  std::fprintf(stderr, "imucap demo: simulated suit %s announcing on 127.0.0.1:%u; connecting...\n",
               link::formatDeviceId(suit_params.device_id).c_str(), *port);
  Status started = ok();
  {
    const StopOnSignal watch(ctx, suit_link);
    started = suit_link.start();
  }
  if (!started) {
    suit.stop();
    if (ctx.stop_requested.load()) return kExitFailure;
    std::fprintf(stderr, "imucap demo: %s\n", started.error().describe().c_str());
    return kExitFailure;
  }
  LiveOptions live;
  live.duration_s = options.duration_s;
  live.json = options.json;
  live.command = "imucap demo";
  const int code = streamLive(ctx, suit_link, live);
  suit.stop();
  return code;
}

}  // namespace

void addDemoCommand(CLI::App& app, AppContext& ctx) {
  auto options = std::make_shared<DemoOptions>();
  auto* cmd = app.add_subcommand("demo", "A simulated 47-node suit and the live host in one process (Ctrl-C ends)");
  cmd->add_option("--rate", options->rate_hz, "Sample rate, Hz")
      ->check(CLI::IsMember({100, 200, 400, 500, 1000}))
      ->capture_default_str();
  cmd->add_option("--duration", options->duration_s, "Seconds to run (default: until Ctrl-C)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--motion", options->motion, "Motion of the simulated sensors")
      ->check(CLI::IsMember({"still", "slow-rotation"}))
      ->capture_default_str();
  cmd->add_flag("--json", options->json, "On exit, print the counters as one JSON object on stdout");
  cmd->callback([&ctx, options] { ctx.action = [&ctx, options] { return runDemo(ctx, *options); }; });
}

}  // namespace imucap::app
