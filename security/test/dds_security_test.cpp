// DDS Security with the real processes and Fast DDS's builtin plugins
// Every test asserts that authentication or access control
// actually happened (a Fast DDS without security would ignore the dds.sec.*
// properties silently and "no data" would prove nothing): a control case
// shows the same thing working without security, or with valid credentials,
// and the refusals are seen in Fast DDS's own results (a participant not
// created, a writer not created, an authentication callback).
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <csignal>
#include <cstring>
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

#include "qcar/test/support.h"

namespace qi = qcar::idl;
namespace qs = qcar::security;
namespace msg = qcar::msg;
namespace fs = std::filesystem;
using namespace std::chrono_literals;

namespace {

using qcar::test::bin;
using qcar::test::eventually;
using qcar::test::wait_ok;
using qcar::test::operator+;
std::string slurp(const fs::path& path) { return qcar::test::slurp(path.string()); }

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
  static void TearDownTestSuite() {
    // A failed test's logs are kept where it ran (the failure names them).
    if (::testing::UnitTest::GetInstance()->failed_test_count() == 0)
      fs::remove_all(root_);
    else
      std::fprintf(stderr, "logs of the failed test kept in %s\n", root_.c_str());
  }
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

RogueOutcome rogue_run(bool secured, const std::vector<std::string>& road_args,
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
  const std::vector<std::string> rt = {"--timing", "realtime", "--rate", "250"};
  auto plant_args = [&](bool sec) {
    std::vector<std::string> v = {"--timing", "realtime", "--rate", "250", "--duration", "3", "--out", file(sec ? "s" : "u") + "/sig.csv",
                                  "--fallback-after", "0.2"};
    if (sec) v = v + std::vector<std::string>{"--secure", a_, "--identity", "plant"};
    return v;
  };
  fs::create_directories(file("u"));
  fs::create_directories(file("s"));
  const auto control = rogue_run(false, rt, plant_args(false), file("u"), [] {});
  EXPECT_GT(rows_driven_by(control.d, 666), 200u) << "control case: the rogue should drive an unsecured plant";
  EXPECT_GT(control.rogue_measurements, 200u);

  const auto sec = rogue_run(true, rt + std::vector<std::string>{"--secure", a_, "--identity", "road"},
                             plant_args(true), file("s"), [&] { as(a_, "recorder"); });
  EXPECT_EQ(rows_driven_by(sec.d, 666), 0u) << "the secured plant applied a command of the unauthenticated rogue";
  const auto& ua = sec.d.col("ua");
  EXPECT_TRUE(std::all_of(ua.begin(), ua.end(), [](double v) { return v == 0.0; }))
      << "the secured plant had no controller: every period must be ua = 0";
  EXPECT_EQ(sec.rogue_measurements, 0u) << "an unauthenticated reader got measurements";
  EXPECT_GT(sec.watcher_measurements, 200u) << "the authenticated watcher (recorder identity) got too few measurements";
  EXPECT_NE(sec.plant_log.find("refused"), std::string::npos) << sec.plant_log;
}



// A certificate from a foreign CA (a complete keystore of its own): the rig's
// participant refuses its authentication and never matches it, while a
// participant of the rig's own CA matches.
TEST_F(Secured, ForeignCaParticipantIsRefusedByAuthentication) {
  const int domain = qi::private_domain(41);
  const auto tr = qi::Transport::Shm;
  const std::string w = qi::endpoint_profile("bench_reliable", "ping", true, tr);
  const std::string r = qi::endpoint_profile("bench_reliable", "ping", false, tr);
  as(a_, "latency");
  qi::Participant rig(domain, tr, "rig");
  auto reader = rig.reader<msg::Ping, msg::PingPubSubType>(qi::topic::ping, r);
  const auto refused0 = qs::refused_participants();
  as_unchecked(qs::identity_files(b_, "latency"));  // valid in its own keystore
  qi::Participant foreign(domain, tr, "foreign");
  auto fw = foreign.writer<msg::Ping, msg::PingPubSubType>(qi::topic::ping, w);
  as(a_, "latency2");
  qi::Participant friendly(domain, tr, "friendly");
  auto ow = friendly.writer<msg::Ping, msg::PingPubSubType>(qi::topic::ping, w);
  ASSERT_TRUE(ow.wait_matched(1, 15s)) << "control: a participant of the rig's CA must match";
  EXPECT_TRUE(eventually([&] { return qs::refused_participants() > refused0; }, 10s))
      << "no failed authentication reported for the foreign participant";
  std::this_thread::sleep_for(1s);
  EXPECT_EQ(fw.matched(), 0) << "the foreign-CA writer matched the rig's reader";
  EXPECT_EQ(reader.matched(), 1) << "the rig's reader must match the friendly writer only";
}

// A valid identity whose permissions lack publishing qcar/command (a
// recorder's): Fast DDS's access control refuses the command writer; the
// same participant may read commands and write its status, and a
// controller's identity may create the command writer (control).
TEST_F(Secured, RecorderIdentityCannotCreateACommandWriter) {
  const int domain = qi::private_domain(43);
  const auto tr = qi::Transport::Shm;
  const std::string cw = qi::endpoint_profile("lockstep", "command", true, tr);
  as(a_, "recorder");
  qi::Participant rec(domain, tr, "recorder");
  EXPECT_NO_THROW((rec.writer<msg::Status, msg::StatusPubSubType>(qi::topic::status, "qcar.status.w")));
  EXPECT_NO_THROW((rec.reader<msg::ActuatorCommand, msg::ActuatorCommandPubSubType>(
      qi::topic::command, qi::endpoint_profile("lockstep", "command", false, tr))));
  EXPECT_THROW((rec.writer<msg::ActuatorCommand, msg::ActuatorCommandPubSubType>(qi::topic::command, cw, 50u)),
               qi::DdsError);
  as(a_, "controller-1");
  qi::Participant ctl(domain, tr, "controller");
  EXPECT_NO_THROW((ctl.writer<msg::ActuatorCommand, msg::ActuatorCommandPubSubType>(qi::topic::command, cw, 50u)));
  // Nor may a controller write the plant's measurements.
  EXPECT_THROW((ctl.writer<msg::Measurement, msg::MeasurementPubSubType>(
                   qi::topic::measurement, qi::endpoint_profile("lockstep", "measurement", true, tr))),
               qi::DdsError);
}

/// A copy of keystore a whose plant identity `spoil` changes.
std::string spoiled(const std::string& a, const fs::path& dir, const std::function<void(const fs::path&)>& spoil) {
  const fs::path d = dir / "ks";
  fs::remove_all(d);
  fs::copy(a, d, fs::copy_options::recursive);
  spoil(d);
  return d.string();
}

/// Fast DDS itself refuses the participant (no pre-flight check), and
/// qcar-plant refuses to start naming `file` and `reason` (exit 2).
void expect_refused_everywhere(const std::string& ks, const std::string& file_suffix,
                               const std::string& reason, const std::string& log) {
  const auto f = qs::identity_files(ks, "plant");
  {
    qi::ParticipantExtras e;
    e.properties = qs::participant_properties(f);
    qi::set_participant_extras(e);
    EXPECT_THROW(qi::Participant(qi::private_domain(47), qi::Transport::Shm, "spoiled"), qi::DdsError)
        << "Fast DDS created a participant with " << file_suffix;
    qi::set_participant_extras({});
  }
  qi::Process plant(bin("qcar-plant"),
                    {"--profiles", QCAR_PROFILES_FILE, "--domain", std::to_string(qi::private_domain(47)), "--secure",
                     ks, "--identity", "plant", "--duration", "0.01"},
                    log);
  EXPECT_EQ(wait_ok(plant, 20s), 2);
  const std::string text = slurp(log);
  EXPECT_NE(text.find(file_suffix), std::string::npos) << text;
  EXPECT_NE(text.find(reason), std::string::npos) << text;
}

std::string read_all(const fs::path& p) { return slurp(p); }
void write_all(const fs::path& p, const std::string& s) {
  std::ofstream f(p, std::ios::binary | std::ios::trunc);
  f << s;
}

// Control for the refusals below: the unspoiled identity makes a participant.
// Fast DDS 2.9 reads the grant's validity as local time: a fresh identity
// must work on a computer at any offset from UTC.
TEST_F(Secured, ValidIdentityMakesAParticipant) {
  as_unchecked(qs::identity_files(a_, "plant"));
  const char* old = std::getenv("TZ");
  const std::string saved = old ? old : "";
  for (const char* tz : {"UTC", "Etc/GMT+12", "America/Los_Angeles", "Pacific/Kiritimati"}) {
    setenv("TZ", tz, 1);
    tzset();
    EXPECT_NO_THROW(qi::Participant(qi::private_domain(53), qi::Transport::Shm, "valid")) << "TZ=" << tz;
    EXPECT_NO_THROW(qs::verify_identity(qs::identity_files(a_, "plant"))) << "TZ=" << tz;
  }
  if (old) setenv("TZ", saved.c_str(), 1); else unsetenv("TZ");
  tzset();
}

TEST_F(Secured, TamperedPermissionsAreRefused) {
  const auto ks = spoiled(a_, dir_, [](const fs::path& d) {
    const fs::path p = d / "identities/plant/permissions.p7s";
    std::string s = read_all(p);
    const auto pos = s.find("<topic>qcar/road</topic>");
    ASSERT_NE(pos, std::string::npos);
    s.replace(pos, 24, "<topic>qcar/*</topic>   ");  // the same length: the plant would subscribe everything
    write_all(p, s);
  });
  expect_refused_everywhere(ks, "identities/plant/permissions.p7s", "signature does not verify", file("plant.log"));
}

TEST_F(Secured, PermissionsResignedByAForeignCaAreRefused) {
  const auto ks = spoiled(a_, dir_, [&](const fs::path& d) {
    write_all(d / "identities/plant/permissions.p7s",
              qs::smime_sign(read_all(d / "identities/plant/permissions.xml"), b_ + "/ca/permissions_ca.pem",
                             b_ + "/ca/permissions_ca.key"));
  });
  expect_refused_everywhere(ks, "identities/plant/permissions.p7s", "signature does not verify", file("plant.log"));
}

TEST_F(Secured, ForeignCaCertificateIsRefused) {
  const auto ks = spoiled(a_, dir_, [&](const fs::path& d) {
    fs::copy_file(b_ + "/identities/latency/cert.pem", d / "identities/plant/cert.pem",
                  fs::copy_options::overwrite_existing);
    fs::copy_file(b_ + "/identities/latency/key.pem", d / "identities/plant/key.pem",
                  fs::copy_options::overwrite_existing);
  });
  expect_refused_everywhere(ks, "identities/plant/cert.pem", "certificate refused by", file("plant.log"));
}

TEST_F(Secured, ExpiredCertificateIsRefused) {
  const auto ks = spoiled(a_, dir_, [](const fs::path& d) {
    qs::AddOptions o;
    o.force = true;
    o.validity = {-10 * 86400, -86400};  // ended yesterday
    qs::add_identity(d.string(), "plant", qs::Role::Plant, o);
  });
  expect_refused_everywhere(ks, "identities/plant/cert.pem", "expired", file("plant.log"));
}

// `qcar run --secure` requires every process's identity and names a missing one.
TEST_F(Secured, RunNamesAMissingIdentity) {
  const auto ks = spoiled(a_, dir_, [](const fs::path& d) { fs::remove_all(d / "identities/controller-1"); });
  qi::Process run(bin("qcar"), {"run", "--secure", ks, "--profiles", QCAR_PROFILES_FILE}, file("run.log"));
  EXPECT_EQ(wait_ok(run, 20s), 2);
  const std::string text = slurp(file("run.log"));
  EXPECT_NE(text.find("no identity 'controller-1'"), std::string::npos) << text;
  EXPECT_NE(text.find("qcar keys add " + ks + " controller-1 --role controller"), std::string::npos) << text;
}


/// The index of the first row at/after `from` whose controller column equals id; -1 if none.
long first_row_with(const std::vector<double>& ctl, double id, std::size_t from = 0) {
  for (std::size_t i = from; i < ctl.size(); ++i)
    if (ctl[i] == id) return static_cast<long>(i);
  return -1;
}

// The secured default scenario (lockstep, every process its own identity)
// equals `qcar simulate` bit for bit, on every signal of every period; and
// the processes did authenticate each other.
TEST_F(Secured, SecuredDefaultScenarioEqualsSimulateBitForBit) {
  qi::Process run(bin("qcar"), {"run", "--secure", a_, "--out", file("run"), "--profiles", QCAR_PROFILES_FILE},
                  file("run.log"));
  ASSERT_EQ(wait_ok(run, 100s), 0) << slurp(file("run.log"));
  qi::Process sim(bin("qcar"), {"simulate", "--out", file("sim.csv")}, file("sim.log"));
  ASSERT_EQ(wait_ok(sim, 60s), 0) << slurp(file("sim.log"));
  const auto plant_log = slurp(file("run/plant.log"));
  EXPECT_NE(plant_log.find("secured: identity plant (role plant)"), std::string::npos) << plant_log;
  EXPECT_NE(plant_log.find("authenticated by plant"), std::string::npos) << plant_log;
  EXPECT_EQ(plant_log.find("refused"), std::string::npos) << plant_log;
  const auto d = qcar::recorder::read_measured_csv(file("run/signals.csv"));
  const auto ref = qcar::recorder::read_measured_csv(file("sim.csv"));
  ASSERT_EQ(d.rows(), ref.rows());
  ASSERT_EQ(d.rows(), 15001u);
  std::size_t compared = 0;
  for (const char* c : {"t", "xr", "xb", "xw", "ab", "ua", "fhyd", "p1", "p2", "xs"}) {
    if (!ref.has(c)) continue;
    ASSERT_TRUE(d.has(c)) << c;
    ++compared;
    const auto& x = d.col(c);
    const auto& y = ref.col(c);
    std::size_t differ = 0, first = 0;
    for (std::size_t k = 0; k < x.size(); ++k)
      if (std::memcmp(&x[k], &y[k], sizeof(double)) != 0 && differ++ == 0) first = k;
    EXPECT_EQ(differ, 0u) << "column " << c << " differs at " << differ << " periods, first k = " << first;
  }
  EXPECT_GE(compared, 6u);
  const auto& ua = d.col("ua");
  EXPECT_GT(*std::max_element(ua.begin(), ua.end()), 0.5) << "the controller must have acted (the comparison means something)";
}

// A secured `qcar run --record` records from period 0: the plant waits for
// the recorder's reader (--wait-readers, passed by qcar run), which
// authenticates after the others (before: the first ~1 s of 15 s missing,
// 1226 measurements). The export, which refuses a recording with a gap, gives
// every period, equal bit for bit to the run's own signals.
TEST_F(Secured, SecuredRecordingHoldsEveryPeriodFromZero) {
  qi::Process run(bin("qcar"), {"run", "--secure", a_, "--duration", "2", "--record", file("run.mcap"), "--out",
                                file("run"), "--profiles", QCAR_PROFILES_FILE},
                  file("run.log"));
  ASSERT_EQ(wait_ok(run, 100s), 0) << slurp(file("run.log"));
  EXPECT_NE(slurp(file("run/recorder.log")).find("authenticated by recorder"), std::string::npos)
      << slurp(file("run/recorder.log"));
  qi::Process exp(bin("qcar"), {"record", "export", file("run.mcap"), "--out", file("rec.csv")}, file("exp.log"));
  ASSERT_EQ(wait_ok(exp, 60s), 0) << slurp(file("exp.log"));
  const auto rec = qcar::recorder::read_measured_csv(file("rec.csv"));
  const auto sig = qcar::recorder::read_measured_csv(file("run/signals.csv"));
  ASSERT_EQ(sig.rows(), 2001u);
  ASSERT_EQ(rec.rows(), sig.rows()) << "the recording does not hold every period";
  EXPECT_EQ(rec.col("t").front(), 0.0);
  for (const char* c : {"xb", "xw", "ab", "ua"}) {
    ASSERT_TRUE(rec.has(c) && sig.has(c)) << c;
    std::size_t differ = 0;
    for (std::size_t k = 0; k < sig.rows(); ++k)
      differ += std::memcmp(&rec.col(c)[k], &sig.col(c)[k], sizeof(double)) != 0;
    EXPECT_EQ(differ, 0u) << "column " << c;
  }
}

// The failover, secured: controller A (strength 10), B (20)
// takes over, B is SIGKILLed and A takes back within the lease, with the same
// bounds as the unsecured test (tests/dds_integration_test.cpp).
TEST_F(Secured, SecuredRunSurvivesControllerSigkillAndFailsOver) {
  const int domain = qi::private_domain(61);
  const double rate = 250;
  const auto rt = std::vector<std::string>{"--timing", "realtime", "--rate", "250"};
  qi::Process road(bin("qcar-road"), common(domain, "road") + rt, file("road.log"));
  qi::Process a(bin("qcar-controller"),
                common(domain, "controller-1") + rt + std::vector<std::string>{"--strength", "10", "--id", "1"},
                file("a.log"));
  qi::Process plant(bin("qcar-plant"),
                    common(domain, "plant") + std::vector<std::string>{"--timing", "realtime", "--rate", "250", "--duration", "120",
                                                                       "--out", file("sig.csv"), "--fallback-after",
                                                                       "0.5"},
                    file("plant.log"));
  // B joins a running loop: once A drives.
  ASSERT_TRUE(eventually([&] { return slurp(file("plant.log")).find("following controller 1") != std::string::npos; },
                         30s))
      << slurp(file("plant.log"));
  qi::Process b(bin("qcar-controller"),
                common(domain, "controller-2") + rt + std::vector<std::string>{"--strength", "20", "--id", "2"},
                file("b.log"));
  // B's secured discovery (authentication handshakes with every participant)
  // takes longer than an unsecured one on a loaded machine, and a stalled
  // handshake restarts B after 6 s (docs/security.md): kill it once it drives.
  EXPECT_TRUE(eventually([&] { return slurp(file("plant.log")).find("following controller 2") != std::string::npos; },
                         25s))
      << slurp(file("plant.log")) << "\n--- controller B:\n" << slurp(file("b.log"));
  std::this_thread::sleep_for(500ms);
  const auto killed_at = slurp(file("plant.log")).size();
  b.signal(SIGKILL);
  // A takes back (the plant's log names it after the kill), and the plant
  // runs on for a progress line more; then the run is stopped (the signals
  // file is completed): the run is as long as the failover needs.
  const auto took_back = [&] {
    const std::string log = slurp(file("plant.log"));
    const auto a_at = log.find("following controller 1", killed_at);
    return a_at != std::string::npos && log.find("progress:", a_at) != std::string::npos;
  };
  EXPECT_TRUE(eventually(took_back, 20s)) << slurp(file("plant.log"));
  plant.signal(SIGINT);
  ASSERT_EQ(wait_ok(plant, 30s), 130) << slurp(file("plant.log"));
  wait_ok(a, 10s);
  wait_ok(road, 10s);
  EXPECT_NE(slurp(file("plant.log")).find("authenticated by plant"), std::string::npos);

  const auto d = qcar::recorder::read_measured_csv(file("sig.csv"));
  const auto& ctl = d.col("controller");
  const auto& seq = d.col("cmd_seq");
  const long a0 = first_row_with(ctl, 1);
  ASSERT_GE(a0, 0) << "controller A never drove the plant";
  const long b0 = first_row_with(ctl, 2, a0);
  ASSERT_GT(b0, a0) << "controller B never took over";
  // The takeover's gap (periods A's last answer was held before B's first
  // arrived) is the machine's real-time figure, printed below; that no period
  // fell back is checked with the others.
  // The plant follows the strongest answer to THIS period: after
  // B's death A's answers drive from the next period, never a fallback.
  long b_last = static_cast<long>(ctl.size()) - 1;
  while (b_last > b0 && ctl[b_last] != 2.0) --b_last;
  const long a1 = first_row_with(ctl, 1, b_last);
  ASSERT_GT(a1, b_last) << "controller A never took back over after B was killed";
  const auto& on_time = d.col("on_time");
  const auto& fallback = d.col("fallback");
  EXPECT_LE(a1 - b_last, 3) << "failover took " << (a1 - b_last) << " periods";
  std::printf("secured takeover: last A seq %.0f, first B seq %.0f; failover: %ld periods (%.0f ms)\n", seq[b0 - 1],
              seq[b0], a1 - b_last, 1000.0 * static_cast<double>(a1 - b_last) / rate);
  // Ownership while B lived: every row is B's, or A's where B's answer missed
  // the period; nobody else's, and never the valve at null. A row whose
  // applied command came late (held) is the machine's real-time figure,
  // printed: B's handshakes load a 2-core machine while B joins (with a second
  // secured run beside it, 1 row in 2 of 12 runs; a 250 ms lease dropped and a
  // period fell back in 1 of 12 - at SCHED_FIFO worse: the handshakes' bursts
  // starve peers of equal priority). Fallbacks count from B's first row.
  long others = 0, held = 0, fallbacks = 0;
  for (long k = b0; k <= b_last; ++k) {
    if (ctl[k] != 2.0 && ctl[k] != 1.0) ++others;
    held += on_time[k] != 1.0;
  }
  for (long k = b0; k < static_cast<long>(fallback.size()); ++k) fallbacks += fallback[k] != 0.0;
  EXPECT_EQ(others, 0) << "rows driven by neither A nor B while B lived";
  EXPECT_EQ(fallbacks, 0) << "fallback periods while a controller answered";
  std::printf("while B lived: %ld rows, %ld of them a late command held\n", b_last - b0 + 1, held);
  EXPECT_EQ(first_row_with(ctl, 2, b_last + 1), -1);
}


// `qcar keys`: init, add, info as a user types them; bad input exits 2 naming what.
TEST_F(Secured, KeysCommandCreatesListsAndRefusesBadInput) {
  const std::string ks = file("cli-ks");
  auto qcar = [&](const std::vector<std::string>& args, const std::string& log) {
    qi::Process p(bin("qcar"), args, file(log));
    return wait_ok(p, 20s);
  };
  ASSERT_EQ(qcar({"keys", "init", ks}, "init.log"), 0) << slurp(file("init.log"));
  ASSERT_EQ(qcar({"keys", "add", ks, "bridge-1", "--role", "plant", "--days", "30"}, "add.log"), 0)
      << slurp(file("add.log"));
  EXPECT_EQ(qcar({"keys", "init", ks}, "again.log"), 2);
  EXPECT_NE(slurp(file("again.log")).find("is a keystore already"), std::string::npos) << slurp(file("again.log"));
  EXPECT_EQ(qcar({"keys", "add", ks, "x", "--role", "admin"}, "role.log"), 2);
  EXPECT_EQ(qcar({"keys", "add", file("nowhere"), "x", "--role", "plant"}, "nowhere.log"), 2);
  EXPECT_NE(slurp(file("nowhere.log")).find("not a keystore"), std::string::npos) << slurp(file("nowhere.log"));
  ASSERT_EQ(qcar({"keys", "info", ks}, "info.log"), 0);
  const std::string info = slurp(file("info.log"));
  EXPECT_NE(info.find("bridge-1"), std::string::npos) << info;
  EXPECT_NE(info.find("plant"), std::string::npos) << info;
  EXPECT_EQ(qs::verify_identity(qs::identity_files(ks, "bridge-1")), "plant");
}

// Data-sharing delivery cannot be secured in Fast DDS 2.9: refused with the reason.
TEST_F(Secured, DataSharingWithSecurityIsRefused) {
  as_unchecked(qs::identity_files(a_, "plant"));
  try {
    qi::Participant p(qi::private_domain(59), qi::Transport::DataSharing, "ds");
    ADD_FAILURE() << "a secured data-sharing participant was created";
  } catch (const qi::DdsError& e) {
    EXPECT_NE(std::string(e.what()).find("data-sharing delivery cannot be secured"), std::string::npos) << e.what();
  }
}

}  // namespace
