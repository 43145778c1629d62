// imucap demo: the simulated suit performing a scene, the live session and the browser viewer, in one process over
// real loopback sockets (docs/viewer.md). The simulated performer runs builtin:demo: the calibration routine, then
// reach, grab, carry, release, point and wave; the demo calibrates the host at the routine's moments.

#include "app_context.hpp"
#include "web/demo_scene.hpp"
#include "web/live_server.hpp"

#include "imucap/runtime/session.hpp"
#include "imucap/runtime/vmc.hpp"
#include "imucap/sim/body_motion.hpp"
#include "imucap/sim/performances.hpp"
#include "imucap/sim/simulated_suit.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <vector>

namespace imucap::app {
namespace {

struct DemoOptions {
  unsigned port = 8080;
  bool port_given = false;
  std::string bind = "127.0.0.1";
  bool no_browser_hint = false;
  double duration_s = 0.0;
  unsigned rate_hz = 200;
  std::string motion = "builtin:demo";
  std::string calibration = "auto";
  std::string web_dir;
  std::string vmc;  ///< VMC receiver HOST:PORT ("" none)
  std::vector<std::string> allow_origins;  ///< more names/origins the viewer may be reached by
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

/// The performance held at its first instant until start(): the routine then begins once the host streams, so
/// the host's calibration steps fall where the routine expects them however long the connection took.
class StartOnCue final : public sim::MotionSource {
 public:
  explicit StartOnCue(std::shared_ptr<const sim::BodyMotion> motion) : motion_(std::move(motion)) {}
  /// Motion time 0 is device time `device_s`.
  void start(double device_s) { start_s_.store(device_s); }
  bool started() const { return std::isfinite(start_s_.load()); }
  double motionTime(double device_s) const { return std::max(device_s - start_s_.load(), kHold_s); }

  sim::SensorKinematics kinematics(std::size_t channel, double t_s) const override {
    return motion_->kinematics(channel, motionTime(t_s));
  }
  void sampleAll(double t_s, std::span<sim::SensorKinematics> out) const override {
    motion_->sampleAll(motionTime(t_s), out);
  }

 private:
  static constexpr double kHold_s = 0.01;  // inside the first still pose, clear of t = 0's differences
  std::shared_ptr<const sim::BodyMotion> motion_;
  std::atomic<double> start_s_{std::numeric_limits<double>::infinity()};
};

/// The demo scene with the cup where the performer's right hand closes on it and the table under the cup's path.
Result<std::string> placeScene(const sim::BodyMotion& motion, double actions_start_s) {
  auto scene = nlohmann::json::parse(demoSceneJson(), nullptr, false);
  if (scene.is_discarded()) return makeError(ErrorCode::Internal, "the built-in demo scene is not JSON");
  const auto grip = [&](double tau) {
    const sim::BodyTruth truth = motion.truth(actions_start_s + tau);
    return sim::gripCentre_m(truth.joints, truth.q_world_segment, body::Side::Right);
  };
  const Vec3 grab = grip(sim::DemoTimes::kGrabReached_s);
  const Vec3 drop = grip(sim::DemoTimes::kReleased_s);
  double cup_half_height = 0.05;
  for (auto& obj : scene["objects"]) {
    if (obj["id"] == "cup") {
      obj["position_m"] = {grab.x(), grab.y(), grab.z()};
      cup_half_height = obj["shape"].value("half_height_m", cup_half_height);
    }
  }
  for (auto& obj : scene["objects"]) {
    if (obj["id"] != "table") continue;
    const double half_thickness = obj["shape"]["half_extents_m"][2].get<double>();
    const double top = std::min(grab.z(), drop.z()) - cup_half_height - 0.002;
    const Vec3 middle = 0.5 * (grab + drop);
    const double half_x = std::max(0.25, 0.5 * std::abs(grab.x() - drop.x()) + 0.15);
    const double half_y = std::max(0.25, 0.5 * std::abs(grab.y() - drop.y()) + 0.15);
    obj["shape"]["half_extents_m"] = {half_x, half_y, half_thickness};
    obj["position_m"] = {middle.x(), middle.y(), top - half_thickness};
  }
  return scene.dump();
}

/// Runs the host's calibration at the routine's moments and resets the scene when the actions loop.
class DemoDirector {
 public:
  DemoDirector(runtime::Session& session, web::SessionBackend& backend, StartOnCue& cue,
               std::optional<sim::CalibrationSchedule> schedule, double actions_start_s, std::string scene,
               bool loops)
      : session_(session), backend_(backend), cue_(cue), schedule_(schedule), actions_start_s_(actions_start_s),
        scene_(std::move(scene)), loops_(loops) {}

  void onSnapshot(const runtime::Snapshot& s) {
    if (s.frame_index == 0) return;
    const double device_s = static_cast<double>(s.device_time_us) * 1e-6;
    if (!cue_.started()) {
      cue_.start(device_s + 0.3);
      std::fprintf(stderr, "imucap demo: streaming; the performer starts the calibration routine\n");
      return;
    }
    const double tau = cue_.motionTime(device_s);
    if (schedule_) {
      step(tau, schedule_->gyro_start_s, runtime::CalibrationStep::Gyro, "gyroscope bias (T-pose, still)");
      step(tau, schedule_->mag_start_s, runtime::CalibrationStep::Mag, "magnetometer (the performer turns)");
      step(tau, schedule_->pose_start_s, runtime::CalibrationStep::TPose, "T-pose alignment");
    }
    if (loops_ && tau >= actions_start_s_) {
      const auto loop = static_cast<int>((tau - actions_start_s_) / sim::DemoTimes::kLoop_s);
      if (loop > loop_) {
        loop_ = loop;
        if (Status st = backend_.loadScene(scene_); !st) {
          std::fprintf(stderr, "imucap demo: resetting the scene failed: %s\n", st.error().describe().c_str());
        }
      }
    }
  }

 private:
  void step(double tau, double at_s, runtime::CalibrationStep which, const char* what) {
    const auto i = static_cast<std::size_t>(which);
    if (done_[i] || tau < at_s) return;
    done_[i] = true;
    if (Status st = session_.calibrate(which); !st) {
      std::fprintf(stderr, "imucap demo: calibration of the %s did not start: %s\n", what,
                   st.error().describe().c_str());
    } else {
      std::fprintf(stderr, "imucap demo: calibrating the %s\n", what);
    }
  }

  runtime::Session& session_;
  web::SessionBackend& backend_;
  StartOnCue& cue_;
  std::optional<sim::CalibrationSchedule> schedule_;
  double actions_start_s_;
  std::string scene_;
  bool loops_;
  int loop_ = 0;
  std::array<bool, 4> done_{};
};

int runDemo(AppContext& ctx, const DemoOptions& options) {
  // With automatic calibration every motion gets the calibration routine in front (builtin:demo and
  // builtin:calibration bring their own), so a clip is calibrated and aligned before it plays.
  sim::BodyMotionParams body;
  body.calibration_routine = options.calibration == "auto";
  auto motion = sim::BodyMotion::fromSpec(options.motion, body);
  if (!motion) {
    std::fprintf(stderr, "imucap demo: %s\n", motion.error().describe().c_str());
    return kExitUsage;
  }
  auto shared_motion = std::make_shared<const sim::BodyMotion>(std::move(*motion));
  auto cue = std::make_shared<StartOnCue>(shared_motion);

  runtime::SessionParams params;
  const auto& routine = shared_motion->calibrationRoutine();
  std::optional<sim::CalibrationSchedule> schedule;
  double actions_start_s = 0.0;
  if (routine) {
    actions_start_s = routine->motionStart_s();
    sim::CalibrationSchedule s;
    if (sim::calibrationSchedule(*routine, params.solver.gyro_calibration_s, params.solver.mag_calibration_s,
                                 params.solver.pose_calibration_s, s)) {
      schedule = s;
    }
  }
  const bool is_demo = options.motion == "builtin:demo";
  std::string scene;
  if (is_demo) {
    auto placed = placeScene(*shared_motion, actions_start_s);
    if (!placed) {
      std::fprintf(stderr, "imucap demo: %s\n", placed.error().describe().c_str());
      return kExitFailure;
    }
    scene = std::move(*placed);
  }
  if (options.calibration == "manual") schedule.reset();
  if (options.calibration == "auto" && !schedule) {
    std::fprintf(stderr, "imucap demo: the motion has no calibration routine; calibrate from the viewer\n");
  }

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
  suit_params.motion_source = cue;
  sim::SimulatedSuit suit(suit_params, ctx.logger("sim"));
  if (Status s = suit.start(); !s) {
    std::fprintf(stderr, "imucap demo: the simulated suit did not start: %s\n", s.error().describe().c_str());
    return kExitFailure;
  }

  params.link.device.automatic = false;
  params.link.device.device_id = suit_params.device_id;
  params.link.discovery = {"127.0.0.1", *port};
  params.link.sample_rate_hz = static_cast<std::uint16_t>(options.rate_hz);
  params.link.discovery_window = std::chrono::milliseconds(300);
  params.scene_json = scene;
  auto session = runtime::Session::create(params, ctx.clock, ctx.logger("session"));
  if (!session) {
    suit.stop();
    std::fprintf(stderr, "imucap demo: %s\n", session.error().describe().c_str());
    return kExitFailure;
  }
  web::SessionBackendParams backend_params;
  backend_params.source = "simulator";
  backend_params.profile = params.solver.profile;
  backend_params.scene_json = scene;
  auto backend = web::SessionBackend::create(**session, backend_params, ctx.clock, ctx.logger("web"));
  if (!backend) {
    suit.stop();
    std::fprintf(stderr, "imucap demo: %s\n", backend.error().describe().c_str());
    return kExitFailure;
  }
  DemoDirector director(**session, **backend, *cue, schedule, actions_start_s, scene, is_demo);
  std::unique_ptr<runtime::VmcSender> vmc;
  if (!options.vmc.empty()) {
    auto sender = runtime::startVmcSender(options.vmc, (*session)->subscribe(), ctx.clock, ctx.logger("vmc"));
    if (!sender) {
      suit.stop();
      std::fprintf(stderr, "imucap demo: %s\n", sender.error().describe().c_str());
      return kExitUsage;
    }
    vmc = std::move(*sender);
  }

  LiveServerOptions live;
  live.web.bind_address = options.bind;
  live.web.port = static_cast<std::uint16_t>(options.port);
  live.web.web_dir = options.web_dir.empty() ? web::defaultWebDir() : std::filesystem::path(options.web_dir);
  live.web.allowed_origins = options.allow_origins;
  live.duration_s = options.duration_s;
  live.browser_hint = !options.no_browser_hint;
  live.command = "imucap demo";
  live.on_snapshot = [&director](const runtime::Snapshot& s) { director.onSnapshot(s); };
  if (!options.port_given && !web::portIsFree(options.bind, live.web.port)) {
    std::fprintf(stderr, "imucap demo: port %u is taken; using a free one\n", options.port);
    live.web.port = 0;
  }
  std::fprintf(stderr, "imucap demo: simulated suit %s (%s) on 127.0.0.1:%u\n",
               link::formatDeviceId(suit_params.device_id).c_str(), options.motion.c_str(), *port);
  const int code = runLiveServer(ctx, **session, **backend, live);
  if (vmc) vmc->stop();
  suit.stop();
  return code;
}

}  // namespace

void addDemoCommand(CLI::App& app, AppContext& ctx) {
  auto o = std::make_shared<DemoOptions>();
  auto* cmd = app.add_subcommand(
      "demo", "A simulated 47-node suit performing a scene, the live session and the browser viewer (Ctrl-C ends)");
  auto* port = cmd->add_option("--port", o->port, "HTTP port of the viewer (0: any free port)")
                   ->check(CLI::Range(0u, 65535u))
                   ->capture_default_str();
  cmd->add_option("--bind", o->bind, "Address the viewer listens on (0.0.0.0: the whole LAN)")->capture_default_str();
  cmd->add_flag("--no-browser-hint", o->no_browser_hint, "Print only the address, not the invitation to open it");
  cmd->add_option("--duration", o->duration_s, "Seconds to run (default: until Ctrl-C)")->check(CLI::PositiveNumber);
  cmd->add_option("--rate", o->rate_hz, "Sample rate, Hz")
      ->check(CLI::IsMember({100u, 200u, 400u, 500u, 1000u}))
      ->capture_default_str();
  cmd->add_option("--motion", o->motion, "What the simulated performer does (builtin:NAME or a BVH file)")
      ->capture_default_str();
  cmd->add_option("--calibration", o->calibration, "auto: calibrate during the routine; manual: from the viewer")
      ->check(CLI::IsMember({"auto", "manual"}))
      ->capture_default_str();
  cmd->add_option("--web-dir", o->web_dir, "The built viewer (default: this build's web/dist)");
  cmd->add_option("--vmc", o->vmc,
                  "Also stream the pose to a VMC receiver at HOST:PORT (port 39539 when omitted; docs/vmc.md)");
  cmd->add_option("--allow-origin", o->allow_origins,
                  "Another name (NAME, NAME:PORT) or page origin (http://NAME:PORT) the viewer may be used from; "
                  "repeat for more (docs/security.md)")
      ->allow_extra_args(false);
  cmd->callback([&ctx, o, port] {
    o->port_given = port->count() > 0;
    ctx.action = [&ctx, o] { return runDemo(ctx, *o); };
  });
}

}  // namespace imucap::app
