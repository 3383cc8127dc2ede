// qcar-live: shows a running rig live - the Foxglove WebSocket protocol
// (foxglove.websocket.v1: Foxglove, Lichtblick) and a live page at
// http://HOST:PORT/, both on one port, fed by best-effort DDS readers of the
// qcar topics (docs/live.md). Runs until SIGINT/SIGTERM or --duration.
// Common options and exit codes: the node skeleton (qcar/idl/node.h): 0 ok,
// 1 failure, 2 bad input (a port in use among them), 130 stopped.
#include <sys/resource.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "qcar/idl/node.h"
#include "qcar/idl/topics.h"
#include "qcar/live/dds_source.h"
#include "qcar/live/page.h"
#include "qcar/live/server.h"

namespace {

/// "TOPIC=VALUE" -> (TOPIC, VALUE); std::invalid_argument naming the option.
std::pair<std::string, std::string> split_kv(const std::string& opt, const std::string& kv) {
  const auto eq = kv.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == kv.size())
    throw std::invalid_argument(fmt::format("{} '{}': expected TOPIC=VALUE", opt, kv));
  const std::string topic = kv.substr(0, eq);
  (void)qcar::idl::topic_info(topic);  // unknown: names the known ones
  return {topic, kv.substr(eq + 1)};
}

double to_number(const std::string& opt, const std::string& kv, const std::string& v) {
  std::size_t used = 0;
  double d = 0;
  try {
    d = std::stod(v, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != v.size()) throw std::invalid_argument(fmt::format("{} '{}': '{}' is not a number", opt, kv, v));
  return d;
}

}  // namespace

int main(int argc, char** argv) {
  namespace qi = qcar::idl;
  namespace ql = qcar::live;
  qi::NodeOptions defaults;
  defaults.name = "live";
  qi::Node node("qcar-live",
                "qcar-live - a running rig live: Foxglove WebSocket protocol and a live page on one port (best-effort "
                "DDS reader of the qcar topics)",
                qi::kDomain | qi::kTransport | qi::kProfiles | qi::kName | qi::kQuiet, defaults);
  ql::ServerOptions so;
  ql::SourceOptions src;
  std::vector<std::string> topics, rates, priorities;
  std::vector<ql::Channel> channels;
  std::size_t queue_kb = so.queue_bytes / 1024;
  double duration = -1;
  qi::JsonOutput json;
  auto& app = node.app();
  app.add_option("--port", so.port, "TCP port of the page and the protocol (0: any free port, printed on the ready line)")
      ->capture_default_str();
  app.add_option("--bind", so.bind, "Address to listen on (0.0.0.0: every interface)")->capture_default_str();
  app.add_option("--topics", topics, "Topics to serve, comma-separated (default: all: " + qi::topic_list() + ")")
      ->delimiter(',');
  app.add_option("--rate", rates,
                 "TOPIC=HZ: forward at most HZ samples a second of TOPIC (decimation, by source time; repeatable; "
                 "default: every sample)");
  app.add_option("--priority", priorities,
                 "TOPIC=N: send-queue priority 0..9 (higher: sent first, dropped last; default qcar/status 2, "
                 "qcar/progress 1, the others 0; repeatable)");
  app.add_option("--queue-kb", queue_kb, "Per-client send queue bound [KiB]; what does not fit is dropped and counted")
      ->check(CLI::Range(16, 1 << 20))
      ->capture_default_str();
  int socket_kb = so.socket_buffer / 1024;
  app.add_option("--socket-kb", socket_kb,
                 "Per-client kernel send buffer [KiB] (SO_SNDBUF): what waits beyond it waits in the queue, by priority")
      ->check(CLI::Range(4, 1 << 16))
      ->capture_default_str();
  double max_delay_ms = so.max_delay_s * 1e3;
  app.add_option("--max-delay-ms", max_delay_ms,
                 "Per client: drop (and count) a message still queued after this long instead of sending it late "
                 "(0: never)")
      ->check(CLI::Range(0.0, 600000.0))
      ->capture_default_str();
  app.add_option("--poll-ms", src.poll_ms, "Drain the DDS readers every MS milliseconds")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  int nice = 10;
  app.add_option("--nice", nice,
                 "Scheduling niceness of qcar-live's own threads (the reader poll and the WebSocket server; 0..19): on a "
                 "busy machine the loop's processes get the CPU first (Fast DDS's threads keep the normal priority)")
      ->check(CLI::Range(0, 19))
      ->capture_default_str();
  app.add_option("--duration", duration, "Serve for S seconds (default: until SIGINT/SIGTERM)");
  qi::add_json_option(app, json, "the summary (per topic and per client: sent, dropped, lost)");
  const auto& c = node.options();
  return node.run(
      argc, argv,
      [&] {
        if (topics.empty()) topics = qi::topic_names();
        for (const auto& t : topics) (void)qi::topic_info(t);
        for (const auto& kv : rates) {
          const auto [t, v] = split_kv("--rate", kv);
          const double hz = to_number("--rate", kv, v);
          if (!(hz > 0)) throw std::invalid_argument(fmt::format("--rate '{}': the rate must be > 0 Hz", kv));
          src.rate_hz[t] = hz;
        }
        std::map<std::string, int> prio;
        for (const auto& kv : priorities) {
          const auto [t, v] = split_kv("--priority", kv);
          const double p = to_number("--priority", kv, v);
          if (p < 0 || p > 9 || p != static_cast<int>(p))
            throw std::invalid_argument(fmt::format("--priority '{}': an integer 0..9", kv));
          prio[t] = static_cast<int>(p);
        }
        so.queue_bytes = queue_kb * 1024;
        so.socket_buffer = socket_kb * 1024;
        so.max_delay_s = max_delay_ms * 1e-3;
        so.page = ql::live_page();
        so.metadata = {{"domain", std::to_string(c.domain)}, {"transport", c.transport}};
        src.domain = c.domain;
        src.transport = c.transport_mode();
        src.name = c.name;
        channels = ql::make_channels(topics, prio);
      },
      [&] {
        // Bound before any DDS entity exists: a port in use is bad input (exit 2), said at once.
        ql::Server server(so, channels);
        ql::DdsSource source(src, server);
        // Niced after the participant exists: Fast DDS's threads (discovery,
        // leases, receive) keep the normal priority - a starved participant
        // misses its 250 ms lease and is dropped by every peer - while this
        // thread (the poll, the copies for the clients) and the server's I/O
        // thread (started below; Linux threads inherit their creator's
        // niceness) yield to the loop's processes on a busy machine.
        if (nice > 0 && setpriority(PRIO_PROCESS, 0, nice) != 0)
          node.note(fmt::format("warning: --nice {}: {}", nice, std::strerror(errno)));
        server.start();
        std::fprintf(stderr, "qcar-live: ready: http://%s:%u/ (Foxglove: ws://%s:%u), domain %d, %zu topics\n",
                     so.bind.c_str(), server.port(), so.bind.c_str(), server.port(), c.domain, channels.size());
        std::fflush(stderr);
        const auto t0 = std::chrono::steady_clock::now();
        source.run([&] {
          return duration < 0 ||
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < duration;
        });
        server.stop(1.0);
        nlohmann::json j;
        j["port"] = server.port();
        j["topics"] = nlohmann::json::object();
        for (const auto& t : source.stats()) {
          j["topics"][t.topic] = {{"received", t.received}, {"forwarded", t.forwarded}, {"decimated", t.decimated},
                                  {"lost", t.lost}, {"unmatched", t.unmatched}};
          node.note(fmt::format("{:<18} {:>9} received, {:>9} forwarded, {} decimated, {} lost before qcar-live, {} "
                                "written before it matched the writer",
                                t.topic, t.received, t.forwarded, t.decimated, t.lost, t.unmatched));
        }
        j["clients"] = nlohmann::json::array();
        for (const auto& cl : server.clients()) {
          std::uint64_t dropped = 0;
          for (const auto& [k, v] : cl.dropped) dropped += v;
          j["clients"].push_back({{"id", cl.id}, {"peer", cl.peer}, {"sent", cl.sent}, {"bytes", cl.bytes},
                                  {"errors", cl.errors}, {"sent_by_topic", cl.sent_by_topic}, {"dropped", cl.dropped},
                                  {"connected_s", cl.connected_s}, {"close_reason", cl.close_reason}});
          node.note(fmt::format("client {} ({}): {} messages sent, {} dropped (send queue full), {} errors, {:.1f} s; {}",
                                cl.id, cl.peer, cl.sent, dropped, cl.errors, cl.connected_s, cl.close_reason));
        }
        if (json.on) json.write(j.dump(2));
        return 0;
      });
}
