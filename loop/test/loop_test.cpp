// The period state machine with fake ports and fake time: fallback,
// takeover, late and missing answers, lockstep grace and dead peers - what
// could only be tested through real processes before.
#include "qcar/loop/loop.h"

#include <cmath>
#include <deque>
#include <vector>

#include <gtest/gtest.h>

#include "qcar/config/load.h"
#include "qcar/controller/law.h"
#include "qcar/loop/signals.h"

namespace ql = qcar::loop;
using qcar::road::RoadSample;

namespace {

/// A rig with no physics: its "sensor" reports the last command applied, so
/// a test can see which answer was applied over which period.
class FakeRig final : public ql::RigBackend {
 public:
  void reset(const RoadSample& r0) override {
    t = r0.t;
    resets++;
  }
  ql::Sample sample() override {
    ql::Sample s;
    s.t = t;
    s.xb = last_ua;
    return s;
  }
  void apply(std::uint64_t k, const ql::Decision& d, const RoadSample& r0, const RoadSample& r1) override {
    EXPECT_EQ(r0.index, k);
    EXPECT_EQ(r1.index, k + 1);
    applied.push_back(d);
    last_ua = d.ua;
    t = r1.t;
  }
  double t = 0, last_ua = 0;
  int resets = 0;
  std::vector<ql::Decision> applied;
};

/// A remote controller port: requests are recorded, answers are handed in by the test.
class FakePort final : public ql::ControllerPort {
 public:
  std::optional<ql::Answer> request(const ql::Sample& m) override {
    requests.push_back(m.seq);
    return std::nullopt;
  }
  void resend(const ql::Sample& m) override { resends.push_back(m.seq); }
  int live_controllers() const override { return live; }
  std::string describe(std::uint64_t id) const override { return "controller " + std::to_string(id) + " (fake)"; }
  std::vector<std::uint64_t> requests, resends;
  int live = -1;
};

/// Road samples on a 1 ms grid, all there unless `missing` says otherwise.
class FakeRoad final : public ql::RoadFeed {
 public:
  std::optional<RoadSample> road(std::uint64_t j) override {
    if (j >= available) return std::nullopt;
    return RoadSample{j, j * 1e-3, 0.0, 0.0};
  }
  int live_roads() const override { return live; }
  std::uint64_t available = 1u << 30;
  int live = -1;
};

ql::Answer answer(std::uint64_t seq, double ua, std::uint64_t id, std::int64_t strength) {
  return ql::Answer{seq, ua, id, strength, 0, 0, 0, 0};
}

struct Harness {
  explicit Harness(ql::Config c) : cfg(c), loop(cfg, rig, port, road, [this](const ql::PeriodRecord& r) { log.push_back(r); }) {}
  ql::Config cfg;
  FakeRig rig;
  FakePort port;
  FakeRoad road;
  std::vector<ql::PeriodRecord> log;
  ql::Loop loop;
};

ql::Config realtime(std::uint64_t periods) {
  ql::Config c;
  c.timing = ql::Timing::Realtime;
  c.period = 1e-3;
  c.periods = periods;
  c.budget = 0.5;
  c.fallback_after = 0.0035;  // 3.5 periods
  return c;
}

ql::Config lockstep(std::uint64_t periods) {
  ql::Config c;
  c.timing = ql::Timing::Lockstep;
  c.period = 1e-3;
  c.periods = periods;
  c.lockstep_grace = 0.05;
  c.resend_after = 0.2;
  c.dead_after = 1.0;
  return c;
}

/// Real time, period k at t = k ms: emit at the tick, hand in `answers`
/// (after `delay` s), then time passes to the budget's end.
void rt_period(Harness& h, const std::vector<ql::Answer>& answers, double delay = 1e-4) {
  const double tick = h.loop.k() * 1e-3;
  h.loop.emit(tick, tick);
  for (const auto& a : answers) h.loop.offer(a, tick + delay);
  h.loop.tick(tick + 0.6e-3);
}

}  // namespace

TEST(Loop, RealTimeAppliesTheAnswerToThisPeriod) {
  Harness h(realtime(3));
  ASSERT_TRUE(h.loop.start(0));
  for (std::uint64_t k = 0; k <= 3; ++k) rt_period(h, {answer(k, 0.1 * k, 7, 10)});
  ASSERT_TRUE(h.loop.done());
  ASSERT_EQ(h.log.size(), 4u);
  for (std::uint64_t k = 0; k <= 3; ++k) {
    EXPECT_EQ(h.log[k].k, k);
    EXPECT_TRUE(h.log[k].decision.on_time);
    EXPECT_EQ(h.log[k].decision.cmd_seq, k);
    EXPECT_DOUBLE_EQ(h.log[k].decision.ua, 0.1 * k);
  }
  EXPECT_EQ(h.rig.applied.size(), 3u);  // the last period is logged, not advanced
  EXPECT_EQ(h.loop.counters().missing_commands, 0u);
}

TEST(Loop, MissingAnswerHoldsThePreviousCommandThenFallsBackToNull) {
  Harness h(realtime(10));
  ASSERT_TRUE(h.loop.start(0));
  rt_period(h, {answer(0, 2.0, 7, 10)});
  for (int k = 1; k <= 6; ++k) rt_period(h, {});  // the controller goes silent
  const auto& d = h.rig.applied;
  ASSERT_EQ(d.size(), 7u);
  // Held while the last answer is younger than fallback_after (3.5 ms) ...
  for (int k = 1; k <= 3; ++k) {
    EXPECT_FALSE(d[k].fallback) << k;
    EXPECT_DOUBLE_EQ(d[k].ua, 2.0) << k;
    EXPECT_EQ(d[k].cmd_seq, 0u) << k;
    EXPECT_FALSE(d[k].on_time) << k;
  }
  // ... then the valve at null.
  for (int k = 4; k <= 6; ++k) {
    EXPECT_TRUE(d[k].fallback) << k;
    EXPECT_EQ(d[k].ua, 0.0) << k;
    EXPECT_EQ(d[k].controller, 0u) << k;
  }
  EXPECT_EQ(h.loop.counters().missing_commands, 6u);
  EXPECT_EQ(h.loop.counters().fallback_periods, 3u);
  // The controller comes back: it drives again at once.
  rt_period(h, {answer(7, 1.5, 7, 10)});
  EXPECT_FALSE(h.rig.applied.back().fallback);
  EXPECT_DOUBLE_EQ(h.rig.applied.back().ua, 1.5);
}

TEST(Loop, NoLiveControllerFallsBackAtOnce) {
  Harness h(realtime(5));
  ASSERT_TRUE(h.loop.start(0));
  rt_period(h, {answer(0, 2.0, 7, 10)});
  h.port.live = 0;  // the transport says its writer is gone
  rt_period(h, {});
  EXPECT_TRUE(h.rig.applied.back().fallback);
  EXPECT_EQ(h.rig.applied.back().ua, 0.0);
}

TEST(Loop, LateAnswerIsCountedLateAndNotApplied) {
  Harness h(realtime(5));
  ASSERT_TRUE(h.loop.start(0));
  rt_period(h, {answer(0, 1.0, 7, 10)});
  rt_period(h, {});                           // period 1: nothing in time
  h.loop.emit(2e-3, 2e-3);                    // period 2 begins
  h.loop.offer(answer(1, 9.0, 7, 10), 2.1e-3);  // the answer to period 1 arrives now
  h.loop.offer(answer(2, 3.0, 7, 10), 2.2e-3);
  h.loop.tick(2.6e-3);
  EXPECT_EQ(h.loop.counters().late_commands, 1u);
  EXPECT_EQ(h.loop.counters().missing_commands, 1u);
  ASSERT_EQ(h.rig.applied.size(), 3u);
  EXPECT_DOUBLE_EQ(h.rig.applied[1].ua, 1.0);  // held, not the late 9 V
  EXPECT_DOUBLE_EQ(h.rig.applied[2].ua, 3.0);
}

TEST(Loop, StandbyTakesOverInThePeriodThePrimaryFirstMisses) {
  Harness h(realtime(10));
  ASSERT_TRUE(h.loop.start(0));
  // Both answer: the stronger (id 1, strength 20) drives - from period 1 on,
  // since the weaker's answer came first in period 0, when nobody was expected.
  for (int k = 0; k < 4; ++k) rt_period(h, {answer(k, 1.0, 2, 10), answer(k, 5.0, 1, 20)});
  EXPECT_EQ(h.rig.applied[0].controller, 2u);
  for (int k = 1; k < 4; ++k) EXPECT_EQ(h.rig.applied[k].controller, 1u) << k;
  // The primary dies: the standby's answer to the same period is applied, no period falls back.
  for (int k = 4; k < 8; ++k) rt_period(h, {answer(k, 1.0, 2, 10)});
  for (int k = 4; k < 8; ++k) {
    EXPECT_EQ(h.rig.applied[k].controller, 2u) << k;
    EXPECT_TRUE(h.rig.applied[k].on_time) << k;
    EXPECT_FALSE(h.rig.applied[k].fallback) << k;
  }
  EXPECT_EQ(h.loop.counters().fallback_periods, 0u);
  EXPECT_EQ(h.loop.counters().missing_commands, 0u);
  EXPECT_EQ(h.loop.counters().takeovers, 2u);  // 2 -> 1 at period 1, 1 -> 2 at period 4
  EXPECT_EQ(h.loop.counters().late_commands, 0u);  // a period decided with the weaker is not late for the stronger
}

TEST(Loop, ThePeriodIsDecidedAsSoonAsTheStrongestExpectedControllerAnswers) {
  Harness h(realtime(10));
  ASSERT_TRUE(h.loop.start(0));
  rt_period(h, {answer(0, 1.0, 2, 10), answer(0, 5.0, 1, 20)});
  // Period 1: the weaker answers first - not decided yet, the stronger answered period 0.
  h.loop.emit(1e-3, 1e-3);
  h.loop.offer(answer(1, 1.0, 2, 10), 1.1e-3);
  EXPECT_TRUE(h.loop.awaiting());
  h.loop.offer(answer(1, 5.0, 1, 20), 1.2e-3);
  EXPECT_FALSE(h.loop.awaiting());  // decided before the budget's end
  EXPECT_DOUBLE_EQ(h.rig.applied.back().ua, 5.0);
  EXPECT_DOUBLE_EQ(h.log.back().decided, 1.2e-3);
}

TEST(Loop, AStrongerControllerThatJoinsTakesOverAndTheWeakerTakesBack) {
  Harness h(realtime(20));
  ASSERT_TRUE(h.loop.start(0));
  for (int k = 0; k < 3; ++k) rt_period(h, {answer(k, 1.0, 2, 10)});
  for (int k = 3; k < 6; ++k) rt_period(h, {answer(k, 1.0, 2, 10), answer(k, 4.0, 3, 30)});
  for (int k = 6; k < 9; ++k) rt_period(h, {answer(k, 1.0, 2, 10)});
  std::vector<std::uint64_t> who;
  for (const auto& d : h.rig.applied) who.push_back(d.controller);
  // The stronger drives from the period after its first answer, and until it stops answering.
  EXPECT_EQ(who, (std::vector<std::uint64_t>{2, 2, 2, 2, 3, 3, 2, 2, 2}));
  EXPECT_EQ(h.loop.counters().controller_switches, 2u);
}

TEST(Loop, LockstepWaitsForTheAnswerHoweverLong) {
  Harness h(lockstep(3));
  ASSERT_TRUE(h.loop.start(0));
  EXPECT_EQ(h.port.requests, (std::vector<std::uint64_t>{0}));
  h.loop.tick(0.1);
  EXPECT_TRUE(h.loop.awaiting());
  h.loop.tick(0.25);  // a silence: measurement 0 is asked for again
  EXPECT_EQ(h.port.resends, (std::vector<std::uint64_t>{0}));
  EXPECT_EQ(h.loop.counters().resends, 1u);
  h.loop.offer(answer(0, 1.0, 7, 10), 0.3);
  EXPECT_EQ(h.port.requests, (std::vector<std::uint64_t>{0, 1}));
  EXPECT_EQ(h.loop.counters().missing_commands, 0u);
}

TEST(Loop, LockstepStandbyReplacesADeadPrimaryAfterTheGrace) {
  Harness h(lockstep(10));
  ASSERT_TRUE(h.loop.start(0));
  double t = 0;
  for (int k = 0; k < 3; ++k) {
    h.loop.offer(answer(k, 1.0, 2, 10), t += 1e-4);
    h.loop.offer(answer(k, 1.0, 1, 20), t += 1e-4);
  }
  EXPECT_EQ(h.loop.k(), 3u);
  h.loop.offer(answer(3, 1.0, 2, 10), t += 1e-4);  // the primary is gone
  h.loop.tick(t + 0.01);
  EXPECT_EQ(h.loop.k(), 3u);  // within the grace, the stronger one may still answer
  h.loop.tick(t + 0.06);
  EXPECT_EQ(h.loop.k(), 4u);
  EXPECT_EQ(h.rig.applied.back().controller, 2u);
  // From now on the standby is the strongest expected: no more waiting.
  h.loop.offer(answer(4, 1.0, 2, 10), t + 0.07);
  EXPECT_EQ(h.loop.k(), 5u);
}

TEST(Loop, LockstepWaitsForAControllerThatHasNotAppearedYet) {
  Harness h(lockstep(10));
  ASSERT_TRUE(h.loop.start(0));
  h.port.live = 0;  // discovery still under way
  EXPECT_NO_THROW(h.loop.tick(5.0));
  h.loop.offer(answer(0, 1.0, 7, 10), 5.1);
  EXPECT_EQ(h.loop.k(), 1u);
}

TEST(Loop, LockstepWithNoControllerLeftNamesTheDeadOneAndThePeriod) {
  Harness h(lockstep(10));
  ASSERT_TRUE(h.loop.start(0));
  h.loop.offer(answer(0, 1.0, 4242, 10), 1e-4);
  h.loop.offer(answer(1, 1.0, 4242, 10), 2e-4);
  h.port.live = 0;
  h.loop.tick(0.5);  // not yet: within dead_after
  try {
    h.loop.tick(1.5);
    FAIL() << "no PeerLost";
  } catch (const ql::PeerLost& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("controller 4242 (fake)"), std::string::npos) << m;
    EXPECT_NE(m.find("period 1"), std::string::npos) << m;
    EXPECT_NE(m.find("period 2"), std::string::npos) << m;
  }
}

// A controller still matched whose answers stop arriving (its measurement
// reader's participant dropped, its command writer's not): waited for ten
// times dead_after, then named - never a hang.
TEST(Loop, LockstepNamesAMatchedControllerThatStoppedAnswering) {
  Harness h(lockstep(10));
  ASSERT_TRUE(h.loop.start(0));
  h.loop.offer(answer(0, 1.0, 4242, 10), 1e-4);
  h.port.live = 1;
  EXPECT_NO_THROW(h.loop.tick(5.0));  // matched: a partition shorter than the bound is ridden out
  try {
    h.loop.tick(10.5);
    FAIL() << "no PeerLost";
  } catch (const ql::PeerLost& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("controller 4242 (fake) stopped answering"), std::string::npos) << m;
    EXPECT_NE(m.find("period 1"), std::string::npos) << m;
  }
}

TEST(Loop, LockstepWaitsForALateRoadSampleAndNamesADeadRoad) {
  Harness h(lockstep(10));
  h.road.available = 3;  // samples 0..2
  ASSERT_TRUE(h.loop.start(0));
  h.loop.offer(answer(0, 1.0, 7, 10), 1e-4);
  h.loop.offer(answer(1, 1.0, 7, 10), 2e-4);
  h.loop.offer(answer(2, 1.0, 7, 10), 3e-4);  // needs road sample 3
  EXPECT_TRUE(h.loop.waiting_road());
  EXPECT_EQ(h.rig.applied.size(), 2u);
  h.road.available = 5;
  h.loop.tick(0.01);
  EXPECT_FALSE(h.loop.waiting_road());
  EXPECT_EQ(h.rig.applied.size(), 3u);
  h.loop.offer(answer(3, 1.0, 7, 10), 0.02);
  h.loop.offer(answer(4, 1.0, 7, 10), 0.03);  // needs sample 5: never comes
  h.road.live = 0;
  EXPECT_THROW(h.loop.tick(2.0), ql::PeerLost);
}

TEST(Loop, RealTimeMissingRoadSampleIsExtrapolatedAndCounted) {
  Harness h(realtime(5));
  h.road.available = 2;
  ASSERT_TRUE(h.loop.start(0));
  rt_period(h, {answer(0, 1.0, 7, 10)});
  rt_period(h, {answer(1, 1.0, 7, 10)});  // road sample 2 is missing
  EXPECT_EQ(h.loop.counters().missing_road, 1u);
  EXPECT_EQ(h.rig.applied.size(), 2u);
}

TEST(Loop, PlainRunWithTheSimulatedRigEqualsTheHandWrittenPeriodSequence) {
  // The loop against the sequence it replaces, written out by hand: sensors,
  // law, log, advance with the road Hermite and the command held.
  const auto params = qcar::config::reference_params();
  auto law = qcar::controller::make_law("pa", params);
  auto law2 = qcar::controller::make_law("pa", params);
  std::vector<RoadSample> road;
  for (int k = 0; k <= 300; ++k) {
    const double t = k * 1e-3;
    road.push_back({static_cast<std::uint64_t>(k), t, 0.01 * std::sin(20 * t), 0.2 * std::cos(20 * t)});
  }
  qcar::plant::Rig a(params, qcar::plant::Mode::Active), b(params, qcar::plant::Mode::Active);
  ql::Config c = lockstep(300);
  ql::SimRig backend(a);
  ql::LawPort port([&](const ql::Sample& m) { return law->update(m).ua; });
  ql::SampledRoad feed(road);
  std::vector<ql::LoopSample> got;
  ql::Loop lp(c, backend, port, feed, [&](const ql::PeriodRecord& r) { got.push_back(ql::to_sample(r)); });
  ql::run_plain(lp);

  b.reset(road[0].t, road[0].xr);
  ASSERT_EQ(got.size(), road.size());
  for (std::size_t k = 0; k < road.size(); ++k) {
    auto s = b.sensors();
    s.seq = k;
    const double ua = law2->update(s).ua;
    EXPECT_EQ(got[k].sensors.xb, s.xb) << k;
    EXPECT_EQ(got[k].state.p1, b.state().p1) << k;
    EXPECT_EQ(got[k].ua, ua) << k;
    if (k + 1 < road.size())
      b.advance(qcar::plant::Hermite{road[k].t, road[k + 1].t, road[k].xr, road[k + 1].xr, road[k].vr, road[k + 1].vr},
                qcar::plant::Hermite::hold(road[k].t, road[k + 1].t, ua));
  }
}

namespace {

/// A rig that is its own master clock (a real rig behind the rig link): the
/// test hands its samples in with on_sample.
class FakePushingRig final : public ql::RigBackend {
 public:
  void reset(const RoadSample&) override {}
  bool pushes_samples() const override { return true; }
  ql::Sample sample() override { return {}; }
  void apply(std::uint64_t, const ql::Decision&, const RoadSample&, const RoadSample&) override {}
  std::string describe() const override { return "rig link 10.0.0.9:47400"; }
};

ql::Sample pushed(std::uint64_t k) {
  ql::Sample s;
  s.seq = k;
  s.t = k * 1e-3;
  return s;
}

}  // namespace

TEST(Loop, ASilentPushingRigGoesDarkThenDeadNamingTheRig) {
  ql::Config c = realtime(100000);
  c.rig_dark_after = 0.1;
  c.rig_dead_after = 5.0;
  FakePushingRig rig;
  FakePort port;
  FakeRoad road;
  ql::Loop loop(c, rig, port, road, [](const ql::PeriodRecord&) {});
  ASSERT_TRUE(loop.start(0.0));
  // A rig still starting is waited for, however long.
  loop.rig_silent(60.0);
  EXPECT_FALSE(loop.rig_dark());
  // Samples 0..9 on its clock, one per ms from t = 60 s.
  for (std::uint64_t k = 0; k < 10; ++k) {
    loop.on_sample(pushed(k), 60.0 + k * 1e-3);
    loop.offer(answer(k, 0.5, 1, 10), 60.0 + k * 1e-3 + 1e-4);
  }
  const double last = 60.009;
  loop.rig_silent(last + 0.099);
  EXPECT_FALSE(loop.rig_dark()) << "dark before rig_dark_after";
  loop.rig_silent(last + 0.101);
  EXPECT_TRUE(loop.rig_dark());
  loop.rig_silent(last + 1.0);
  EXPECT_EQ(loop.counters().rig_dark_spells, 1u) << "one spell, counted once";
  // Back: the next sample ends the spell.
  loop.on_sample(pushed(500), last + 1.0);
  EXPECT_FALSE(loop.rig_dark());
  loop.rig_silent(last + 1.0 + 4.9);
  EXPECT_TRUE(loop.rig_dark());
  EXPECT_EQ(loop.counters().rig_dark_spells, 2u);
  // Silent past rig_dead_after: the run fails naming the rig and the period.
  try {
    loop.rig_silent(last + 1.0 + 5.01);
    FAIL() << "no PeerLost after 5 s of silence";
  } catch (const ql::PeerLost& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("rig is silent"), std::string::npos) << what;
    EXPECT_NE(what.find("rig link 10.0.0.9:47400"), std::string::npos) << what;
    EXPECT_NE(what.find("period 500"), std::string::npos) << what;
  }
}

TEST(Loop, RigDeadAfterZeroNeverEndsTheRun) {
  ql::Config c = realtime(100000);
  c.rig_dead_after = 0;
  FakePushingRig rig;
  FakePort port;
  FakeRoad road;
  ql::Loop loop(c, rig, port, road, [](const ql::PeriodRecord&) {});
  ASSERT_TRUE(loop.start(0.0));
  loop.on_sample(pushed(0), 1.0);
  EXPECT_NO_THROW(loop.rig_silent(1000.0));
  EXPECT_TRUE(loop.rig_dark());
}

TEST(Loop, WithoutFallbackFromStartTheValveIsAtNullButNotFallenBackUntilFallbackAfter) {
  ql::Config c = realtime(20);
  c.fallback_from_start = false;  // a rig's watchdog: counts periods without a command from the first
  Harness h(c);
  ASSERT_TRUE(h.loop.start(0.0));
  for (int k = 0; k < 6; ++k) rt_period(h, {});
  ASSERT_EQ(h.rig.applied.size(), 6u);
  // fallback_after = 3.5 periods: periods 0-2 are at null without a fallback, from period 3 on it is one.
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(h.rig.applied[k].ua, 0.0) << k;
    EXPECT_FALSE(h.rig.applied[k].fallback) << k;
  }
  for (int k = 3; k < 6; ++k) EXPECT_TRUE(h.rig.applied[k].fallback) << k;
  // A command ends it; the default (a plant) falls back at period 0 at once.
  rt_period(h, {answer(6, 1.25, 1, 10)});
  EXPECT_FALSE(h.rig.applied[6].fallback);
  EXPECT_EQ(h.rig.applied[6].ua, 1.25);
  Harness plant(realtime(5));
  ASSERT_TRUE(plant.loop.start(0.0));
  rt_period(plant, {});
  EXPECT_TRUE(plant.rig.applied[0].fallback);
}
