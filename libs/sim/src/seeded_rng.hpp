#pragma once
// Every random stream of the simulated suit is an std::mt19937_64 seeded from the suit's seed, a stream tag and a
// channel, so that runs with the same seed draw the same numbers and streams stay independent of each other.

#include <cstdint>
#include <random>

namespace imucap::sim {

enum class RngStream : std::uint32_t { Motion = 1, Sensor = 2, Faults = 3, Status = 4, Mounting = 5 };

inline std::mt19937_64 makeRng(std::uint64_t seed, RngStream stream, std::uint64_t channel = 0) {
  std::seed_seq seq{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32),
                    static_cast<std::uint32_t>(stream), static_cast<std::uint32_t>(channel),
                    static_cast<std::uint32_t>(channel >> 32)};
  return std::mt19937_64(seq);
}

}  // namespace imucap::sim
