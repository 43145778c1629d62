#pragma once
// The live status line and the end-of-session summary shared by `imucap run` and `imucap demo`.

#include "app_context.hpp"

#include "imucap/link/suit_link.hpp"

namespace imucap::app {

/// "1.2.3"
std::string firmwareText(const protocol::FirmwareVersion& f);

struct LiveOptions {
  double duration_s = 0.0;  ///< 0: until Ctrl-C
  bool json = false;        ///< print the summary as one JSON object on stdout at the end
  const char* command = "imucap run";
};

/// Shows the status line while `suit_link` streams (refreshed 4 times a second on a terminal, once a second
/// otherwise), until the duration ends, Ctrl-C, or the session fails; then stops the link and prints the summary.
/// Returns the exit code.
int streamLive(AppContext& ctx, link::SuitLink& suit_link, const LiveOptions& options);

/// Calls link.stop() when Ctrl-C arrives while start() is still searching.
class StopOnSignal {
 public:
  StopOnSignal(AppContext& ctx, link::SuitLink& suit_link);
  ~StopOnSignal();
  StopOnSignal(const StopOnSignal&) = delete;
  StopOnSignal& operator=(const StopOnSignal&) = delete;

 private:
  std::atomic<bool> done_{false};
  std::thread thread_;
};

}  // namespace imucap::app
