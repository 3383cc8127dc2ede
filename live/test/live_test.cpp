// qcar::live without DDS: the send queue's drop policy, the protocol's
// messages and request parsing, and the real server on a loopback port with
// a real WebSocket client (Boost.Beast's): the handshake, subscriptions,
// message frames byte for byte, bad requests answered with error statuses
// while the connection stays, a huge frame closing with 1009, the page over
// HTTP, and a stalled client whose low-priority frames are dropped and
// counted while its high-priority ones still arrive.
#include <chrono>
#include <cstring>
#include <thread>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "qcar/live/dds_source.h"
#include "qcar/live/protocol.h"
#include "qcar/live/send_queue.h"
#include "qcar/live/server.h"

namespace {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using nlohmann::json;
using namespace qcar::live;
using namespace std::chrono_literals;

Frame data_frame(std::uint32_t ch, int prio, std::size_t n) {
  Frame f;
  f.channel = ch;
  f.priority = prio;
  f.head = message_header(1, 0);
  f.payload = std::make_shared<Bytes>(n, static_cast<std::uint8_t>(ch));
  return f;
}

TEST(SendQueue, DropsTheOldestOfTheLowestPriorityFirstAndCountsThem) {
  SendQueue q(10 * (13 + 100));
  for (int i = 0; i < 8; ++i) EXPECT_TRUE(q.push(data_frame(1, 0, 100)));
  EXPECT_TRUE(q.push(data_frame(2, 2, 100)));
  EXPECT_TRUE(q.push(data_frame(2, 2, 100)));
  EXPECT_EQ(q.messages(), 10u);
  // Full: a status-level frame evicts a measurement-level one, never the other way round.
  EXPECT_TRUE(q.push(data_frame(2, 2, 100)));
  EXPECT_EQ(q.dropped().at(1), 1u);
  for (int i = 0; i < 7; ++i) EXPECT_TRUE(q.push(data_frame(2, 2, 100)));
  EXPECT_EQ(q.dropped().at(1), 8u);  // every priority-0 frame went
  EXPECT_FALSE(q.push(data_frame(1, 0, 100)));  // only more important frames left: the new one goes
  EXPECT_EQ(q.dropped().at(1), 9u);
  EXPECT_FALSE(q.dropped().count(2));
  EXPECT_EQ(q.dropped_total(), 9u);
  EXPECT_FALSE(q.push(data_frame(3, 9, 5000)));  // larger than the bound
  // Sent highest first.
  q.push(Frame{.binary = false, .control = true, .head = "ctl"});
  EXPECT_TRUE(q.pop()->control);
  EXPECT_EQ(q.pop()->channel, 2u);
}

TEST(SendQueue, AFrameQueuedLongerThanTheMaxAgeIsDroppedAndCounted) {
  SendQueue q(1 << 20, 1000);  // 1000 ns
  for (int i = 0; i < 3; ++i) {
    auto f = data_frame(1, 0, 10);
    f.queued_ns = 100 * (i + 1);  // 100, 200, 300
    q.push(std::move(f));
  }
  auto s = data_frame(2, 2, 10);
  s.queued_ns = 150;
  q.push(std::move(s));
  // At 1250: the status (150) is too old, so are the first measurements (100, 200); 300 is not.
  const auto f = q.pop(1250);
  ASSERT_TRUE(f);
  EXPECT_EQ(f->channel, 1u);
  EXPECT_EQ(f->queued_ns, 300);
  EXPECT_EQ(q.dropped().at(1), 2u);
  EXPECT_EQ(q.dropped().at(2), 1u);
  EXPECT_FALSE(q.pop(1250));
  // Without a max age nothing ages out.
  SendQueue forever(1 << 20);
  auto g = data_frame(1, 0, 10);
  g.queued_ns = 1;
  forever.push(std::move(g));
  EXPECT_TRUE(forever.pop(1'000'000'000'000));
}

TEST(SendQueue, ControlFramesAreNotBoundedAndANewTimeReplacesTheQueuedOne) {
  SendQueue q(64);
  for (int i = 0; i < 3; ++i) {
    Frame t;
    t.control = t.is_time = true;
    t.head = time_frame(static_cast<std::uint64_t>(i));
    q.push(std::move(t));
  }
  Frame s;
  s.control = true;
  s.binary = false;
  s.head = std::string(1000, 'x');  // over the data bound: control frames do not count
  q.push(std::move(s));
  auto a = q.pop();
  ASSERT_TRUE(a && a->is_time);
  EXPECT_EQ(a->head, time_frame(2));
  EXPECT_EQ(q.pop()->head.size(), 1000u);
  EXPECT_FALSE(q.pop());
  for (std::size_t i = 0; i < SendQueue::kMaxControl + 10; ++i) q.push(Frame{.binary = false, .control = true, .head = "s"});
  EXPECT_EQ(q.control_dropped(), 10u);
}

TEST(Protocol, FrameHeadersAreLittleEndian) {
  const auto h = message_header(0x01020304u, 0x1122334455667788ull);
  ASSERT_EQ(h.size(), 13u);
  const unsigned char want[] = {0x01, 0x04, 0x03, 0x02, 0x01, 0x88, 0x77, 0x66, 0x55, 0x44, 0x33, 0x22, 0x11};
  EXPECT_EQ(std::memcmp(h.data(), want, 13), 0);
  const auto t = time_frame(0x0102ull);
  ASSERT_EQ(t.size(), 9u);
  EXPECT_EQ(static_cast<unsigned char>(t[0]), 0x02);
  EXPECT_EQ(static_cast<unsigned char>(t[1]), 0x02);
  EXPECT_EQ(static_cast<unsigned char>(t[2]), 0x01);
}

TEST(Protocol, ParsesSubscribeUnsubscribeAndNamesWhatIsWrong) {
  const auto s = std::get<Subscribe>(parse_request(R"({"op":"subscribe","subscriptions":[{"id":3,"channelId":9}]})"));
  ASSERT_EQ(s.subscriptions.size(), 1u);
  EXPECT_EQ(s.subscriptions[0], std::make_pair(3u, 9u));
  EXPECT_EQ(std::get<Unsubscribe>(parse_request(R"({"op":"unsubscribe","subscriptionIds":[3,4]})")).ids,
            (std::vector<std::uint32_t>{3, 4}));
  EXPECT_EQ(std::get<Unsupported>(parse_request(R"({"op":"setParameters","parameters":[]})")).op, "setParameters");
  const auto msg = [](const std::string& text) {
    try {
      parse_request(text);
    } catch (const ProtocolError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(msg("{\"op\":").find("malformed JSON"), std::string::npos);
  EXPECT_NE(msg("[1,2]").find("JSON object"), std::string::npos);
  EXPECT_NE(msg(R"({"subscriptions":[]})").find("\"op\""), std::string::npos);
  EXPECT_NE(msg(R"({"op":"frobnicate"})").find("unknown op \"frobnicate\""), std::string::npos);
  EXPECT_NE(msg(R"({"op":"subscribe"})").find("\"subscriptions\" must be an array"), std::string::npos);
  EXPECT_NE(msg(R"({"op":"subscribe","subscriptions":[{"id":1}]})").find("missing \"channelId\""), std::string::npos);
  EXPECT_NE(msg(R"({"op":"subscribe","subscriptions":[{"id":-1,"channelId":1}]})").find("out of range"),
            std::string::npos);
  EXPECT_NE(msg(R"({"op":"subscribe","subscriptions":[{"id":4294967296,"channelId":1}]})").find("out of range"),
            std::string::npos);
  EXPECT_NE(msg(R"({"op":"unsubscribe","subscriptionIds":["a"]})").find("must be an integer"), std::string::npos);
}

TEST(Channels, EveryTopicIsAnOmgidlCdrChannelWithTheIdlText) {
  const auto ch = make_channels({"qcar/measurement", "qcar/status"}, {{"qcar/measurement", 5}});
  ASSERT_EQ(ch.size(), 2u);
  EXPECT_EQ(ch[0].id, 1u);
  EXPECT_EQ(ch[0].schema_name, "qcar::msg::Measurement");
  EXPECT_EQ(ch[0].encoding, "cdr");
  EXPECT_EQ(ch[0].schema_encoding, "omgidl");
  EXPECT_NE(ch[0].schema.find("struct Measurement"), std::string::npos);
  EXPECT_EQ(ch[0].priority, 5);
  EXPECT_EQ(ch[1].priority, 2);  // status: the default above the data topics
  EXPECT_THROW(make_channels({"qcar/nope"}, {}), std::invalid_argument);
  EXPECT_THROW(make_channels({"qcar/road"}, {{"qcar/nope", 1}}), std::invalid_argument);
}

/// A Foxglove client made of Beast's synchronous WebSocket client (a read
/// that never completes is caught by the test's CTest timeout).
struct Client {
  net::io_context ioc;
  websocket::stream<tcp::socket> ws{ioc};
  explicit Client(std::uint16_t port, int rcvbuf = 0) {
    auto& s = ws.next_layer();
    s.open(tcp::v4());
    if (rcvbuf > 0) s.set_option(net::socket_base::receive_buffer_size(rcvbuf));
    s.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
    ws.set_option(websocket::stream_base::decorator(
        [](websocket::request_type& r) { r.set(http::field::sec_websocket_protocol, kSubprotocol); }));
    websocket::response_type res;
    ws.handshake(res, "127.0.0.1", "/");
    EXPECT_EQ(res[http::field::sec_websocket_protocol], kSubprotocol);
  }
  /// The next frame: (is text, bytes).
  std::pair<bool, std::string> read() {
    beast::flat_buffer b;
    ws.read(b);
    return {ws.got_text(), beast::buffers_to_string(b.data())};
  }
  json read_json() {
    for (int i = 0; i < 1000; ++i) {
      auto [text, s] = read();
      if (text) return json::parse(s);
    }
    ADD_FAILURE() << "no text frame in 1000 frames";
    return {};
  }
  json next_status() {
    for (int i = 0; i < 1000; ++i) {
      const auto j = read_json();
      if (j.value("op", "") == "status") return j;
    }
    return {};
  }
  void send(const std::string& s) {
    ws.text(true);
    ws.write(net::buffer(s));
  }
  void subscribe(std::uint32_t id, std::uint32_t channel) {
    send(json{{"op", "subscribe"}, {"subscriptions", {{{"id", id}, {"channelId", channel}}}}}.dump());
  }
};

ServerOptions test_options() {
  ServerOptions o;
  o.port = 0;
  o.page = "<!doctype html><title>qcar live test page</title>";
  o.time_hz = 20;
  o.drop_status_s = 0.2;
  return o;
}

std::shared_ptr<const Bytes> bytes(std::initializer_list<std::uint8_t> b) { return std::make_shared<Bytes>(b); }

TEST(LiveServer, HandshakeAdvertisesEveryChannelAndDeliversOnlySubscribedSamples) {
  Server srv(test_options(), make_channels({"qcar/road", "qcar/measurement"}, {}));
  srv.start();
  Client c(srv.port());
  const auto info = c.read_json();
  EXPECT_EQ(info["op"], "serverInfo");
  EXPECT_EQ(info["capabilities"], json::array({"time"}));
  const auto adv = c.read_json();
  ASSERT_EQ(adv["op"], "advertise");
  ASSERT_EQ(adv["channels"].size(), 2u);
  EXPECT_EQ(adv["channels"][1]["topic"], "qcar/measurement");
  EXPECT_EQ(adv["channels"][1]["schemaName"], "qcar::msg::Measurement");
  EXPECT_EQ(adv["channels"][1]["encoding"], "cdr");
  EXPECT_EQ(adv["channels"][1]["schemaEncoding"], "omgidl");
  EXPECT_EQ(adv["channels"][1]["schema"], qcar_idl_text());
  c.subscribe(7, 2);
  ASSERT_TRUE(qcar::idl::wait_until([&] { return !srv.clients().empty(); }, 2s));
  std::this_thread::sleep_for(100ms);  // the subscribe is handled
  srv.publish(1, 111, bytes({9, 9}));          // not subscribed: not sent
  srv.publish(2, 0x0102030405060708ull, bytes({0, 1, 0, 0, 42}));
  for (;;) {
    auto [text, f] = c.read();
    if (text) continue;
    if (f[0] == 0x02) {  // time frames carry the newest sample time
      continue;
    }
    ASSERT_EQ(f.size(), 13u + 5u);
    EXPECT_EQ(f.substr(0, 13), message_header(7, 0x0102030405060708ull));
    EXPECT_EQ(f.substr(13), std::string("\x00\x01\x00\x00\x2a", 5));
    break;
  }
  // A time frame with the newest sample time follows within a tick.
  for (int i = 0; i < 100; ++i) {
    auto [text, f] = c.read();
    if (!text && f[0] == 0x02) {
      EXPECT_EQ(f, time_frame(0x0102030405060708ull));
      break;
    }
  }
  const auto st = srv.clients();
  ASSERT_EQ(st.size(), 1u);
  EXPECT_EQ(st[0].sent, 1u);
  EXPECT_EQ(st[0].sent_by_topic.at("qcar/measurement"), 1u);
  srv.stop();
}

TEST(LiveServer, BadRequestsGetAnErrorStatusAndTheConnectionGoesOn) {
  auto o = test_options();
  o.max_text = 4096;
  o.max_frame = 64 * 1024;
  Server srv(o, make_channels({"qcar/measurement"}, {}));
  srv.start();
  Client c(srv.port());
  c.read_json();
  c.read_json();
  const auto expect_error = [&](const std::string& send, const std::string& what) {
    SCOPED_TRACE(send.substr(0, 60));
    c.send(send);
    const auto s = c.next_status();
    EXPECT_EQ(s.value("level", -1), 2);
    EXPECT_NE(s.value("message", "").find(what), std::string::npos) << s.dump();
  };
  expect_error("{\"op\": \"subscribe\", ", "malformed JSON");
  expect_error("\"just a string\"", "JSON object");
  expect_error(R"({"op":"frobnicate"})", "unknown op \"frobnicate\"");
  expect_error(R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":99}]})", "unknown channel id 99");
  expect_error(R"({"op":"unsubscribe","subscriptionIds":[5]})", "no subscription with id 5");
  expect_error(R"({"op":"getParameters","parameterNames":[]})", "not supported");
  expect_error(std::string(10000, ' '), "exceeds the 4096-byte limit");
  c.ws.binary(true);
  c.ws.write(net::buffer(std::string("\x01\x00\x00\x00\x00", 5)));
  EXPECT_NE(c.next_status().value("message", "").find("binary client messages are not supported"), std::string::npos);
  // Still connected and served: a valid subscription delivers.
  c.subscribe(1, 1);
  std::this_thread::sleep_for(100ms);
  expect_error(R"({"op":"subscribe","subscriptions":[{"id":2,"channelId":1}]})", "already subscribed");
  srv.publish(1, 5, bytes({1, 2, 3}));
  for (;;) {
    auto [text, f] = c.read();
    if (!text && f[0] == 0x01) {
      EXPECT_EQ(f.substr(13), std::string("\x01\x02\x03", 3));
      break;
    }
  }
  // A frame over max_frame: closed with 1009 and a reason; the server goes on.
  c.send(std::string(100 * 1024, 'x'));
  beast::flat_buffer b;
  beast::error_code ec;
  for (int i = 0; i < 100 && !ec; ++i) c.ws.read(b, ec);
  // The client reads the close frame (code 1009), or - when the server has
  // torn the connection down before the client answered it - a broken pipe;
  // the server's own record says 1009 either way (below).
  if (ec == websocket::error::closed)
    EXPECT_EQ(c.ws.reason().code, websocket::close_code::too_big);
  else
    EXPECT_TRUE(ec == net::error::broken_pipe || ec == net::error::connection_reset || ec == net::error::eof)
        << ec.message();
  Client d(srv.port());
  EXPECT_EQ(d.read_json()["op"], "serverInfo");
  const auto st = srv.clients();
  ASSERT_GE(st.size(), 2u);
  EXPECT_EQ(st[0].errors, 9u);
  EXPECT_NE(st[0].close_reason.find("1009"), std::string::npos) << st[0].close_reason;
  srv.stop();
}

TEST(LiveServer, ServesThePageOverHttpAndRefusesAWebSocketWithoutTheSubprotocol) {
  Server srv(test_options(), make_channels({"qcar/measurement"}, {}));
  srv.start();
  const auto get = [&](const std::string& target, bool upgrade) {
    net::io_context ioc;
    tcp::socket s(ioc);
    s.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), srv.port()));
    http::request<http::string_body> req(http::verb::get, target, 11);
    req.set(http::field::host, "127.0.0.1");
    if (upgrade) {
      req.set(http::field::connection, "Upgrade");
      req.set(http::field::upgrade, "websocket");
      req.set(http::field::sec_websocket_version, "13");
      req.set(http::field::sec_websocket_key, "dGhlIHNhbXBsZSBub25jZQ==");
    }
    http::write(s, req);
    beast::flat_buffer b;
    http::response<http::string_body> res;
    http::read(s, b, res);
    return res;
  };
  const auto page = get("/", false);
  EXPECT_EQ(page.result(), http::status::ok);
  EXPECT_EQ(page.body(), test_options().page);
  EXPECT_NE(std::string(page[http::field::content_type]).find("text/html"), std::string::npos);
  EXPECT_EQ(get("/nope", false).result(), http::status::not_found);
  const auto ws = get("/", true);
  EXPECT_EQ(ws.result(), http::status::bad_request);
  EXPECT_NE(ws.body().find("foxglove.websocket.v1"), std::string::npos);
  srv.stop();
}

TEST(LiveServer, AStalledClientLosesLowPriorityFramesCountedAndStillGetsStatus) {
  auto o = test_options();
  o.queue_bytes = 64 * 1024;
  o.max_delay_s = 0;  // only the bound and the priorities decide (aging: SendQueue's own test)
  Server srv(o, make_channels({"qcar/measurement", "qcar/status"}, {}));  // priorities 0 and 2
  srv.start();
  Client c(srv.port(), 4096);
  c.read_json();
  c.read_json();
  c.subscribe(1, 1);
  c.subscribe(2, 2);
  ASSERT_TRUE(qcar::idl::wait_until([&] { return srv.clients().size() == 1; }, 2s));
  std::this_thread::sleep_for(100ms);
  // 40 MB of measurements at once (far beyond the socket buffers and the
  // 64 KiB queue) with a status frame every 1000 measurements; the client reads nothing meanwhile.
  const int n = 40000, every = 1000;
  const auto meas = std::make_shared<Bytes>(1000, 7);
  int statuses = 0;
  for (int i = 0; i < n; ++i) {
    srv.publish(1, static_cast<std::uint64_t>(i + 1), meas);
    if (i % every == 0) {
      srv.publish(2, static_cast<std::uint64_t>(i + 1), bytes({static_cast<std::uint8_t>(statuses), 0, 0, 0}));
      ++statuses;
    }
  }
  std::this_thread::sleep_for(600ms);  // a drop-status round passes while it is stalled
  int got_meas = 0, got_status = 0;
  bool drop_warning = false;
  std::uint64_t last_status_seen = 0;
  for (;;) {
    // Done when every frame is accounted for: sent and read, or dropped.
    const auto now = srv.clients()[0];
    std::uint64_t dropped_now = 0;
    for (const auto& [t, k] : now.dropped) dropped_now += k;
    const auto read_frames = static_cast<std::uint64_t>(got_meas + got_status);
    if (got_status == statuses && drop_warning && now.sent == read_frames &&
        now.sent + dropped_now == static_cast<std::uint64_t>(n + statuses))
      break;
    beast::flat_buffer b;
    beast::error_code ec;
    c.ws.read(b, ec);
    ASSERT_FALSE(ec) << ec.message() << " after " << got_meas << " measurements and " << got_status << " statuses";
    const auto f = beast::buffers_to_string(b.data());
    if (c.ws.got_text()) {
      const auto j = json::parse(f);
      if (j.value("op", "") == "status" && j.value("message", "").find("dropped: qcar/measurement=") != std::string::npos) {
        drop_warning = true;
        EXPECT_EQ(j.value("level", -1), 1);
      }
      continue;
    }
    if (f[0] != 0x01) continue;
    std::uint32_t sub = 0;
    std::memcpy(&sub, f.data() + 1, 4);
    if (sub == 1) ++got_meas;
    if (sub == 2) {
      EXPECT_EQ(static_cast<std::uint8_t>(f[13]), last_status_seen) << "status frames arrive in order, none lost";
      ++last_status_seen;
      ++got_status;
    }
  }
  const auto st = srv.clients()[0];
  EXPECT_EQ(got_status, statuses);  // every high-priority frame arrived
  ASSERT_TRUE(st.dropped.count("qcar/measurement"));
  const auto dropped = st.dropped.at("qcar/measurement");
  EXPECT_GT(dropped, static_cast<std::uint64_t>(n / 2));
  EXPECT_EQ(dropped + static_cast<std::uint64_t>(got_meas), static_cast<std::uint64_t>(n))
      << "every measurement was either sent or counted as dropped";
  EXPECT_FALSE(st.dropped.count("qcar/status"));
  srv.stop();
}

TEST(LiveServer, APortInUseIsABindError) {
  Server a(test_options(), make_channels({"qcar/status"}, {}));
  auto o = test_options();
  o.port = a.port();
  try {
    Server b(o, make_channels({"qcar/status"}, {}));
    FAIL() << "a second server bound the same port";
  } catch (const BindError& e) {
    EXPECT_NE(std::string(e.what()).find("in use"), std::string::npos) << e.what();
  }
  o.bind = "not-an-address";
  EXPECT_THROW(Server(o, make_channels({"qcar/status"}, {})), BindError);
}

}  // namespace
