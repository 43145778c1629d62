#include "imucap/interact/temporal.hpp"

namespace imucap::interact {

int GestureFilter::update(const Classification& c, double t_s) {
  int effective = c.index;
  const int held = state_.stable;
  if (held >= 0 && static_cast<std::size_t>(held) < c.normalised.size() &&
      c.normalised[static_cast<std::size_t>(held)] < params_.release_ratio) {
    effective = held;  // hysteresis: keep the held gesture until it is clearly left
  }
  if (effective >= 0 && effective != held && c.normalised[static_cast<std::size_t>(effective)] >= params_.enter_ratio) {
    effective = held;  // a new gesture must be clearly inside its threshold to start
  }
  if (effective == state_.stable) {
    state_.has_candidate = false;
    return state_.stable;
  }
  if (!state_.has_candidate || state_.candidate != effective) {
    state_.has_candidate = true;
    state_.candidate = effective;
    state_.candidate_since_s = t_s;
  }
  if (t_s - state_.candidate_since_s >= params_.hold_s - 1e-9) {
    state_.stable = effective;
    state_.has_candidate = false;
  }
  return state_.stable;
}

}  // namespace imucap::interact
