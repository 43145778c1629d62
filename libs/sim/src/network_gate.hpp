#pragma once
// The suit's side of an injected network cut (FaultParams::cuts): while `cut` is set nothing leaves the suit (data,
// control messages, announces) and nothing that arrives is acted on, as when the Wi-Fi link is gone. Suit thread
// only.

namespace imucap::sim {

struct NetworkGate {
  bool cut = false;
};

}  // namespace imucap::sim
