#include "config.hpp"

#include "imucap/body/topology.hpp"
#include "imucap/protocol/messages.hpp"

#include <algorithm>
#include <charconv>
#include <fstream>
#include <map>
#include <sstream>

namespace imucap::suitd {
namespace {

constexpr std::size_t kChannels = protocol::kChannelCount;

std::vector<std::string> splitWords(std::string_view line) {
  std::vector<std::string> words;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
    std::size_t j = i;
    while (j < line.size() && line[j] != ' ' && line[j] != '\t' && line[j] != '\r') ++j;
    if (j > i) words.emplace_back(line.substr(i, j - i));
    i = j;
  }
  return words;
}

template <typename T>
bool parseInt(std::string_view text, T& out, int base = 10) {
  if (base == 10 && text.size() > 2 && text[0] == '0' && (text[1] == 'x' || text[1] == 'X')) {
    text.remove_prefix(2);
    base = 16;
  }
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), out, base);
  return ec == std::errc{} && end == text.data() + text.size() && !text.empty();
}

bool parseDouble(std::string_view text, double& out) {
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), out);
  return ec == std::errc{} && end == text.data() + text.size() && !text.empty() && out >= 0.0 && out <= 604800.0;
}

class Parser {
 public:
  explicit Parser(std::string_view origin) : origin_(origin) {}

  Status line(int number, const std::vector<std::string>& w) {
    line_ = number;
    const std::string& key = w[0];
    const auto need = [&](std::size_t n, std::string_view usage) -> Status {
      if (w.size() != n + 1) return fail("'" + key + "' takes " + std::string(usage));
      return ok();
    };
    const auto number_in = [&](auto& out, auto lo, auto hi, std::string_view what) -> Status {
      if (Status s = need(1, what); !s) return s;
      long long v = 0;
      if (!parseInt(w[1], v) || v < static_cast<long long>(lo) || v > static_cast<long long>(hi)) {
        return fail("'" + key + "' must be " + std::string(what) + ", not '" + w[1] + "'");
      }
      out = static_cast<std::remove_reference_t<decltype(out)>>(v);
      return ok();
    };
    if (key == "backend") {
      if (Status s = need(1, "one of spidev, fpga, emulated"); !s) return s;
      if (w[1] == "spidev") c_.backend = BackendKind::Spidev;
      else if (w[1] == "fpga") c_.backend = BackendKind::Fpga;
      else if (w[1] == "emulated") c_.backend = BackendKind::Emulated;
      else return fail("unknown backend '" + w[1] + "' (spidev, fpga or emulated)");
      backend_set_ = true;
      return ok();
    }
    if (key == "device_id") {
      if (Status s = need(1, "an id (decimal or 0x hex)"); !s) return s;
      if (!parseInt(w[1], c_.device_id) || c_.device_id == 0) return fail("device_id must be a non-zero number, not '" + w[1] + "'");
      return ok();
    }
    if (key == "name") {
      if (w.size() < 2) return fail("'name' takes a name");
      std::string name = w[1];
      for (std::size_t i = 2; i < w.size(); ++i) name += " " + w[i];
      if (name.size() > 32) return fail("the name is longer than 32 bytes");
      c_.name = name;
      return ok();
    }
    if (key == "rate") return number_in(c_.rate_hz, 1, 1000, "a sample rate in Hz, 1..1000");
    if (key == "rates") {
      if (Status s = need(1, "a comma-separated list of rates in Hz"); !s) return s;
      c_.rates_hz.clear();
      std::stringstream in(w[1]);
      std::string item;
      while (std::getline(in, item, ',')) {
        unsigned v = 0;
        if (!parseInt(item, v) || v < 1 || v > 1000) return fail("'" + item + "' in 'rates' is not a rate in 1..1000 Hz");
        c_.rates_hz.push_back(static_cast<std::uint16_t>(v));
      }
      return ok();
    }
    if (key == "discovery_port") return number_in(c_.discovery_port, 1, 65535, "a UDP port, 1..65535");
    if (key == "device_port") return number_in(c_.device_port, 0, 65535, "a UDP port, 0..65535 (0: any)");
    if (key == "announce") {
      if (Status s = need(1, "HOST:PORT"); !s) return s;
      c_.announce.push_back(w[1]);
      return ok();
    }
    if (key == "broadcast") {
      if (Status s = need(1, "on or off"); !s) return s;
      if (w[1] != "on" && w[1] != "off") return fail("'broadcast' is on or off, not '" + w[1] + "'");
      c_.broadcast = w[1] == "on";
      return ok();
    }
    if (key == "bind") {
      if (Status s = need(1, "an IPv4 address"); !s) return s;
      c_.bind = w[1];
      return ok();
    }
    if (key == "calibration_file") {
      if (Status s = need(1, "a file name"); !s) return s;
      c_.calibration_file = w[1];
      return ok();
    }
    if (key == "sensor") {
      if (Status s = need(2, "SOURCE NODE (lane:N, chip:N or /dev/spidevB.C; a node name or channel 0..46)"); !s) return s;
      return sensor(w[1], w[2]);
    }
    if (key == "sensors") {
      // "sensors lane 0-46": lane (chip) i carries node i.
      if (Status s = need(2, "lane|chip FIRST-LAST (source i carries node i)"); !s) return s;
      const auto dash = w[2].find('-');
      unsigned first = 0, last = 0;
      if ((w[1] != "lane" && w[1] != "chip") || dash == std::string::npos ||
          !parseInt(std::string_view(w[2]).substr(0, dash), first) ||
          !parseInt(std::string_view(w[2]).substr(dash + 1), last) || first > last || last >= kChannels) {
        return fail("'sensors' takes lane|chip FIRST-LAST with 0 <= FIRST <= LAST <= 46, not '" + w[1] + " " + w[2] + "'");
      }
      for (unsigned i = first; i <= last; ++i) {
        if (Status s = sensor(w[1] + ":" + std::to_string(i), std::to_string(i)); !s) return s;
      }
      return ok();
    }
    if (key == "spi_speed_hz") return number_in(c_.spi_speed_hz, 10'000, 7'000'000, "an SCLK rate in Hz, 10000..7000000");
    if (key == "spi_mode") {
      if (Status s = number_in(c_.spi_mode, 0, 3, "0 or 3"); !s) return s;
      if (c_.spi_mode != 0 && c_.spi_mode != 3) return fail("'spi_mode' must be 0 or 3 (the ICM-20948 takes those)");
      return ok();
    }
    if (key == "uio") {
      if (Status s = need(1, "a UIO device (/dev/uioN)"); !s) return s;
      c_.uio = w[1];
      return ok();
    }
    if (key == "fpga_clock_hz") return number_in(c_.fpga_clock_hz, 1'000'000, 500'000'000, "the fabric clock in Hz, 1e6..5e8");
    if (key == "fpga_capture") return number_in(c_.fpga_capture, 0, 15, "0..15");
    if (key == "motion") {
      if (Status s = need(1, "still, slow-rotation, builtin:NAME or FILE.bvh"); !s) return s;
      c_.motion = w[1];
      return ok();
    }
    if (key == "seed") {
      if (Status s = need(1, "a number"); !s) return s;
      if (!parseInt(w[1], c_.seed)) return fail("'seed' must be a number, not '" + w[1] + "'");
      return ok();
    }
    if (key == "fault") return fault(w);
    if (key == "battery_capacity_file" || key == "battery_voltage_file" || key == "temperature_file") {
      if (Status s = need(1, "a file name"); !s) return s;
      (key == "battery_capacity_file"   ? c_.battery_capacity_file
       : key == "battery_voltage_file" ? c_.battery_voltage_file
                                       : c_.temperature_file) = w[1];
      return ok();
    }
    if (key == "mag_axes") {
      if (Status s = need(1, "datasheet, swapped-xy or as-is"); !s) return s;
      if (w[1] == "datasheet") c_.driver.mag_axes = icm20948::kMagAxesDatasheet;
      else if (w[1] == "swapped-xy") c_.driver.mag_axes = icm20948::kMagAxesSwappedXY;
      else if (w[1] == "as-is") c_.driver.mag_axes = icm20948::kMagAxesAsIs;
      else return fail("'mag_axes' is datasheet, swapped-xy or as-is, not '" + w[1] + "'");
      return ok();
    }
    return fail("unknown setting '" + key + "'");
  }

  Result<DaemonConfig> finish() {
    line_ = 0;
    if (!backend_set_) return fail("no 'backend' line (spidev, fpga or emulated)");
    if (c_.sensors.empty()) return fail("no 'sensor' line: the channel map is empty");
    const std::string_view want = c_.backend == BackendKind::Spidev ? "/dev/" : c_.backend == BackendKind::Fpga ? "lane:" : "chip:";
    for (const SensorEntry& s : c_.sensors) {
      if (s.source.rfind(want, 0) != 0) {
        line_ = s.line;
        return fail("source '" + s.source + "' does not fit backend " + std::string(toString(c_.backend)) + " (use " +
                    std::string(want) + (c_.backend == BackendKind::Spidev ? "spidevB.C" : "N") + ")");
      }
    }
    for (const EmulatedFault& f : c_.faults) {
      line_ = f.line;
      if (c_.backend != BackendKind::Emulated) return fail("'fault' is for the emulated backend only");
      const bool mapped = std::any_of(c_.sensors.begin(), c_.sensors.end(), [&](const SensorEntry& s) { return s.channel == f.channel; });
      if (!mapped) return fail("fault on channel " + std::to_string(f.channel) + ", which no sensor line maps");
    }
    line_ = 0;
    if (std::find(c_.rates_hz.begin(), c_.rates_hz.end(), c_.rate_hz) == c_.rates_hz.end()) {
      return fail("'rate' " + std::to_string(c_.rate_hz) + " Hz is not in 'rates'");
    }
    return std::move(c_);
  }

 private:
  Status sensor(const std::string& source, const std::string& node_text) {
    SensorEntry e;
    e.line = line_;
    e.source = source;
    if (source.rfind("lane:", 0) == 0 || source.rfind("chip:", 0) == 0) {
      if (!parseInt(std::string_view(source).substr(5), e.index) || e.index >= kChannels) {
        return fail("'" + source + "': the lane or chip is a number 0..46");
      }
    } else if (source.rfind("/dev/", 0) != 0) {
      return fail("unknown sensor source '" + source + "' (lane:N, chip:N or a /dev/spidevB.C device)");
    }
    unsigned channel = 0;
    if (parseInt(node_text, channel)) {
      if (channel >= kChannels) return fail("node " + node_text + " is out of range (nodes are 0..46)");
    } else {
      auto node = body::nodeFromName(node_text);
      if (!node) return fail("'" + node_text + "' is neither a node name (pelvis, left_forearm, ...) nor a channel 0..46");
      channel = static_cast<unsigned>(body::index(*node));
    }
    e.channel = static_cast<std::uint8_t>(channel);
    for (const SensorEntry& other : c_.sensors) {
      if (other.channel == e.channel) {
        return fail("node " + node_text + " (channel " + std::to_string(channel) + ") is already mapped on line " +
                    std::to_string(other.line) + " to " + other.source);
      }
      if (other.source == e.source) {
        return fail("source " + source + " is already mapped on line " + std::to_string(other.line));
      }
    }
    c_.sensors.push_back(e);
    return ok();
  }

  Status fault(const std::vector<std::string>& w) {
    if (w.size() != 4 && w.size() != 5) return fail("'fault' takes CHANNEL KIND AT_S [UNTIL_S]");
    EmulatedFault f;
    f.line = line_;
    unsigned channel = 0;
    if (!parseInt(w[1], channel) || channel >= kChannels) return fail("fault channel '" + w[1] + "' is not 0..46");
    f.channel = static_cast<std::uint8_t>(channel);
    const std::string& k = w[2];
    if (k != "absent" && k != "stuck" && k != "mag-nack" && k != "mag-overflow" && k != "bit-errors") {
      return fail("unknown fault '" + k + "' (absent, stuck, mag-nack, mag-overflow, bit-errors)");
    }
    f.kind = k;
    if (!parseDouble(w[3], f.at_s)) return fail("fault start '" + w[3] + "' is not seconds in [0, 604800]");
    if (w.size() == 5) {
      double until = 0.0;
      if (!parseDouble(w[4], until) || until <= f.at_s) return fail("fault end '" + w[4] + "' is not seconds after its start");
      f.until_s = until;
    }
    c_.faults.push_back(f);
    return ok();
  }

  Error fail(const std::string& what) const {
    std::string where(origin_);
    if (line_ > 0) where += ":" + std::to_string(line_);
    return makeError(ErrorCode::InvalidArgument, where + ": " + what);
  }

  std::string_view origin_;
  int line_ = 0;
  bool backend_set_ = false;
  DaemonConfig c_;
};

}  // namespace

std::string_view toString(BackendKind kind) {
  switch (kind) {
    case BackendKind::Spidev: return "spidev";
    case BackendKind::Fpga: return "fpga";
    case BackendKind::Emulated: return "emulated";
  }
  return "?";
}

Result<DaemonConfig> parseConfig(std::string_view text, std::string_view origin) {
  Parser parser(origin);
  int number = 0;
  while (!text.empty()) {
    ++number;
    const auto end = text.find('\n');
    std::string_view line = text.substr(0, end);
    text = end == std::string_view::npos ? std::string_view{} : text.substr(end + 1);
    if (const auto hash = line.find('#'); hash != std::string_view::npos) line = line.substr(0, hash);
    const auto words = splitWords(line);
    if (words.empty()) continue;
    if (Status s = parser.line(number, words); !s) return std::move(s).error();
  }
  return parser.finish();
}

Result<DaemonConfig> loadConfig(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return makeError(ErrorCode::NotFound, "cannot read the configuration file '" + file.string() + "'");
  std::stringstream text;
  text << in.rdbuf();
  return parseConfig(text.str(), file.string());
}

}  // namespace imucap::suitd
