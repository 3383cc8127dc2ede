// The control period's state machine (see loop.h).
#include "qcar/loop/loop.h"

#include <fmt/format.h>

namespace qcar::loop {

plant::Hermite road_interval(const road::RoadSample& a, const road::RoadSample& b) {
  return {a.t, b.t, a.xr, b.xr, a.vr, b.vr};
}

void SimRig::apply(std::uint64_t, const Decision& d, const road::RoadSample& r0, const road::RoadSample& r1) {
  // Command k held over [t_k, t_{k+1}] (zero-order hold, convention 9).
  rig_.advance(road_interval(r0, r1), d.ua);
}

std::optional<road::RoadSample> GeneratedRoad::road(std::uint64_t j) {
  while (next_ <= j) {
    const road::RoadSample s = src_.next();
    have_[s.index % have_.size()] = s;
    ++next_;
  }
  // Only the last two samples are ever asked for again: a ring, so that the
  // period allocates nothing.
  const auto& slot = have_[j % have_.size()];
  if (!slot || slot->index != j) return std::nullopt;
  return *slot;
}

// ---------------------------------------------------------------- Arbiter

void Arbiter::begin(std::uint64_t k, double now) {
  k_ = k;
  begun_ = now;
  if (first_begun_ < 0) first_begun_ = now;
  best_.reset();
  decided_ = false;
  answers_ = 0;
}

void Arbiter::offer(const Answer& a) {
  auto& kn = known_[a.controller];
  kn.strength = a.strength;
  if (a.seq <= k_ && (!kn.answered_any || a.seq > kn.last_seq)) {
    // Expected from the next period on, even when this answer came after
    // the period was decided (a controller that joins: it drives from the
    // period after its first answer).
    kn.last_seq = a.seq;
    kn.answered_any = true;
  }
  if (a.seq == k_ && !decided_) {
    ++answers_;
    // The strongest wins; between equals the lower id, as DDS ownership does.
    if (!best_ || a.strength > best_->strength ||
        (a.strength == best_->strength && a.controller < best_->controller))
      best_ = a;
    return;
  }
  // An answer after its period was decided without one: late, not lost
  // (counted once per period).
  const bool after_decision = (a.seq == k_ && decided_) || a.seq + 1 == k_;
  if (c_.timing == Timing::Realtime && after_decision && a.seq != last_late_ && a.seq != last_on_time_) {
    ++n_.late_commands;
    last_late_ = a.seq;
  }
}

bool Arbiter::settled() const {
  if (!best_) return false;
  // Still expected: a stronger controller that answered the previous period.
  for (const auto& [id, kn] : known_)
    if (id != best_->controller && kn.answered_any && kn.last_seq + 1 == k_ && kn.strength > best_->strength)
      return false;
  return true;
}

Decision Arbiter::decide(double now, int live) {
  Decision d;
  decided_ = true;
  if (best_) {
    d = {best_->ua, best_->seq, best_->controller, true, false};
    held_ = d;
    have_held_ = true;
    last_answer_time_ = now;
    last_id_ = best_->controller;
    last_seq_ = best_->seq;
    last_on_time_ = best_->seq;
  } else {
    ++n_.missing_commands;
    const bool silent = have_held_ ? now - last_answer_time_ > c_.fallback_after
                                   : c_.fallback_from_start || now - first_begun_ > c_.fallback_after;
    if (live == 0 || silent) {
      d = {0.0, 0, 0, false, true};  // the valve at null
      ++n_.fallback_periods;
    } else if (have_held_) {
      d = {held_.ua, held_.cmd_seq, held_.controller, false, false};  // the last command held
    } else {
      d = {0.0, 0, 0, false, false};  // no command yet: the valve at null, not yet a fallback
    }
  }
  if (d.controller != following_) {
    if (following_ != 0 || d.controller == 0) ++n_.controller_switches;
    if (following_ != 0 && d.controller != 0) ++n_.takeovers;
    following_ = d.controller;
  }
  return d;
}

// ---------------------------------------------------------------- Loop

Loop::Loop(const Config& c, RigBackend& rig, ControllerPort& port, RoadFeed& road, Sink sink, RoadWait on_road_wait)
    : c_(c), rig_(rig), port_(port), road_(road), sink_(std::move(sink)), on_road_wait_(std::move(on_road_wait)),
      arb_(c) {}

bool Loop::start(double now) {
  if (started_) return true;
  const auto r = road_.road(0);
  if (!r) {
    if (on_road_wait_) on_road_wait_(0);
    return false;
  }
  r0_ = *r;
  rig_.reset(r0_);
  started_ = true;
  k_ = 0;
  phase_ = Phase::Idle;
  if (c_.timing == Timing::Lockstep && !rig_.pushes_samples()) {
    Sample s = rig_.sample();
    s.seq = 0;
    send(s, now);
    pump(now);
  }
  return true;
}

void Loop::emit(double now, double tick) {
  if (phase_ != Phase::Idle || done_) return;
  tick_ = tick;
  Sample s = rig_.sample();
  s.seq = k_;
  send(s, now);
  pump(now);
}

void Loop::on_sample(const Sample& s, double now) {
  if (done_ || !started_) return;
  last_sample_ = now;
  have_sample_ = true;
  rig_dark_ = false;
  if (s.seq < k_) return;  // an old measurement (the rig link filters these already)
  if (phase_ == Phase::Awaiting) decide(now);  // the rig moved on: period k's time is over
  if (phase_ != Phase::Idle) return;           // still logging / waiting for the road
  if (s.seq > c_.periods) {  // the rig went past the run's end while the link was dark
    phase_ = Phase::Done;
    done_ = true;
    return;
  }
  if (s.seq > k_) {
    // The rig's clock is the master: periods it skipped (lost measurement
    // frames) are gone; the road follows its sequence.
    if (auto r = road_.road(s.seq))
      r0_ = *r;
    else  // not there: continue the last sample's slope to the rig's time
      r0_ = {s.seq, s.t, r0_.xr + r0_.vr * (s.t - r0_.t), r0_.vr};
    k_ = s.seq;
  }
  tick_ = now;
  send(s, now);
  pump(now);
}

void Loop::rig_silent(double now) {
  // Only a rig that has said something can go silent (a rig still starting
  // is waited for).
  if (!started_ || done_ || !have_sample_) return;
  const double quiet = now - last_sample_;
  if (c_.rig_dead_after > 0 && quiet > c_.rig_dead_after)
    throw PeerLost(fmt::format("the rig is silent: no measurement for {:.0f} s after period {} ({})", c_.rig_dead_after,
                               k_, rig_.describe()));
  if (!rig_dark_ && quiet > c_.rig_dark_after) {
    rig_dark_ = true;
    ++arb_.counters().rig_dark_spells;
  }
}

void Loop::send(const Sample& s, double now) {
  m_ = s;
  arb_.begin(k_, now);
  sent_ = last_resend_ = now;
  phase_ = Phase::Awaiting;
  if (auto a = port_.request(m_)) {
    a->arrived = now;
    immediate_ = *a;  // handled by pump(): no recursion through the next period
  }
}

void Loop::pump(double now) {
  while (immediate_) {
    const Answer a = *immediate_;
    immediate_.reset();
    handle(a, now);
  }
}

void Loop::offer(const Answer& a, double now) {
  handle(a, now);
  pump(now);
}

void Loop::handle(const Answer& a, double now) {
  if (phase_ != Phase::Awaiting || a.seq != k_) {
    arb_.offer(a);  // counts it late where it is
    return;
  }
  const bool first = !arb_.answered();
  arb_.offer(a);
  if (first && arb_.answered()) first_answer_ = now;
  // Lockstep, before any controller has driven: every live controller may
  // answer (within the grace), so the strongest drives from period 0 - which
  // controller drives does not depend on which answer came first.
  if (c_.timing == Timing::Lockstep && arb_.last_controller() == 0 && arb_.answers() < port_.live_controllers()) return;
  if (arb_.settled()) decide(now);
}

double Loop::budget_end() const {
  return std::min(sent_ + c_.budget * c_.period, tick_ + c_.period);
}

std::optional<double> Loop::next_deadline() const {
  if (phase_ != Phase::Awaiting) return std::nullopt;
  if (c_.timing == Timing::Realtime) return budget_end();
  if (arb_.answered()) return first_answer_ + c_.lockstep_grace;
  return last_resend_ + c_.resend_after;
}

void Loop::tick(double now) {
  if (!started_ || done_) return;
  if (phase_ == Phase::Road) {
    advance(now);
    if (phase_ == Phase::Road && c_.dead_after > 0 && now - road_wait_ > c_.dead_after && road_.live_roads() == 0)
      throw PeerLost(fmt::format("no road generator left: road sample {} never came (waited {:.1f} s at period {})",
                                 k_ + 1, now - road_wait_, k_));
    pump(now);
    return;
  }
  if (phase_ != Phase::Awaiting) return;
  if (c_.timing == Timing::Realtime) {
    if (now >= budget_end()) decide(now);
  } else if (arb_.answered()) {
    if (now - first_answer_ >= c_.lockstep_grace) decide(now);  // the stronger one did not answer
  } else {
    if (now - last_resend_ >= c_.resend_after) {
      // A lost sample or a discovery race: ask again.
      port_.resend(m_);
      ++arb_.counters().resends;
      last_resend_ = now;
    }
    // A controller that answered and is gone (none has appeared yet: the run
    // waits, discovery can take seconds on a loaded machine).
    const std::uint64_t last = arb_.last_controller();
    if (c_.dead_after > 0 && last != 0 && now - sent_ > c_.dead_after && port_.live_controllers() == 0)
      throw PeerLost(fmt::format("{} died: it answered period {} last, none is left to answer period {}",
                                 port_.describe(last), arb_.last_answered(), k_));
    // Matched but silent for ten times that: its measurements or its answers
    // no longer get through (a participant of it dropped by the others while
    // the one that writes its commands is still matched). Named, not waited
    // for forever.
    if (c_.dead_after > 0 && last != 0 && now - sent_ > 10 * c_.dead_after)
      throw PeerLost(fmt::format("{} stopped answering: it answered period {} last, and nothing answered period {} "
                                 "in {:.1f} s although a controller is still matched",
                                 port_.describe(last), arb_.last_answered(), k_, now - sent_));
  }
  pump(now);
}

void Loop::decide(double now) {
  rec_.k = k_;
  rec_.sensors = m_;
  rec_.vr = r0_.vr;
  rec_.decision = arb_.decide(now, port_.live_controllers());
  rec_.answer = rec_.decision.on_time ? *arb_.best() : Answer{};
  rec_.sent = sent_;
  rec_.decided = now;
  if (const plant::State* x = rig_.truth()) {
    rec_.has_truth = true;
    rec_.truth = *x;  // at t_k: copied before the rig advances
  }
  phase_ = Phase::Decided;
  ++arb_.counters().periods;
  if (k_ == c_.periods) {
    phase_ = Phase::Done;
    done_ = true;
    sink_(rec_);
    return;
  }
  road_wait_ = now;
  advance(now);
}

void Loop::advance(double now) {
  std::optional<road::RoadSample> r1 = road_.road(k_ + 1);
  if (!r1) {
    if (c_.timing == Timing::Lockstep) {
      if (phase_ != Phase::Road && on_road_wait_) on_road_wait_(k_ + 1);
      phase_ = Phase::Road;  // tick() tries again
      return;
    }
    // Real time: the road is late; continue the last sample's slope (counted).
    ++arb_.counters().missing_road;
    r1 = road::RoadSample{k_ + 1, r0_.t + c_.period, r0_.xr + r0_.vr * c_.period, r0_.vr};
  }
  rig_.apply(k_, rec_.decision, r0_, *r1);
  r0_ = *r1;
  ++k_;
  phase_ = Phase::Idle;
  if (c_.timing == Timing::Lockstep && !rig_.pushes_samples()) {
    // Measurement k+1 goes out before period k is logged: the controller
    // computes while the sink writes.
    Sample s = rig_.sample();
    s.seq = k_;
    const PeriodRecord done = rec_;
    send(s, now);
    sink_(done);
    return;
  }
  sink_(rec_);
}

void run_plain(Loop& loop) {
  if (!loop.start(0.0) || !loop.done())
    throw std::runtime_error(fmt::format("run_plain(): the loop stopped at period {} (no road sample {})", loop.k(),
                                         loop.k() + 1));
}

}  // namespace qcar::loop
