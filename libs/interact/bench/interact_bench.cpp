// One frame of recognition and collision queries for two hands against 1000 objects: uniform grid vs brute force.
#include "imucap/interact/classifier.hpp"
#include "imucap/interact/collision.hpp"
#include "imucap/interact/population.hpp"

#include <benchmark/benchmark.h>

namespace {
using namespace imucap;
using namespace imucap::interact;

struct World {
  std::vector<SphereSet> shapes{sphereSetFromSphere(0.05), sphereSetFromBox(Vec3(0.06, 0.04, 0.03)),
                                sphereSetFromCapsule(0.02, 0.06), sphereSetFromCylinder(0.04, 0.05)};
  std::vector<PlacedShape> objects;
  UniformGrid grid{0.25};
  std::array<HandJoints, 2> hands;
  GestureModel model = *defaultGestureModel();
  World() {
    Rng rng(1);
    for (std::uint32_t i = 0; i < 1000; ++i) {
      PlacedShape p{&shapes[i % shapes.size()], Vec3(rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(0, 2)),
                    randomRotation(rng)};
      objects.push_back(p);
      grid.insert(i, {p.position_m + p.q_world_object * p.shape->bounds.centre_m, p.shape->bounds.radius_m});
    }
    const HandPerson person = samplePerson(2);
    const auto skel = skeletonOf(person);
    hands[0] = poseHand(skel, Side::Left, gestureAngles(skel, person, SimGesture::Grab, 1), Quat(), Vec3(0.1, 0.2, 1));
    hands[1] = poseHand(skel, Side::Right, gestureAngles(skel, person, SimGesture::Open, 2), Quat(), Vec3(0.3, -0.2, 1));
  }
};

void frame(benchmark::State& state, bool use_grid) {
  World w;
  std::size_t contacts = 0;
  for (auto _ : state) {
    for (const auto& h : w.hands) {
      const auto c = w.model.active().classify(computeFeatures(h));
      benchmark::DoNotOptimize(c.index);
      contacts += handContacts(handColliders(h), w.objects, use_grid ? &w.grid : nullptr).size();
    }
  }
  benchmark::DoNotOptimize(contacts);
}

void BM_FrameGrid(benchmark::State& s) { frame(s, true); }
void BM_FrameBruteForce(benchmark::State& s) { frame(s, false); }
BENCHMARK(BM_FrameGrid);
BENCHMARK(BM_FrameBruteForce);

}  // namespace
