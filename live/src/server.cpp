// The server core (server.h) on Boost.Beast: one I/O thread owns every
// socket; publish() (the DDS thread) only fills the clients' queues under
// their locks and posts a write when a client's writer is idle.
#include "qcar/live/server.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>
#include <optional>
#include <thread>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <fmt/format.h>

#include "qcar/live/send_queue.h"

namespace qcar::live {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using Clock = std::chrono::steady_clock;

namespace {

bool asks_subprotocol(const http::request<http::string_body>& req) {
  const auto v = req[http::field::sec_websocket_protocol];
  std::string s(v.data(), v.size());
  std::size_t pos = 0;
  while (pos <= s.size()) {
    const auto comma = s.find(',', pos);
    std::string item = s.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
    item.erase(0, item.find_first_not_of(" \t"));
    item.erase(item.find_last_not_of(" \t") + 1);
    if (item == kSubprotocol) return true;
    if (comma == std::string::npos) break;
    pos = comma + 1;
  }
  return false;
}

std::string counts_text(const std::map<std::string, std::uint64_t>& m) {
  std::string s;
  for (const auto& [k, v] : m) s += fmt::format("{}{}={}", s.empty() ? "" : " ", k, v);
  return s.empty() ? "none" : s;
}

std::int64_t steady_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count();
}

}  // namespace

struct Session;

struct Server::Impl {
  ServerOptions o;
  std::vector<Channel> channels;
  std::map<std::uint32_t, const Channel*> by_id;
  std::map<std::uint32_t, std::atomic<int>> subscribers;  // per channel (made once: no rehash, no move)
  std::string server_info, advertise;
  // Destroyed in reverse: sessions and sockets before the io_context.
  net::io_context ioc{1};
  tcp::acceptor acceptor{ioc};
  net::steady_timer timer{ioc};
  std::thread thread;
  mutable std::mutex mu;  // sessions, closed, next_id
  std::vector<std::shared_ptr<Session>> sessions;
  std::vector<ClientStats> closed;
  std::uint64_t next_id = 1;
  std::atomic<std::uint64_t> latest_time{0};
  mutable std::mutex up_mu;
  std::map<std::uint32_t, std::uint64_t> upstream, unmatched;
  std::atomic<bool> stopping{false};
  Clock::time_point last_drop_round = Clock::now();

  std::string topic(std::uint32_t ch) const {
    const auto it = by_id.find(ch);
    return it == by_id.end() ? fmt::format("channel {}", ch) : it->second->topic;
  }
  /// What never reached the server, by topic: {lost, unmatched}.
  std::pair<std::map<std::string, std::uint64_t>, std::map<std::string, std::uint64_t>> upstream_by_topic() const {
    std::lock_guard<std::mutex> l(up_mu);
    std::pair<std::map<std::string, std::uint64_t>, std::map<std::string, std::uint64_t>> m;
    for (const auto& [c, n] : upstream) m.first[topic(c)] = n;
    for (const auto& [c, n] : unmatched) m.second[topic(c)] = n;
    return m;
  }
  void do_accept();
  void on_tick();
  void remove(Session* s, ClientStats st);
  void open_session(tcp::socket sock, http::request<http::string_body> req);
};

/// One Foxglove client.
struct Session : std::enable_shared_from_this<Session> {
  Server::Impl& srv;
  websocket::stream<beast::tcp_stream> ws;
  http::request<http::string_body> req;
  beast::flat_buffer rbuf;
  std::mutex mu;  // everything below
  SendQueue q;
  std::map<std::uint32_t, std::uint32_t> subs;      // subscription id -> channel
  std::map<std::uint32_t, std::uint32_t> chan_sub;  // channel -> subscription id
  bool open = false, writing = false, kicked = false, closing = false, close_sent = false, closed = false;
  Frame cur;
  ClientStats st;
  std::map<std::uint32_t, std::uint64_t> sent_by_channel;
  std::uint64_t reported_drops = 0, reported_upstream = 0, last_time = 0;
  Clock::time_point since = Clock::now();

  Session(Server::Impl& s, tcp::socket sock, http::request<http::string_body> r, std::uint64_t id)
      : srv(s), ws(std::move(sock)), req(std::move(r)),
        q(s.o.queue_bytes, static_cast<std::int64_t>(s.o.max_delay_s * 1e9)) {
    st.id = id;
    boost::system::error_code ec;
    if (s.o.socket_buffer > 0)
      beast::get_lowest_layer(ws).socket().set_option(net::socket_base::send_buffer_size(s.o.socket_buffer), ec);
    const auto ep = beast::get_lowest_layer(ws).socket().remote_endpoint(ec);
    st.peer = ec ? std::string("?") : fmt::format("{}:{}", ep.address().to_string(), ep.port());
  }

  ClientStats stats_locked() const {
    ClientStats s = st;
    for (const auto& [c, n] : q.dropped()) s.dropped[srv.topic(c)] = n;
    for (const auto& [c, n] : sent_by_channel) s.sent_by_topic[srv.topic(c)] = n;
    s.connected_s = std::chrono::duration<double>(Clock::now() - since).count();
    return s;
  }

  void start() {
    ws.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws.set_option(websocket::stream_base::decorator([](websocket::response_type& res) {
      res.set(http::field::server, "qcar-live");
      res.set(http::field::sec_websocket_protocol, kSubprotocol);
    }));
    ws.read_message_max(srv.o.max_frame);
    ws.auto_fragment(false);
    ws.async_accept(req, [self = shared_from_this()](beast::error_code ec) {
      if (ec) return self->finish("handshake failed: " + ec.message());
      self->on_open();
    });
  }

  void control(std::string text, bool binary = false, bool is_time = false) {  // mu held
    Frame f;
    f.binary = binary;
    f.control = true;
    f.is_time = is_time;
    f.head = std::move(text);
    q.push(std::move(f));
  }

  void on_open() {
    {
      std::lock_guard<std::mutex> l(mu);
      open = true;
      control(srv.server_info);
      control(srv.advertise);
    }
    read();
    write();
  }

  void read() {
    ws.async_read(rbuf, [self = shared_from_this()](beast::error_code ec, std::size_t) { self->on_read(ec); });
  }

  void on_read(beast::error_code ec) {
    if (ec) {
      if (ec == websocket::error::message_too_big)
        return finish(fmt::format("closed with code 1009: a frame over {} bytes", srv.o.max_frame));
      return finish(ec == websocket::error::closed ? "closed by the client" : "read: " + ec.message());
    }
    const bool text = ws.got_text();
    const std::size_t n = rbuf.size();
    std::string msg = text && n <= srv.o.max_text ? beast::buffers_to_string(rbuf.data()) : std::string();
    rbuf.consume(n);
    {
      std::lock_guard<std::mutex> l(mu);
      if (!text)
        error("binary client messages are not supported (no clientPublish or services capability advertised)");
      else if (n > srv.o.max_text)
        error(fmt::format("message of {} bytes exceeds the {}-byte limit for requests", n, srv.o.max_text));
      else
        handle(msg);
    }
    write();
    read();
  }

  void error(const std::string& what) {  // mu held
    ++st.errors;
    control(status_json(StatusLevel::Error, what));
  }

  void handle(const std::string& text) {  // mu held
    Request r;
    try {
      r = parse_request(text);
    } catch (const ProtocolError& e) {
      return error(e.what());
    }
    if (const auto* s = std::get_if<Subscribe>(&r)) {
      for (const auto& [sid, ch] : s->subscriptions) {
        if (!srv.by_id.count(ch)) {
          error(fmt::format("subscribe: unknown channel id {} (subscription {})", ch, sid));
          continue;
        }
        if (subs.count(sid)) {
          error(fmt::format("subscribe: subscription id {} is already in use (channel {})", sid, subs[sid]));
          continue;
        }
        if (chan_sub.count(ch)) {
          error(fmt::format("subscribe: channel {} ({}) is already subscribed as {}", ch, srv.topic(ch), chan_sub[ch]));
          continue;
        }
        subs[sid] = ch;
        chan_sub[ch] = sid;
        ++srv.subscribers.at(ch);
      }
    } else if (const auto* u = std::get_if<Unsubscribe>(&r)) {
      for (const auto sid : u->ids) {
        const auto it = subs.find(sid);
        if (it == subs.end()) {
          error(fmt::format("unsubscribe: no subscription with id {}", sid));
          continue;
        }
        chan_sub.erase(it->second);
        --srv.subscribers.at(it->second);
        subs.erase(it);
      }
    } else {
      error(fmt::format("op \"{}\" is not supported by this server (capabilities: time)",
                        std::get<Unsupported>(r).op));
    }
  }

  /// From publish() (any thread): queue a sample if subscribed.
  void offer(std::uint32_t ch, std::uint64_t time_ns, int priority, const std::shared_ptr<const Bytes>& payload) {
    bool post = false;
    {
      std::lock_guard<std::mutex> l(mu);
      if (!open || closing || closed) return;
      const auto it = chan_sub.find(ch);
      if (it == chan_sub.end()) return;
      Frame f;
      f.channel = ch;
      f.priority = priority;
      f.head = message_header(it->second, time_ns);
      f.payload = payload;
      f.queued_ns = steady_ns();
      q.push(std::move(f));
      if (!writing && !kicked) post = kicked = true;
    }
    if (post)
      net::post(ws.get_executor(), [self = shared_from_this()] {
        {
          std::lock_guard<std::mutex> l(self->mu);
          self->kicked = false;
        }
        self->write();
      });
  }

  /// I/O thread: send the next frame unless one is under way.
  void write() {
    std::unique_lock<std::mutex> l(mu);
    if (writing || closed || close_sent) return;
    auto f = q.pop(steady_ns());
    if (!f) {
      if (closing) {
        close_sent = true;
        l.unlock();
        ws.async_close(websocket::close_reason(websocket::close_code::going_away, "qcar-live stopping"),
                       [self = shared_from_this()](beast::error_code) { self->finish("server stopped"); });
      }
      return;
    }
    writing = true;
    cur = std::move(*f);
    l.unlock();
    ws.text(!cur.binary);
    std::array<net::const_buffer, 2> bufs = {net::buffer(cur.head),
                                             cur.payload ? net::buffer(*cur.payload) : net::const_buffer()};
    ws.async_write(bufs, [self = shared_from_this()](beast::error_code ec, std::size_t n) { self->on_write(ec, n); });
  }

  void on_write(beast::error_code ec, std::size_t n) {
    if (ec) return finish("write: " + ec.message());
    {
      std::lock_guard<std::mutex> l(mu);
      writing = false;
      st.bytes += n;
      if (!cur.control) {
        ++st.sent;
        ++sent_by_channel[cur.channel];
      }
      cur = Frame{};
    }
    write();
  }

  /// I/O thread, every 1/time_hz: the newest time; at most every drop_status_s, what was dropped.
  using Upstream = std::pair<std::map<std::string, std::uint64_t>, std::map<std::string, std::uint64_t>>;
  void tick(bool drop_round, const Upstream& up) {
    {
      std::lock_guard<std::mutex> l(mu);
      if (!open || closing || closed) return;
      const auto t = srv.latest_time.load();
      if (t > last_time) {
        last_time = t;
        control(time_frame(t), true, true);
      }
      std::uint64_t up_total = 0;
      for (const auto& [k, v] : up.first) up_total += v;
      for (const auto& [k, v] : up.second) up_total += v;
      if (drop_round && (q.dropped_total() != reported_drops || up_total != reported_upstream)) {
        reported_drops = q.dropped_total();
        reported_upstream = up_total;
        control(status_json(StatusLevel::Warning, drop_text(up), "qcar-live.drops"));
      }
    }
    write();
  }

  std::string drop_text(const Upstream& up) const {  // mu held
    const auto s = stats_locked();
    return fmt::format(
        "send queue full ({} bytes), dropped: {} | lost before qcar-live (DDS): {} | written before qcar-live matched "
        "the writer: {}",
        q.max_bytes(), counts_text(s.dropped), counts_text(up.first), counts_text(up.second));
  }

  /// I/O thread: the final status, then close.
  void begin_close(const Upstream& up) {
    {
      std::lock_guard<std::mutex> l(mu);
      if (closed || closing) return;
      closing = true;
      if (!open) return;
      q.clear_messages();
      control(status_json(StatusLevel::Info, fmt::format("qcar-live stopping: sent {} messages; {}", st.sent, drop_text(up)),
                          "qcar-live.final"));
    }
    write();
  }

  void cut() {
    boost::system::error_code ec;
    beast::get_lowest_layer(ws).socket().close(ec);
  }

  void finish(const std::string& why) {
    ClientStats s;
    {
      std::lock_guard<std::mutex> l(mu);
      if (closed) return;
      closed = true;
      for (const auto& [ch, sid] : chan_sub) --srv.subscribers.at(ch);
      chan_sub.clear();
      subs.clear();
      st.close_reason = why;
      s = stats_locked();
      s.open = false;
    }
    srv.remove(this, std::move(s));
  }
};

void Server::Impl::remove(Session* s, ClientStats st) {
  std::lock_guard<std::mutex> l(mu);
  const auto it = std::find_if(sessions.begin(), sessions.end(), [&](const auto& p) { return p.get() == s; });
  if (it == sessions.end()) return;
  closed.push_back(std::move(st));
  // The session lives on in its pending handlers; the list only forgets it.
  sessions.erase(it);
}

void Server::Impl::open_session(tcp::socket sock, http::request<http::string_body> req) {
  std::shared_ptr<Session> s;
  {
    std::lock_guard<std::mutex> l(mu);
    if (stopping) return;
    s = std::make_shared<Session>(*this, std::move(sock), std::move(req), next_id++);
    s->st.open = true;
    sessions.push_back(s);
  }
  s->start();
}

/// One HTTP request: the page, a 404, or the WebSocket upgrade.
struct HttpConn : std::enable_shared_from_this<HttpConn> {
  Server::Impl& srv;
  beast::tcp_stream stream;
  beast::flat_buffer buf;
  std::optional<http::request_parser<http::string_body>> parser;
  std::shared_ptr<http::response<http::string_body>> res;

  HttpConn(Server::Impl& s, tcp::socket sock) : srv(s), stream(std::move(sock)) {}

  void run() {
    parser.emplace();
    parser->body_limit(8192);
    parser->header_limit(16384);
    stream.expires_after(std::chrono::seconds(10));
    http::async_read(stream, buf, *parser,
                     [self = shared_from_this()](beast::error_code ec, std::size_t) { self->on_read(ec); });
  }

  void on_read(beast::error_code ec) {
    if (ec) {
      if (ec == http::error::body_limit || ec == http::error::header_limit)
        return reply(http::status::payload_too_large, "text/plain", "request too large\n", 11);
      if (ec != http::error::end_of_stream && ec != beast::error::timeout)
        return reply(http::status::bad_request, "text/plain", "bad request: " + ec.message() + "\n", 11);
      return;
    }
    auto req = parser->release();
    if (websocket::is_upgrade(req)) {
      if (!asks_subprotocol(req))
        return reply(http::status::bad_request, "text/plain",
                     std::string("qcar-live speaks the Foxglove WebSocket protocol: ask for the subprotocol ") +
                         kSubprotocol + "\n",
                     req.version());
      stream.expires_never();
      srv.open_session(stream.release_socket(), std::move(req));
      return;
    }
    const auto target = std::string(req.target());
    const auto path = target.substr(0, target.find('?'));
    if (req.method() != http::verb::get && req.method() != http::verb::head)
      return reply(http::status::method_not_allowed, "text/plain", "only GET\n", req.version());
    if (path == "/" || path == "/index.html")
      return reply(http::status::ok, "text/html; charset=utf-8", srv.o.page, req.version(),
                   req.method() == http::verb::head);
    return reply(http::status::not_found, "text/plain", "not found: " + path + " (the live page is at /)\n",
                 req.version());
  }

  void reply(http::status status, const char* type, std::string body, unsigned version, bool head = false) {
    res = std::make_shared<http::response<http::string_body>>(status, version);
    res->set(http::field::server, "qcar-live");
    res->set(http::field::content_type, type);
    res->set(http::field::cache_control, "no-store");
    res->keep_alive(false);
    res->body() = std::move(body);
    res->prepare_payload();
    if (head) res->body().clear();
    http::async_write(stream, *res, [self = shared_from_this()](beast::error_code, std::size_t) {
      beast::error_code ec;
      self->stream.socket().shutdown(tcp::socket::shutdown_send, ec);
    });
  }
};

void Server::Impl::do_accept() {
  acceptor.async_accept([this](beast::error_code ec, tcp::socket sock) {
    if (ec) {
      if (ec == net::error::operation_aborted || !acceptor.is_open()) return;
    } else {
      std::make_shared<HttpConn>(*this, std::move(sock))->run();
    }
    do_accept();
  });
}

void Server::Impl::on_tick() {
  const auto period = std::chrono::duration<double>(1.0 / std::max(0.1, o.time_hz));
  timer.expires_after(std::chrono::duration_cast<Clock::duration>(period));
  timer.async_wait([this](beast::error_code ec) {
    if (ec || stopping) return;
    const auto now = Clock::now();
    const bool drop_round = std::chrono::duration<double>(now - last_drop_round).count() >= o.drop_status_s;
    if (drop_round) last_drop_round = now;
    const auto up = upstream_by_topic();
    std::vector<std::shared_ptr<Session>> list;
    {
      std::lock_guard<std::mutex> l(mu);
      list = sessions;
    }
    for (auto& s : list) s->tick(drop_round, up);
    on_tick();
  });
}

Server::Server(ServerOptions o, std::vector<Channel> channels) : impl_(std::make_shared<Impl>()) {
  auto& im = *impl_;
  im.o = std::move(o);
  im.channels = std::move(channels);
  for (const auto& c : im.channels) {
    im.by_id[c.id] = &c;
    im.subscribers[c.id] = 0;
  }
  im.server_info = server_info_json(im.o.name, {"time"}, im.o.metadata,
                                    fmt::format("{}", std::chrono::system_clock::now().time_since_epoch().count()));
  im.advertise = advertise_json(im.channels);
  boost::system::error_code ec;
  const auto addr = net::ip::make_address(im.o.bind, ec);
  if (ec) throw BindError(fmt::format("--bind {}: not an IP address ({})", im.o.bind, ec.message()));
  const tcp::endpoint ep(addr, im.o.port);
  const std::string where = fmt::format("{}:{}", im.o.bind, im.o.port);
  im.acceptor.open(ep.protocol(), ec);
  if (ec) throw BindError(fmt::format("cannot open a socket for {}: {}", where, ec.message()));
  im.acceptor.set_option(net::socket_base::reuse_address(true), ec);
  im.acceptor.bind(ep, ec);
  if (ec)
    throw BindError(fmt::format("cannot listen on {}: {}{}", where, ec.message(),
                                ec == net::error::address_in_use ? " (another server has the port: choose another with --port)"
                                                                  : ""));
  im.acceptor.listen(net::socket_base::max_listen_connections, ec);
  if (ec) throw BindError(fmt::format("cannot listen on {}: {}", where, ec.message()));
}

Server::~Server() { stop(0.2); }

std::uint16_t Server::port() const {
  boost::system::error_code ec;
  const auto ep = impl_->acceptor.local_endpoint(ec);
  return ec ? 0 : ep.port();
}

const std::vector<Channel>& Server::channels() const { return impl_->channels; }

void Server::start() {
  auto& im = *impl_;
  if (im.thread.joinable()) return;
  im.do_accept();
  im.on_tick();
  im.thread = std::thread([&im] { im.ioc.run(); });
}

void Server::stop(double grace_s) {
  auto& im = *impl_;
  if (!im.thread.joinable()) return;
  const auto up = im.upstream_by_topic();
  net::post(im.ioc, [&im, up] {
    std::vector<std::shared_ptr<Session>> list;
    {
      std::lock_guard<std::mutex> l(im.mu);
      im.stopping = true;
      list = im.sessions;
    }
    boost::system::error_code ec;
    im.acceptor.close(ec);
    im.timer.cancel();
    for (auto& s : list) s->begin_close(up);
  });
  const auto end = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(grace_s));
  while (Clock::now() < end && connected() > 0) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  // Whoever did not take the final status and the close in time is cut.
  net::post(im.ioc, [&im] {
    std::vector<std::shared_ptr<Session>> list;
    {
      std::lock_guard<std::mutex> l(im.mu);
      list = im.sessions;
    }
    for (auto& s : list) {
      s->finish("cut: did not read the final status within the grace period");
      s->cut();
    }
  });
  const auto hard = Clock::now() + std::chrono::seconds(2);
  while (Clock::now() < hard && connected() > 0) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  im.ioc.stop();
  im.thread.join();
}

void Server::publish(std::uint32_t channel, std::uint64_t time_ns, std::shared_ptr<const Bytes> payload) {
  auto& im = *impl_;
  const auto it = im.by_id.find(channel);
  if (it == im.by_id.end()) return;
  for (auto t = im.latest_time.load(); time_ns > t && !im.latest_time.compare_exchange_weak(t, time_ns);) {
  }
  std::lock_guard<std::mutex> l(im.mu);
  for (auto& s : im.sessions) s->offer(channel, time_ns, it->second->priority, payload);
}

bool Server::wanted(std::uint32_t channel) const {
  const auto it = impl_->subscribers.find(channel);
  return it != impl_->subscribers.end() && it->second.load(std::memory_order_relaxed) > 0;
}

void Server::set_upstream_lost(std::uint32_t channel, std::uint64_t lost, std::uint64_t unmatched) {
  std::lock_guard<std::mutex> l(impl_->up_mu);
  impl_->upstream[channel] = lost;
  impl_->unmatched[channel] = unmatched;
}

std::vector<ClientStats> Server::clients() const {
  auto& im = *impl_;
  std::vector<std::shared_ptr<Session>> list;
  std::vector<ClientStats> out;
  {
    std::lock_guard<std::mutex> l(im.mu);
    out = im.closed;
    list = im.sessions;
  }
  for (auto& s : list) {
    std::lock_guard<std::mutex> l(s->mu);
    auto st = s->stats_locked();
    st.open = true;
    out.push_back(std::move(st));
  }
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.id < b.id; });
  return out;
}

std::size_t Server::connected() const {
  std::lock_guard<std::mutex> l(impl_->mu);
  return impl_->sessions.size();
}

}  // namespace qcar::live
