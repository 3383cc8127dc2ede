// The rig node (see rig_node.h): qcar::loop's period state machine between
// DDS and a rig backend.
#include "qcar/rig/rig_node.h"

#include <sys/prctl.h>
#include <time.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <exception>
#include <fstream>
#include <map>
#include <mutex>
#include <optional>
#include <type_traits>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "qcar/convert/convert.h"
#include "qcar/idl/topics.h"
#include "qcar/idl/validate.h"
#include "qcar/recorder/measured_csv.h"

namespace qcar::rig {

namespace msg = qcar::msg;
using Clock = std::chrono::steady_clock;

namespace {

void sleep_until(Clock::time_point tick) {
  static_assert(std::is_same_v<Clock, std::chrono::steady_clock>);
  const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(tick.time_since_epoch()).count();
  const timespec ts{static_cast<time_t>(ns / 1000000000), static_cast<long>(ns % 1000000000)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR && !idl::g_stop) {
  }
}

loop::Timing loop_timing(idl::Timing t) {
  return t == idl::Timing::Lockstep ? loop::Timing::Lockstep : loop::Timing::Realtime;
}

}  // namespace

// Threads. Lockstep: the command reader's listener (Fast DDS's receive thread
// of cmd_part) offers answers to the loop, which advances the rig and writes
// measurement k+1 there; the main thread calls tick() for what time does
// (late road samples, re-sends, the grace for a stronger controller, dead
// peers). Real time: the main thread alone, no listener.
//
// Deadlock freedom (lockstep): the lockstep writers are reliable KEEP_ALL, so
// a write may wait for a slow recorder's acknowledgements, which reach a
// participant through its receive thread. The command reader therefore lives
// in a participant of its own (cmd_part): the listener's writes wait for the
// other participant's thread. Everything the loop touches is under `mu`. The
// main thread never take()s commands while the listener is installed: Fast
// DDS calls the listener holding the reader's lock, which take() needs too.
struct RigNode::Impl : eprosima::fastdds::dds::DataReaderListener, loop::ControllerPort, loop::RoadFeed {
  PlantOptions o;
  loop::RigBackend& backend;
  PushingBackend* pusher = nullptr;
  idl::Participant part;
  std::unique_ptr<idl::Participant> cmd_part;  // lockstep: the command reader alone (see above)
  idl::Writer<msg::Measurement> meas_w;
  idl::Writer<msg::PlantState> state_w;
  idl::Writer<msg::Status> status_w;
  idl::Writer<msg::Progress> progress_w;
  idl::Reader<msg::RoadSample> road_r;
  idl::Reader<msg::ActuatorCommand> cmd_r;
  idl::Reader<msg::Status> status_r;
  struct RoadEntry {
    road::RoadSample sample;
    std::int64_t tx_ns = 0, rx_ns = 0;
  };
  /// Road samples by seq: a ring of slots (the road publishes at most its
  /// window, 60, ahead of the plant), so that storing and finding one in the
  /// period allocates nothing; a sample further ahead than the ring waits in
  /// `road_far` (empty in a normal run).
  static constexpr std::size_t kRoadSlots = 256;
  std::array<std::optional<RoadEntry>, kRoadSlots> road_ring{};
  std::map<std::uint64_t, RoadEntry> road_far;
  void put_road(const RoadEntry& e, std::uint64_t from) {
    if (e.sample.index >= from + kRoadSlots) {
      road_far[e.sample.index] = e;
      return;
    }
    road_ring[e.sample.index % kRoadSlots] = e;
  }
  const RoadEntry* find_road(std::uint64_t j) {
    if (!road_far.empty() && road_far.begin()->first <= j) {
      // Those now within the ring's reach move into it.
      const std::uint64_t from = lp ? lp->k() : 0;
      while (!road_far.empty() && road_far.begin()->first < from + kRoadSlots) {
        road_ring[road_far.begin()->first % kRoadSlots] = road_far.begin()->second;
        road_far.erase(road_far.begin());
      }
    }
    const auto& e = road_ring[j % kRoadSlots];
    return e && e->sample.index == j ? &*e : nullptr;
  }
  std::map<std::uint64_t, std::string> names;       // controller id -> process name (from qcar/status)
  PlantCounters extra;
  std::unique_ptr<loop::Loop> lp;
  std::unique_ptr<loop::SignalsStream> signals;  // --out: written as the run goes
  PlantResult* res = nullptr;
  msg::Measurement last_msg;
  msg::ProcessState pstate = msg::ProcessState::STARTING;
  loop::Decision last_decision;
  Clock::time_point t0 = Clock::now(), last_status{};
  double h = 0;

  std::mutex mu;
  std::condition_variable cv;  // the listener wakes the main thread: done, failed, road missing
  std::exception_ptr failure;  // under mu: thrown in the listener, rethrown by run()
  bool stopping = false;       // under mu: the listener is being removed
  bool listening = false;      // main thread only

  Impl(PlantOptions opt, loop::RigBackend& b)
      : o(std::move(opt)), backend(b), pusher(dynamic_cast<PushingBackend*>(&b)), part(o.domain, o.transport, o.name) {
    if (o.timing == idl::Timing::Lockstep)
      cmd_part = std::make_unique<idl::Participant>(o.domain, o.transport, o.name + "-cmd");
    // Deadline and lifespan follow the control period (the file states them for 1 kHz).
    const std::optional<double> time_scale = idl::kProfileControlRate / o.params.simulation.control_rate;
    using idl::TopicId;
    meas_w = idl::open_writer<TopicId::Measurement>(part, o.timing, {}, time_scale);
    state_w = idl::open_writer<TopicId::State>(part, o.timing);
    status_w = idl::open_writer<TopicId::Status>(part, o.timing);
    progress_w = idl::open_writer<TopicId::Progress>(part, o.timing);
    road_r = idl::open_reader<TopicId::Road>(part, o.timing);
    cmd_r = idl::open_reader<TopicId::Command>(cmd_part ? *cmd_part : part, o.timing, time_scale);
    status_r = idl::open_reader<TopicId::Status>(part, o.timing);
    h = 1.0 / o.params.simulation.control_rate;
    if (o.progress_every == 0) o.progress_every = o.timing == idl::Timing::Lockstep ? 30 : 1;

    loop::Config c;
    c.timing = loop_timing(o.timing);
    c.period = h;
    c.periods = static_cast<std::uint64_t>(std::llround(o.duration * o.params.simulation.control_rate));
    if (c.periods < 1)
      throw std::invalid_argument(fmt::format("{}: duration {} s is shorter than one control period", o.name, o.duration));
    c.budget = o.command_budget;
    c.fallback_after = o.fallback_after;
    c.dead_after = o.dead_after;
    c.rig_dark_after = o.fallback_after;  // the rig's watchdog trips about as soon as ours would
    lp = std::make_unique<loop::Loop>(
        c, backend, *this, *this, [this](const loop::PeriodRecord& r) { on_period(r); },
        [this](std::uint64_t) { publish_progress(lp ? lp->k() : 0, true); });
  }

  double now_s() const { return std::chrono::duration<double>(Clock::now() - t0).count(); }

  // ---- status -------------------------------------------------------------

  void publish_status(bool force = false) {
    const auto now = Clock::now();
    if (!force && now - last_status < std::chrono::milliseconds(100)) return;
    last_status = now;
    const auto& n = lp->counters();
    msg::Status s;
    s.name(o.name);
    s.role("plant");
    s.state(pstate);
    s.seq(lp->k());
    s.late_commands(n.late_commands);
    s.missing_commands(n.missing_commands);
    s.rejected_samples(extra.rejected_samples);
    s.fallback(last_decision.fallback || link_dark || (pusher && pusher->rig_fallback()));
    s.active_controller(last_decision.controller);
    status_w.write(s);
  }

  void set_state(msg::ProcessState st) {
    if (st == pstate) return;
    pstate = st;
    publish_status(true);
  }

  /// Tells the road the node is at period k (it needs road samples from
  /// k + 1 on): every progress_every periods, and when it waits for one.
  void publish_progress(std::uint64_t k, bool force = false) {
    if (!force && k % o.progress_every != 0) return;
    msg::Progress p;
    p.rig(o.rig);
    p.seq(k);
    progress_w.write(p);
  }

  /// Process names of the controllers, for messages (main thread).
  void drain_status() {
    msg::Status s;
    while (status_r.take(s))
      if (std::string(s.role()) == "controller") names[s.active_controller()] = s.name();
  }

  // ---- loop::ControllerPort -------------------------------------------------

  std::optional<loop::Answer> request(const loop::Sample& m) override {
    last_msg = convert::to_measurement(o.rig, m);
    if (!o.timing_csv.empty()) note_meas_tx(m.seq, idl::realtime_ns());
    meas_w.write(last_msg);
    return std::nullopt;  // the answers come through the command reader
  }
  void resend(const loop::Sample&) override { meas_w.write(last_msg); }
  int live_controllers() const override {
    // Lockstep: a SIGKILLed controller's writer goes with its participant's
    // lease; real time: its liveliness (the command reader's own lease).
    return o.timing == idl::Timing::Lockstep ? cmd_r.matched() : cmd_r.alive_writers();
  }
  std::string describe(std::uint64_t id) const override {
    const auto it = names.find(id);
    return it == names.end() ? fmt::format("controller {}", id) : fmt::format("controller {} ({})", id, it->second);
  }

  /// Offers every command received to the loop (under mu).
  void drain_commands() {
    msg::ActuatorCommand cmd;
    eprosima::fastdds::dds::SampleInfo info;
    const double now = now_s();
    while (cmd_r.take(cmd, &info)) {
      if (cmd.rig() != o.rig) continue;
      if (auto why = idl::invalid_reason(cmd, o.params.servovalve.voltage_limit); !why.empty()) {
        ++extra.rejected_samples;
        ++lp->counters().rejected_commands;
        std::fprintf(stderr, "%s: rejected command for period %llu from controller %llu: %s\n", o.name.c_str(),
                     static_cast<unsigned long long>(cmd.seq()), static_cast<unsigned long long>(cmd.controller()),
                     why.c_str());
        continue;
      }
      loop::Answer a;
      a.seq = cmd.seq();
      a.ua = cmd.ua();
      a.controller = cmd.controller();
      a.strength = cmd.strength();
      a.arrived = now;
      a.rx_ns = idl::reception_ns(info);
      a.tx_ns = idl::source_ns(info);
      a.meas_rx_ns = cmd.rx_ns();
      lp->offer(a, now);
    }
  }

  // ---- loop::RoadFeed ---------------------------------------------------------

  std::optional<road::RoadSample> road(std::uint64_t j) override {
    const RoadEntry* e = find_road(j);
    if (!e) {
      drain_road();
      e = find_road(j);
      if (!e) return std::nullopt;
    }
    return e->sample;
  }
  int live_roads() const override { return road_r.matched(); }

  /// Takes every road sample received (valid ones kept by seq).
  void drain_road() {
    msg::RoadSample s;
    eprosima::fastdds::dds::SampleInfo info;
    const std::uint64_t from = lp ? lp->k() : 0;
    while (road_r.take(s, &info)) {
      if (s.rig() != o.rig) continue;
      if (auto why = idl::invalid_reason(s); !why.empty()) {
        ++extra.rejected_samples;
        std::fprintf(stderr, "%s: rejected road sample %llu: %s\n", o.name.c_str(),
                     static_cast<unsigned long long>(s.seq()), why.c_str());
        continue;
      }
      if (s.seq() < from) continue;
      put_road({road::RoadSample{s.seq(), s.t(), s.xr(), s.vr()}, idl::source_ns(info), idl::reception_ns(info)},
               from);
    }
  }

  // ---- the sink: period k logged --------------------------------------------

  void on_period(const loop::PeriodRecord& r) {
    const auto& d = r.decision;
    last_decision = d;
    if (signals) signals->append(r);  // flushed every 100 ms: a killed node loses at most that
    if (!o.timing_csv.empty()) {
      PeriodTiming pt;
      if (const RoadEntry* e = find_road(r.k + 1)) {
        pt.road_tx = e->tx_ns;
        pt.road_rx = e->rx_ns;
      }
      pt.meas_tx = meas_tx_of(r.k);
      pt.meas_rx = d.on_time ? r.answer.meas_rx_ns : 0;
      pt.cmd_tx = r.answer.tx_ns;
      pt.cmd_rx = r.answer.rx_ns;
      res->timing.push_back(pt);
    }
    publish_state(r);
    publish_progress(r.k + 1);
    // Said once per change of the loop's own fallback (not of the state: a
    // rig whose watchdog holds the valve keeps the state FALLBACK).
    if (d.fallback && !fallback_said)
      std::fprintf(stderr, "%s: no live controller at period %llu: fallback ua = 0\n", o.name.c_str(),
                   static_cast<unsigned long long>(r.k));
    if (!d.fallback && fallback_said)
      std::fprintf(stderr, "%s: controller %llu live again at period %llu\n", o.name.c_str(),
                   static_cast<unsigned long long>(d.controller), static_cast<unsigned long long>(r.k));
    fallback_said = d.fallback;
    if (d.controller != following && d.controller != 0) {
      std::fprintf(stderr, "%s: following controller %llu from period %llu\n", o.name.c_str(),
                   static_cast<unsigned long long>(d.controller), static_cast<unsigned long long>(r.k));
    }
    following = d.controller;
    const bool rig_null = pusher && pusher->rig_fallback();
    if (rig_null && !rig_null_said)
      std::fprintf(stderr, "%s: the rig's watchdog has the valve at null (period %llu)\n", o.name.c_str(),
                   static_cast<unsigned long long>(r.k));
    if (!rig_null && rig_null_said)
      std::fprintf(stderr, "%s: the rig's watchdog released the valve (period %llu)\n", o.name.c_str(),
                   static_cast<unsigned long long>(r.k));
    rig_null_said = rig_null;
    set_state(d.fallback || rig_null ? msg::ProcessState::FALLBACK : msg::ProcessState::RUNNING);
    print_progress(r.k + 1);
  }
  /// About once a second of wall time on stderr (--quiet: never): how far the run is.
  void print_progress(std::uint64_t periods_done) {
    if (o.quiet) return;
    const double w = now_s();
    if (w < next_progress_s) return;
    next_progress_s = std::floor(w) + 1.0;
    std::fprintf(stderr, "%s: progress: %.3f of %.3f s simulated (period %llu), %.0f s wall\n", o.name.c_str(),
                 static_cast<double>(periods_done) * h, o.duration, static_cast<unsigned long long>(periods_done), w);
  }
  double next_progress_s = 1.0;
  bool rig_null_said = false;
  bool fallback_said = false;  // the last period fell back (the loop's own fallback)
  bool link_dark = false;  // bridge: no measurement for fallback_after - the rig's watchdog nulls the valve
  std::uint64_t following = 0;
  /// k -> write time of measurement k (timing CSV only), a ring: only the
  /// period being logged is asked for.
  struct MeasTx {
    std::uint64_t k = ~0ULL;
    std::int64_t ns = 0;
  };
  std::array<MeasTx, 64> meas_tx{};
  void note_meas_tx(std::uint64_t k, std::int64_t ns) { meas_tx[k % meas_tx.size()] = {k, ns}; }
  std::int64_t meas_tx_of(std::uint64_t k) {
    const auto& e = meas_tx[k % meas_tx.size()];
    return e.k == k ? e.ns : 0;
  }

  void publish_state(const loop::PeriodRecord& r) { state_w.write(convert::to_state(o.rig, r)); }

  // ---- DDS listener (lockstep) ------------------------------------------------

  void on_data_available(eprosima::fastdds::dds::DataReader*) override {
    std::lock_guard<std::mutex> lock(mu);
    if (stopping || failure || idl::g_stop || !lp->started() || lp->done()) return;
    try {
      drain_commands();
    } catch (...) {  // rethrown by run() in the main thread
      failure = std::current_exception();
    }
    if (failure || lp->done() || lp->waiting_road() || lp->arbiter().answered()) cv.notify_all();
  }

  void stop_listening() { idl::stop_listening(cmd_r, mu, stopping, listening); }
  ~Impl() override { stop_listening(); }

  // ---- drivers ---------------------------------------------------------------

  /// Waits for road sample 0 (and --wait-readers) and starts the loop (measurement 0 out in lockstep).
  bool start() {
    auto last_msg_time = Clock::now();
    while (o.wait_readers > 0 && meas_w.matched() < static_cast<int>(o.wait_readers)) {
      if (idl::g_stop) return false;
      if (Clock::now() - last_msg_time > std::chrono::seconds(5)) {
        std::fprintf(stderr, "%s: waiting for %u readers of qcar/measurement (%d matched) on domain %d\n",
                     o.name.c_str(), o.wait_readers, meas_w.matched(), o.domain);
        last_msg_time = Clock::now();
      }
      set_state(msg::ProcessState::WAITING);
      publish_status();
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    for (;;) {
      {
        std::lock_guard<std::mutex> lock(mu);
        if (lp->start(now_s())) return true;
      }
      if (idl::g_stop) return false;
      if (Clock::now() - last_msg_time > std::chrono::seconds(5)) {
        std::fprintf(stderr, "%s: waiting for road sample 0 on domain %d\n", o.name.c_str(), o.domain);
        last_msg_time = Clock::now();
      }
      set_state(msg::ProcessState::WAITING);
      publish_status();
      publish_progress(0, true);
      road_r.wait(std::chrono::milliseconds(50));
    }
  }

  void run_lockstep() {
    // The listener is there before measurement 0 goes out, so it sees every
    // answer (a callback before the loop has started returns at once).
    cmd_r.listen(this);
    listening = true;
    if (!start()) return;
    set_state(msg::ProcessState::RUNNING);
    std::unique_lock<std::mutex> lock(mu);
    auto waiting_msg = Clock::now();
    std::uint64_t waiting_k = ~0ULL;
    while (!lp->done() && !failure && !idl::g_stop) {
      try {
        lp->tick(now_s());
      } catch (...) {
        failure = std::current_exception();
        break;
      }
      if (lp->done()) break;
      if (lp->k() > 0) idl::note_run_started();  // period 0 decided: nothing restarts this process now
      const auto now = Clock::now();
      if (lp->k() != waiting_k) {
        waiting_k = lp->k();
        waiting_msg = now;
      }
      drain_status();
      if (now - waiting_msg > std::chrono::seconds(5)) {
        std::fprintf(stderr, lp->waiting_road() ? "%s: waiting for road sample %llu on domain %d\n"
                                                : "%s: waiting for the command answering period %llu (domain %d)\n",
                     o.name.c_str(), static_cast<unsigned long long>(lp->k() + (lp->waiting_road() ? 1 : 0)),
                     o.domain);
        waiting_msg = now;
        set_state(msg::ProcessState::WAITING);
      }
      publish_status();
      if (lp->waiting_road()) {
        lock.unlock();
        road_r.wait(std::chrono::milliseconds(20));
        lock.lock();
        continue;
      }
      auto wait = std::chrono::milliseconds(20);
      if (const auto dl = lp->next_deadline()) {
        const auto left = std::chrono::duration<double>(*dl - now_s());
        wait = std::clamp(std::chrono::duration_cast<std::chrono::milliseconds>(left) + std::chrono::milliseconds(1),
                          std::chrono::milliseconds(1), std::chrono::milliseconds(20));
      }
      cv.wait_for(lock, wait);
    }
    lock.unlock();
    stop_listening();
  }

  /// Waits for answers to the current period until it is decided (real
  /// time: or its budget has ended; main thread, no listener).
  void await_answers() {
    for (;;) {
      std::unique_lock<std::mutex> lock(mu);
      if (!lp->awaiting() || idl::g_stop) return;
      const double dl = lp->next_deadline().value_or(now_s());
      const double now = now_s();
      if (now >= dl) {
        lp->tick(now);  // lockstep: a re-send or the grace; may throw PeerLost
        if (o.timing != idl::Timing::Lockstep) return;
        continue;
      }
      lock.unlock();
      cmd_r.wait(std::chrono::microseconds(std::llround((dl - now) * 1e6)) + std::chrono::microseconds(1));
      lock.lock();
      drain_commands();
    }
  }

  void run_realtime_clocked() {
    // A timer wakes this thread within 1 us of its tick instead of the
    // default 50 us slack Linux allows a normal thread.
    if (prctl(PR_SET_TIMERSLACK, 1UL) != 0)
      std::fprintf(stderr, "%s: warning: prctl(PR_SET_TIMERSLACK) failed; ticks may wake up to 50 us late\n",
                   o.name.c_str());
    if (!start()) return;
    idl::note_run_started();  // the rig's clock runs: nothing restarts this process now
    set_state(msg::ProcessState::RUNNING);
    const auto tick0 = Clock::now() + std::chrono::milliseconds(20);
    const auto period = std::chrono::duration<double>(h);
    while (!lp->done()) {
      const auto tick = tick0 + std::chrono::duration_cast<Clock::duration>(period * static_cast<double>(lp->k()));
      sleep_until(tick);
      if (idl::g_stop) return;
      {
        std::lock_guard<std::mutex> lock(mu);
        drain_commands();  // what came since: late answers, counted
        lp->emit(now_s(), std::chrono::duration<double>(tick - t0).count());
      }
      await_answers();
      if (Clock::now() > tick + std::chrono::duration_cast<Clock::duration>(period)) ++extra.overruns;
      drain_status();
      publish_status();
    }
  }

  void run_pushed() {
    if (!start()) return;
    idl::note_run_started();  // the rig's clock runs: nothing restarts this process now
    set_state(msg::ProcessState::RUNNING);
    auto last_sample = Clock::now();
    auto last_msg_time = Clock::now();
    while (!lp->done() && !idl::g_stop) {
      if (lp->waiting_road()) {  // lockstep: road sample k+1 is late; the road was told where we are
        {
          std::lock_guard<std::mutex> lock(mu);
          lp->tick(now_s());
        }
        if (lp->waiting_road()) road_r.wait(std::chrono::milliseconds(20));
        publish_status();
        continue;
      }
      const auto s = pusher->wait_sample(std::chrono::milliseconds(50));
      if (!s) {
        // The loop's rig-silence rules: dark (the rig's watchdog has the
        // valve at null) and dead (PeerLost, naming the rig).
        const bool was_dark = lp->rig_dark();
        {
          std::lock_guard<std::mutex> lock(mu);
          lp->rig_silent(now_s());
        }
        link_dark = lp->rig_dark();
        if (link_dark && !was_dark) {
          std::fprintf(stderr, "%s: no measurement from the rig for %.0f ms after period %llu: the rig's watchdog has the valve at null\n",
                       o.name.c_str(), 1e3 * o.fallback_after, static_cast<unsigned long long>(lp->k()));
          if (pstate == msg::ProcessState::FALLBACK) publish_status(true);
          set_state(msg::ProcessState::FALLBACK);
        }
        if (Clock::now() - last_sample > std::chrono::seconds(2) && Clock::now() - last_msg_time > std::chrono::seconds(5)) {
          std::fprintf(stderr, "%s: no measurement from the rig for %.0f s (%s)\n", o.name.c_str(),
                       std::chrono::duration<double>(Clock::now() - last_sample).count(), pusher->describe().c_str());
          last_msg_time = Clock::now();
          set_state(msg::ProcessState::WAITING);
        }
        publish_status();
        continue;
      }
      last_sample = Clock::now();
      {
        std::lock_guard<std::mutex> lock(mu);
        drain_commands();
        lp->on_sample(*s, now_s());
      }
      link_dark = lp->rig_dark();
      await_answers();
      drain_status();
      publish_status();
    }
  }

  PlantResult run() {
    PlantResult r;
    res = &r;
    const std::uint64_t periods = static_cast<std::uint64_t>(std::llround(o.duration * o.params.simulation.control_rate));
    if (!o.timing_csv.empty()) r.timing.reserve(periods + 1);
    if (!o.out_csv.empty())
      signals = std::make_unique<loop::SignalsStream>(
          o.out_csv, o.mode, o.params.simulation.control_rate, "dds",
          fmt::format("qcar-{} ({} over DDS, backend {})", o.backend == "bridge" ? "bridge" : "plant",
                      idl::profile_set(o.timing), o.backend),
          /*road_velocity=*/!pusher);  // a rig's xr is its own measurement: the road generator's vr is not its slope
    const auto wall0 = Clock::now();
    publish_status(true);
    try {
      if (pusher)
        run_pushed();  // the rig's clock (or, in lockstep, its answers) paces the loop
      else if (o.timing == idl::Timing::Lockstep)
        run_lockstep();
      else
        run_realtime_clocked();
    } catch (...) {
      stop_listening();
      std::lock_guard<std::mutex> lock(mu);
      failure = std::current_exception();
    }
    r.interrupted = !lp->done();
    if (signals) {
      std::lock_guard<std::mutex> lock(mu);
      signals->finish();  // PATH.partial -> PATH: complete rows, atomically
      r.signals_rows = signals->rows();
    }
    static_cast<loop::Counters&>(extra) = lp->counters();
    extra.wall_s = std::chrono::duration<double>(Clock::now() - wall0).count();
    r.counters = extra;
    // Samples the reliable (lockstep) writers still hold unacknowledged - a
    // recorder behind by up to the writers' history (1024) - would go with
    // the participant: let them drain first. A live reader takes them at its
    // own pace (a recorder at 320 samples/s needs 3.2 s, more on a loaded
    // machine); a dead one is dropped within the participant lease, which
    // ends the wait too. Bounded at 30 s, and reported.
    const auto drain0 = Clock::now();
    const eprosima::fastrtps::Duration_t kDrain(30, 0);
    const bool acked = meas_w.get()->wait_for_acknowledgments(kDrain) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK &&
                       state_w.get()->wait_for_acknowledgments(kDrain) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK;
    r.drain_s = std::chrono::duration<double>(Clock::now() - drain0).count();
    r.drain_acked = acked;
    if (!acked)
      std::fprintf(stderr, "%s: warning: not every reader acknowledged the last samples within 30 s\n", o.name.c_str());
    else if (r.drain_s > 0.5)
      std::fprintf(stderr, "%s: every reader acknowledged the last samples after %.1f s\n", o.name.c_str(), r.drain_s);
    set_state(failure || r.interrupted ? msg::ProcessState::FAILED : msg::ProcessState::FINISHED);
    // Let the status reach late readers before the participant goes.
    status_w.get()->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(0, 300000000));
    res = nullptr;
    if (failure) std::rethrow_exception(failure);
    return r;
  }
};

RigNode::RigNode(PlantOptions options, loop::RigBackend& backend)
    : impl_(std::make_unique<Impl>(std::move(options), backend)) {}
RigNode::~RigNode() = default;
PlantResult RigNode::run() { return impl_->run(); }

namespace {

void write_text_atomic(const std::string& path, const std::string& text, const std::string& who) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp);
    f << text;
    if (!f) throw std::runtime_error(who + ": cannot write " + tmp);
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) throw std::runtime_error(who + ": cannot rename " + tmp + " to " + path);
}

}  // namespace

void write_outputs(const PlantOptions& o, const PlantResult& r, const std::string& backend_summary) {
  const std::string who = "qcar-" + o.name;
  if (!o.summary_json.empty()) {
    const auto& c = r.counters;
    nlohmann::json j;
    j["periods"] = c.periods;
    j["late_commands"] = c.late_commands;
    j["missing_commands"] = c.missing_commands;
    j["fallback_periods"] = c.fallback_periods;
    j["rejected_samples"] = c.rejected_samples;
    j["missing_road"] = c.missing_road;
    j["overruns"] = c.overruns;
    j["resends"] = c.resends;
    j["controller_switches"] = c.controller_switches;
    j["takeovers"] = c.takeovers;
    j["wall_s"] = c.wall_s;
    j["steps_per_s"] = c.wall_s > 0 ? static_cast<double>(c.periods) / c.wall_s : 0.0;
    j["interrupted"] = r.interrupted;
    j["drain_s"] = r.drain_s;            // the end's wait for every reliable reader's acknowledgement
    j["drain_acked"] = r.drain_acked;
    j["timing"] = idl::profile_set(o.timing);
    j["transport"] = idl::to_string(o.transport);
    j["backend"] = o.backend;
    // The loop's round trip at the rig node: measurement k written -> its answer received (periods answered in time).
    std::vector<double> rtt;
    for (const auto& t : r.timing)
      if (t.meas_tx > 0 && t.cmd_rx > t.meas_tx) rtt.push_back(static_cast<double>(t.cmd_rx - t.meas_tx) / 1e3);
    if (!rtt.empty()) {
      std::sort(rtt.begin(), rtt.end());
      const auto q = [&](double f) { return rtt[std::min(rtt.size() - 1, static_cast<std::size_t>(f * rtt.size()))]; };
      j["round_trip_us"] = {{"n", rtt.size()}, {"p50", q(0.5)}, {"p99", q(0.99)}, {"max", rtt.back()}};
    }
    const auto b = nlohmann::json::parse(backend_summary);
    if (!b.empty()) j["link"] = b;
    write_text_atomic(o.summary_json, j.dump(2) + "\n", who);
  }
  if (!o.timing_csv.empty()) {
    std::string text = "k,road_tx,road_rx,meas_tx,meas_rx,cmd_tx,cmd_rx\n";
    for (std::size_t k = 0; k < r.timing.size(); ++k) {
      const auto& t = r.timing[k];
      text += fmt::format("{},{},{},{},{},{},{}\n", k, t.road_tx, t.road_rx, t.meas_tx, t.meas_rx, t.cmd_tx, t.cmd_rx);
    }
    write_text_atomic(o.timing_csv, text, who);
  }
}

}  // namespace qcar::rig
