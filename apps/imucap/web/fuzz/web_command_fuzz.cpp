// The bytes a viewer's connection hands the server, as the server takes them: a WebSocket text message (a
// command), the HTTP request target, the Host and Origin headers. Nothing may crash or throw; every message gets
// one reply that is a JSON object carrying its id; a file name from a command either stays inside the folder or is
// refused; a request target either resolves below the web folder or gets an error status.

#include "session_backend.hpp"
#include "web_server.hpp"

#include <nlohmann/json.hpp>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>

namespace {

namespace fs = std::filesystem;
using imucap::web::HostPolicy;

struct Fixture {
  fs::path root = fs::weakly_canonical(fs::temp_directory_path());
  fs::path folder = root / "imucap-web-fuzz-recordings";
  HostPolicy policy = *HostPolicy::create(8080, "127.0.0.1", {"studio.example:9000"});
};

bool inside(const fs::path& folder, const fs::path& file) { return file.parent_path() == folder; }

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const Fixture fx;
  const std::string text(reinterpret_cast<const char*>(data), size);

  const imucap::web::ViewerCommand command = imucap::web::parseViewerCommand(text);
  const imucap::Result<nlohmann::json> result =
      command.error ? imucap::Result<nlohmann::json>(*command.error) : imucap::Result<nlohmann::json>(command.request);
  const nlohmann::json reply = nlohmann::json::parse(imucap::web::commandReply(command.id, result), nullptr, false);
  if (reply.is_discarded() || !reply.is_object() || reply.value("type", "") != "reply") __builtin_trap();
  if (!command.error && reply["id"] != command.id) __builtin_trap();
  if (!command.error) {
    for (const char* key : {"path", "recording", "out"}) {
      if (!command.request.contains(key) || !command.request[key].is_string()) continue;
      const auto file = imucap::web::fileInFolder(fx.folder, command.request[key].get<std::string>(), ".imucap");
      if (file && !inside(fx.folder, *file)) __builtin_trap();
    }
  }

  const imucap::web::StaticPath path = imucap::web::resolveStaticPath(fx.root, text);
  if (path.status == 200) {
    const fs::path resolved = fs::weakly_canonical(path.file);
    const auto [end, ignored] = std::mismatch(fx.root.begin(), fx.root.end(), resolved.begin(), resolved.end());
    if (end != fx.root.end()) __builtin_trap();  // served from outside the web folder
  }
  (void)fx.policy.allowsHost(text, "127.0.0.1");
  (void)fx.policy.allowsOrigin(text, "");
  return 0;
}
