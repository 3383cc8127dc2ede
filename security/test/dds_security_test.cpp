// DDS Security with the real processes and Fast DDS's builtin plugins
// (issue 12 item 5). Every test asserts that authentication or access control
// actually happened (a Fast DDS without security would ignore the dds.sec.*
// properties silently and "no data" would prove nothing): a control case
// shows the same thing working without security, or with valid credentials,
// and the refusals are seen in Fast DDS's own results (a participant not
// created, a writer not created, an authentication callback).
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <functional>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "qcar/idl/dds.h"
#include "qcar/idl/launch.h"
#include "qcar/recorder/measured_csv.h"
#include "qcar/security/keystore.h"
#include "qcar/security/secure.h"

namespace qi = qcar::idl;
namespace qs = qcar::security;
namespace msg = qcar::msg;
namespace fs = std::filesystem;
using namespace std::chrono_literals;

namespace {

std::string bin(const std::string& name) { return qi::find_binary(name, QCAR_BIN_DIR); }

std::string slurp(const fs::path& path) {
  std::ifstream f(path);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

std::vector<std::string> operator+(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

int wait_ok(qi::Process& p, std::chrono::milliseconds timeout) {
  auto c = p.wait(timeout);
  if (!c) {
    ADD_FAILURE() << p.name() << " did not exit within " << timeout.count() << " ms";
    return p.stop();
  }
  return *c;
}

/// Keystores made once per test process: `a` (the rig's) and `b` (a foreign
/// one, its own CAs), in a directory named with the pid.
class Secured : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = fs::temp_directory_path() / ("qcar-security-test-" + std::to_string(getpid()));
    fs::remove_all(root_);
    a_ = (root_ / "a").string();
    b_ = (root_ / "b").string();
    qs::init_keystore(a_);
    qs::init_keystore(b_);
    for (auto [n, r] : {std::pair{"plant", qs::Role::Plant}, std::pair{"road", qs::Role::Road},
                        std::pair{"recorder", qs::Role::Recorder}, std::pair{"controller-1", qs::Role::Controller},
                        std::pair{"controller-2", qs::Role::Controller}, std::pair{"latency", qs::Role::Latency},
                        std::pair{"latency2", qs::Role::Latency}})
      qs::add_identity(a_, n, r);
    qs::add_identity(b_, "latency", qs::Role::Latency);
    qi::load_profiles(QCAR_PROFILES_FILE);
  }
  static void TearDownTestSuite() { fs::remove_all(root_); }
  void SetUp() override {
    dir_ = root_ / ::testing::UnitTest::GetInstance()->current_test_info()->name();
    fs::create_directories(dir_);
    qi::set_participant_extras({});
  }
  void TearDown() override { qi::set_participant_extras({}); }

  /// The participants created after this carry identity `name` of keystore `ks`.
  static void as(const std::string& ks, const std::string& name) {
    qs::SecureOptions o{ks, name};
    qs::enable_security(o, name, "test");
  }
  /// As `as`, but without the pre-flight check: what Fast DDS alone does.
  static void as_unchecked(const qs::IdentityFiles& f) {
    qi::ParticipantExtras e;
    e.properties = qs::participant_properties(f);
    qi::set_participant_extras(e);
  }
  std::vector<std::string> common(int domain, const std::string& identity) const {
    std::vector<std::string> v = {"--domain", std::to_string(domain), "--profiles", QCAR_PROFILES_FILE};
    if (!identity.empty()) v = v + std::vector<std::string>{"--secure", a_, "--identity", identity};
    return v;
  }
  std::string file(const std::string& f) const { return (dir_ / f).string(); }

  static fs::path root_;
  static std::string a_, b_;
  fs::path dir_;
};
fs::path Secured::root_;
std::string Secured::a_, Secured::b_;

/// One real-time run (road + plant at 250 Hz, 3 s) with a rogue controller in
/// this process that has no credentials: it answers every measurement it
/// reads with ua = 2 V at ownership strength 1000 and, blind, writes commands
/// for the periods it guesses from the clock. A secured reader (the recorder's
/// identity) watches the measurements. Returns the plant's signals.
struct RogueOutcome {
  qcar::recorder::MeasuredData d;
  std::size_t rogue_measurements = 0, watcher_measurements = 0;
  std::string plant_log;
};

RogueOutcome rogue_run(const Secured& t, bool secured, const std::vector<std::string>& road_args,
                       const std::vector<std::string>& plant_args, const std::string& dir,
                       const std::function<void()>& watcher_identity) {
  RogueOutcome out;
  const int domain = qi::private_domain(secured ? 23 : 29);
  const auto tr = qi::Transport::Shm;
  qi::set_participant_extras({});
  qi::Participant rogue(domain, tr, "rogue");
  auto cw = rogue.writer<msg::ActuatorCommand, msg::ActuatorCommandPubSubType>(
      qi::topic::command, qi::endpoint_profile("realtime", "command", true, tr), 1000u, 4.0);
  auto mr = rogue.reader<msg::Measurement, msg::MeasurementPubSubType>(
      qi::topic::measurement, qi::endpoint_profile("realtime", "measurement", false, tr), 4.0);
  watcher_identity();
  qi::Participant watcher(domain, tr, "watcher");
  auto wr = watcher.reader<msg::Measurement, msg::MeasurementPubSubType>(
      qi::topic::measurement, qi::endpoint_profile("realtime", "measurement", false, tr), 4.0);
  qi::set_participant_extras({});
  const std::vector<std::string> c = {"--domain", std::to_string(domain), "--profiles", QCAR_PROFILES_FILE};
  qi::Process road(bin("qcar-road"), c + road_args, dir + "/road.log");
  qi::Process plant(bin("qcar-plant"), c + plant_args, dir + "/plant.log");
  const auto t0 = std::chrono::steady_clock::now();
  msg::Measurement m;
  msg::ActuatorCommand cmd;
  cmd.controller(666);
  cmd.ua(2.0);
  while (plant.running() && std::chrono::steady_clock::now() - t0 < 40s) {
    mr.wait(2ms);
    while (mr.take(m)) {
      ++out.rogue_measurements;
      cmd.seq(m.seq());
      cmd.t(m.t());
      cw.write(cmd);
    }
    while (wr.take(m)) ++out.watcher_measurements;
    // Blind: the periods the clock suggests (the plant starts a little after t0).
    const auto k = static_cast<std::uint64_t>(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() * 250.0);
    for (std::uint64_t g = k > 200 ? k - 200 : 0; g < k + 50; g += 10) {
      cmd.seq(g);
      cmd.t(g / 250.0);
      cw.write(cmd);
    }
  }
  EXPECT_EQ(wait_ok(plant, 30s), 0) << slurp(dir + "/plant.log");
  road.stop();
  while (wr.take(m)) ++out.watcher_measurements;
  out.plant_log = slurp(dir + "/plant.log");
  out.d = qcar::recorder::read_measured_csv(dir + "/sig.csv");
  return out;
}

std::size_t rows_driven_by(const qcar::recorder::MeasuredData& d, double id) {
  const auto& ctl = d.col("controller");
  return static_cast<std::size_t>(std::count(ctl.begin(), ctl.end(), id));
}

// A participant with no credentials publishing commands: the secured plant
// applies none of them and logs the refused participant; it reads no
// measurement either, while a secured reader reads them. Control: the same
// rogue against the unsecured plant drives it.
TEST_F(Secured, UnauthenticatedCommanderIsIgnoredAndCannotReadMeasurements) {
  const std::vector<std::string> rt = {"--qos", "realtime", "--rate", "250"};
  auto plant_args = [&](bool sec) {
    std::vector<std::string> v = {"--realtime", "--rate", "250", "--duration", "3", "--out", file(sec ? "s" : "u") + "/sig.csv",
                                  "--fallback-after", "0.2"};
    if (sec) v = v + std::vector<std::string>{"--secure", a_, "--identity", "plant"};
    return v;
  };
  fs::create_directories(file("u"));
  fs::create_directories(file("s"));
  const auto control = rogue_run(*this, false, rt, plant_args(false), file("u"), [] {});
  EXPECT_GT(rows_driven_by(control.d, 666), 200u) << "control case: the rogue should drive an unsecured plant";
  EXPECT_GT(control.rogue_measurements, 200u);

  const auto sec = rogue_run(*this, true, rt + std::vector<std::string>{"--secure", a_, "--identity", "road"},
                             plant_args(true), file("s"), [&] { as(a_, "recorder"); });
  EXPECT_EQ(rows_driven_by(sec.d, 666), 0u) << "the secured plant applied a command of the unauthenticated rogue";
  const auto& ua = sec.d.col("ua");
  EXPECT_TRUE(std::all_of(ua.begin(), ua.end(), [](double v) { return v == 0.0; }))
      << "the secured plant had no controller: every period must be ua = 0";
  EXPECT_EQ(sec.rogue_measurements, 0u) << "an unauthenticated reader got measurements";
  EXPECT_GT(sec.watcher_measurements, 200u) << "the authenticated watcher (recorder identity) got too few measurements";
  EXPECT_NE(sec.plant_log.find("refused"), std::string::npos) << sec.plant_log;
}

}  // namespace
