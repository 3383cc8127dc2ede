#pragma once
// What live_run_test and live_interop_test share: a free loopback port, a
// line awaited in a child's log, and a Foxglove client (Beast's) that can
// stall on purpose.
#include <chrono>
#include <fstream>
#include <optional>
#include <string>
#include <thread>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>

#include "qcar/idl/launch.h"
#include "qcar/live/protocol.h"

namespace qcar::live::test {

/// A port nobody listens on now (bound to port 0, then released).
inline std::uint16_t free_port() {
  boost::asio::io_context ioc;
  boost::asio::ip::tcp::acceptor a(ioc, {boost::asio::ip::make_address("127.0.0.1"), 0});
  return a.local_endpoint().port();
}

/// The first line of `log` that starts with `prefix`, once it appears; nullopt
/// when `p` ends first or `timeout` passes.
inline std::optional<std::string> wait_line(const std::string& log, const std::string& prefix, idl::Process& p,
                                            std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    {
      std::ifstream f(log);
      for (std::string l; std::getline(f, l);)
        if (l.rfind(prefix, 0) == 0) return l;
    }
    if (!p.running() || std::chrono::steady_clock::now() > end) return std::nullopt;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

/// The port of qcar-live's ready line ("qcar-live: ready: http://127.0.0.1:PORT/ ...").
inline std::uint16_t ready_port(const std::string& line) {
  const auto colon = line.find(':', line.find("http://") + 7);
  return static_cast<std::uint16_t>(std::stoi(line.substr(colon + 1)));
}

/// A Foxglove client made of Beast's synchronous WebSocket client.
struct WsClient {
  boost::asio::io_context ioc;
  boost::beast::websocket::stream<boost::asio::ip::tcp::socket> ws{ioc};
  nlohmann::json advertise;
  /// rcvbuf > 0: a small socket receive buffer (a stalled client fills it soon).
  explicit WsClient(std::uint16_t port, int rcvbuf = 0) {
    namespace http = boost::beast::http;
    auto& s = ws.next_layer();
    s.open(boost::asio::ip::tcp::v4());
    if (rcvbuf > 0) s.set_option(boost::asio::socket_base::receive_buffer_size(rcvbuf));
    s.connect({boost::asio::ip::make_address("127.0.0.1"), port});
    ws.set_option(boost::beast::websocket::stream_base::decorator(
        [](boost::beast::websocket::request_type& r) { r.set(http::field::sec_websocket_protocol, kSubprotocol); }));
    ws.handshake("127.0.0.1", "/");
  }
  /// Reads serverInfo and advertise, then subscribes to every channel (subscription id = channel id).
  void subscribe_all() {
    for (int i = 0; i < 2; ++i) {
      boost::beast::flat_buffer b;
      ws.read(b);
      const auto j = nlohmann::json::parse(boost::beast::buffers_to_string(b.data()));
      if (j.value("op", "") == "advertise") advertise = j;
    }
    nlohmann::json subs = nlohmann::json::array();
    for (const auto& c : advertise["channels"]) subs.push_back({{"id", c["id"]}, {"channelId", c["id"]}});
    ws.text(true);
    ws.write(boost::asio::buffer(nlohmann::json{{"op", "subscribe"}, {"subscriptions", subs}}.dump()));
  }
  /// Reads frames until the server closes; returns the status messages seen, counts the message frames.
  std::vector<nlohmann::json> read_to_close(std::uint64_t* messages = nullptr) {
    std::vector<nlohmann::json> statuses;
    for (;;) {
      boost::beast::flat_buffer b;
      boost::beast::error_code ec;
      ws.read(b, ec);
      if (ec) break;
      if (ws.got_text()) {
        auto j = nlohmann::json::parse(boost::beast::buffers_to_string(b.data()));
        if (j.value("op", "") == "status") statuses.push_back(std::move(j));
      } else if (messages && b.size() > 0 && static_cast<const std::uint8_t*>(b.data().data())[0] == 0x01) {
        ++*messages;
      }
    }
    return statuses;
  }
};

}  // namespace qcar::live::test
