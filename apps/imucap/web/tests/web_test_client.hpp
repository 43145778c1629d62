#pragma once
// Small blocking HTTP and WebSocket clients for the server tests (Boost.Beast), with receive timeouts so that a
// broken server fails a test instead of hanging it.

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>

#include <sys/socket.h>
#include <sys/time.h>

#include <chrono>
#include <cstdint>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <random>
#include <optional>
#include <string>
#include <vector>

namespace imucap::web::test {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;

/// A new folder in the system's temporary folder, named `prefix` and a random number, holding a stand-in viewer
/// (site/index.html) for a server's --web-dir; the caller removes it.
inline std::filesystem::path makeSiteFolder(const std::string& prefix) {
  std::random_device rd;
  const auto dir = std::filesystem::temp_directory_path() / (prefix + std::to_string(rd()));
  std::filesystem::create_directories(dir / "site");
  std::ofstream(dir / "site" / "index.html") << "<!doctype html>";
  return dir;
}

inline void setReceiveTimeout(tcp::socket& socket, int seconds) {
  timeval tv{seconds, 0};
  ::setsockopt(socket.native_handle(), SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof(tv));
}

struct HttpReply {
  int status = 0;
  std::string content_type;
  std::string body;
};

/// One GET (or HEAD) with the target sent exactly as given (no normalisation), on a fresh connection. `host` is the
/// Host header ("" gives the server's own, 127.0.0.1:PORT).
inline HttpReply httpRequest(std::uint16_t port, const std::string& target, http::verb verb = http::verb::get,
                             const std::string& host = "") {
  net::io_context ioc;
  tcp::socket socket(ioc);
  socket.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
  setReceiveTimeout(socket, 20);
  http::request<http::empty_body> req{verb, target, 11};
  req.set(http::field::host, host.empty() ? "127.0.0.1:" + std::to_string(port) : host);
  req.keep_alive(false);
  beast::error_code ec;
  http::write(socket, req, ec);  // a server that closed at once answers nothing: status 0
  beast::flat_buffer buffer;
  http::response_parser<http::string_body> parser;
  if (verb == http::verb::head) parser.skip(true);
  http::read(socket, buffer, parser, ec);
  HttpReply reply;
  if (!parser.is_header_done() || (ec && ec != http::error::end_of_stream)) return reply;
  const auto& res = parser.get();
  reply.status = static_cast<int>(res.result_int());
  reply.content_type = std::string(res[http::field::content_type]);
  reply.body = res.body();
  return reply;
}

/// A WebSocket upgrade with the given Host and Origin ("" leaves Origin out), written by hand: the status of the
/// server's answer (101 when it became a WebSocket) and its body.
inline HttpReply tryUpgrade(std::uint16_t port, const std::string& host, const std::string& origin) {
  net::io_context ioc;
  tcp::socket socket(ioc);
  socket.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
  setReceiveTimeout(socket, 20);
  http::request<http::empty_body> req{http::verb::get, "/ws", 11};
  req.set(http::field::host, host);
  req.set(http::field::upgrade, "websocket");
  req.set(http::field::connection, "Upgrade");
  req.set(http::field::sec_websocket_key, "dGhlIHNhbXBsZSBub25jZQ==");
  req.set(http::field::sec_websocket_version, "13");
  if (!origin.empty()) req.set(http::field::origin, origin);
  beast::error_code ec;
  http::write(socket, req, ec);
  beast::flat_buffer buffer;
  http::response_parser<http::string_body> parser;
  http::read_header(socket, buffer, parser, ec);
  HttpReply reply;
  if (ec || !parser.is_header_done()) return reply;
  reply.status = static_cast<int>(parser.get().result_int());
  reply.content_type = std::string(parser.get()[http::field::content_type]);
  if (reply.status != 101) {
    http::read(socket, buffer, parser, ec);
    reply.body = parser.get().body();
  }
  return reply;
}

/// A blocking WebSocket client of /ws.
class WsClient {
 public:
  /// `receive_buffer_bytes` > 0 shrinks the socket's receive buffer (a viewer that cannot keep up).
  explicit WsClient(std::uint16_t port, int receive_buffer_bytes = 0) : ws_(ioc_) {
    auto& socket = ws_.next_layer();
    socket.open(tcp::v4());
    if (receive_buffer_bytes > 0) {
      ::setsockopt(socket.native_handle(), SOL_SOCKET, SO_RCVBUF, &receive_buffer_bytes, sizeof(int));
    }
    socket.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
    setReceiveTimeout(socket, 20);
    ws_.handshake("127.0.0.1:" + std::to_string(port), "/ws");
  }

  struct Message {
    bool binary = false;
    std::string data;
  };

  /// The next message, or empty on a timeout or a closed connection.
  std::optional<Message> read() {
    beast::flat_buffer buffer;
    beast::error_code ec;
    ws_.read(buffer, ec);
    if (ec) return std::nullopt;
    return Message{ws_.got_binary(), beast::buffers_to_string(buffer.data())};
  }

  /// The next text message, skipping snapshots: first one that command() passed over, then from the connection.
  /// Empty on a closed connection, or when none came within `within` (snapshots keep coming meanwhile).
  std::optional<std::string> readText(std::chrono::milliseconds within = std::chrono::seconds(20)) {
    if (!passed_over_.empty()) {
      std::string text = std::move(passed_over_.front());
      passed_over_.pop_front();
      return text;
    }
    const auto deadline = std::chrono::steady_clock::now() + within;
    while (std::chrono::steady_clock::now() < deadline) {
      auto m = read();
      if (!m) return std::nullopt;
      if (!m->binary) return m->data;
    }
    return std::nullopt;
  }

  /// Sends a command with the next id and returns its reply, or an empty object when none came within `within`.
  /// The text messages on the way (a description the command caused may come before its reply) are kept for
  /// readText().
  nlohmann::json command(nlohmann::json request, std::chrono::milliseconds within = std::chrono::seconds(20)) {
    request["id"] = ++next_id_;
    sendText(request.dump());
    const auto deadline = std::chrono::steady_clock::now() + within;
    while (std::chrono::steady_clock::now() < deadline) {
      auto m = read();
      if (!m) break;
      if (m->binary) continue;
      auto json = nlohmann::json::parse(m->data, nullptr, false);
      if (json.is_object() && json.value("type", "") == "reply" && json.value("id", -1) == next_id_) return json;
      passed_over_.push_back(std::move(m->data));
    }
    return nlohmann::json::object();
  }

  /// The next binary message (a snapshot), skipping text.
  std::optional<std::string> readBinary() {
    for (int i = 0; i < 1000; ++i) {
      auto m = read();
      if (!m) return std::nullopt;
      if (m->binary) return m->data;
    }
    return std::nullopt;
  }

  void sendText(const std::string& text) {
    ws_.text(true);
    ws_.write(net::buffer(text));
  }

  /// Sends without throwing: false when the connection is gone.
  bool trySendText(const std::string& text) {
    ws_.text(true);
    beast::error_code ec;
    ws_.write(net::buffer(text), ec);
    return !ec;
  }

  /// Reads until the server closes the connection (or `max_messages` went by); the close code it gave, 0 none
  /// (then lastError() says what ended the reads).
  int readUntilClosed(int max_messages = 100000) {
    for (int i = 0; i < max_messages; ++i) {
      beast::flat_buffer buffer;
      beast::error_code ec;
      ws_.read(buffer, ec);
      last_error_ = ec.message();
      if (ec == websocket::error::closed) return static_cast<int>(ws_.reason().code);
      if (ec) return 0;
    }
    return 0;
  }
  const std::string& lastError() const { return last_error_; }
  /// The reason text of the server's close frame.
  std::string closeReason() const { return std::string(ws_.reason().reason.c_str()); }

 private:
  net::io_context ioc_;
  websocket::stream<tcp::socket> ws_;
  std::string last_error_;
  std::deque<std::string> passed_over_;  // text messages command() read on the way to its reply
  int next_id_ = 0;
};

template <typename T>
T readAt(const std::string& bytes, std::size_t offset) {
  T v{};
  std::memcpy(&v, bytes.data() + offset, sizeof(T));  // the test machine is little-endian, like the wire
  return v;
}

}  // namespace imucap::web::test
