// Suit configurations: a suit fitted with part of the 47 nodes says so in its announce, Hello and status, and its
// frames carry only those channels.

#include "imucap/body/configuration.hpp"
#include "imucap/body/sensor_map.hpp"
#include "suit_fixture.hpp"

#include <gtest/gtest.h>

#include <bit>

namespace imucap::sim::test {
namespace {

class SuitConfigurations : public SuitFixture, public ::testing::WithParamInterface<body::SuitConfiguration> {};

TEST_P(SuitConfigurations, AnnounceStatusAndFramesCarryTheFittedNodes) {
  const body::SuitConfiguration config = GetParam();
  const body::SensorMap map = body::SensorMap::defaultMap();
  const std::uint64_t fitted = map.channelMask(body::nodesOf(config));
  ASSERT_NE(fitted, 0u);
  SuitParams p = baseParams();
  p.fitted_mask = fitted;
  p.status_interval_s = 0.05;
  ASSERT_TRUE(startAndClaim(p));
  EXPECT_EQ(last_announce.fitted_mask, fitted);
  EXPECT_EQ(static_cast<std::size_t>(std::popcount(last_announce.fitted_mask)), body::nodesOf(config).count());
  EXPECT_EQ(hello.fitted_mask, fitted);
  EXPECT_EQ(map.nodeMask(hello.fitted_mask), body::nodesOf(config));

  ASSERT_TRUE(acked(protocol::StartStream{1}, 1));  // 200 Hz
  std::vector<protocol::DataFrame> frames;
  const SteadyTime end = TestHost::now() + std::chrono::milliseconds(300);
  while (TestHost::now() < end) {
    if (auto f = host.receiveFrame(std::chrono::milliseconds(100))) frames.push_back(*f);
  }
  ASSERT_FALSE(frames.empty());
  bool saw_mag = false;
  for (const auto& f : frames) {
    ASSERT_EQ(f.presence_mask, fitted) << "seq " << f.sequence;
    ASSERT_EQ(f.mag_new_mask & ~fitted, 0u);
    saw_mag = saw_mag || f.mag_new_mask != 0;
    for (std::size_t c = 0; c < protocol::kChannelCount; ++c) {
      if ((fitted >> c & 1u) == 0) {
        ASSERT_EQ(f.nodes[c], protocol::NodeSample{}) << "unfitted channel " << c;
      } else {
        ASSERT_NE(f.nodes[c], protocol::NodeSample{}) << "fitted channel " << c << " is empty";
      }
    }
  }
  EXPECT_TRUE(saw_mag);

  std::vector<protocol::Status> statuses;
  for (const auto& m : host.skipped()) {
    if (auto* s = std::get_if<protocol::Status>(&m)) statuses.push_back(*s);
  }
  const SteadyTime until = TestHost::now() + std::chrono::milliseconds(500);
  while (TestHost::now() < until && statuses.size() < 2) {
    auto m = host.receiveControl(until - TestHost::now());
    if (!m) break;
    if (auto* s = std::get_if<protocol::Status>(&*m)) statuses.push_back(*s);
  }
  ASSERT_FALSE(statuses.empty());
  for (const auto& s : statuses) {
    for (std::size_t c = 0; c < protocol::kChannelCount; ++c) {
      const bool is_fitted = (fitted >> c & 1u) != 0;
      EXPECT_EQ(s.node_health[c] == protocol::NodeHealth::NotFitted, !is_fitted) << "channel " << c;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Named, SuitConfigurations, ::testing::ValuesIn(body::kSuitConfigurations),
                         [](const ::testing::TestParamInfo<body::SuitConfiguration>& param_info) {
                           std::string name(body::toString(param_info.param));
                           std::erase(name, '-');
                           return name;
                         });

}  // namespace
}  // namespace imucap::sim::test
