#include "driver_source.hpp"

namespace imucap::suitd {

protocol::NodeHealth wireHealth(icm20948::HealthState state) {
  using icm20948::HealthState;
  switch (state) {
    case HealthState::Ok: return protocol::NodeHealth::Ok;
    case HealthState::OutOfRange: return protocol::NodeHealth::Saturated;
    case HealthState::Missing: return protocol::NodeHealth::NotResponding;
    case HealthState::MagLost:
    case HealthState::BusErrors:
    case HealthState::Stuck:
    case HealthState::ConfigFailed: break;
  }
  return protocol::NodeHealth::Fault;
}

DriverFrameSource::DriverFrameSource(SensorBackend& backend, Logger log) : backend_(backend), log_(std::move(log)) {
  health_.fill(protocol::NodeHealth::NotFitted);
  for (const SensorSlot& slot : backend_.sensors()) {
    sensor_health_[slot.channel] = slot.driver->health();
    health_[slot.channel] = wireHealth(slot.driver->health().state);
  }
}

void DriverFrameSource::restart() {}

void DriverFrameSource::build(std::uint64_t device_time_us, std::uint64_t present_mask, double,
                              protocol::DataFrame& frame) {
  backend_.beginFrame(device_time_us);
  frame.device_time_us = device_time_us;
  frame.presence_mask = 0;
  frame.mag_new_mask = 0;
  frame.nodes.fill(protocol::NodeSample{});
  for (SensorSlot& slot : backend_.sensors()) {
    const std::uint64_t bit = std::uint64_t{1} << slot.channel;
    const icm20948::Health& h = slot.driver->sample(sample_);
    if (!(h == sensor_health_[slot.channel])) {  // read on this thread, the one that writes it
      const bool worse = h.state != icm20948::HealthState::Ok;
      if (worse) {
        log_.warn("channel {} ({}): {}", slot.channel, slot.source, icm20948::describe(h));
      } else {
        log_.info("channel {} ({}): healthy again", slot.channel, slot.source);
      }
      const std::lock_guard<std::mutex> lock(health_mutex_);
      sensor_health_[slot.channel] = h;
      health_[slot.channel] = wireHealth(h.state);
    }
    if (h.state == icm20948::HealthState::OutOfRange) saturated_ |= bit;
    if ((present_mask & bit) == 0 || !sample_.valid) continue;
    protocol::NodeSample& n = frame.nodes[slot.channel];
    n.acc = sample_.raw.acc;
    n.gyr = sample_.raw.gyr;
    n.temperature = sample_.raw.temperature;
    if (sample_.mag_valid && sample_.mag_new) {
      last_mag_[slot.channel] = sample_.raw.mag;
      frame.mag_new_mask |= bit;
    }
    n.mag = last_mag_[slot.channel];
    frame.presence_mask |= bit;
  }
  ++frames_;
}

std::uint64_t DriverFrameSource::takeSaturatedMask() {
  const std::uint64_t mask = saturated_;
  saturated_ = 0;
  return mask;
}

}  // namespace imucap::suitd
