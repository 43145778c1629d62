// The binary snapshot at its documented offsets (docs/viewer.md) and the description's content.

#include "snapshot_codec.hpp"
#include "web_test_client.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdio>

namespace imucap::web {
namespace {

using test::readAt;

std::string bytesOf(const std::vector<std::uint8_t>& v) { return std::string(v.begin(), v.end()); }

TEST(SnapshotCodec, EveryFieldAtItsOffset) {
  runtime::Snapshot s;
  s.frame_index = 123456789;
  s.sequence = 4242;
  s.t_s = 12.5;
  s.root_m = Vec3(0.5, -1.0, 0.95);
  s.hardware.phase = runtime::LinkPhase::Streaming;
  s.hardware.battery_percent = 64;
  s.hardware.charging = 1;
  s.hardware.wifi_rssi_dbm = -48;
  s.hardware.sample_rate_hz = 1000;
  s.hardware.nodes_ok = 46;
  s.hardware.frame_rate_hz = 999.5f;
  s.hardware.rtt_ms = 1.25f;
  s.hardware.device_id = 0x123456789ABCull;
  s.hardware.frames_received = 1'000'000;
  s.hardware.frames_lost = 17;
  std::snprintf(s.hardware.device_name, sizeof(s.hardware.device_name), "suit-7");
  s.calibration.step = runtime::CalibrationStep::TPose;
  s.calibration.phase = runtime::CalibrationPhase::Running;
  s.calibration.progress = 0.5f;
  std::snprintf(s.calibration.message, sizeof(s.calibration.message), "hold a T-pose");
  s.recording.active = 1;
  s.recording.frames = 321;
  std::snprintf(s.recording.path, sizeof(s.recording.path), "take-1.imucap");
  s.hands[0].present = 1;
  s.hands[0].gesture = 2;
  s.hands[0].confidence = 0.75f;
  s.hands[0].holding = 1;
  s.hands[0].contact_count = 2;
  s.hands[0].contacts[0] = 1;
  s.hands[0].contacts[1] = 3;
  std::snprintf(s.hands[0].gesture_label, sizeof(s.hands[0].gesture_label), "pinch");
  s.segments[46].q_world_segment = Quat(0.0, 0.0, 0.0, 1.0);
  s.segments[46].joint_m = Vec3(1, 2, 3);
  s.segments[46].end_m = Vec3(4, 5, 6);
  s.segments[46].flags = runtime::kSegmentPresent | runtime::kSegmentHasEnd;
  s.segments[46].health = 2;
  s.segments[46].channel = 45;
  s.object_count = 2;
  s.objects[1].position_m = Vec3(0.3, 0.4, 1.1);
  s.objects[1].bounding_radius_m = 0.05f;
  s.objects[1].flags = runtime::kObjectGrabbable | runtime::kObjectHeldLeft;

  std::vector<std::uint8_t> out;
  encodeSnapshot(s, 2.5f, out);
  ASSERT_EQ(out.size(), snapshotMessageSize(2));
  const std::string b = bytesOf(out);
  EXPECT_EQ(b.substr(0, 4), "IMSN");
  EXPECT_EQ(readAt<std::uint16_t>(b, 8), 2);
  EXPECT_EQ(readAt<std::uint32_t>(b, 12), 4242u);
  EXPECT_EQ(readAt<double>(b, 16), 123456789.0);
  EXPECT_EQ(readAt<double>(b, 24), 12.5);
  EXPECT_FLOAT_EQ(readAt<float>(b, 36), -1.0f);
  EXPECT_FLOAT_EQ(readAt<float>(b, 44), 2.5f);

  const std::size_t h = kHardwareOffset;
  EXPECT_EQ(readAt<std::uint8_t>(b, h), static_cast<std::uint8_t>(runtime::LinkPhase::Streaming));
  EXPECT_EQ(readAt<std::uint8_t>(b, h + 1), 64);
  EXPECT_EQ(readAt<std::int8_t>(b, h + 3), -48);
  EXPECT_EQ(readAt<std::uint16_t>(b, h + 4), 1000);
  EXPECT_FLOAT_EQ(readAt<float>(b, h + 16), 1.25f);
  EXPECT_EQ(readAt<std::uint32_t>(b, h + 20), 0x56789ABCu);
  EXPECT_EQ(readAt<std::uint32_t>(b, h + 24), 0x1234u);
  EXPECT_EQ(readAt<double>(b, h + 32), 1e6);
  EXPECT_EQ(readAt<double>(b, h + 40), 17.0);
  EXPECT_EQ(std::string(b.data() + h + 56), "suit-7");

  EXPECT_EQ(readAt<std::uint8_t>(b, kCalibrationOffset), static_cast<std::uint8_t>(runtime::CalibrationStep::TPose));
  EXPECT_EQ(readAt<std::uint8_t>(b, kCalibrationOffset + 1), 1);
  EXPECT_FLOAT_EQ(readAt<float>(b, kCalibrationOffset + 4), 0.5f);
  EXPECT_EQ(std::string(b.data() + kCalibrationOffset + 8), "hold a T-pose");
  EXPECT_EQ(readAt<std::uint8_t>(b, kRecordingOffset), 1);
  EXPECT_EQ(readAt<double>(b, kRecordingOffset + 8), 321.0);
  EXPECT_EQ(std::string(b.data() + kRecordingOffset + 24), "take-1.imucap");

  EXPECT_EQ(readAt<std::int8_t>(b, kHandsOffset + 1), 2);
  EXPECT_EQ(readAt<std::uint8_t>(b, kHandsOffset + 3), 2);
  EXPECT_FLOAT_EQ(readAt<float>(b, kHandsOffset + 4), 0.75f);
  EXPECT_EQ(readAt<std::int16_t>(b, kHandsOffset + 20), 1);
  EXPECT_EQ(std::string(b.data() + kHandsOffset + 24), "pinch");
  EXPECT_EQ(readAt<std::int16_t>(b, kHandsOffset + 56 + 2), 3);
  EXPECT_EQ(readAt<std::int16_t>(b, kHandsOffset + 56 + 4), -1);  // unused contact slots read -1
  EXPECT_EQ(readAt<std::int16_t>(b, kHandsOffset + kHandSize + 20), -1);  // the right hand holds nothing

  const std::size_t seg = kSegmentsOffset + 46 * kSegmentSize;
  EXPECT_FLOAT_EQ(readAt<float>(b, seg + 0), 0.0f);   // w
  EXPECT_FLOAT_EQ(readAt<float>(b, seg + 12), 1.0f);  // z
  EXPECT_FLOAT_EQ(readAt<float>(b, seg + 20), 2.0f);  // joint y
  EXPECT_FLOAT_EQ(readAt<float>(b, seg + 36), 6.0f);  // end z
  EXPECT_EQ(readAt<std::uint16_t>(b, seg + 40), runtime::kSegmentPresent | runtime::kSegmentHasEnd);
  EXPECT_EQ(readAt<std::uint8_t>(b, seg + 42), 2);
  EXPECT_EQ(readAt<std::int8_t>(b, seg + 43), 45);

  const std::size_t obj = kSegmentsOffset + 47 * kSegmentSize + kObjectSize;
  EXPECT_FLOAT_EQ(readAt<float>(b, obj + 8), 1.1f);
  EXPECT_FLOAT_EQ(readAt<float>(b, obj + 12), 1.0f);  // identity quaternion w
  EXPECT_FLOAT_EQ(readAt<float>(b, obj + 28), 0.05f);
  EXPECT_EQ(readAt<std::uint8_t>(b, obj + 32), runtime::kObjectGrabbable | runtime::kObjectHeldLeft);
}

TEST(SnapshotCodec, TextFieldsAreAlwaysTerminated) {
  runtime::Snapshot s;
  for (auto& c : s.hardware.device_name) c = 'x';  // no NUL at all
  std::vector<std::uint8_t> out;
  encodeSnapshot(s, 0.0f, out);
  EXPECT_EQ(out[kHardwareOffset + 56 + runtime::kLabelSize - 1], 0);
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(out.data()) + kHardwareOffset + 56).size(), runtime::kLabelSize - 1);
}

TEST(SnapshotCodec, DescriptionHasTheSkeletonSceneAndLabels) {
  auto scene = interact::parseScene(
      R"({"objects": [{"id": "cup", "shape": {"type": "sphere", "radius_m": 0.04}, "position_m": [0, 0.5, 1],
           "tags": ["grabbable"]}, {"id": "table", "shape": {"type": "box", "half_extents_m": [0.3, 0.3, 0.02]},
           "position_m": [0, 0.5, 0.7]}]})");
  ASSERT_TRUE(scene) << scene.error().describe();
  DescriptionInput input;
  input.scene = &*scene;
  input.gesture_labels = {"open", "fist"};
  input.source = "simulator";
  input.can_export = true;
  const auto d = nlohmann::json::parse(describe(input));
  ASSERT_EQ(d["nodes"].size(), 47u);
  for (const auto& node : d["nodes"]) {
    EXPECT_LT(node["parent"].get<int>(), node["index"].get<int>()) << "parents come first";
    EXPECT_GT(node["length_m"].get<double>(), 0.0) << node["name"];
  }
  EXPECT_EQ(d["nodes"][2]["name"], "head");
  EXPECT_TRUE(d["nodes"][2].contains("end_offset_m"));
  EXPECT_TRUE(d["nodes"][11].contains("heel_m"));  // left foot
  EXPECT_EQ(d["nodes"][19]["finger"], "index");
  EXPECT_NEAR(d["nodes"][4]["length_m"].get<double>(), input.profile.upper_arm_length_m, 1e-9);
  ASSERT_EQ(d["scene"]["objects"].size(), 2u);
  EXPECT_EQ(d["scene"]["objects"][0]["id"], "cup");
  EXPECT_TRUE(d["scene"]["objects"][0]["grabbable"]);
  EXPECT_FALSE(d["scene"]["objects"][1]["grabbable"]);
  EXPECT_GT(d["scene"]["objects"][1]["spheres"].size(), 4u);
  EXPECT_DOUBLE_EQ(d["scene"]["objects"][0]["spheres"][0][3].get<double>(), 0.04);
  EXPECT_EQ(d["gestures"], nlohmann::json({"open", "fist"}));
  EXPECT_TRUE(d["commands"]["export_bvh"]);
}

TEST(SnapshotCodec, EachDrawnBoneEndsAtAChildsJointOrAtTheSegmentsEnd) {
  // The viewer draws each limb along bone_m: it must lead to where the next segment starts (a forearm to its own
  // wrist, not to whatever node comes next in the numbering), or to the segment's free end.
  const auto d = nlohmann::json::parse(describe(DescriptionInput{}));
  const auto& nodes = d["nodes"];
  for (const auto& node : nodes) {
    const auto bone = node["bone_m"].get<std::vector<double>>();
    bool ends_somewhere = node.contains("end_offset_m") && node["end_offset_m"].get<std::vector<double>>() == bone;
    for (const auto& other : nodes) {
      if (other["parent"] == node["index"] && other["joint_offset_m"].get<std::vector<double>>() == bone) {
        ends_somewhere = true;
      }
    }
    EXPECT_TRUE(ends_somewhere || node["kind"] == "pelvis") << node["name"] << "'s bone leads nowhere";
  }
  EXPECT_NEAR(nodes[8]["length_m"].get<double>(), DescriptionInput{}.profile.forearm_length_m, 1e-9)
      << "right forearm";
  EXPECT_NEAR(nodes[5]["length_m"].get<double>(), DescriptionInput{}.profile.forearm_length_m, 1e-9)
      << "left forearm";
}

TEST(SnapshotCodec, CalibrationStepNames) {
  runtime::CalibrationStep step{};
  for (const char* name : {"gyro", "mag", "tpose", "npose"}) {
    ASSERT_TRUE(parseCalibrationStep(name, step)) << name;
    EXPECT_EQ(toString(step), name);
  }
  EXPECT_FALSE(parseCalibrationStep("t-pose", step));
}

}  // namespace
}  // namespace imucap::web
