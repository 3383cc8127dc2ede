// Interoperability of qcar's MCAP files with the field's own readers.
//
// The files are written with qcar::recorder's mcap::Writer exactly as
// qcar-recorder writes them: one omgidl schema per qcar type carrying the
// text of idl/qcar.idl, one cdr channel per topic with QoS metadata, zstd
// chunks, and as payloads the bytes Fast DDS puts on the wire (the
// fastddsgen-generated PubSubTypes' serialize(), as in qcar-recorder).
// Then read_mcap.mjs reads them with @mcap/core (indexed and stream readers)
// and decodes every message with @foxglove/omgidl-serialization from the
// schema embedded in the file; this test compares every count and every
// value with what was written. Doubles are compared bit for bit (the JSON
// carries JavaScript's shortest round-trip form, which parses back to the
// same double), 64-bit integers exactly (printed from BigInt).
//
// Truncated files stand for a killed recorder: the file as it is on disk
// while the writer is still open (what SIGKILL leaves), cut in the middle of
// the last chunk, before DataEnd and inside the summary. The stream reader
// must decode every message of the complete chunks, as many as qcar's own
// reader recovers.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <memory>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <random>
#include <set>
#include <chrono>
#include <thread>
#include <tuple>
#include <sstream>
#include <string>
#include <variant>
#include <vector>

#include <fastdds/rtps/common/SerializedPayload.h>

#include "qcar/idl/dds.h"
#include "qcar/idl/launch.h"
#include "qcar/recorder/cdr.h"
#include "qcar/recorder/mcap.h"
#include "qcarPubSubTypes.h"

#ifndef QCAR_NODE
#error "QCAR_NODE (the node executable) must be defined by CMake"
#endif
#ifndef QCAR_READ_MCAP
#error "QCAR_READ_MCAP (read_mcap.mjs beside its node_modules) must be defined by CMake"
#endif
#ifndef QCAR_IDL_FILE
#error "QCAR_IDL_FILE (idl/qcar.idl) must be defined by CMake"
#endif

namespace mc = qcar::recorder::mcap;
namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

// ------------------------------------------------------------ expected values

using Bytes = std::vector<std::uint8_t>;
using Value = std::variant<double, std::uint64_t, std::int64_t, std::uint32_t, bool, std::string, Bytes>;
using Fields = std::vector<std::pair<std::string, Value>>;

struct Expected {
  std::uint16_t channel = 0;
  std::uint32_t sequence = 0;
  std::uint64_t log_time = 0;
  std::uint64_t publish_time = 0;
  Fields fields;
};

struct ChannelSpec {
  std::uint16_t id = 0;
  std::string topic;
  std::string type;  // schema name
  mc::KeyValues metadata;
};

/// What was written: channels, and every message in write (= file) order.
struct Written {
  std::vector<ChannelSpec> channels;
  std::vector<Expected> messages;
  mc::WriterStats stats;
  std::size_t count(std::uint16_t channel, std::size_t first_n = std::numeric_limits<std::size_t>::max()) const {
    std::size_t n = 0;
    for (std::size_t i = 0; i < messages.size() && i < first_n; ++i) n += messages[i].channel == channel;
    return n;
  }
};

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("interop_test: cannot read " + path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void write_bytes(const std::string& path, mc::ByteSpan bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  if (!out) throw std::runtime_error("interop_test: cannot write " + path);
}

/// Fixed-seed values that exercise the encoding: magnitudes from 1e-9 to
/// 1e7, negative zero, the smallest subnormal, the largest double, NaN and
/// infinities (a rig's transducer can deliver a NaN; the recorder records it).
class Values {
 public:
  explicit Values(std::uint64_t seed) : rng_(seed) {}
  double real(std::size_t k, double scale) {
    switch (k % 97) {
      case 7: return std::numeric_limits<double>::quiet_NaN();
      case 8: return std::numeric_limits<double>::infinity();
      case 9: return -std::numeric_limits<double>::infinity();
      case 10: return -0.0;
      case 11: return std::numeric_limits<double>::denorm_min();
      case 12: return std::numeric_limits<double>::max();
      case 13: return 1.0 / 3.0;
      default: return scale * normal_(rng_);
    }
  }
  std::uint64_t u64() { return rng_(); }  // full 64 bits: beyond 2^53 most of the time
  std::int64_t i64() { return static_cast<std::int64_t>(rng_()); }

 private:
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
};

template <class PubSub, class T>
Bytes serialize(const T& sample) {
  PubSub type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(const_cast<T*>(&sample))());
  if (!type.serialize(const_cast<T*>(&sample), &payload))
    throw std::runtime_error(std::string("interop_test: Fast DDS serialize failed for ") + type.getName());
  return Bytes(payload.data, payload.data + payload.length);
}

struct WriteOptions {
  std::size_t periods = 600;   // 1 kHz samples per fast topic (0.6 s)
  std::uint64_t chunk_ns = 20'000'000;
  bool close = true;           // false: leave the writer open and return the file as it is on disk now
};

constexpr std::uint64_t kT0 = 1'765'000'000'123'456'789ull;  // CLOCK_REALTIME-like: > 2^53 ns
constexpr std::uint64_t kMs = 1'000'000ull;

/// Writes the qcar topics as qcar-recorder does. With close = false the
/// writer is destroyed only after `snapshot` has been filled with the bytes
/// on disk, i.e. what a SIGKILLed recorder leaves behind.
Written write_file(const std::string& path, const WriteOptions& o, Bytes* snapshot = nullptr) {
  const std::string idl = read_text(QCAR_IDL_FILE);
  const mc::ByteSpan idl_bytes(reinterpret_cast<const std::uint8_t*>(idl.data()), idl.size());
  mc::WriterOptions wo;
  wo.chunk_duration_ns = o.chunk_ns;
  auto w = std::make_unique<mc::Writer>(path, wo);
  Written out;

  std::map<std::string, std::uint16_t> schemas;
  const auto channel = [&](const char* topic, const char* type, const char* reliability, const char* history) {
    if (!schemas.count(type)) schemas[type] = w->add_schema(type, "omgidl", idl_bytes);
    mc::KeyValues meta{{"reliability", reliability},
                       {"durability", "VOLATILE"},
                       {"history", history},
                       {"ownership", std::string(topic) == qcar::idl::topic::command ? "EXCLUSIVE" : "SHARED"},
                       {"dds_type", type}};
    const auto id = w->add_channel(schemas[type], topic, "cdr", meta);
    out.channels.push_back({id, topic, type, meta});
    return id;
  };
  const auto road = channel(qcar::idl::topic::road, "qcar::msg::RoadSample", "BEST_EFFORT", "KEEP_LAST 64");
  const auto meas = channel(qcar::idl::topic::measurement, "qcar::msg::Measurement", "BEST_EFFORT", "KEEP_LAST 64");
  const auto cmd = channel(qcar::idl::topic::command, "qcar::msg::ActuatorCommand", "BEST_EFFORT", "KEEP_LAST 64");
  const auto state = channel(qcar::idl::topic::state, "qcar::msg::PlantState", "BEST_EFFORT", "KEEP_LAST 64");
  const auto status = channel(qcar::idl::topic::status, "qcar::msg::Status", "RELIABLE", "KEEP_LAST 1");
  const auto ping = channel(qcar::idl::topic::ping, "qcar::msg::Ping", "RELIABLE", "KEEP_LAST 8");

  std::map<std::uint16_t, std::uint32_t> seq;
  const auto put = [&](std::uint16_t ch, std::uint64_t log_time, const Bytes& data, Fields fields) {
    Expected e{ch, ++seq[ch], log_time, log_time - 37'000 * (1 + seq[ch] % 5), std::move(fields)};
    w->write(mc::MessageView{e.channel, e.sequence, e.log_time, e.publish_time, data});
    out.messages.push_back(std::move(e));
  };

  Values v(20261214);
  const std::uint64_t rig = 0xFEDC'BA98'7654'3210ull;  // a key beyond 2^53
  for (std::size_t k = 0; k < o.periods; ++k) {
    const std::uint64_t t_ns = kT0 + k * kMs;
    const double t = 1e-3 * static_cast<double>(k);
    {
      qcar::msg::RoadSample s;
      s.rig(rig); s.seq(k); s.t(t); s.xr(v.real(k, 0.02)); s.vr(v.real(k + 1, 0.3));
      put(road, t_ns + 50'000, serialize<qcar::msg::RoadSamplePubSubType>(s),
          {{"rig", s.rig()}, {"seq", s.seq()}, {"t", s.t()}, {"xr", s.xr()}, {"vr", s.vr()}});
    }
    {
      qcar::msg::Measurement m;
      m.rig(rig); m.seq(k); m.t(t);
      m.xr(v.real(k, 0.02)); m.xb(v.real(k + 2, 0.01)); m.xw(v.real(k + 3, 0.015));
      m.vb(v.real(k + 4, 0.2)); m.vw(v.real(k + 5, 0.5)); m.fhyd(v.real(k + 6, 2e3));
      m.p1(1e7 + v.real(k + 20, 1e5)); m.p2(v.real(k + 30, 1e6)); m.ab(v.real(k + 40, 3.0)); m.xs(v.real(k + 50, 1e-9));
      put(meas, t_ns + 100'000, serialize<qcar::msg::MeasurementPubSubType>(m),
          {{"rig", m.rig()}, {"seq", m.seq()}, {"t", m.t()}, {"xr", m.xr()}, {"xb", m.xb()}, {"xw", m.xw()},
           {"vb", m.vb()}, {"vw", m.vw()}, {"fhyd", m.fhyd()}, {"p1", m.p1()}, {"p2", m.p2()}, {"ab", m.ab()},
           {"xs", m.xs()}});
    }
    {
      qcar::msg::ActuatorCommand c;
      c.rig(rig); c.seq(k); c.t(t); c.ua(v.real(k + 60, 2.0)); c.controller(v.u64());
      c.strength(k % 50 == 0 ? std::numeric_limits<std::int64_t>::min() : -static_cast<std::int64_t>(k));
      c.rx_ns(v.i64());
      put(cmd, t_ns + 300'000, serialize<qcar::msg::ActuatorCommandPubSubType>(c),
          {{"rig", c.rig()}, {"seq", c.seq()}, {"t", c.t()}, {"ua", c.ua()}, {"controller", c.controller()},
           {"strength", c.strength()}, {"rx_ns", c.rx_ns()}});
    }
    {
      qcar::msg::PlantState s;
      s.rig(rig); s.seq(k); s.t(t);
      s.xb(v.real(k + 70, 0.01)); s.vb(v.real(k + 71, 0.2)); s.xw(v.real(k + 72, 0.015)); s.vw(v.real(k + 73, 0.5));
      s.xr(v.real(k + 74, 0.02)); s.xs(v.real(k + 75, 1e-4)); s.p1(v.real(k + 76, 1e7)); s.p2(v.real(k + 77, 1e7));
      s.fhyd(v.real(k + 78, 2e3)); s.fsusp(v.real(k + 79, 1e3)); s.ffric(v.real(k + 80, 50.0));
      s.ab(v.real(k + 81, 3.0)); s.aw(v.real(k + 82, 30.0)); s.ua(v.real(k + 83, 2.0));
      s.stuck(k % 3 == 0 ? 1 : 0); s.cmd_seq(k == 0 ? 0 : k - 1); s.controller(k % 100 < 5 ? 0 : v.u64());
      put(state, t_ns + 400'000, serialize<qcar::msg::PlantStatePubSubType>(s),
          {{"rig", s.rig()}, {"seq", s.seq()}, {"t", s.t()}, {"xb", s.xb()}, {"vb", s.vb()}, {"xw", s.xw()},
           {"vw", s.vw()}, {"xr", s.xr()}, {"xs", s.xs()}, {"p1", s.p1()}, {"p2", s.p2()}, {"fhyd", s.fhyd()},
           {"fsusp", s.fsusp()}, {"ffric", s.ffric()}, {"ab", s.ab()}, {"aw", s.aw()}, {"ua", s.ua()},
           {"stuck", s.stuck()}, {"cmd_seq", s.cmd_seq()}, {"controller", s.controller()}});
    }
    if (k % 100 == 0) {  // 10 Hz heartbeats of two processes: strings, an enum, a boolean
      for (const char* who : {"plant", "controller-4242"}) {
        qcar::msg::Status s;
        const bool plant = std::string(who) == "plant";
        s.name(who); s.role(plant ? "plant" : "controller");
        s.state(static_cast<qcar::msg::ProcessState>((k / 100 + (plant ? 0 : 3)) % 6));
        s.seq(k); s.late_commands(v.u64() % 1000); s.missing_commands(k / 7); s.rejected_samples(k % 3);
        s.fallback(plant && (k / 100) % 2 == 1); s.active_controller(plant ? 4242 : 0);
        s.strength(plant ? 0 : -v.i64() / 3);
        put(status, t_ns + 600'000 + (plant ? 0 : 1000), serialize<qcar::msg::StatusPubSubType>(s),
            {{"name", std::string(s.name().c_str())}, {"role", std::string(s.role().c_str())},
             {"state", static_cast<std::uint32_t>(s.state())}, {"seq", s.seq()},
             {"late_commands", s.late_commands()}, {"missing_commands", s.missing_commands()},
             {"rejected_samples", s.rejected_samples()}, {"fallback", s.fallback()},
             {"active_controller", s.active_controller()}, {"strength", s.strength()}});
      }
    }
    if (k % 10 == 5) {  // an octet sequence of every length 0..59 (alignment of what follows a sequence)
      qcar::msg::Ping p;
      p.seq(k); p.t_ns(static_cast<std::int64_t>(t_ns));
      Bytes payload(k / 10);
      for (auto& b : payload) b = static_cast<std::uint8_t>(v.u64());
      p.payload(payload);
      put(ping, t_ns + 700'000, serialize<qcar::msg::PingPubSubType>(p),
          {{"seq", p.seq()}, {"t_ns", p.t_ns()}, {"payload", p.payload()}});
    }
  }
  out.stats = w->stats();
  if (!o.close) {
    if (snapshot) *snapshot = mc::load_file(path);
    // Destroying the writer would close the file properly: the snapshot taken
    // above is what a SIGKILL at this instant leaves.
  }
  w->close();
  out.stats = w->stats();
  return out;
}

// ------------------------------------------------------------ running node

struct NodeRun {
  int exit_code = -1;
  std::string out;
};

/// The node found at configure time, or $QCAR_INTEROP_NODE (to try another node version).
std::string node_exe() {
  const char* env = std::getenv("QCAR_INTEROP_NODE");
  return env && *env ? env : QCAR_NODE;
}

NodeRun run_node(const std::string& file, const std::string& mode = "auto") {
  std::string cmd;  // appended piecewise: GCC 12 warns falsely (-Wrestrict) on "..." + std::string chains
  for (const std::string& part : {std::string("'"), node_exe(), std::string("' '"), std::string(QCAR_READ_MCAP),
                                  std::string("' --reader "), mode, std::string(" '"), file, std::string("'")})
    cmd += part;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) throw std::runtime_error("interop_test: popen failed: " + cmd);
  NodeRun r;
  char buf[1 << 16];
  for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, p)) > 0;) r.out.append(buf, n);
  const int status = ::pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return r;
}

json read_with_node(const std::string& file, const std::string& mode = "auto") {
  const auto r = run_node(file, mode);
  if (r.exit_code != 0)
    throw std::runtime_error("interop_test: node read_mcap.mjs --reader " + mode + " " + file + " exited with " +
                             std::to_string(r.exit_code) + " (its stderr is above)");
  return json::parse(r.out);
}

// ------------------------------------------------------------ comparing

std::string describe(const json& j) { return j.dump().substr(0, 200); }

/// Compares one decoded field; returns "" or what differs.
std::string compare(const Value& want, const json& got) {
  struct V {
    const json& g;
    std::string operator()(double d) const {
      if (std::isnan(d)) return g == "NaN" ? "" : "want NaN, got " + describe(g);
      if (std::isinf(d)) return g == (d > 0 ? "Infinity" : "-Infinity") ? "" : "want infinity, got " + describe(g);
      if (!g.is_number()) return "want a number, got " + describe(g);
      const double x = g.get<double>();
      if (std::memcmp(&x, &d, sizeof d) != 0) {
        char b[96];
        std::snprintf(b, sizeof b, "want %.17g, got %.17g", d, x);
        return b;
      }
      return "";
    }
    std::string operator()(std::uint64_t u) const {
      if (!g.is_number_integer() || g.is_number_float() || (g.is_number_integer() && !g.is_number_unsigned() && u != 0))
        return "want uint64 " + std::to_string(u) + ", got " + describe(g);
      return g.get<std::uint64_t>() == u ? "" : "want " + std::to_string(u) + ", got " + describe(g);
    }
    std::string operator()(std::int64_t i) const {
      if (!g.is_number_integer()) return "want int64 " + std::to_string(i) + ", got " + describe(g);
      if (g.is_number_unsigned() && i < 0) return "want " + std::to_string(i) + ", got " + describe(g);
      return g.get<std::int64_t>() == i ? "" : "want " + std::to_string(i) + ", got " + describe(g);
    }
    std::string operator()(std::uint32_t u) const {
      return g.is_number_unsigned() && g.get<std::uint64_t>() == u ? ""
                                                                    : "want " + std::to_string(u) + ", got " + describe(g);
    }
    std::string operator()(bool b) const {
      return g.is_boolean() && g.get<bool>() == b ? "" : std::string("want ") + (b ? "true" : "false") + ", got " +
                                                             describe(g);
    }
    std::string operator()(const std::string& s) const {
      return g.is_string() && g.get<std::string>() == s ? "" : "want \"" + s + "\", got " + describe(g);
    }
    std::string operator()(const Bytes& b) const {
      if (!g.is_array() || g.size() != b.size())
        return "want " + std::to_string(b.size()) + " octets, got " + describe(g);
      for (std::size_t i = 0; i < b.size(); ++i)
        if (!g[i].is_number_unsigned() || g[i].get<std::uint64_t>() != b[i])
          return "octet " + std::to_string(i) + ": want " + std::to_string(b[i]) + ", got " + describe(g[i]);
      return "";
    }
  };
  return std::visit(V{got}, want);
}

const json& channel_json(const json& out, const std::string& topic) {
  for (const auto& c : out.at("channels"))
    if (c.at("topic") == topic) return c;
  throw std::runtime_error("interop_test: the npm readers report no channel '" + topic + "'");
}

/// Expects the npm readers' view `out` to hold, per channel, exactly the
/// first `n_written` messages of `w` (in file order), every value equal.
/// Returns the number of messages compared.
std::size_t expect_decoded(const json& out, const Written& w, std::size_t n_written) {
  std::size_t compared = 0, mismatches = 0;
  EXPECT_EQ(out.at("channels").size(), w.channels.size());
  std::size_t total = 0;
  for (const auto& spec : w.channels) {
    SCOPED_TRACE("topic " + spec.topic);
    const json& c = channel_json(out, spec.topic);
    EXPECT_EQ(c.at("id").get<int>(), spec.id);
    EXPECT_EQ(c.at("schema_name"), spec.type);
    EXPECT_EQ(c.at("schema_encoding"), "omgidl");
    EXPECT_EQ(c.at("message_encoding"), "cdr");
    EXPECT_EQ(c.at("metadata").get<mc::KeyValues>(), spec.metadata);
    const json& msgs = c.at("messages");
    const std::size_t want_n = w.count(spec.id, n_written);
    EXPECT_EQ(c.at("message_count").get<std::size_t>(), want_n);
    EXPECT_EQ(msgs.size(), want_n);
    total += msgs.size();
    std::size_t j = 0;
    for (std::size_t i = 0; i < n_written && j < msgs.size(); ++i) {
      const Expected& e = w.messages[i];
      if (e.channel != spec.id) continue;
      const json& m = msgs[j++];
      const auto where = spec.topic + " message #" + std::to_string(j - 1);
      const auto fail = [&](const std::string& what) {
        if (++mismatches <= 20) ADD_FAILURE() << where << ": " << what;
      };
      if (m.at("sequence").get<std::uint64_t>() != e.sequence) fail("sequence " + describe(m.at("sequence")));
      if (m.at("log_time").get<std::uint64_t>() != e.log_time) fail("log_time " + describe(m.at("log_time")));
      if (m.at("publish_time").get<std::uint64_t>() != e.publish_time)
        fail("publish_time " + describe(m.at("publish_time")));
      const json& d = m.at("data");
      if (!d.is_object() || d.size() != e.fields.size()) {
        fail("decoded " + describe(d) + ": want " + std::to_string(e.fields.size()) + " fields");
        continue;
      }
      for (const auto& [name, want] : e.fields) {
        if (!d.contains(name)) {
          fail("no field '" + name + "' in " + describe(d));
          continue;
        }
        const auto why = compare(want, d.at(name));
        if (!why.empty()) fail(name + ": " + why);
      }
      ++compared;
    }
  }
  EXPECT_EQ(out.at("message_count").get<std::size_t>(), total);
  EXPECT_EQ(mismatches, 0u) << "decoded values differ from what was written (first 20 shown)";
  return compared;
}

class McapInterop : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() / ("qcar_interop_" + std::to_string(::getpid()) + "_" + info->name());
    fs::create_directories(dir_);
  }
  void TearDown() override {
    if (HasFailure())
      std::cerr << "files kept in " << dir_ << "\n";
    else
      fs::remove_all(dir_);
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

// ------------------------------------------------------------ tests

TEST_F(McapInterop, IndexedReaderDecodesEveryMessage) {
  const auto file = path("complete.mcap");
  const auto w = write_file(file, {});
  ASSERT_GE(w.stats.chunks, 20u) << "several chunks wanted";
  const json out = read_with_node(file);
  std::cout << "node " << out.at("node").get<std::string>() << ", @mcap/core indexed reader: "
            << out.at("message_count") << " messages in " << out.at("chunks") << " chunks, " << out.at("size")
            << " bytes\n";
  EXPECT_EQ(out.at("reader"), "indexed");
  EXPECT_TRUE(out.at("complete").get<bool>());
  EXPECT_EQ(out.at("header").at("library"), "qcar");
  EXPECT_EQ(out.at("header").at("profile"), "");
  EXPECT_EQ(out.at("chunks").get<std::uint64_t>(), w.stats.chunks);
  const json& st = out.at("statistics");
  EXPECT_EQ(st.at("message_count").get<std::uint64_t>(), w.messages.size());
  EXPECT_EQ(st.at("channel_count").get<std::size_t>(), w.channels.size());
  EXPECT_EQ(st.at("schema_count").get<std::size_t>(), w.channels.size());  // one type per topic here
  EXPECT_EQ(st.at("chunk_count").get<std::uint64_t>(), w.stats.chunks);
  EXPECT_EQ(st.at("message_start_time").get<std::uint64_t>(), w.messages.front().log_time);
  EXPECT_EQ(st.at("message_end_time").get<std::uint64_t>(), w.messages.back().log_time);
  for (const auto& c : w.channels)
    EXPECT_EQ(st.at("channel_message_counts").at(std::to_string(c.id)).get<std::size_t>(), w.count(c.id)) << c.topic;
  EXPECT_EQ(expect_decoded(out, w, w.messages.size()), w.messages.size());
}

TEST_F(McapInterop, StreamReaderDecodesEveryMessageOfACompleteFile) {
  const auto file = path("complete.mcap");
  const auto w = write_file(file, {});
  const json out = read_with_node(file, "stream");
  std::cout << "@mcap/core stream reader: " << out.at("message_count") << " messages in " << out.at("chunks")
            << " chunks\n";
  EXPECT_EQ(out.at("reader"), "stream");
  EXPECT_TRUE(out.at("complete").get<bool>()) << "Footer and trailing magic read";
  EXPECT_TRUE(out.at("data_end").get<bool>());
  EXPECT_EQ(out.at("bytes_unparsed").get<std::uint64_t>(), 0u);
  EXPECT_EQ(out.at("chunks").get<std::uint64_t>(), w.stats.chunks);
  EXPECT_EQ(expect_decoded(out, w, w.messages.size()), w.messages.size());
}

// What a SIGKILLed recorder leaves: the file as it is on disk while the
// writer is open (complete chunks only; the open chunk is in memory).
TEST_F(McapInterop, StreamReaderReadsAKilledRecordersFile) {
  const auto file = path("open.mcap");
  Bytes snapshot;
  WriteOptions o;
  o.close = false;
  const auto w = write_file(file, o, &snapshot);
  const auto killed = path("killed.mcap");
  write_bytes(killed, snapshot);

  const auto own = mc::read_all(snapshot, killed);
  EXPECT_TRUE(own.scan.truncated);
  const std::size_t n = own.messages.size();
  ASSERT_GT(n, 0u);
  ASSERT_LT(n, w.messages.size());
  for (std::size_t i = 0; i < n; ++i) {  // qcar's reader: a prefix of what was written
    ASSERT_EQ(own.messages[i].channel_id, w.messages[i].channel) << i;
    ASSERT_EQ(own.messages[i].log_time, w.messages[i].log_time) << i;
  }
  // At most the open chunk is lost: every lost message lies within one chunk duration of the last one.
  EXPECT_LT(w.messages.back().log_time - w.messages[n].log_time, WriteOptions{}.chunk_ns);

  const json out = read_with_node(killed);  // auto: no summary, so the stream reader
  std::cout << "killed recorder's file (" << snapshot.size() << " bytes): @mcap/core stream reader decoded "
            << out.at("message_count") << " of " << w.messages.size() << " written, qcar's reader recovers " << n
            << "\n";
  EXPECT_EQ(out.at("reader"), "stream");
  EXPECT_TRUE(out.contains("indexed_error"));
  EXPECT_FALSE(out.at("complete").get<bool>());
  EXPECT_FALSE(out.at("data_end").get<bool>());
  EXPECT_EQ(out.at("bytes_unparsed").get<std::uint64_t>(), 0u) << "the writer writes whole chunks";
  EXPECT_EQ(out.at("chunks").get<std::uint64_t>(), own.scan.chunks);
  EXPECT_EQ(expect_decoded(out, w, n), n);
}

// Cuts of a complete file: inside the last chunk (a write torn by the kill),
// just before DataEnd, and inside the summary.
TEST_F(McapInterop, StreamReaderReadsTruncatedFiles) {
  const auto file = path("complete.mcap");
  const auto w = write_file(file, {});
  const Bytes full = mc::load_file(file);
  const mc::IndexedReader index(full, file);
  const auto& chunks = index.chunk_indexes();
  ASSERT_GE(chunks.size(), 2u);
  const auto& last = chunks.back();
  std::size_t in_last = 0;
  for (const auto& m : w.messages) in_last += m.log_time >= last.message_start_time;
  ASSERT_GT(in_last, 0u);

  struct Cut {
    std::string name;
    std::uint64_t at;
    std::size_t messages;  // expected to survive
  };
  const std::uint64_t after_indexes = last.chunk_start_offset + last.chunk_length + last.message_index_length;
  const std::vector<Cut> cuts = {
      {"mid_last_chunk", last.chunk_start_offset + last.chunk_length / 2, w.messages.size() - in_last},
      {"last_chunk_record_header", last.chunk_start_offset + 5, w.messages.size() - in_last},
      {"before_data_end", after_indexes, w.messages.size()},
      {"mid_summary", (full.size() + after_indexes) / 2, w.messages.size()},
  };
  for (const auto& cut : cuts) {
    SCOPED_TRACE("cut " + cut.name + " at byte " + std::to_string(cut.at) + " of " + std::to_string(full.size()));
    ASSERT_LT(cut.at, full.size());
    const auto cut_file = path(cut.name + ".mcap");
    const mc::ByteSpan bytes(full.data(), cut.at);
    write_bytes(cut_file, bytes);
    const auto own = mc::read_all(bytes, cut_file);
    EXPECT_TRUE(own.scan.truncated);
    EXPECT_EQ(own.messages.size(), cut.messages);

    const json out = read_with_node(cut_file);
    std::cout << "cut " << cut.name << " at " << cut.at << " of " << full.size() << " bytes: @mcap/core "
              << out.at("reader").get<std::string>() << " reader decoded " << out.at("message_count") << " of "
              << w.messages.size() << " (qcar's reader: " << own.messages.size() << ")\n";
    EXPECT_EQ(out.at("reader"), "stream");
    EXPECT_FALSE(out.at("complete").get<bool>());
    EXPECT_EQ(out.at("message_count").get<std::size_t>(), own.messages.size());
    EXPECT_EQ(expect_decoded(out, w, cut.messages), cut.messages);
  }
}

// The script must fail, not skip, when the readers reject something: a
// corrupted chunk (CRC / zstd) and a message too short for its type.
TEST_F(McapInterop, ReaderFailuresMakeTheScriptFail) {
  const auto file = path("complete.mcap");
  write_file(file, {});
  Bytes bytes = mc::load_file(file);
  const mc::IndexedReader index(bytes, file);
  const auto& c = index.chunk_indexes().at(1);
  bytes[c.chunk_start_offset + c.chunk_length - 10] ^= 0x5A;  // inside the compressed records
  const auto corrupt = path("corrupt.mcap");
  write_bytes(corrupt, bytes);
  for (const char* mode : {"indexed", "stream"}) {
    const auto r = run_node(corrupt, mode);
    EXPECT_NE(r.exit_code, 0) << mode << " reader accepted a corrupted chunk";
  }

  const auto short_file = path("short.mcap");
  {
    const std::string idl = read_text(QCAR_IDL_FILE);
    mc::Writer w(short_file);
    const auto s = w.add_schema("qcar::msg::Measurement", "omgidl",
                                mc::ByteSpan(reinterpret_cast<const std::uint8_t*>(idl.data()), idl.size()));
    const auto ch = w.add_channel(s, qcar::idl::topic::measurement, "cdr");
    qcar::msg::Measurement m;
    const Bytes good = serialize<qcar::msg::MeasurementPubSubType>(m);
    w.write(mc::MessageView{ch, 1, kT0, kT0, good});
    const Bytes cut(good.begin(), good.begin() + 20);
    w.write(mc::MessageView{ch, 2, kT0 + kMs, kT0 + kMs, cut});
    w.close();
  }
  const auto r = run_node(short_file);
  EXPECT_NE(r.exit_code, 0) << "a 20-byte Measurement decoded: " << r.out.substr(0, 300);
}

#ifdef QCAR_BIN_DIR
// ------------------------------------------------------------ a real recording

/// Compares the npm readers' decoding of every message of `file` with qcar's
/// own decoder (cdr.h, from the same embedded schema): same messages, same
/// fields, same values bit for bit. Returns the number of messages compared.
std::size_t expect_same_as_qcar(const json& out, const mc::McapFile& own) {
  namespace cdr = qcar::recorder::cdr;
  struct Decoder {
    cdr::TypeSet types;
    const cdr::StructType* type = nullptr;
  };
  std::map<std::uint16_t, Decoder> decoders;
  for (const auto& [id, c] : own.channels) {
    const auto& s = own.schemas.at(c.schema_id);
    auto& d = decoders[id];
    d.types = cdr::TypeSet::parse(std::string(s.data.begin(), s.data.end()), s.name);
    d.type = &d.types.find(s.name);
  }
  using Key = std::tuple<std::uint16_t, std::uint64_t, std::uint32_t>;  // channel, log time, sequence
  std::map<Key, const mc::Message*> by_key;
  for (const auto& m : own.messages) EXPECT_TRUE(by_key.emplace(Key{m.channel_id, m.log_time, m.sequence}, &m).second);

  std::size_t compared = 0, mismatches = 0;
  EXPECT_EQ(out.at("channels").size(), own.channels.size());
  for (const auto& c : out.at("channels")) {
    const auto id = c.at("id").get<std::uint16_t>();
    const auto& d = decoders.at(id);
    for (const auto& m : c.at("messages")) {
      const Key key{id, m.at("log_time").get<std::uint64_t>(), m.at("sequence").get<std::uint32_t>()};
      const auto it = by_key.find(key);
      const auto where = c.at("topic").get<std::string>() + " sequence " + std::to_string(std::get<2>(key));
      const auto fail = [&](const std::string& what) {
        if (++mismatches <= 20) ADD_FAILURE() << where << ": " << what;
      };
      if (it == by_key.end()) {
        fail("not in the file as qcar reads it");
        continue;
      }
      if (m.at("publish_time").get<std::uint64_t>() != it->second->publish_time) fail("publish_time differs");
      const cdr::Fields f = cdr::decode(d.types, *d.type, it->second->data);
      const json& got = m.at("data");
      if (got.size() != f.size()) fail("decoded " + describe(got) + ": qcar decodes " + std::to_string(f.size()) + " fields");
      for (std::size_t i = 0; i < f.size() && i < d.type->members.size(); ++i) {
        const auto& [name, v] = f[i];
        const auto& member = d.type->members[i];  // qcar's topic types: flat structs, one field per member
        if (!got.contains(name)) {
          fail("no field '" + name + "'");
          continue;
        }
        std::string why;
        if (member.kind == cdr::Kind::Enum) {
          const auto& e = d.types.enums().at(member.type).enumerators;
          const json& g = got.at(name);
          why = g.is_number_unsigned() && g.get<std::size_t>() < e.size() && e[g.get<std::size_t>()] == std::get<std::string>(v)
                    ? ""
                    : "enum: want " + std::get<std::string>(v) + ", got " + describe(g);
        } else {
          why = std::visit([&](const auto& x) { return compare(Value(x), got.at(name)); }, v);
        }
        if (!why.empty()) fail(name + ": " + why);
      }
      ++compared;
    }
  }
  EXPECT_EQ(mismatches, 0u) << "the npm readers decode differently from qcar's decoder (first 20 shown)";
  return compared;
}

// `qcar run --record FILE` of the default scenario
// (no scenario file: active rig, PA, the step road, lockstep), which starts
// qcar-recorder before the other processes and stops it last: the npm
// readers decode the whole file, as qcar reads it, and it holds every period.
TEST_F(McapInterop, RecordedQcarRunDecodesCompletely) {
  using namespace std::chrono_literals;
  const std::string bin = QCAR_BIN_DIR;
  // Above idl::private_domain()'s 1..200 (qcar run's and the DDS tests' own), so a
  // parallel test's rig never shares this run's domain.
  const int domain = 201 + static_cast<int>(::getpid() % 32);
  const auto file = path("run.mcap");
  const auto run_log = path("run.log");
  qcar::idl::Process run(bin + "/qcar",
                         {"run", "--record", file, "--domain", std::to_string(domain), "--out", path("run")}, run_log);
  const auto run_code = run.wait(100s);
  ASSERT_TRUE(run_code.has_value()) << "qcar run did not finish in 100 s: " << read_text(run_log);
  ASSERT_EQ(*run_code, 0) << read_text(run_log);

  const auto summary = json::parse(read_text(path("run") + "/summary.json"));
  const auto periods = summary.at("plant").at("periods").get<std::size_t>();
  const auto own = mc::read_all(mc::load_file(file), file);
  ASSERT_FALSE(own.scan.truncated) << own.scan.truncation;
  std::map<std::string, std::size_t> own_counts;
  for (const auto& m : own.messages) ++own_counts[own.channels.at(m.channel_id).topic];

  const json out = read_with_node(file);
  EXPECT_EQ(out.at("reader"), "indexed");
  EXPECT_EQ(out.at("message_count").get<std::size_t>(), own.messages.size());
  std::cout << "qcar run --record (default scenario, " << periods << " periods): " << own.messages.size()
            << " messages in " << out.at("chunks") << " chunks; @mcap/core + omgidl-serialization decoded "
            << out.at("message_count") << ":";
  for (const auto& c : out.at("channels")) {
    const auto topic = c.at("topic").get<std::string>();
    std::cout << " " << topic << " " << c.at("message_count");
    EXPECT_EQ(c.at("message_count").get<std::size_t>(), own_counts[topic]) << topic;
  }
  std::cout << "\n";
  EXPECT_EQ(expect_same_as_qcar(out, own), own.messages.size());
  const json stream = read_with_node(file, "stream");
  EXPECT_TRUE(stream.at("complete").get<bool>());
  EXPECT_EQ(expect_same_as_qcar(stream, own), own.messages.size());

  // The recording is the run: the recorder's own counts (its metadata), and
  // every period's measurement and plant state (seq 0 .. periods-1, as the
  // npm readers decode them), none lost. (The plant may send a measurement
  // twice, e.g. seq 0 again while the controller joins: recorded as seen on
  // the wire, counted as seq_backwards.)
  const json* meta = nullptr;
  for (const auto& m : stream.at("metadata"))
    if (m.at("name") == "qcar.recorder") meta = &m.at("metadata");
  ASSERT_NE(meta, nullptr) << "no qcar.recorder metadata";
  for (const char* topic : {qcar::idl::topic::measurement, qcar::idl::topic::state}) {
    SCOPED_TRACE(topic);
    const auto recorded = std::stoull(meta->at(std::string(topic) + ".messages").get<std::string>());
    const auto lost = std::stoull(meta->at(std::string(topic) + ".seq_gaps").get<std::string>());
    EXPECT_EQ(own_counts[topic], recorded);
    std::set<std::uint64_t> seqs;
    for (const auto& m : channel_json(out, topic).at("messages")) seqs.insert(m.at("data").at("seq").get<std::uint64_t>());
    ASSERT_FALSE(seqs.empty());
    EXPECT_EQ(*seqs.begin(), 0u);
    EXPECT_EQ(*seqs.rbegin(), periods - 1);
    EXPECT_EQ(lost, 0u);
    EXPECT_EQ(std::stoull(meta->at(std::string(topic) + ".dds_sample_lost").get<std::string>()), 0u);
    EXPECT_EQ(seqs.size(), periods) << "distinct seq recorded " << seqs.size() << ", lost " << lost;
  }
  // qcar run's summary names the file and gives the same counts.
  ASSERT_TRUE(summary.contains("recording")) << summary.dump(2);
  EXPECT_EQ(summary.at("recording").at("lost").get<std::size_t>(), 0u);
  EXPECT_EQ(summary.at("recording").at("messages").get<std::size_t>(), own.messages.size());
}
#endif  // QCAR_BIN_DIR

}  // namespace
