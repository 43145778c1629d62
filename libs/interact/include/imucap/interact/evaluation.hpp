#pragma once
// Evaluation on simulated hands: accuracy and confusion on a held-out population, the delay from gesture onset to
// a stable label and flicker while held, and the cup scenario (reach, grab, carry, release).

#include "imucap/interact/classifier.hpp"
#include "imucap/interact/interaction.hpp"
#include "imucap/interact/population.hpp"

#include <array>
#include <string>
#include <vector>

namespace imucap::interact {

/// Labelled features of a simulated population (labels: open, grab, pinch, point, none).
std::vector<LabelledFeatures> labelledFeatures(const std::vector<HandSample>& samples);
/// Trains both classifiers on a simulated population (the default templates: trainingPopulation()).
Result<GestureModel> trainFromPopulation(const PopulationSpec& spec, const TrainParams& params = {});

inline constexpr std::array<std::string_view, 5> kEvalLabels{"open", "grab", "pinch", "point", "none"};

struct MethodReport {
  std::string method;
  double accuracy = 0.0;
  std::array<std::array<std::size_t, 5>, 5> confusion{};  ///< [truth][predicted] in kEvalLabels order
};

struct TemporalReport {
  std::size_t transitions = 0;
  std::size_t late = 0;          ///< stable label later than 100 ms after onset
  std::size_t never_stable = 0;  ///< held shapes whose stable label was wrong (misclassified, not late)
  std::size_t flickers = 0;      ///< stable-label changes while a gesture is held (after onset + 100 ms)
  double onset_mean_s = 0.0;     ///< delay from onset (the hand reaches the shape) to the stable label, >= 0
  double onset_p95_s = 0.0;
  double onset_max_s = 0.0;
};

struct CupReport {
  bool grabbed = false;
  bool released = false;
  bool untagged_never_grabbed = true;
  Vec3 final_m = Vec3::Zero();
  Vec3 truth_m = Vec3::Zero();
  double error_m = 0.0;
  double release_speed_m_s = 0.0;
};

struct EvalSpec {
  PopulationSpec held_out = heldOutPopulation();
  std::size_t temporal_persons = 12;
  double frame_rate_hz = 100.0;
  double frame_noise_rad = 0.035;  ///< per-frame noise on every joint angle (2 deg)
  GestureFilterParams filter{};
};

struct GestureEvalReport {
  std::size_t samples = 0;
  std::string default_method;
  MethodReport template_method;
  MethodReport gaussian_method;
  TemporalReport temporal;
  CupReport cup;
  std::string toJson() const;
  std::string toText() const;
};

MethodReport evaluateClassifier(const GestureClassifier& c, const std::vector<LabelledFeatures>& samples);
TemporalReport evaluateTemporal(const GestureModel& model, const EvalSpec& spec);
CupReport runCupScenario(const GestureModel& model, const EvalSpec& spec);
GestureEvalReport evaluateGestures(const GestureModel& model, const EvalSpec& spec = {});

}  // namespace imucap::interact
