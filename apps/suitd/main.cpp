// imucap-suitd: the suit daemon (docs/suit.md, "The suit daemon").
//   imucap-suitd --config FILE [--duration S] [--log-level LEVEL] [--check]

#include "daemon.hpp"

#include <charconv>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <string>
#include <string_view>

namespace {

constexpr const char* kUsage =
    "usage: imucap-suitd --config FILE [--duration S] [--log-level trace|debug|info|warn|error] [--check]\n"
    "  --config FILE   the daemon's configuration (backend, channel map, network; docs/suit.md)\n"
    "  --duration S    stop after S seconds (0, the default: run until SIGINT or SIGTERM)\n"
    "  --log-level L   log lines at L and above on stderr (info)\n"
    "  --check         read and check the configuration, print what it sets up, and exit\n";

int usage(const std::string& message) {
  std::fprintf(stderr, "imucap-suitd: %s\n%s", message.c_str(), kUsage);
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace imucap;
  std::string config_file;
  double duration_s = 0.0;
  LogLevel level = LogLevel::Info;
  bool check = false;
  for (int i = 1; i < argc; ++i) {
    const std::string_view arg = argv[i];
    const bool has_value = i + 1 < argc;
    if (arg == "--help" || arg == "-h") {
      std::fputs(kUsage, stdout);
      return 0;
    } else if (arg == "--config" && has_value) {
      config_file = argv[++i];
    } else if (arg == "--duration" && has_value) {
      const std::string_view v = argv[++i];
      const auto [end, ec] = std::from_chars(v.data(), v.data() + v.size(), duration_s);
      if (ec != std::errc{} || end != v.data() + v.size() || !(duration_s >= 0.0 && duration_s <= 604800.0)) {
        return usage("--duration takes seconds in [0, 604800], not '" + std::string(v) + "'");
      }
    } else if (arg == "--log-level" && has_value) {
      if (!parseLogLevel(argv[++i], level)) return usage("unknown log level '" + std::string(argv[i]) + "'");
    } else if (arg == "--check") {
      check = true;
    } else {
      return usage("unknown or incomplete option '" + std::string(arg) + "'");
    }
  }
  if (config_file.empty()) return usage("--config FILE is required");

  auto config = suitd::loadConfig(config_file);
  if (!config) {
    std::fprintf(stderr, "imucap-suitd: %s\n", config.error().message.c_str());
    return 2;
  }
  if (check) {
    std::printf("backend %s, device id 0x%llX \"%s\", %u Hz, %zu sensor(s)\n",
                std::string(suitd::toString(config.value().backend)).c_str(),
                static_cast<unsigned long long>(config.value().device_id), config.value().name.c_str(),
                config.value().rate_hz, config.value().sensors.size());
    for (const auto& s : config.value().sensors) std::printf("  %s -> channel %u\n", s.source.c_str(), s.channel);
    return 0;
  }

  // SIGINT and SIGTERM end the daemon: blocked here (every thread started later inherits the mask) and waited for.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  StderrSink sink;
  Logger log(&sink, "suitd", level);
  auto daemon = suitd::Daemon::create(std::move(config).value(), log);
  if (!daemon) {
    std::fprintf(stderr, "imucap-suitd: %s\n", daemon.error().message.c_str());
    return 1;
  }
  if (Status s = daemon.value()->start(); !s) {
    std::fprintf(stderr, "imucap-suitd: %s\n", s.error().message.c_str());
    return 1;
  }
  if (duration_s > 0.0) {
    timespec timeout{};
    timeout.tv_sec = static_cast<time_t>(duration_s);
    timeout.tv_nsec = static_cast<long>((duration_s - std::floor(duration_s)) * 1e9);
    sigtimedwait(&signals, nullptr, &timeout);
  } else {
    int signal = 0;
    sigwait(&signals, &signal);
  }
  const auto counters = daemon.value()->counters();
  daemon.value()->stop();
  std::fprintf(stderr, "imucap-suitd: %llu sessions, %llu frames, %llu timing slips\n",
               static_cast<unsigned long long>(counters.sessions),
               static_cast<unsigned long long>(counters.frames_generated),
               static_cast<unsigned long long>(counters.timing_slips));
  return 0;
}
