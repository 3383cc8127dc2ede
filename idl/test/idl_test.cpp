// The DDS helper layer in one process, on a private domain: profiles load,
// entities come from profile names, samples go through bit for bit, bad
// profile names and bad samples are refused with errors naming them.
#include <fcntl.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>
#include <utime.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <string>

#include <gtest/gtest.h>

#include "qcar/idl/dds.h"
#include "qcar/idl/shm.h"
#include "qcar/idl/validate.h"

namespace qi = qcar::idl;
namespace msg = qcar::msg;

namespace {

class DdsTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { qi::load_profiles(QCAR_PROFILES_FILE); }
};

template <class T>
bool take_within(qi::Reader<T>& r, T& out, int ms) {
  for (int i = 0; i < ms; ++i) {
    if (r.take(out)) return true;
    r.wait(std::chrono::milliseconds(1));
  }
  return false;
}

}  // namespace

TEST_F(DdsTest, MeasurementRoundTripsBitForBitInEveryProfileSet) {
  for (const char* set : {"lockstep", "realtime", "realtime_reliable"}) {
    for (auto tr : {qi::Transport::Shm, qi::Transport::DataSharing}) {
      const int domain = qi::private_domain(17);
      qi::Participant a(domain, tr, "idl_test_a");
      qi::Participant b(domain, tr, "idl_test_b");
      auto w = a.writer<msg::Measurement, msg::MeasurementPubSubType>(
          qi::topic::measurement, qi::endpoint_profile(set, "measurement", true, tr));
      auto r = b.reader<msg::Measurement, msg::MeasurementPubSubType>(
          qi::topic::measurement, qi::endpoint_profile(set, "measurement", false, tr));
      ASSERT_TRUE(w.wait_matched(1, std::chrono::seconds(5))) << set;
      ASSERT_TRUE(r.wait_matched(1, std::chrono::seconds(5))) << set;
      msg::Measurement m;
      m.seq(42);
      m.t(0.042);
      m.xb(std::nextafter(1e-3, 1.0));
      m.p1(5.123456789012345e6);
      m.ab(-0.1);
      msg::Measurement got;
      bool ok = false;
      for (int i = 0; i < 50 && !ok; ++i) {  // best effort: resend until one arrives
        w.write(m);
        ok = take_within(r, got, 20);
      }
      ASSERT_TRUE(ok) << set << " " << qi::to_string(tr);
      EXPECT_EQ(got.seq(), 42u);
      EXPECT_EQ(got.xb(), m.xb());
      EXPECT_EQ(got.p1(), m.p1());
      EXPECT_EQ(got.ab(), m.ab());
    }
  }
}

TEST_F(DdsTest, CommandTopicDeliversEveryControllersAnswer) {
  const int domain = qi::private_domain(23);
  const auto tr = qi::Transport::Shm;
  qi::Participant p(domain, tr, "idl_test_plant");
  qi::Participant weak(domain, tr, "idl_test_weak");
  qi::Participant strong(domain, tr, "idl_test_strong");
  auto r = p.reader<msg::ActuatorCommand, msg::ActuatorCommandPubSubType>(
      qi::topic::command, qi::endpoint_profile("lockstep", "command", false, tr));
  auto w1 = weak.writer<msg::ActuatorCommand, msg::ActuatorCommandPubSubType>(
      qi::topic::command, qi::endpoint_profile("lockstep", "command", true, tr), 10u);
  auto w2 = strong.writer<msg::ActuatorCommand, msg::ActuatorCommandPubSubType>(
      qi::topic::command, qi::endpoint_profile("lockstep", "command", true, tr), 20u);
  ASSERT_TRUE(r.wait_matched(2, std::chrono::seconds(20)));
  ASSERT_TRUE(w1.wait_matched(1, std::chrono::seconds(20)));
  ASSERT_TRUE(w2.wait_matched(1, std::chrono::seconds(20)));
  // SHARED ownership: every controller's answer reaches the plant, whose
  // arbiter (qcar::loop) applies the strongest answer to each period; a
  // weaker controller's answer must not be filtered out by DDS, or a standby
  // could not take over in the period its primary first misses.
  msg::ActuatorCommand c;
  c.controller(2);
  c.seq(1);
  w2.write(c);
  msg::ActuatorCommand got;
  ASSERT_TRUE(take_within(r, got, 2000));
  EXPECT_EQ(got.controller(), 2u);
  c.controller(1);
  c.seq(1);
  w1.write(c);  // the weaker writer, same period
  ASSERT_TRUE(take_within(r, got, 2000));
  EXPECT_EQ(got.controller(), 1u);
  EXPECT_EQ(got.seq(), 1u);
  EXPECT_FALSE(r.take(got));
}

TEST_F(DdsTest, UnknownProfileIsRefusedNamingIt) {
  qi::Participant p(qi::private_domain(29), qi::Transport::Shm, "idl_test_bad");
  try {
    p.writer<msg::Measurement, msg::MeasurementPubSubType>(qi::topic::measurement, "nosuch.measurement.w");
    FAIL() << "no exception";
  } catch (const qi::DdsError& e) {
    EXPECT_NE(std::string(e.what()).find("nosuch.measurement.w"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(qi::topic::measurement), std::string::npos) << e.what();
  }
}

TEST_F(DdsTest, TopicWithAnotherTypeIsRefused) {
  qi::Participant p(qi::private_domain(31), qi::Transport::Shm, "idl_test_type");
  p.topic<msg::MeasurementPubSubType>(qi::topic::measurement);
  EXPECT_THROW(p.topic<msg::RoadSamplePubSubType>(qi::topic::measurement), qi::DdsError);
}

TEST(Validate, RefusesNonFiniteAndOutOfRangeValues) {
  msg::Measurement m;
  EXPECT_EQ(qi::invalid_reason(m), "");
  m.fhyd(std::numeric_limits<double>::quiet_NaN());
  EXPECT_NE(qi::invalid_reason(m).find("fhyd"), std::string::npos);
  msg::ActuatorCommand c;
  c.ua(9.0);
  EXPECT_NE(qi::invalid_reason(c, 8.0).find("ua"), std::string::npos);
  c.ua(-8.0);
  EXPECT_EQ(qi::invalid_reason(c, 8.0), "");
  msg::RoadSample s;
  s.vr(std::numeric_limits<double>::infinity());
  EXPECT_NE(qi::invalid_reason(s).find("vr"), std::string::npos);
}

TEST(Profiles, MissingFileIsRefused) {
  EXPECT_THROW(qi::find_profiles_file("/nonexistent/qcar_profiles.xml"), qi::DdsError);
}

namespace {

// A domain without any shared-memory file (the DDS tests and the MCAP
// interoperability test use domains up to 232, and may have left files).
int empty_domain() {
  for (int d = 232; d > 0; --d)
    if (!qi::shm::domain_has_files(d)) return d;
  ADD_FAILURE() << "every domain has shared-memory files";
  return 0;
}

// A port file of `domain` as a dead or live process leaves it: the segment,
// its lock file, aged `age_s` seconds.
std::string fake_port_file(int domain, const std::string& suffix, int age_s) {
  const std::string path = qi::shm::directory() + "/fastrtps_port" + std::to_string(7410 + 250 * domain) + suffix;
  const int fd = ::open(path.c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0644);
  EXPECT_GE(fd, 0) << path;
  ::close(fd);
  const utimbuf t{::time(nullptr) - age_s, ::time(nullptr) - age_s};
  ::utime(path.c_str(), &t);
  return path;
}

}  // namespace

TEST(Shm, DeadPortFilesAreClearedAndLiveOnesKept) {
  const int domain = empty_domain();
  namespace fs = std::filesystem;
  const auto seg = fake_port_file(domain, "", 60);
  const auto lock = fake_port_file(domain, "_el", 60);
  EXPECT_TRUE(qi::shm::domain_has_files(domain));
  {  // a live listener holds the lock: the domain is busy, nothing is removed
    const int fd = ::open(lock.c_str(), O_RDONLY | O_CLOEXEC);
    ASSERT_EQ(::flock(fd, LOCK_SH), 0);
    EXPECT_FALSE(qi::shm::domain_idle(domain));
    EXPECT_TRUE(qi::shm::clear_domain(domain).empty());
    EXPECT_TRUE(fs::exists(seg));
    ::close(fd);
  }
  fake_port_file(domain, "_el", 1);  // just created: may be a participant starting
  EXPECT_FALSE(qi::shm::domain_idle(domain));
  fake_port_file(domain, "_el", 60);
  EXPECT_TRUE(qi::shm::domain_idle(domain));  // lock free and old: its owner is dead
  EXPECT_EQ(qi::shm::clear_domain(domain).size(), 2u);
  EXPECT_FALSE(fs::exists(seg));
  EXPECT_FALSE(fs::exists(lock));
  EXPECT_FALSE(qi::shm::domain_has_files(domain));
}

// A domain is reserved for the process that took it, even with no
// shared-memory file in it (a run over UDP): another process starting its
// search at the same place gets another domain. (Two parallel tests on one
// domain over UDP discover each other by multicast.)
TEST_F(DdsTest, PrivateDomainIsReservedAgainstAnotherProcess) {
  const int d = qi::private_domain(77);
  EXPECT_FALSE(qi::shm::domain_has_files(d));  // nothing of it on disk but the reservation
  const pid_t parent = getpid();
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    // The same start as the parent's: 1 + (pid + offset) % 200.
    const int offset = 77 + static_cast<int>(parent) - static_cast<int>(getpid());
    _exit(qi::private_domain(((offset % 200) + 200) % 200));
  }
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_NE(WEXITSTATUS(status), d) << "the child took the parent's domain";
  EXPECT_GE(WEXITSTATUS(status), 1);
}

TEST_F(DdsTest, PrivateDomainSkipsADomainWithALiveParticipant) {
  const int d = qi::private_domain(41);
  qi::Participant p(d, qi::Transport::Shm, "idl_test_live");
  auto w = p.writer<msg::Measurement, msg::MeasurementPubSubType>(
      qi::topic::measurement, qi::endpoint_profile("lockstep", "measurement", true, qi::Transport::Shm));
  EXPECT_TRUE(qi::shm::domain_has_files(d));
  EXPECT_FALSE(qi::shm::domain_idle(d));
  EXPECT_NE(qi::private_domain(41), d);
}
