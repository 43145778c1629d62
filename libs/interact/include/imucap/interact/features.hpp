#pragma once
// Hand features for gesture recognition. All of them are distances divided by the hand size, or angles, so they
// do not depend on the frame the joints are given in, nor on the hand's size.

#include "imucap/interact/hand.hpp"

#include <array>
#include <string_view>

namespace imucap::interact {

/// Number of the original distance features (indices 0..9 of HandFeatures::value).
inline constexpr std::size_t kDistanceFeatureCount = 10;
/// All features: the ten distances, the thumb-tip to index-tip distance and five finger flexion sums.
inline constexpr std::size_t kFeatureCount = 16;

/// value[0..4]: fingertip to the finger's root (thumb: CMC joint; others: knuckle), thumb..little, / hand size;
/// value[5..9]: fingertip to the palm centre, thumb..little, / hand size;
/// value[10]: thumb tip to index tip / hand size;
/// value[11..15]: each finger's flexion, the sum of the angles between successive bones (fingers: the palm axis
/// wrist->middle knuckle, then proximal, middle, distal; thumb: metacarpal, proximal, distal), divided by pi.
struct HandFeatures {
  std::array<double, kFeatureCount> value{};
  double hand_size_m = 0.0;
};

HandFeatures computeFeatures(const HandJoints& hand);
/// Short names of the features ("tip_root_thumb", ..., "flex_little"), for files and reports.
std::string_view featureName(std::size_t i);

}  // namespace imucap::interact
