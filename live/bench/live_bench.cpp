// The message rate qcar-live's server core sustains to one client: the real
// Server on loopback and one Beast WebSocket client reading as fast as it
// can, fed measurement-sized samples (100 bytes of CDR) as fast as one
// thread can publish them for a few seconds. Prints what was published,
// delivered and dropped per second (the queue bounds the difference).
//
//   build/live/live_bench [seconds]
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <thread>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>

#include "qcar/live/dds_source.h"
#include "qcar/live/server.h"

int main(int argc, char** argv) {
  namespace beast = boost::beast;
  namespace net = boost::asio;
  using namespace qcar::live;
  const double seconds = argc > 1 ? std::atof(argv[1]) : 3.0;
  ServerOptions o;
  o.port = 0;
  Server srv(o, make_channels({"qcar/measurement"}, {}));
  srv.start();

  net::io_context ioc;
  beast::websocket::stream<net::ip::tcp::socket> ws(ioc);
  ws.next_layer().connect({net::ip::make_address("127.0.0.1"), srv.port()});
  ws.set_option(beast::websocket::stream_base::decorator([](beast::websocket::request_type& r) {
    r.set(beast::http::field::sec_websocket_protocol, kSubprotocol);
  }));
  ws.handshake("127.0.0.1", "/");
  for (int i = 0; i < 2; ++i) {
    beast::flat_buffer b;
    ws.read(b);
  }
  ws.text(true);
  ws.write(net::buffer(std::string(R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":1}]})")));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));

  std::atomic<std::uint64_t> got{0};
  std::thread reader([&] {
    for (;;) {
      beast::flat_buffer b;
      beast::error_code ec;
      ws.read(b, ec);
      if (ec) return;
      if (!ws.got_text()) got.fetch_add(1, std::memory_order_relaxed);
    }
  });
  const auto payload = std::make_shared<Bytes>(100, 0);
  std::uint64_t published = 0;
  const auto t0 = std::chrono::steady_clock::now();
  const auto end = t0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(seconds));
  while (std::chrono::steady_clock::now() < end) {
    for (int i = 0; i < 64; ++i) srv.publish(1, ++published, payload);
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // the queue drains
  const auto delivered = got.load();
  const auto st = srv.clients().at(0);
  std::uint64_t dropped = 0;
  for (const auto& [t, n] : st.dropped) dropped += n;
  std::printf("live_bench: %.1f s: published %.0f /s, delivered %.0f /s (%.1f MB/s of frames), dropped %.0f /s; "
              "sent %llu + dropped %llu = published %llu\n",
              wall, published / wall, delivered / wall, static_cast<double>(st.bytes) / wall / 1e6, dropped / wall,
              static_cast<unsigned long long>(st.sent), static_cast<unsigned long long>(dropped),
              static_cast<unsigned long long>(published));
  srv.stop(0.5);
  reader.join();
  return 0;
}
