// qcar-recorder as a real process on a private domain: what it records
// against what was published, after SIGTERM and after SIGKILL.
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <thread>

#include "qcar/idl/dds.h"
#include "qcar/recorder/cdr.h"
#include "qcar/recorder/mcap.h"
#include "recorder_node.h"
#include <fstream>

extern char** environ;

namespace qi = qcar::idl;
namespace mc = qcar::recorder::mcap;
namespace cdr = qcar::recorder::cdr;
namespace fs = std::filesystem;
using namespace std::chrono_literals;

namespace {

struct Child {
  pid_t pid = -1;
  double cpu_s = 0;  ///< user + system CPU of the child, once reaped
  explicit Child(const std::vector<std::string>& args) {
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    if (posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ) != 0) pid = -1;
  }
  int wait_exit(std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
      int st = 0;
      struct rusage ru {};
      const pid_t r = ::wait4(pid, &st, WNOHANG, &ru);
      if (r == pid) {
        pid = -1;
        cpu_s = static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
                1e-6 * static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
        return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
      }
      std::this_thread::sleep_for(10ms);
    }
    return -1;
  }
  ~Child() {
    if (pid > 0) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, nullptr, 0);
    }
  }
};

struct Published {
  std::vector<qcar::msg::Measurement> m;
};

// Publishes n measurements at about `rate` Hz once the recorder has matched.
Published publish(int domain, std::size_t n, double rate) {
  qi::Participant p(domain, qi::Transport::Shm, "recorder-test-pub");
  auto w = p.writer<qcar::msg::Measurement, qcar::msg::MeasurementPubSubType>(
      qi::topic::measurement, qi::endpoint_profile("lockstep", "measurement", true, qi::Transport::Shm));
  EXPECT_TRUE(w.wait_matched(1, 20s)) << "qcar-recorder never matched";
  // The writer has matched the recorder's reader; give the reader's side of
  // discovery time to match the writer too (volatile samples sent before
  // that are not the recorder's to lose).
  std::this_thread::sleep_for(1s);
  Published out;
  const auto period = std::chrono::duration<double>(1.0 / rate);
  const auto t0 = std::chrono::steady_clock::now();
  for (std::size_t k = 0; k < n; ++k) {
    qcar::msg::Measurement s;
    s.rig(1);
    s.seq(k);
    s.t(1e-3 * static_cast<double>(k));
    s.xb(0.01 * std::sin(0.01 * static_cast<double>(k)));
    s.xw(-1.0 / (1.0 + static_cast<double>(k)));
    w.write(s);
    out.m.push_back(s);
    std::this_thread::sleep_until(t0 + (static_cast<double>(k) + 1) * period);
  }
  std::this_thread::sleep_for(500ms);  // let the recorder's timer close the last chunk
  return out;
}

std::string idl_of(const mc::McapFile& f) {
  const auto& s = f.schemas.begin()->second;
  return std::string(s.data.begin(), s.data.end());
}

void expect_recorded(const mc::McapFile& f, const Published& pub) {
  ASSERT_EQ(f.channels.size(), 1u);
  const auto& ch = f.channels.begin()->second;
  EXPECT_EQ(ch.topic, "qcar/measurement");
  EXPECT_EQ(ch.message_encoding, "cdr");
  EXPECT_EQ(ch.metadata.at("reliability"), "RELIABLE");
  EXPECT_EQ(f.schemas.at(ch.schema_id).name, "qcar::msg::Measurement");
  EXPECT_EQ(f.schemas.at(ch.schema_id).encoding, "omgidl");
  const auto ts = cdr::TypeSet::parse(idl_of(f));
  const auto& type = ts.find("qcar::msg::Measurement");
  ASSERT_EQ(f.messages.size(), pub.m.size());
  for (std::size_t k = 0; k < pub.m.size(); ++k) {
    const auto fields = cdr::decode(ts, type, f.messages[k].data);
    ASSERT_EQ(std::get<std::uint64_t>(fields[1].second), pub.m[k].seq());
    ASSERT_EQ(std::get<double>(fields[4].second), pub.m[k].xb());  // bit-exact
    ASSERT_EQ(std::get<double>(fields[5].second), pub.m[k].xw());
    ASSERT_GE(f.messages[k].log_time, f.messages[k].publish_time);
  }
}

class RecorderApp : public ::testing::Test {
 protected:
  void SetUp() override {
    qi::load_profiles(QCAR_PROFILES_FILE);
    dir_ = fs::temp_directory_path() / ("qcar_recorder_app_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::vector<std::string> args(const std::string& out, int domain) {
    return {QCAR_RECORDER_BIN, "--out", out, "--domain", std::to_string(domain), "--topics", "qcar/measurement",
            "--profiles", QCAR_PROFILES_FILE, "--chunk-ms", "50"};
  }
  fs::path dir_;
};

}  // namespace

TEST_F(RecorderApp, SigtermClosesAFileWithEverythingPublished) {
  const int domain = qi::private_domain(11);
  const auto out = (dir_ / "term.mcap").string();
  Child rec(args(out, domain));
  ASSERT_GT(rec.pid, 0);
  const auto pub = publish(domain, 1500, 2000.0);
  ::kill(rec.pid, SIGTERM);
  ASSERT_EQ(rec.wait_exit(10s), 130);  // stopped by a signal (the file is complete)
  std::printf("qcar-recorder CPU: %.3f s for 1500 messages at 2 kHz (%.1f us per message, start-up included)\n",
              rec.cpu_s, 1e6 * rec.cpu_s / 1500);
  const auto bytes = mc::load_file(out);
  const auto f = mc::read_all(bytes, out);
  EXPECT_FALSE(f.scan.truncated) << f.scan.truncation;
  EXPECT_TRUE(mc::has_valid_summary(bytes));
  expect_recorded(f, pub);
  ASSERT_EQ(f.metadata.size(), 1u);
  EXPECT_EQ(f.metadata[0].metadata.at("qcar/measurement.seq_gaps"), "0");
  EXPECT_EQ(f.metadata[0].metadata.at("qcar/measurement.messages"), "1500");
}

TEST_F(RecorderApp, SigkillLeavesAStreamReadableFileLosingAtMostTheOpenChunk) {
  const int domain = qi::private_domain(23);
  const auto out = (dir_ / "kill.mcap").string();
  Child rec(args(out, domain));
  ASSERT_GT(rec.pid, 0);
  const auto pub = publish(domain, 1000, 1000.0);  // then 0.5 s quiet: the timer closes the last chunk
  ::kill(rec.pid, SIGKILL);
  ASSERT_EQ(rec.wait_exit(10s), 128 + SIGKILL);
  const auto f = mc::read_all(mc::load_file(out), out);  // no recovery step
  EXPECT_TRUE(f.scan.truncated);
  expect_recorded(f, pub);
  // And `recover` gives it its summary.
  const auto fixed = (dir_ / "fixed.mcap").string();
  const auto r = mc::recover(out, fixed);
  EXPECT_EQ(r.messages, pub.m.size());
  EXPECT_TRUE(mc::has_valid_summary(mc::load_file(fixed)));
}

namespace {

// An MCAP file of n measurements `dt_ms` apart, as qcar-recorder writes them.
std::vector<qcar::msg::Measurement> write_measurements(const std::string& path, std::size_t n, double dt_ms) {
  mc::Writer w(path);
  const std::string idl = qcar::recorder_app::qcar_idl_text();
  const auto s = w.add_schema("qcar::msg::Measurement", "omgidl",
                              mc::ByteSpan(reinterpret_cast<const std::uint8_t*>(idl.data()), idl.size()));
  const auto c = w.add_channel(s, "qcar/measurement", "cdr", {});
  qcar::msg::MeasurementPubSubType type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.m_typeSize);
  std::vector<qcar::msg::Measurement> out;
  for (std::size_t k = 0; k < n; ++k) {
    qcar::msg::Measurement m;
    m.rig(1);
    m.seq(k);
    m.t(1e-3 * dt_ms * static_cast<double>(k));
    m.xb(std::cos(0.1 * static_cast<double>(k)) * 1e-3);
    m.ab(1.0 / 3.0 + static_cast<double>(k));
    payload.length = 0;
    payload.pos = 0;
    EXPECT_TRUE(type.serialize(&m, &payload));
    const auto t = static_cast<std::uint64_t>(1e6 * dt_ms * static_cast<double>(k)) + 5'000'000'000ull;
    w.write(mc::MessageView{c, static_cast<std::uint32_t>(k), t, t, mc::ByteSpan(payload.data, payload.length)});
    out.push_back(m);
  }
  w.close();
  return out;
}

}  // namespace

TEST_F(RecorderApp, ReplayPublishesTheRecordingWithScaledTiming) {
  // Replay a recording while qcar-recorder records it again: the CDR bytes
  // must come back identical, spread over the recorded time / --rate.
  const int domain = qi::private_domain(37);
  const auto file = (dir_ / "replay.mcap").string();
  const auto sent = write_measurements(file, 200, 5.0);  // 0.995 s recorded
  const auto again = (dir_ / "again.mcap").string();
  Child rec(args(again, domain));
  ASSERT_GT(rec.pid, 0);
  Child rep({QCAR_REPLAY_BIN, file, "--domain", std::to_string(domain), "--speed", "4", "--wait-readers", "1",
             "--profiles", QCAR_PROFILES_FILE});
  ASSERT_GT(rep.pid, 0);
  ASSERT_EQ(rep.wait_exit(30s), 0);
  std::this_thread::sleep_for(300ms);
  ::kill(rec.pid, SIGTERM);
  ASSERT_EQ(rec.wait_exit(10s), 130);  // stopped by a signal (the file is complete)
  const auto original = mc::read_all(mc::load_file(file), file);
  const auto replayed = mc::read_all(mc::load_file(again), again);
  ASSERT_EQ(replayed.messages.size(), sent.size());
  for (std::size_t k = 0; k < sent.size(); ++k) ASSERT_EQ(replayed.messages[k].data, original.messages[k].data) << k;
  // The replay's pacing shows in the source timestamps (publish_time).
  const double span =
      static_cast<double>(replayed.messages.back().publish_time - replayed.messages.front().publish_time) * 1e-9;
  EXPECT_GT(span, 0.995 / 4 * 0.9);  // the recorded 0.995 s at --rate 4
  EXPECT_LT(span, 0.995 / 4 + 0.5);
}

TEST_F(RecorderApp, ReplayRefusesCorruptAndForeignFiles) {
  const auto bad = (dir_ / "bad.mcap").string();
  std::ofstream(bad) << "definitely not MCAP";
  Child a({QCAR_REPLAY_BIN, bad, "--profiles", QCAR_PROFILES_FILE});
  EXPECT_EQ(a.wait_exit(20s), 2);
  const auto file = (dir_ / "ok.mcap").string();
  write_measurements(file, 10, 1.0);
  Child b({QCAR_REPLAY_BIN, file, "--topics", "qcar/nope", "--profiles", QCAR_PROFILES_FILE});
  EXPECT_EQ(b.wait_exit(20s), 2);
}

// The recorder keeps up with a 10 kHz total message rate
// in real time (best-effort writers: nothing waits for it) with zero losses.
// Four topics at 2.5 kHz each for 3 s, written by this process with the
// real-time writer profiles; the file must hold every message, in order,
// with no sequence gap and no DDS sample-lost in its metadata.
TEST_F(RecorderApp, KeepsUpWithTenKilohertzInRealTimeWithoutLoss) {
  const int domain = qi::private_domain(53);
  const auto out = (dir_ / "10khz.mcap").string();
  Child rec({QCAR_RECORDER_BIN, "--out", out, "--domain", std::to_string(domain), "--timing", "realtime",
             "--profiles", QCAR_PROFILES_FILE, "--topics", "qcar/road,qcar/measurement,qcar/command,qcar/state"});
  ASSERT_GT(rec.pid, 0);
  const auto tr = qi::Transport::Shm;
  const double per_topic_hz = 2500, seconds = 3;
  const auto n = static_cast<std::uint64_t>(per_topic_hz * seconds);
  {
    qi::Participant p(domain, tr, "recorder-10khz-pub");
    auto road = p.writer<qcar::msg::RoadSample, qcar::msg::RoadSamplePubSubType>(
        qi::topic::road, qi::endpoint_profile("realtime", "road", true, tr));
    auto meas = p.writer<qcar::msg::Measurement, qcar::msg::MeasurementPubSubType>(
        qi::topic::measurement, qi::endpoint_profile("realtime", "measurement", true, tr));
    auto cmd = p.writer<qcar::msg::ActuatorCommand, qcar::msg::ActuatorCommandPubSubType>(
        qi::topic::command, qi::endpoint_profile("realtime", "command", true, tr), 10u);
    auto state = p.writer<qcar::msg::PlantState, qcar::msg::PlantStatePubSubType>(
        qi::topic::state, qi::endpoint_profile("realtime", "state", true, tr));
    ASSERT_TRUE(road.wait_matched(1, 20s) && meas.wait_matched(1, 20s) && cmd.wait_matched(1, 20s) &&
                state.wait_matched(1, 20s))
        << "qcar-recorder never matched";
    std::this_thread::sleep_for(1s);  // the readers' side of discovery (best effort: nothing is resent)
    const auto period = std::chrono::duration<double>(1.0 / per_topic_hz);
    const auto t0 = std::chrono::steady_clock::now();
    for (std::uint64_t k = 0; k < n; ++k) {
      const double t = static_cast<double>(k) / per_topic_hz;
      qcar::msg::RoadSample r;
      r.rig(1);
      r.seq(k);
      r.t(t);
      road.write(r);
      qcar::msg::Measurement m;
      m.rig(1);
      m.seq(k);
      m.t(t);
      meas.write(m);
      qcar::msg::ActuatorCommand c;
      c.rig(1);
      c.seq(k);
      c.t(t);
      c.ua(1e-3 * static_cast<double>(k));
      cmd.write(c);
      qcar::msg::PlantState s;
      s.rig(1);
      s.seq(k);
      s.t(t);
      state.write(s);
      std::this_thread::sleep_until(t0 + (static_cast<double>(k) + 1) * period);
    }
    const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("published %llu messages on 4 topics in %.3f s (%.0f msg/s)\n",
                static_cast<unsigned long long>(4 * n), took, 4.0 * static_cast<double>(n) / took);
    EXPECT_LT(took, seconds * 1.25) << "the publisher itself could not hold 10 kHz";
    std::this_thread::sleep_for(500ms);
  }
  ::kill(rec.pid, SIGTERM);
  ASSERT_EQ(rec.wait_exit(20s), 130);
  std::printf("qcar-recorder CPU: %.3f s for %llu messages (%.1f us per message, start-up included)\n", rec.cpu_s,
              static_cast<unsigned long long>(4 * n), 1e6 * rec.cpu_s / (4.0 * static_cast<double>(n)));
  const auto f = mc::read_all(mc::load_file(out), out);
  ASSERT_EQ(f.metadata.size(), 1u);
  const auto& md = f.metadata[0].metadata;
  for (const char* topic : {"qcar/road", "qcar/measurement", "qcar/command", "qcar/state"}) {
    SCOPED_TRACE(topic);
    const std::string t = topic;
    std::printf("%-18s messages %s, seq gaps %s, DDS sample-lost %s, max lag %s s\n", topic,
                md.at(t + ".messages").c_str(), md.at(t + ".seq_gaps").c_str(), md.at(t + ".dds_sample_lost").c_str(),
                md.at(t + ".max_lag_s").c_str());
    EXPECT_EQ(md.at(t + ".messages"), std::to_string(n));
    EXPECT_EQ(md.at(t + ".seq_gaps"), "0");
    EXPECT_EQ(md.at(t + ".seq_backwards"), "0");
    EXPECT_EQ(md.at(t + ".dds_sample_lost"), "0");
  }
  EXPECT_EQ(f.messages.size(), 4 * n);
}
