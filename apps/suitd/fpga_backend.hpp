#pragma once
// The FPGA backend: the capture core (hw/capture) through its register window. The core clocks every sensor at
// once (shared SCLK, CS_N, MOSI; one MISO lane each) and keeps the newest burst of every lane in its front buffer.
// Each lane has a driver over a LaneBus:
//   - a sample burst (0xAD + 23 bytes) is served from the front buffer that beginFrame() read (one SEQ-checked
//     read of every mapped lane per frame); nothing goes on the bus;
//   - every other transaction goes through the command path (CMD_WDATA, CMD, wait for CMD_BUSY to clear), and a
//     read's bytes come from the lane's slot of the command area.
// Because MOSI is shared, a write reaches every chip. open() therefore runs the first lane's init with its
// DEVICE_RESET (which resets all chips), then every other lane's init without it: the writes after the reset are
// idempotent, so the chips end as the first init left them, and every lane's read-backs are checked on that lane.
// A lane that is re-initialised later (a chip that came back) never resets the others: its DEVICE_RESET is not
// sent (a chip that comes back after losing power is at its reset values anyway), and while its setup selects
// another register bank the core's sampling and identity check are paused (the bursts read bank 0).

#include "backend.hpp"
#include "capture_map.hpp"
#include "config.hpp"

#include <array>
#include <memory>
#include <vector>

namespace imucap::suitd {

class FpgaBackend final : public SensorBackend {
 public:
  /// `window`: the UIO mapping (or a test's fake). `real_waits`: the drivers' waits sleep (off for a fake core,
  /// whose commands complete at once).
  FpgaBackend(const DaemonConfig& config, std::unique_ptr<capture::RegisterWindow> window, bool real_waits = true);
  ~FpgaBackend() override;

  Status open(const Logger& log) override;
  void beginFrame(std::uint64_t device_time_us) override;
  std::span<SensorSlot> sensors() override { return slots_; }

  /// SEQ of the burst beginFrame() last read; PRESENT, ERR, STUCK masks read with it (bit = lane).
  std::uint32_t lastSequence() const { return seq_; }
  std::uint64_t presentLanes() const { return present_; }

  // For the lane buses (one per lane; all on the daemon's thread).
  Status command(std::uint8_t lane, std::span<const std::uint8_t> tx, std::span<std::uint8_t> rx);
  void sampleBytes(std::uint8_t lane, std::span<std::uint8_t> out) const;
  bool resetsAllowed() const { return resets_allowed_; }
  bool realWaits() const { return real_waits_; }

 private:
  class LaneBus;
  Status waitCommand();
  void pauseSampling(bool pause);

  const DaemonConfig& config_;
  std::unique_ptr<capture::RegisterWindow> window_;
  bool real_waits_ = true;
  std::vector<std::unique_ptr<LaneBus>> buses_;
  std::vector<std::unique_ptr<icm20948::Icm20948>> drivers_;
  std::vector<SensorSlot> slots_;
  std::array<std::array<std::uint8_t, capture::kLaneSlot>, 64> front_{};  ///< per lane, the last front buffer read
  std::uint32_t seq_ = 0;
  std::uint64_t present_ = 0;
  bool resets_allowed_ = true;
  bool sampling_ = false;  ///< CTRL.SAMPLE_EN as the daemon set it (after open)
  bool paused_ = false;
  int bank_ = 0;           ///< the register bank the chips have selected (the writes are shared)
};

}  // namespace imucap::suitd
