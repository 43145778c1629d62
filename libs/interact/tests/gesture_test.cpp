#include "imucap/interact/classifier.hpp"
#include "imucap/interact/evaluation.hpp"
#include "imucap/interact/population.hpp"
#include "imucap/interact/temporal.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace imucap::interact {
namespace {

GestureModel model() {
  auto r = defaultGestureModel();
  EXPECT_TRUE(r) << r.error().describe();
  return r ? *r : GestureModel{};
}

HandJoints flatHand() {
  HandJoints h;
  h.side = Side::Right;
  h.wrist_m = Vec3(0, 0, 0);
  const std::array<double, 4> y{0.02, 0.0, -0.02, -0.04};
  for (std::size_t f = 1; f < 5; ++f)
    for (std::size_t k = 0; k < 4; ++k) h.point_m[f][k] = Vec3(0.1 + 0.03 * static_cast<double>(k), y[f - 1], 0);
  h.point_m[0] = {Vec3(0.02, 0.03, 0), Vec3(0.05, 0.05, 0), Vec3(0.08, 0.06, 0), Vec3(0.10, 0.07, 0)};
  return h;
}

TEST(Features, HandComputedPose) {
  HandJoints h = flatHand();
  // Index bent 90 deg at the PIP joint: the last two bones point straight down (towards the palm: -z for this
  // right hand).
  h.point_m[1][2] = Vec3(0.13, 0.02, -0.03);
  h.point_m[1][3] = Vec3(0.13, 0.02, -0.06);
  // Ring bent 45 deg at the knuckle, straight after it.
  const double c = 0.03 * std::sqrt(0.5);
  h.point_m[3][1] = h.point_m[3][0] + Vec3(c, 0, -c);
  h.point_m[3][2] = h.point_m[3][1] + Vec3(c, 0, -c);
  h.point_m[3][3] = h.point_m[3][2] + Vec3(c, 0, -c);
  // Little finger spread 0.2 rad away from the ring finger in the palm plane.
  const Vec3 away(std::cos(0.2), -std::sin(0.2), 0.0);
  for (std::size_t k = 1; k < 4; ++k) h.point_m[4][k] = h.point_m[4][0] + 0.03 * static_cast<double>(k) * away;
  const HandFeatures f = computeFeatures(h);
  EXPECT_NEAR(f.hand_size_m, 0.19, 1e-12);
  EXPECT_NEAR(f.finger_length_m, 0.09, 1e-12);
  EXPECT_NEAR(f.value[0], 0.5, 1e-9);   // index: one right angle at the PIP / pi
  EXPECT_NEAR(f.value[1], 0.0, 1e-9);   // straight middle finger
  EXPECT_NEAR(f.value[2], 0.0, 1e-9);   // the ring finger is straight after its knuckle
  EXPECT_NEAR(f.value[4], 0.0, 1e-9);   // the index knuckle is straight
  EXPECT_NEAR(f.value[6], 0.25, 1e-9);  // ring: 45 deg at the knuckle, towards the palm
  EXPECT_NEAR(f.value[9], (Vec3(0.10, 0.07, 0) - Vec3(0.13, 0.02, -0.06)).norm() / 0.09, 1e-12);
  EXPECT_NEAR(f.value[13], (Vec3(0.10, 0.07, 0) - Vec3(0.1, 0.02, 0)).norm() / 0.09, 1e-12);
  EXPECT_NEAR(f.value[14], 0.0, 1e-9);        // index and middle side by side
  EXPECT_NEAR(f.value[16], 0.2 / kPi, 1e-9);  // ring and little
  EXPECT_NEAR(f.distance[2], 0.09 / 0.19, 1e-12);  // the template method's middle tip to knuckle
  // The same pose turned, moved, scaled, and with the wrist and the thumb's base where another tracker puts them
  // (the wrist further up the forearm, the thumb's CMC joint elsewhere) gives the same features.
  HandJoints moved = h;
  const Quat q = Quat::fromAxisAngle(Vec3(1, 2, 3), 1.1);
  const Vec3 shift(1, 2, 3);
  auto place = [&](const Vec3& p) -> Vec3 {
    const Vec3 scaled = 1.3 * p;
    return q * scaled + shift;
  };
  const Vec3 wrist_up_the_arm(-0.02, 0.0, 0.0);
  const Vec3 other_thumb_base(-0.005, 0.024, -0.01);
  moved.wrist_m = place(wrist_up_the_arm);
  for (std::size_t fi = 0; fi < 5; ++fi)
    for (std::size_t k = 0; k < 4; ++k) moved.point_m[fi][k] = place(h.point_m[fi][k]);
  moved.point_m[0][0] = place(other_thumb_base);
  const HandFeatures g = computeFeatures(moved);
  for (std::size_t i = 0; i < kFeatureCount; ++i) EXPECT_NEAR(g.value[i], f.value[i], 1e-7) << featureName(i);
}

TEST(Classifier, BothMethodsOnClearPoses) {
  std::size_t right_template = 0, right_gauss = 0, n = 0;
  for (std::uint64_t seed = 5000; seed < 5005; ++seed) {
    const HandPerson person = samplePerson(seed);
    const auto skel = skeletonOf(person);
    for (const auto g : {SimGesture::Open, SimGesture::Grab, SimGesture::Pinch, SimGesture::Point}) {
      const auto f = computeFeatures(poseHand(skel, Side::Left, gestureAngles(skel, person, g, seed, 0.0),
                                              Quat(), Vec3(0, 0, 1)));
      right_template += model().template_classifier.label(model().template_classifier.classify(f).index) == labelOf(g);
      right_gauss += model().gaussian.label(model().gaussian.classify(f).index) == labelOf(g);
      ++n;
    }
  }
  EXPECT_EQ(right_gauss, n);
  EXPECT_GE(static_cast<double>(right_template), 0.7 * static_cast<double>(n));  // the weaker baseline
}

TEST(Classifier, HeldOutAccuracyAtLeast97Percent) {
#ifdef IMUCAP_SLOW_BUILD
  GTEST_SKIP() << "a training on the simulated population takes a minute or more in the -O0 sanitizer build; the optimised builds run it";
#endif
  const auto test = labelledFeatures(samplePopulation(heldOutPopulation()));
  const MethodReport g = evaluateClassifier(model().gaussian, test);
  const MethodReport t = evaluateClassifier(model().template_classifier, test);
  EXPECT_GE(g.accuracy, 0.99);
  EXPECT_GT(g.accuracy, t.accuracy);  // the better classifier is the default
  EXPECT_EQ(model().default_method, ClassifierMethod::Gaussian);
  for (std::size_t k = 0; k < 5; ++k) EXPECT_GT(g.confusion[k][k], 0U) << kEvalLabels[k];
}

TEST(Classifier, UserGestureCanBeAdded) {
  PopulationSpec spec = trainingPopulation();
  spec.persons = 12;
  auto samples = samplePopulation(spec);
  std::vector<LabelledFeatures> train;
  for (const auto& s : samples)
    train.push_back({s.gesture == SimGesture::Peace ? "peace" : std::string(labelOf(s.gesture)), computeFeatures(s.hand)});
  auto m = trainModel(train);
  ASSERT_TRUE(m) << m.error().describe();
  ASSERT_GE(m->gaussian.indexOf("peace"), 0);
  const HandPerson person = samplePerson(777);
  const auto skel = skeletonOf(person);
  const auto f = computeFeatures(poseHand(skel, Side::Right, gestureAngles(skel, person, SimGesture::Peace, 1),
                                          Quat(), Vec3::Zero()));
  EXPECT_EQ(m->gaussian.label(m->gaussian.classify(f).index), "peace");
  auto again = GestureModel::fromJson(m->toJson());
  ASSERT_TRUE(again) << again.error().describe();
  EXPECT_EQ(again->gaussian.label(again->gaussian.classify(f).index), "peace");
}

TEST(Classifier, TemplateFileErrors) {
  EXPECT_NE(GestureModel::fromJson("{").error().message.find("not valid JSON"), std::string::npos);
  EXPECT_NE(GestureModel::fromJson("{\"format\": \"x\"}").error().message.find("format"), std::string::npos);
  std::string text = model().toJson();
  text.replace(text.find("\"threshold\""), 11, "\"thresh\"");
  EXPECT_NE(GestureModel::fromJson(text).error().message.find("threshold"), std::string::npos);
  std::vector<LabelledFeatures> few{{"grab", {}}, {"grab", {}}};
  EXPECT_NE(trainModel(few).error().message.find("at least"), std::string::npos);
  // Version 1 files hold templates of the earlier features.
  std::string v1 = model().toJson();
  v1.replace(v1.find("\"version\": 2"), 12, "\"version\": 1");
  EXPECT_NE(GestureModel::fromJson(v1).error().message.find("train them again"), std::string::npos);
}

TEST(Temporal, StableWithin100msAndNoFlickerUnderNoise) {
  EvalSpec spec;
  spec.temporal_persons = 6;
  const TemporalReport r = evaluateTemporal(model(), spec);
  EXPECT_EQ(r.transitions, 6U * 12U);
  EXPECT_EQ(r.late, 0U) << "p95 " << r.onset_p95_s << " max " << r.onset_max_s;
  EXPECT_EQ(r.flickers, 0U);
  EXPECT_LE(r.never_stable, 2U);  // misclassified held shapes (the held-out accuracy bounds these)
  EXPECT_LE(r.onset_max_s, 0.1);
}

TEST(Temporal, HoldTimeAndHysteresis) {
  GestureFilter filter(GestureFilterParams{0.04, 0.9, 1.35});
  Classification grab{0, 0.5, {0.5, 3.0}};
  Classification none_near{-1, 1.2, {1.2, 3.0}};  // just outside grab's threshold
  Classification none_far{-1, 2.0, {2.0, 3.0}};
  EXPECT_EQ(filter.update(grab, 0.00), -1);
  EXPECT_EQ(filter.update(grab, 0.02), -1);
  EXPECT_EQ(filter.update(grab, 0.04), 0);       // after the hold time
  EXPECT_EQ(filter.update(none_near, 0.06), 0);  // hysteresis keeps it
  EXPECT_EQ(filter.update(none_far, 0.08), 0);   // one far frame is not enough
  EXPECT_EQ(filter.update(grab, 0.10), 0);
  EXPECT_EQ(filter.update(none_far, 0.12), 0);
  EXPECT_EQ(filter.update(none_far, 0.16), -1);
  // A held gesture is let go at once when a reject class (index 2: another known shape) is clearly better, even
  // inside the hysteresis band: a thumbs-up after a fist is not kept as grab.
  EXPECT_EQ(filter.update(grab, 0.20), -1);
  EXPECT_EQ(filter.update(grab, 0.24), 0);
  Classification thumbs_up{-1, 0.4, {1.05, 3.0, 0.4}};
  EXPECT_EQ(filter.update(thumbs_up, 0.26), 0);  // the hold time still applies
  EXPECT_EQ(filter.update(thumbs_up, 0.30), -1);
}

TEST(OpenXr, RoundTripInAnyFrame) {
  const HandPerson person = samplePerson(31);
  const auto skel = skeletonOf(person);
  Rng rng(4);
  const HandJoints hand = poseHand(skel, Side::Left, gestureAngles(skel, person, SimGesture::Pinch, 3),
                                   randomRotation(rng), Vec3(3, -2, 1));
  auto parsed = parseOpenXrPoses(formatOpenXrPoses({hand}, {"pinch"}));
  ASSERT_TRUE(parsed) << parsed.error().describe();
  ASSERT_EQ(parsed->hands.size(), 1U);
  EXPECT_EQ(parsed->hands[0].side, Side::Left);
  EXPECT_EQ(parsed->labels[0], "pinch");
  const auto a = computeFeatures(hand), b = computeFeatures(parsed->hands[0]);
  for (std::size_t i = 0; i < kFeatureCount; ++i) EXPECT_NEAR(a.value[i], b.value[i], 1e-9);
  EXPECT_EQ(model().active().label(model().active().classify(b).index), "pinch");
}

TEST(OpenXr, ClearErrors) {
  auto msg = [](std::string_view text) { return parseOpenXrPoses(text).error().message; };
  EXPECT_NE(msg("[{").find("not valid JSON"), std::string::npos);
  EXPECT_NE(msg("{}").find("array"), std::string::npos);
  EXPECT_NE(msg(R"([{"joints": []}])").find("side"), std::string::npos);
  EXPECT_NE(msg(R"([{"side": "up", "joints": []}])").find("'up'"), std::string::npos);
  EXPECT_NE(msg(R"([{"side": "left", "joints": [[0,0,0]]}])").find("has 1 entries"), std::string::npos);
  std::string joints = "[";
  for (int i = 0; i < 26; ++i) joints += i == 5 ? "[0,\"a\",0]," : "[0,0,0],";
  joints.back() = ']';
  EXPECT_NE(msg("[{\"side\": \"right\", \"joints\": " + joints + "}]").find("pose 0: joint 5"), std::string::npos);
  std::string zeros = "[";
  for (int i = 0; i < 26; ++i) zeros += "[0,0,0],";
  zeros.back() = ']';
  EXPECT_NE(msg("[{\"side\": \"right\", \"joints\": " + zeros + "}]").find("no size"), std::string::npos);
}

}  // namespace
}  // namespace imucap::interact
