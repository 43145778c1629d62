// The daemon's configuration file: what it sets, and a clear message naming the line for each mistake.
#include "config.hpp"

#include <gtest/gtest.h>

namespace imucap::suitd {
namespace {

std::string errorOf(std::string_view text) {
  auto c = parseConfig(text, "suitd.conf");
  return c ? std::string("(parsed)") : c.error().message;
}

TEST(SuitdConfig, ReadsTheBackendTheNetworkAndTheChannelMap) {
  auto c = parseConfig(R"(# a Zynq suit
backend fpga
device_id 0x1234
name hall suit
rate 400
announce 192.168.1.10:30301
broadcast off
calibration_file /var/lib/imucap/cal.json
sensor lane:0 pelvis
sensor lane:5 left_forearm   # wired there
sensor lane:9 40
uio /dev/uio1
fpga_clock_hz 98000000
mag_axes swapped-xy
)", "x.conf");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(c.value().backend, BackendKind::Fpga);
  EXPECT_EQ(c.value().device_id, 0x1234u);
  EXPECT_EQ(c.value().name, "hall suit");
  EXPECT_EQ(c.value().rate_hz, 400);
  EXPECT_FALSE(c.value().broadcast);
  ASSERT_EQ(c.value().sensors.size(), 3u);
  EXPECT_EQ(c.value().sensors[0].channel, 0);  // pelvis is node 0, carried on channel 0 by the default map
  EXPECT_EQ(c.value().sensors[1].index, 5u);
  EXPECT_EQ(c.value().sensors[1].line, 10);
  EXPECT_EQ(c.value().sensors[2].channel, 40);
  EXPECT_EQ(c.value().uio, "/dev/uio1");
  EXPECT_EQ(c.value().driver.mag_axes, icm20948::kMagAxesSwappedXY);
}

TEST(SuitdConfig, SensorsShorthandMapsEveryLaneToItsNode) {
  auto c = parseConfig("backend emulated\nsensors chip 0-46\nfault 3 absent 1 2.5\n", "x");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(c.value().sensors.size(), 47u);
  ASSERT_EQ(c.value().faults.size(), 1u);
  EXPECT_EQ(c.value().faults[0].until_s, 2.5);
}

TEST(SuitdConfig, EachMistakeNamesItsLine) {
  EXPECT_EQ(errorOf("backend fpga\nsensor lane:0 0\nsensr lane:1 1\n"), "suitd.conf:3: unknown setting 'sensr'");
  EXPECT_EQ(errorOf("backend fpga\nsensor lane:0 pelvis\nsensor lane:1 0\n"),
            "suitd.conf:3: node 0 (channel 0) is already mapped on line 2 to lane:0");
  EXPECT_EQ(errorOf("backend fpga\nsensor lane:47 3\n"), "suitd.conf:2: 'lane:47': the lane or chip is a number 0..46");
  EXPECT_EQ(errorOf("backend fpga\nsensor lane:1 left_elbow\n"),
            "suitd.conf:2: 'left_elbow' is neither a node name (pelvis, left_forearm, ...) nor a channel 0..46");
  EXPECT_EQ(errorOf("backend spidev\nsensor lane:1 3\n"),
            "suitd.conf:2: source 'lane:1' does not fit backend spidev (use /dev/spidevB.C)");
  EXPECT_EQ(errorOf("backend fpga\n"), "suitd.conf: no 'sensor' line: the channel map is empty");
  EXPECT_EQ(errorOf("sensor lane:1 3\n"), "suitd.conf: no 'backend' line (spidev, fpga or emulated)");
  EXPECT_EQ(errorOf("backend fpga\nsensor lane:1 3\nrate 250\n"), "suitd.conf: 'rate' 250 Hz is not in 'rates'");
  EXPECT_EQ(errorOf("backend emulated\nsensor chip:1 3\nfault 4 absent 1\n"),
            "suitd.conf:3: fault on channel 4, which no sensor line maps");
  EXPECT_EQ(errorOf("backend spidev\nspi_speed_hz 9000000\n"),
            "suitd.conf:2: 'spi_speed_hz' must be an SCLK rate in Hz, 10000..7000000, not '9000000'");
}

TEST(SuitdConfig, AMissingFileIsNamed) {
  auto c = loadConfig("/nonexistent/suitd.conf");
  ASSERT_FALSE(c);
  EXPECT_EQ(c.error().message, "cannot read the configuration file '/nonexistent/suitd.conf'");
}

}  // namespace
}  // namespace imucap::suitd
