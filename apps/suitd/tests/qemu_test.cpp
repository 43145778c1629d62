// The armhf daemon (the Zynq's Cortex-A9 build) under qemu-arm: it streams to the host library over loopback with
// no frame lost, and an injected chip fault shows on that node only (IMUCAP_SUITD_QEMU_TEST).
#include "stream_check.hpp"

namespace imucap::suitd {
namespace {

TEST(SuitdQemu, TheArmhfDaemonStreamsAndAChipFaultShowsOnItsNodeOnly) {
  testing::checkDaemonBinary(IMUCAP_QEMU_ARM, IMUCAP_SUITD_ARMHF, "suitd_qemu");
}

}  // namespace
}  // namespace imucap::suitd
