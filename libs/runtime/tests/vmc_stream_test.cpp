// VMC out, the wire: the OSC bytes, the sender against a local UDP socket, and the sender against a real OSC
// receiver (Debian's oscdump, liblo-tools).

#include "vmc_test_support.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <optional>
#include <sstream>
#include <thread>

extern char** environ;

namespace imucap::runtime {
namespace {

using namespace vmc_test;
using std::chrono::steady_clock;

constexpr auto kNetworkTimeout = std::chrono::seconds(30);

// ---- OSC bytes -----------------------------------------------------------------------------------------------------

TEST(VmcOsc, StatusOnlyFrameHasTheExactOscBytes) {
  VmcFrame frame;
  frame.loaded = 0;
  frame.calibration_state = 3;
  frame.tracking = 1;
  frame.time_s = 1.5f;
  std::vector<std::vector<std::uint8_t>> datagrams;
  encodeVmcFrame(frame, 1400, datagrams);
  ASSERT_EQ(datagrams.size(), 1u);
  const std::vector<std::uint8_t> expected{
      '#', 'b', 'u', 'n', 'd', 'l', 'e', 0,  0, 0, 0, 0, 0, 0, 0, 1,                  // bundle, immediately
      0, 0, 0, 36,                                                                    // element size
      '/', 'V', 'M', 'C', '/', 'E', 'x', 't', '/', 'O', 'K', 0,                       // address
      ',', 'i', 'i', 'i', 'i', 0, 0, 0,                                               // type tags
      0, 0, 0, 0,  0, 0, 0, 3,  0, 0, 0, 0,  0, 0, 0, 1,                              // loaded, calib, mode, tracking
      0, 0, 0, 20,                                                                    // element size
      '/', 'V', 'M', 'C', '/', 'E', 'x', 't', '/', 'T', 0, 0,                         // address
      ',', 'f', 0, 0,                                                                 // type tags
      0x3f, 0xc0, 0x00, 0x00,                                                         // 1.5f
  };
  EXPECT_EQ(datagrams[0], expected);
}

TEST(VmcOsc, FullFrameSplitsIntoBundlesThatFitTheDatagramLimit) {
  const VmcFrame frame = frameOf(posedSnapshot({{NodeId::LeftForearm, rotZ(-90)}}));
  std::vector<std::vector<std::uint8_t>> datagrams;
  for (const std::size_t limit : {std::size_t{256}, std::size_t{512}, std::size_t{1400}, std::size_t{65507}}) {
    SCOPED_TRACE(limit);
    encodeVmcFrame(frame, limit, datagrams);
    std::vector<OscMessage> messages;
    for (const auto& d : datagrams) {
      EXPECT_LE(d.size(), limit);
      EXPECT_EQ(d.size() % 4, 0u);
      const auto part = readBundle(d);
      EXPECT_FALSE(part.empty());
      messages.insert(messages.end(), part.begin(), part.end());
    }
    ASSERT_EQ(messages.size(), 3 + kVmcBoneCount);
    EXPECT_EQ(messages[0].address, "/VMC/Ext/OK");
    EXPECT_EQ(messages[0].types, ",iiii");
    EXPECT_EQ(messages[0].ints, (std::vector<std::int32_t>{1, 3, 0, 1}));
    EXPECT_EQ(messages[1].address, "/VMC/Ext/T");
    EXPECT_EQ(messages[1].floats, std::vector<float>{1.25f});
    EXPECT_EQ(messages[2].address, "/VMC/Ext/Root/Pos");
    EXPECT_EQ(messages[2].types, ",sfffffff");
    EXPECT_EQ(messages[2].strings, std::vector<std::string>{"root"});
    EXPECT_EQ(messages[2].floats, (std::vector<float>{0, 0, 0, 0, 0, 0, 1}));
    for (std::size_t i = 0; i < kVmcBoneCount; ++i) {
      const OscMessage& m = messages[3 + i];
      const VmcBone& bone = frame.bones[i];
      EXPECT_EQ(m.address, "/VMC/Ext/Bone/Pos");
      EXPECT_EQ(m.types, ",sfffffff");
      ASSERT_EQ(m.strings.size(), 1u);
      EXPECT_EQ(m.strings[0], vmcBoneNames()[i]);
      ASSERT_EQ(m.floats.size(), 7u);
      const std::array<double, 7> values{bone.position.x(), bone.position.y(), bone.position.z(), bone.rotation.x(),
                                         bone.rotation.y(), bone.rotation.z(), bone.rotation.w()};
      for (std::size_t k = 0; k < 7; ++k) EXPECT_EQ(m.floats[k], static_cast<float>(values[k])) << m.strings[0];
    }
    if (limit == 1400) {
      EXPECT_EQ(datagrams.size(), 4u);
    }
    if (limit == 65507) {
      EXPECT_EQ(datagrams.size(), 1u);
    }
  }
  // Encoding again into the same buffers gives the same bytes.
  std::vector<std::vector<std::uint8_t>> again = datagrams;
  encodeVmcFrame(frame, 65507, datagrams);
  EXPECT_EQ(again, datagrams);
}

TEST(VmcOsc, OmittedUndrivenBonesAreNotSentAndSentOnesAreUnchanged) {
  // A gloves-only suit: the 30 finger bones and the two hands are driven, nothing else.
  const Snapshot snapshot = withOnlyDriven(posedSnapshot({{NodeId::LeftIndexProximal, rotX(-60)}}),
                                           body::gloveNodesMask(body::Side::Left) |
                                               body::gloveNodesMask(body::Side::Right));
  VmcFrameParams params;
  std::vector<std::vector<std::uint8_t>> datagrams;
  const auto messagesOf = [&](const VmcFrame& frame) {
    encodeVmcFrame(frame, 1400, datagrams);
    std::vector<OscMessage> out;
    for (const auto& d : datagrams) {
      const auto part = readBundle(d);
      out.insert(out.end(), part.begin(), part.end());
    }
    return out;
  };
  const VmcFrame all = frameOf(snapshot, params);
  const std::vector<OscMessage> every = messagesOf(all);
  ASSERT_EQ(every.size(), 3 + kVmcBoneCount) << "send (the default): every bone, driven or not";
  params.undriven = VmcUndriven::Omit;
  const VmcFrame some = frameOf(snapshot, params);
  const std::vector<OscMessage> driven = messagesOf(some);
  ASSERT_EQ(driven.size(), 3u + 32u);
  EXPECT_LE(datagrams.size(), 3u);  // 35 messages instead of 52: one datagram fewer
  EXPECT_EQ(driven[0].address, "/VMC/Ext/OK");
  EXPECT_EQ(driven[2].address, "/VMC/Ext/Root/Pos");
  std::map<std::string, OscMessage> by_name;
  for (const OscMessage& m : every) {
    if (m.address == "/VMC/Ext/Bone/Pos") by_name[m.strings[0]] = m;
  }
  for (std::size_t i = 3; i < driven.size(); ++i) {
    const OscMessage& m = driven[i];
    ASSERT_EQ(m.address, "/VMC/Ext/Bone/Pos");
    const std::string& name = m.strings[0];
    const bool finger_or_hand = name.find("Thumb") != std::string::npos || name.find("Index") != std::string::npos ||
                                name.find("Middle") != std::string::npos || name.find("Ring") != std::string::npos ||
                                name.find("Little") != std::string::npos || name == "LeftHand" || name == "RightHand";
    EXPECT_TRUE(finger_or_hand) << name;
    EXPECT_EQ(m.floats, by_name.at(name).floats) << name << ": the same values as when every bone is sent";
  }
  // Not loaded yet: status only, as before.
  Snapshot empty;
  const VmcFrame status = frameOf(empty, params);
  EXPECT_EQ(messagesOf(status).size(), 2u);
}

TEST(VmcOsc, BoneNamesAreTheUnityHumanBodyBones) {
  const auto names = vmcBoneNames();
  std::vector<std::string_view> sorted(names.begin(), names.end());
  std::sort(sorted.begin(), sorted.end());
  EXPECT_EQ(std::adjacent_find(sorted.begin(), sorted.end()), sorted.end()) << "duplicate bone name";
  for (const char* expected :
       {"Hips", "Spine", "Chest", "Neck", "Head", "LeftShoulder", "LeftUpperArm", "LeftLowerArm", "LeftHand",
        "RightShoulder", "RightUpperArm", "RightLowerArm", "RightHand", "LeftUpperLeg", "LeftLowerLeg", "LeftFoot",
        "RightUpperLeg", "RightLowerLeg", "RightFoot", "LeftThumbProximal", "LeftThumbIntermediate",
        "LeftThumbDistal", "LeftIndexProximal", "LeftIndexIntermediate", "LeftIndexDistal", "LeftMiddleProximal",
        "LeftMiddleIntermediate", "LeftMiddleDistal", "LeftRingProximal", "LeftRingIntermediate", "LeftRingDistal",
        "LeftLittleProximal", "LeftLittleIntermediate", "LeftLittleDistal", "RightThumbProximal",
        "RightThumbIntermediate", "RightThumbDistal", "RightIndexProximal", "RightIndexIntermediate",
        "RightIndexDistal", "RightMiddleProximal", "RightMiddleIntermediate", "RightMiddleDistal",
        "RightRingProximal", "RightRingIntermediate", "RightRingDistal", "RightLittleProximal",
        "RightLittleIntermediate", "RightLittleDistal"}) {
    EXPECT_TRUE(std::binary_search(sorted.begin(), sorted.end(), std::string_view(expected))) << expected;
  }
  EXPECT_EQ(names[0], "Hips");
}

// ---- Sender --------------------------------------------------------------------------------------------------------

/// A UDP socket on 127.0.0.1 and an ephemeral port.
class UdpPort {
 public:
  UdpPort() {
    fd_ = ::socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    address.sin_port = 0;
    if (::bind(fd_, reinterpret_cast<sockaddr*>(&address), sizeof address) != 0) throw std::runtime_error("bind");
    socklen_t length = sizeof address;
    ::getsockname(fd_, reinterpret_cast<sockaddr*>(&address), &length);
    port_ = ntohs(address.sin_port);
  }
  ~UdpPort() { close(); }
  UdpPort(const UdpPort&) = delete;
  UdpPort& operator=(const UdpPort&) = delete;
  std::uint16_t port() const { return port_; }
  void close() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }
  /// The next datagram within `timeout`, or empty.
  std::optional<std::vector<std::uint8_t>> receive(std::chrono::milliseconds timeout) {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(timeout.count())) <= 0) return std::nullopt;
    std::vector<std::uint8_t> buffer(65536);
    const ssize_t n = ::recv(fd_, buffer.data(), buffer.size(), 0);
    if (n < 0) return std::nullopt;
    buffer.resize(static_cast<std::size_t>(n));
    return buffer;
  }

 private:
  int fd_ = -1;
  std::uint16_t port_ = 0;
};

/// Polls `done` until it holds or the generous network timeout passes.
bool eventually(const std::function<bool()>& done) {
  const auto deadline = steady_clock::now() + kNetworkTimeout;
  while (steady_clock::now() < deadline) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return done();
}

VmcParams paramsFor(std::uint16_t port) {
  VmcParams params;
  params.target = {"127.0.0.1", port};
  params.rate_hz = 120.0;
  return params;
}

TEST(VmcSender, RejectsBadParametersClearly) {
  SteadyClock clock;
  const auto channel = std::make_shared<SnapshotChannel>();
  const auto expectError = [&](VmcParams params, ErrorCode code, const std::string& needle) {
    auto sender = VmcSender::create(std::move(params), channel, clock, Logger{});
    ASSERT_FALSE(sender) << needle;
    EXPECT_EQ(sender.error().code, code);
    EXPECT_NE(sender.error().message.find(needle), std::string::npos) << sender.error().message;
  };
  VmcParams rate = paramsFor(9);
  rate.rate_hz = 0.0;
  expectError(rate, ErrorCode::InvalidArgument, "outside 1..1000 Hz");
  VmcParams size = paramsFor(9);
  size.max_datagram_bytes = 100;
  expectError(size, ErrorCode::InvalidArgument, "max_datagram_bytes 100");
  VmcParams bind = paramsFor(9);
  bind.bind_address = "eth0";
  expectError(bind, ErrorCode::InvalidArgument, "bind address 'eth0' is not a numeric IP address");
  VmcParams unknown = paramsFor(9);
  unknown.target.host = "no-such-host.invalid";
  expectError(unknown, ErrorCode::NotFound,
              "cannot resolve the target host 'no-such-host.invalid'");
  // A local port someone else holds.
  UdpPort taken;
  VmcParams busy = paramsFor(9);
  busy.bind_address = "127.0.0.1";
  busy.bind_port = taken.port();
  expectError(busy, ErrorCode::Io, "cannot bind the sending socket to 127.0.0.1:" + std::to_string(taken.port()));
  auto no_channel = VmcSender::create(paramsFor(9), nullptr, clock, Logger{});
  EXPECT_FALSE(no_channel);
}

TEST(VmcSender, StreamsPublishedSnapshotsToAUdpReceiver) {
  SteadyClock clock;
  UdpPort receiver;
  const auto channel = std::make_shared<SnapshotChannel>();
  VmcParams params = paramsFor(receiver.port());
  params.bind_address = "127.0.0.1";
  auto created = VmcSender::create(params, channel, clock, Logger{});
  ASSERT_TRUE(created) << created.error().describe();
  auto& sender = **created;
  EXPECT_EQ(sender.target(), "127.0.0.1:" + std::to_string(receiver.port()));
  EXPECT_EQ(sender.local().rfind("127.0.0.1:", 0), 0u) << sender.local();
  ASSERT_TRUE(sender.start());
  EXPECT_FALSE(sender.start());  // already runs

  channel->back() = posedSnapshot({{NodeId::LeftForearm, rotZ(-90)}});
  channel->publish();

  // Collect datagrams until one frame's LeftLowerArm shows the bent forearm.
  std::map<std::string, OscMessage> last;
  const bool got = eventually([&] {
    while (auto d = receiver.receive(std::chrono::milliseconds(50))) {
      EXPECT_LE(d->size(), params.max_datagram_bytes);
      for (auto& m : readBundle(*d)) {
        const std::string key = m.strings.empty() ? m.address : m.strings[0];
        last[key] = m;
      }
    }
    auto it = last.find("LeftLowerArm");
    const bool bent = it != last.end() && std::abs(it->second.floats[4] - static_cast<float>(kHalfSqrt2)) < 1e-6f;
    return bent && last.size() == 3 + kVmcBoneCount;  // OK, T, root and every bone
  });
  ASSERT_TRUE(got) << last.size() << " distinct messages";
  EXPECT_EQ(last.at("/VMC/Ext/OK").ints[0], 1);

  // A new snapshot reaches the receiver too.
  channel->back() = posedSnapshot({{NodeId::LeftForearm, rotZ(-45)}});
  channel->publish();
  ASSERT_TRUE(eventually([&] {
    while (auto d = receiver.receive(std::chrono::milliseconds(50))) {
      for (auto& m : readBundle(*d)) {
        if (!m.strings.empty() && m.strings[0] == "LeftLowerArm") last[m.strings[0]] = m;
      }
    }
    return std::abs(last.at("LeftLowerArm").floats[4] - static_cast<float>(std::sin(degToRad(22.5)))) < 1e-6f;
  }));
  sender.stop();
  const VmcStats stats = sender.stats();
  EXPECT_GE(stats.frames_sent, 2u);
  EXPECT_GT(stats.bytes_sent, 0u);
  EXPECT_EQ(stats.send_errors, 0u);
  sender.stop();  // twice is fine
}

TEST(VmcSender, StartsFromTheCommandLineText) {
  SteadyClock clock;
  const auto channel = std::make_shared<SnapshotChannel>();
  auto bad = startVmcSender("127.0.0.1:port", channel, clock, Logger{});
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("the port 'port' is not a number in 1..65535"), std::string::npos);

  UdpPort receiver;
  auto sender = startVmcSender("127.0.0.1:" + std::to_string(receiver.port()), channel, clock, Logger{});
  ASSERT_TRUE(sender) << sender.error().describe();
  channel->back() = posedSnapshot({});
  channel->publish();
  bool bones = false;
  ASSERT_TRUE(eventually([&] {
    while (auto d = receiver.receive(std::chrono::milliseconds(50))) {
      for (const auto& m : readBundle(*d)) bones = bones || m.address == "/VMC/Ext/Bone/Pos";
    }
    return bones;
  }));
  EXPECT_EQ((*sender)->target(), "127.0.0.1:" + std::to_string(receiver.port()));
}

TEST(VmcSender, KeepsStatusGoingWithoutNewSnapshots) {
  SteadyClock clock;
  UdpPort receiver;
  const auto channel = std::make_shared<SnapshotChannel>();
  VmcParams params = paramsFor(receiver.port());
  params.keepalive_s = 0.05;
  auto sender = VmcSender::create(params, channel, clock, Logger{});
  ASSERT_TRUE(sender);
  ASSERT_TRUE((*sender)->start());
  channel->back() = posedSnapshot({});
  channel->publish();
  // The frame (tracking), then repeats marked as not tracking, with the bones still there.
  bool tracking_seen = false, repeat_seen = false;
  ASSERT_TRUE(eventually([&] {
    while (auto d = receiver.receive(std::chrono::milliseconds(50))) {
      for (const auto& m : readBundle(*d)) {
        if (m.address != "/VMC/Ext/OK") continue;
        if (m.ints[3] == 1) tracking_seen = true;
        if (tracking_seen && m.ints[3] == 0 && m.ints[0] == 1) repeat_seen = true;
      }
    }
    return repeat_seen;
  }));
  EXPECT_GT((*sender)->stats().keepalives_sent, 0u);
}

TEST(VmcSender, AnUnreachableTargetIsReportedAndStreamingGoesOn) {
  SteadyClock clock;
  MemorySink sink;
  std::uint16_t closed_port = 0;
  {
    UdpPort probe;  // a port that was free a moment ago; nothing listens on it now
    closed_port = probe.port();
  }
  const auto channel = std::make_shared<SnapshotChannel>();
  auto sender = VmcSender::create(paramsFor(closed_port), channel, clock, Logger(&sink, "vmc", LogLevel::Info));
  ASSERT_TRUE(sender) << sender.error().describe();
  ASSERT_TRUE((*sender)->start());
  channel->back() = posedSnapshot({});
  channel->publish();
  ASSERT_TRUE(eventually([&] { return (*sender)->stats().send_errors >= 3; }));
  const VmcStats stats = (*sender)->stats();
  EXPECT_NE(stats.last_error.find("refused"), std::string::npos) << stats.last_error;
  EXPECT_TRUE(sink.contains("streaming goes on"));
  // Still running: more snapshots are taken and sent (the sender's thread did not give up).
  channel->back() = posedSnapshot({{NodeId::Head, rotY(10)}});
  channel->publish();
  const std::uint64_t datagrams = stats.datagrams_sent;
  EXPECT_TRUE(eventually([&] { return (*sender)->stats().datagrams_sent > datagrams; }));
  (*sender)->stop();
}

// ---- A real OSC receiver: oscdump (liblo-tools) --------------------------------------------------------------------

std::optional<std::string> findProgram(const std::string& name) {
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path ? path : "/usr/bin:/bin");
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    const std::filesystem::path candidate = std::filesystem::path(dir) / name;
    if (::access(candidate.c_str(), X_OK) == 0) return candidate.string();
  }
  return std::nullopt;
}

/// oscdump on a port, its stdout read line by line.
class OscDump {
 public:
  OscDump(const std::string& program, std::uint16_t port) {
    int fds[2];
    if (::pipe(fds) != 0) throw std::runtime_error("pipe");
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, fds[1], STDOUT_FILENO);
    posix_spawn_file_actions_addclose(&actions, fds[0]);
    posix_spawn_file_actions_addclose(&actions, fds[1]);
    const std::string port_text = std::to_string(port);
    std::vector<char*> argv{const_cast<char*>(program.c_str()), const_cast<char*>("-L"),
                            const_cast<char*>(port_text.c_str()), nullptr};
    const int rc = posix_spawn(&pid_, program.c_str(), &actions, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    ::close(fds[1]);
    read_fd_ = fds[0];
    if (rc != 0) throw std::runtime_error("cannot start oscdump");
  }
  ~OscDump() {
    if (pid_ > 0) {
      ::kill(pid_, SIGTERM);
      int status = 0;
      ::waitpid(pid_, &status, 0);
    }
    if (read_fd_ >= 0) ::close(read_fd_);
  }
  OscDump(const OscDump&) = delete;
  OscDump& operator=(const OscDump&) = delete;

  /// Complete lines printed within `timeout`.
  std::vector<std::string> lines(std::chrono::milliseconds timeout) {
    pollfd p{read_fd_, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(timeout.count())) > 0) {
      char chunk[65536];
      const ssize_t n = ::read(read_fd_, chunk, sizeof chunk);
      if (n > 0) pending_.append(chunk, static_cast<std::size_t>(n));
    }
    std::vector<std::string> out;
    std::size_t newline;
    while ((newline = pending_.find('\n')) != std::string::npos) {
      out.push_back(pending_.substr(0, newline));
      pending_.erase(0, newline + 1);
    }
    return out;
  }

 private:
  pid_t pid_ = -1;
  int read_fd_ = -1;
  std::string pending_;
};

/// One oscdump line: "<time> <address> <types> <args...>", strings in double quotes.
struct DumpedMessage {
  std::string address;
  std::string types;
  std::vector<std::string> args;
};

std::optional<DumpedMessage> parseDumpLine(const std::string& line) {
  std::istringstream in(line);
  std::string time;
  DumpedMessage m;
  if (!(in >> time >> m.address >> m.types)) return std::nullopt;
  if (m.address.empty() || m.address[0] != '/') return std::nullopt;
  std::string arg;
  while (in >> arg) m.args.push_back(arg);
  return m;
}

TEST(VmcOscDump, ARealOscReceiverSeesEveryBoneWithTheRightTypesAndValues) {
  const auto program = findProgram("oscdump");
  if (!program) GTEST_SKIP() << "oscdump (Debian liblo-tools) is not installed; scripts/bootstrap installs it";

  std::uint16_t port = 0;
  {
    UdpPort probe;  // a free port: bind port 0, read it, close, hand it to oscdump
    port = probe.port();
  }
  OscDump dump(*program, port);
  SteadyClock clock;
  MemorySink sink;
  const auto channel = std::make_shared<SnapshotChannel>();
  auto created = VmcSender::create(paramsFor(port), channel, clock, Logger(&sink, "vmc", LogLevel::Info));
  ASSERT_TRUE(created) << created.error().describe();
  ASSERT_TRUE((*created)->start());

  const Snapshot bent = posedSnapshot({{NodeId::LeftForearm, rotZ(-90)}, {NodeId::RightIndexProximal, rotX(60)}});
  const VmcFrame expected = frameOf(bent);

  // oscdump binds a moment after it starts; frames keep coming, so poll until one complete frame shows.
  std::map<std::string, DumpedMessage> seen;  // by bone name, or address for the status messages
  const auto complete = [&] {
    if (!seen.count("/VMC/Ext/OK") || !seen.count("/VMC/Ext/T") || !seen.count("root")) return false;
    for (const auto name : vmcBoneNames()) {
      if (!seen.count(std::string(name))) return false;
    }
    return true;
  };
  const auto deadline = steady_clock::now() + kNetworkTimeout;
  while (!complete() && steady_clock::now() < deadline) {
    // Published again and again, as the session does: every frame is then a tracking one, not a keep-alive.
    channel->back() = bent;
    channel->publish();
    for (const std::string& line : dump.lines(std::chrono::milliseconds(100))) {
      auto m = parseDumpLine(line);
      if (!m) continue;
      const bool transform = m->address == "/VMC/Ext/Bone/Pos" || m->address == "/VMC/Ext/Root/Pos";
      std::string key = m->address;
      if (transform && !m->args.empty()) key = m->args[0].substr(1, m->args[0].size() - 2);  // strip the quotes
      seen[key] = *m;
    }
  }
  (*created)->stop();
  ASSERT_TRUE(complete()) << "oscdump did not print a complete frame within " << kNetworkTimeout.count() << " s ("
                          << seen.size() << " distinct messages)";

  const DumpedMessage& ok = seen.at("/VMC/Ext/OK");
  EXPECT_EQ(ok.types, "iiii");
  EXPECT_EQ(ok.args, (std::vector<std::string>{"1", "3", "0", "1"}));
  EXPECT_EQ(seen.at("/VMC/Ext/T").types, "f");
  const DumpedMessage& root = seen.at("root");
  EXPECT_EQ(root.address, "/VMC/Ext/Root/Pos");
  EXPECT_EQ(root.types, "sfffffff");
  ASSERT_EQ(root.args.size(), 8u);
  EXPECT_DOUBLE_EQ(std::stod(root.args[7]), 1.0);

  for (const VmcBone& bone : expected.bones) {
    const DumpedMessage& m = seen.at(std::string(bone.name));
    SCOPED_TRACE(bone.name);
    EXPECT_EQ(m.address, "/VMC/Ext/Bone/Pos");
    EXPECT_EQ(m.types, "sfffffff");
    ASSERT_EQ(m.args.size(), 8u);
    EXPECT_EQ(m.args[0], "\"" + std::string(bone.name) + "\"");
    const std::array<double, 7> values{bone.position.x(), bone.position.y(), bone.position.z(), bone.rotation.x(),
                                       bone.rotation.y(), bone.rotation.z(), bone.rotation.w()};
    for (std::size_t k = 0; k < 7; ++k) EXPECT_NEAR(std::stod(m.args[k + 1]), values[k], 1.5e-6) << k;
  }
  // The known pose, as the receiver printed it: the left forearm +90 deg about Unity y, the right index curled
  // +60 deg about Unity z (right-hand flexion is positive about our x), the hips at (east, up, north).
  const auto value = [&](const char* bone, std::size_t k) { return std::stod(seen.at(bone).args[k + 1]); };
  EXPECT_NEAR(value("LeftLowerArm", 3), 0.0, 1e-6);
  EXPECT_NEAR(value("LeftLowerArm", 4), kHalfSqrt2, 1e-6);
  EXPECT_NEAR(value("LeftLowerArm", 5), 0.0, 1e-6);
  EXPECT_NEAR(value("LeftLowerArm", 6), kHalfSqrt2, 1e-6);
  EXPECT_NEAR(value("RightIndexProximal", 5), -0.5, 1e-6);
  EXPECT_NEAR(value("RightIndexProximal", 6), std::cos(degToRad(30)), 1e-6);
  EXPECT_NEAR(value("Hips", 0), 0.3, 1e-6);
  EXPECT_NEAR(value("Hips", 1), 0.95, 1e-6);
  EXPECT_NEAR(value("Hips", 2), -1.2, 1e-6);
}

}  // namespace
}  // namespace imucap::runtime
