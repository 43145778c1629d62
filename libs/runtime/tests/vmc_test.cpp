// VMC out, the conversion: host:port parsing, the axis mappings, known poses give the expected Unity local
// rotations, and a Unity-style forward kinematics of what is sent lands on our joints.

#include "vmc_test_support.hpp"

#include <random>

namespace imucap::runtime {
namespace {

using namespace vmc_test;

/// Unity (x, y, z, w) components.
void expectUnityRotation(const Quat& q, double x, double y, double z, double w, const std::string& what) {
  SCOPED_TRACE(what);
  EXPECT_NEAR(q.x(), x, 1e-9);
  EXPECT_NEAR(q.y(), y, 1e-9);
  EXPECT_NEAR(q.z(), z, 1e-9);
  EXPECT_NEAR(q.w(), w, 1e-9);
}

// ---- host:port -------------------------------------------------------------------------------------------------------

TEST(VmcHostPort, ParsesTheUsualForms) {
  auto a = parseHostPort("192.168.1.20:39539");
  ASSERT_TRUE(a) << a.error().describe();
  EXPECT_EQ(a->host, "192.168.1.20");
  EXPECT_EQ(a->port, 39539);
  auto b = parseHostPort("localhost:9000");
  ASSERT_TRUE(b);
  EXPECT_EQ(b->host, "localhost");
  EXPECT_EQ(b->port, 9000);
  auto c = parseHostPort("[::1]:1");
  ASSERT_TRUE(c);
  EXPECT_EQ(c->host, "::1");
  EXPECT_EQ(c->port, 1);
  EXPECT_EQ(toString(*c), "[::1]:1");
  auto d = parseHostPort("marionette.local");
  ASSERT_TRUE(d);
  EXPECT_EQ(d->port, kVmcDefaultPort);
  auto e = parseHostPort("[fe80::1]");
  ASSERT_TRUE(e);
  EXPECT_EQ(e->host, "fe80::1");
  EXPECT_EQ(e->port, kVmcDefaultPort);
  EXPECT_EQ(toString(*a), "192.168.1.20:39539");
}

TEST(VmcHostPort, RejectsBadTextWithAReason) {
  const std::vector<std::pair<std::string, std::string>> cases{
      {"", "empty"},
      {":39539", "the host is empty"},
      {"host:", "the port '' is not a number in 1..65535"},
      {"host:abc", "the port 'abc' is not a number in 1..65535"},
      {"host:0", "the port '0' is not a number in 1..65535"},
      {"host:65536", "the port '65536' is not a number in 1..65535"},
      {"host:12x", "the port '12x' is not a number in 1..65535"},
      {"host:-1", "the port '-1' is not a number in 1..65535"},
      {"::1:39539", "an IPv6 address needs brackets"},
      {"[::1:39539", "missing ']'"},
      {"[::1]39539", "expected ':PORT' after ']'"},
      {"[]:39539", "the host is empty"},
      {"my host:1", "the host contains a space"},
  };
  for (const auto& [text, reason] : cases) {
    auto r = parseHostPort(text);
    ASSERT_FALSE(r) << "'" << text << "' was accepted";
    EXPECT_EQ(r.error().code, ErrorCode::InvalidArgument);
    EXPECT_NE(r.error().message.find(reason), std::string::npos) << r.error().message;
    EXPECT_NE(r.error().message.find("'" + text + "'"), std::string::npos) << r.error().message;
    EXPECT_NE(r.error().message.find("HOST:PORT"), std::string::npos) << r.error().message;
  }
}

// ---- Frames --------------------------------------------------------------------------------------------------------

TEST(VmcFrames, WorldAndSegmentAxesMapOntoUnity) {
  // Default heading: north is Unity +Z, east +X, up +Y.
  expectNear(unityFromWorld(Vec3(1, 0, 0), 0.5 * kPi), Vec3(1, 0, 0), 1e-12, "east");
  expectNear(unityFromWorld(Vec3(0, 1, 0), 0.5 * kPi), Vec3(0, 0, 1), 1e-12, "north");
  expectNear(unityFromWorld(Vec3(0, 0, 1), 0.5 * kPi), Vec3(0, 1, 0), 1e-12, "up");
  // Heading east as forward: east is +Z, north is -X (left).
  expectNear(unityFromWorld(Vec3(1, 0, 0), 0.0), Vec3(0, 0, 1), 1e-12, "east forward");
  expectNear(unityFromWorld(Vec3(0, 1, 0), 0.0), Vec3(-1, 0, 0), 1e-12, "north left");
  // Segment axes: forward -> +Z, left -> -X, up -> +Y.
  expectNear(unityFromSegment(Vec3(1, 0, 0)), Vec3(0, 0, 1), 1e-12, "forward");
  expectNear(unityFromSegment(Vec3(0, 1, 0)), Vec3(-1, 0, 0), 1e-12, "left");
  expectNear(unityFromSegment(Vec3(0, 0, 1)), Vec3(0, 1, 0), 1e-12, "up");
}

TEST(VmcFrames, RotationsKeepTheirMeaningAcrossTheHandednessChange) {
  // For any rotation q and vector v: unity(q * v) == unityQ(q) * unity(v), and the result is a proper rotation.
  std::mt19937 rng(5);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int i = 0; i < 200; ++i) {
    const Quat q(n(rng), n(rng), n(rng), n(rng));
    const Vec3 v(n(rng), n(rng), n(rng));
    const Quat qu = unityFromSegment(q);
    expectNear(unityFromSegment(Vec3(q * v)), qu * unityFromSegment(v), 1e-12, "rotated vector");
    EXPECT_GE(qu.w(), 0.0);
  }
}

TEST(VmcFrames, TPoseSendsIdentityRotationsAndTheSkeletonOffsets) {
  const body::Skeleton skeleton = testSkeleton();
  const Snapshot snapshot = posedSnapshot({});
  const VmcFrame frame = frameOf(snapshot);
  EXPECT_EQ(frame.loaded, 1);
  EXPECT_EQ(frame.tracking, 1);
  EXPECT_EQ(frame.calibration_state, 3);
  EXPECT_FLOAT_EQ(frame.time_s, 1.25f);
  for (const VmcBone& bone : frame.bones) {
    EXPECT_LT(bone.rotation.angle(), 1e-9) << bone.name;
  }

  // Hips: the pelvis joint in Unity world coordinates (east, up, north), facing +Z.
  expectNear(boneNamed(frame, "Hips").position, Vec3(0.3, 0.95, -1.2), 1e-12, "hips");
  // Arms along -X (left) / +X (right), legs down -Y, the spine up +Y.
  const double upper_arm = skeleton.jointOffset(NodeId::LeftForearm).norm();
  const double thigh = skeleton.jointOffset(NodeId::LeftShank).norm();
  expectNear(boneNamed(frame, "LeftLowerArm").position, Vec3(-upper_arm, 0, 0), 1e-12, "left lower arm");
  expectNear(boneNamed(frame, "RightLowerArm").position, Vec3(upper_arm, 0, 0), 1e-12, "right lower arm");
  expectNear(boneNamed(frame, "LeftLowerLeg").position, Vec3(0, -thigh, 0), 1e-12, "left lower leg");
  expectNear(boneNamed(frame, "Spine").position, unityFromSegment(skeleton.jointOffset(NodeId::Chest)), 1e-12,
             "spine");
  EXPECT_LT(boneNamed(frame, "LeftUpperLeg").position.x(), -0.05);
  EXPECT_GT(boneNamed(frame, "RightUpperLeg").position.x(), 0.05);
  // Neck at the neck base; Head 30% of the way up the head segment.
  const Vec3 chest_to_neck = skeleton.jointOffset(NodeId::Head);
  expectNear(boneNamed(frame, "Chest").position + boneNamed(frame, "Neck").position,
             unityFromSegment(chest_to_neck), 1e-12, "neck base");
  expectNear(boneNamed(frame, "Head").position, unityFromSegment(Vec3(0.3 * *skeleton.endOffset(NodeId::Head))),
             1e-12, "head");
  // Fingers point along the arm: the left index phalanges along -X.
  EXPECT_LT(boneNamed(frame, "LeftIndexIntermediate").position.x(), -0.01);
  EXPECT_GT(boneNamed(frame, "RightLittleDistal").position.x(), 0.01);
}

TEST(VmcFrames, LeftForearmBentForwardIsNinetyDegreesAboutUnityY) {
  // Elbow flexion with the arm out to the side in the T-pose swings the forearm from pointing left to pointing
  // forward: -90 deg about our up axis, +90 deg about Unity's (left-handed) y.
  const VmcFrame frame = frameOf(posedSnapshot({{NodeId::LeftForearm, rotZ(-90)}}));
  const VmcBone& lower_arm = boneNamed(frame, "LeftLowerArm");
  expectUnityRotation(lower_arm.rotation, 0.0, kHalfSqrt2, 0.0, kHalfSqrt2, "LeftLowerArm");
  // Unity's rest forearm direction (-X, the avatar's left) turns to +Z, the avatar's forward.
  expectNear(lower_arm.rotation * Vec3(-1, 0, 0), Vec3(0, 0, 1), 1e-12, "forearm direction");
  // The hand follows the forearm: no rotation of its own; the rest of the body stays in the T-pose.
  for (const VmcBone& bone : frame.bones) {
    if (bone.name != "LeftLowerArm") {
      EXPECT_LT(bone.rotation.angle(), 1e-9) << bone.name;
    }
  }
}

TEST(VmcFrames, KneeFlexionIsAboutUnityX) {
  // Knee flexion swings the shank back: +90 deg about our left axis, +90 deg about Unity x.
  const VmcFrame frame = frameOf(posedSnapshot({{NodeId::RightShank, rotY(90)}}));
  const VmcBone& lower_leg = boneNamed(frame, "RightLowerLeg");
  expectUnityRotation(lower_leg.rotation, kHalfSqrt2, 0.0, 0.0, kHalfSqrt2, "RightLowerLeg");
  expectNear(lower_leg.rotation * Vec3(0, -1, 0), Vec3(0, 0, -1), 1e-12, "shank points backwards");
}

TEST(VmcFrames, FingersAndTheThumbMapOntoUnityNames) {
  // Left finger flexion is negative about the segment x axis (docs/body.md): curling bends towards the palm,
  // which faces down in the T-pose.
  const VmcFrame frame = frameOf(posedSnapshot({{NodeId::LeftIndexProximal, rotX(-90)},
                                                {NodeId::LeftThumbMetacarpal, rotZ(30)},
                                                {NodeId::LeftThumbProximal, rotX(-20)},
                                                {NodeId::RightLittleDistal, rotX(45)}}));
  const VmcBone& index = boneNamed(frame, "LeftIndexProximal");
  expectUnityRotation(index.rotation, 0.0, 0.0, kHalfSqrt2, kHalfSqrt2, "LeftIndexProximal");
  expectNear(index.rotation * Vec3(-1, 0, 0), Vec3(0, -1, 0), 1e-12, "index curls towards the palm");
  // Our thumb metacarpal is Unity's ThumbProximal, our thumb proximal its ThumbIntermediate.
  EXPECT_NEAR(radToDeg(boneNamed(frame, "LeftThumbProximal").rotation.angle()), 30.0, 1e-9);
  EXPECT_NEAR(radToDeg(boneNamed(frame, "LeftThumbIntermediate").rotation.angle()), 20.0, 1e-9);
  EXPECT_LT(boneNamed(frame, "LeftThumbDistal").rotation.angle(), 1e-9);
  expectUnityRotation(boneNamed(frame, "RightLittleDistal").rotation, 0.0, 0.0, -std::sin(degToRad(22.5)),
                      std::cos(degToRad(22.5)), "RightLittleDistal");
  EXPECT_LT(boneNamed(frame, "LeftIndexIntermediate").rotation.angle(), 1e-9);
}

TEST(VmcFrames, HipsCarryTheHeadingAndTheRoot) {
  // Facing east with the default forward (north = +Z): the avatar turns to +X, +90 deg about Unity y.
  const VmcFrame east = frameOf(posedSnapshot({}, 0.0));
  expectUnityRotation(boneNamed(east, "Hips").rotation, 0.0, kHalfSqrt2, 0.0, kHalfSqrt2, "Hips east");
  EXPECT_LT(boneNamed(east, "Spine").rotation.angle(), 1e-9);
  // With east as the configured forward, the same performer faces +Z.
  VmcFrameParams forward_east;
  forward_east.forward_heading_rad = 0.0;
  EXPECT_LT(boneNamed(frameOf(posedSnapshot({}, 0.0), forward_east), "Hips").rotation.angle(), 1e-9);
  // The root is the world origin, unrotated.
  EXPECT_EQ(east.root_position, Vec3::Zero());
  EXPECT_LT(east.root_rotation.angle(), 1e-12);
}

TEST(VmcFrames, UnityForwardKinematicsOfTheSentBonesLandsOnOurJoints) {
  // Random pose: chaining the sent local transforms the way Unity does (p = p_parent + R_parent * local_p,
  // R = R_parent * local_R) from Hips must put every bone on our world joint (in Unity coordinates).
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> angle(-0.8, 0.8);
  std::map<NodeId, Quat> local;
  for (const NodeId node : body::nodesInTreeOrder()) {
    local[node] = Quat::exp(Vec3(angle(rng), angle(rng), angle(rng)));
  }
  const double heading_deg = 37.0;
  const Snapshot snapshot = posedSnapshot(local, heading_deg, Vec3(1.5, 2.5, 0.9));
  const VmcFrame frame = frameOf(snapshot);

  // Unity parent of each bone, by name (the HumanBodyBones hierarchy).
  const std::map<std::string_view, std::string_view> parent_of{
      {"Spine", "Hips"}, {"Chest", "Spine"}, {"Neck", "Chest"}, {"Head", "Neck"}};
  std::map<std::string, std::pair<Vec3, Quat>> world;  // name -> (position, rotation), Unity
  const auto parentName = [&](std::string_view name) -> std::string {
    const std::string n(name);
    if (auto it = parent_of.find(name); it != parent_of.end()) return std::string(it->second);
    const std::string side = n.rfind("Left", 0) == 0 ? "Left" : "Right";
    const std::string part = n.substr(side.size());
    if (part == "Shoulder") return "Chest";
    if (part == "UpperArm") return side + "Shoulder";
    if (part == "LowerArm") return side + "UpperArm";
    if (part == "Hand") return side + "LowerArm";
    if (part == "UpperLeg") return "Hips";
    if (part == "LowerLeg") return side + "UpperLeg";
    if (part == "Foot") return side + "LowerLeg";
    for (const char* finger : {"Thumb", "Index", "Middle", "Ring", "Little"}) {
      const std::string f = finger;
      if (part == f + "Proximal") return side + "Hand";
      if (part == f + "Intermediate") return side + f + "Proximal";
      if (part == f + "Distal") return side + f + "Intermediate";
    }
    ADD_FAILURE() << "unexpected bone " << n;
    return "Hips";
  };
  for (const VmcBone& bone : frame.bones) {
    if (bone.name == "Hips") {
      world[std::string(bone.name)] = {bone.position, bone.rotation};
      continue;
    }
    const auto it = world.find(parentName(bone.name));
    ASSERT_NE(it, world.end()) << bone.name << " comes before its parent";
    const auto& [p_parent, q_parent] = it->second;
    world[std::string(bone.name)] = {p_parent + q_parent * bone.position, q_parent * bone.rotation};
  }

  const double heading = 0.5 * kPi;
  const auto expectAt = [&](const char* name, NodeId node) {
    expectNear(world.at(name).first, unityFromWorld(snapshot.segments[index(node)].joint_m, heading), 1e-9, name);
    // The bone's world rotation is the segment's, seen in Unity axes.
    const Quat expected =
        unityFromSegment(Quat::fromAxisAngle(Vec3::UnitZ(), -heading) * snapshot.segments[index(node)].q_world_segment);
    EXPECT_LT(world.at(name).second.angleTo(expected), 1e-9) << name;
  };
  expectAt("Hips", NodeId::Pelvis);
  expectAt("Spine", NodeId::Chest);
  expectAt("Neck", NodeId::Head);
  expectAt("LeftShoulder", NodeId::LeftShoulder);
  expectAt("LeftHand", NodeId::LeftHand);
  expectAt("RightLowerArm", NodeId::RightForearm);
  expectAt("LeftFoot", NodeId::LeftFoot);
  expectAt("RightFoot", NodeId::RightFoot);
  expectAt("LeftThumbDistal", NodeId::LeftThumbDistal);
  expectAt("RightLittleDistal", NodeId::RightLittleDistal);
  expectAt("RightIndexIntermediate", NodeId::RightIndexMiddle);
  EXPECT_EQ(world.size(), kVmcBoneCount);
}

TEST(VmcFrames, BonesOfUndrivenSegmentsAreMarked) {
  // An upper-body suit whose right arm lost its sensors, and a left glove without sensors placed by a tracker.
  body::NodeMask fitted = body::allNodesMask();
  for (const NodeId n : {NodeId::LeftThigh, NodeId::LeftShank, NodeId::LeftFoot, NodeId::RightThigh, NodeId::RightShank,
                         NodeId::RightFoot, NodeId::RightUpperArm, NodeId::RightForearm}) {
    fitted.reset(index(n));
  }
  fitted &= ~body::gloveNodesMask(body::Side::Left);
  Snapshot snapshot = withOnlyDriven(posedSnapshot({}), fitted);
  snapshot.segments[index(NodeId::LeftHand)].flags |= kSegmentTracked | kSegmentPlaced;
  VmcFrameParams params;
  EXPECT_EQ(params.undriven, VmcUndriven::Send);
  const VmcFrame sent = frameOf(snapshot, params);
  EXPECT_FALSE(sent.omit_undriven);
  for (const char* name : {"Hips", "Spine", "Chest", "Neck", "Head", "RightShoulder", "RightHand", "LeftHand"}) {
    EXPECT_TRUE(boneNamed(sent, name).driven) << name;
  }
  for (const char* name : {"LeftUpperLeg", "RightFoot", "RightUpperArm", "RightLowerArm", "LeftIndexDistal",
                           "LeftThumbProximal"}) {
    EXPECT_FALSE(boneNamed(sent, name).driven) << name;
  }
  params.undriven = VmcUndriven::Omit;
  const VmcFrame omitted = frameOf(snapshot, params);
  EXPECT_TRUE(omitted.omit_undriven);
  // The marks do not change the values: the same bones, positions and rotations either way.
  for (std::size_t i = 0; i < kVmcBoneCount; ++i) {
    EXPECT_EQ(omitted.bones[i].driven, sent.bones[i].driven);
    EXPECT_EQ(omitted.bones[i].position, sent.bones[i].position);
  }

  ASSERT_TRUE(parseVmcUndriven("send"));
  EXPECT_EQ(*parseVmcUndriven("omit"), VmcUndriven::Omit);
  auto bad = parseVmcUndriven("hide");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("'hide' is not one of send, omit"), std::string::npos) << bad.error().message;
}

TEST(VmcFrames, StatusFollowsTheSnapshot) {
  Snapshot snapshot;  // nothing solved yet
  VmcFrame frame = frameOf(snapshot);
  EXPECT_EQ(frame.loaded, 0);
  EXPECT_EQ(frame.tracking, 0);
  EXPECT_EQ(frame.calibration_state, 0);
  snapshot.frame_index = 1;
  snapshot.hardware.phase = LinkPhase::Replay;
  snapshot.calibration.step = CalibrationStep::TPose;
  snapshot.calibration.phase = CalibrationPhase::Running;
  frame = frameOf(snapshot);
  EXPECT_EQ(frame.loaded, 1);
  EXPECT_EQ(frame.tracking, 1);
  EXPECT_EQ(frame.calibration_state, 2);
  snapshot.calibration.phase = CalibrationPhase::Done;
  snapshot.calibration.aligned = 1;
  snapshot.hardware.phase = LinkPhase::Reconnecting;
  frame = frameOf(snapshot);
  EXPECT_EQ(frame.calibration_state, 3);
  EXPECT_EQ(frame.tracking, 0);
}

}  // namespace
}  // namespace imucap::runtime
