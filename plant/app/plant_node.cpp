// qcar-plant's DDS adapter (see plant_node.h).
#include "plant_node.h"

#include <sys/prctl.h>
#include <time.h>
#include <unistd.h>

#include <chrono>
#include <cerrno>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <optional>
#include <cmath>
#include <type_traits>
#include <cstdio>
#include <fstream>
#include <map>
#include <thread>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "qcar/idl/validate.h"
#include "qcar/recorder/measured_csv.h"
#include "qcar/sim/closed_loop.h"

namespace qcar::plant_app {

namespace msg = qcar::msg;
using Clock = std::chrono::steady_clock;

// Lockstep is driven by the command reader's listener: when command k
// arrives, Fast DDS's receive thread logs period k, advances the rig and
// writes measurement k+1, with no hand-over to a thread of ours on the
// loop's critical path (the main thread's wake-up cost ~50 us a step, a
// quarter of it). The main thread starts the run, takes over when a road
// sample is not there yet, re-sends a measurement after a silence and
// publishes the status.
//
// Deadlock freedom: the lockstep writers are reliable KEEP_ALL, so a write
// may wait for a slow recorder's acknowledgements, which reach a participant
// through its receive thread. The command reader therefore lives in a
// participant of its own (cmd_part): the listener's writes wait for the other
// participant's thread, which goes on taking acknowledgements. Everything a
// period touches is under `mu`.
struct PlantNode::Impl : eprosima::fastdds::dds::DataReaderListener {
  PlantOptions o;
  idl::Participant part;
  std::unique_ptr<idl::Participant> cmd_part;  // lockstep: the command reader alone (see above)
  idl::Writer<msg::Measurement> meas_w;
  idl::Writer<msg::PlantState> state_w;
  idl::Writer<msg::Status> status_w;
  idl::Writer<msg::Progress> progress_w;
  idl::Reader<msg::RoadSample> road_r;
  idl::Reader<msg::ActuatorCommand> cmd_r;
  plant::Rig rig;
  struct RoadEntry {
    road::RoadSample sample;
    std::int64_t tx_ns = 0, rx_ns = 0;
  };
  std::map<std::uint64_t, RoadEntry> road;  // seq -> sample
  PlantCounters c;
  std::uint64_t active_controller = 0;
  bool fallback = false;
  msg::ProcessState pstate = msg::ProcessState::STARTING;
  std::uint64_t seq = 0;
  Clock::time_point last_status{};
  double h = 0;
  std::chrono::microseconds spin{0};

  /// A lockstep run in progress (under mu).
  struct Lockstep {
    PlantResult* res = nullptr;
    std::uint64_t periods = 0;
    std::uint64_t k = 0;        ///< the period whose command is awaited
    plant::Sensors s;           ///< what measurement k said
    msg::Measurement m;         ///< measurement k (re-sent after a silence)
    Clock::time_point sent{};   ///< when it was last written
    bool have_cmd = false;      ///< command k taken
    double ua = 0;              ///< its ua, applied over [t_k, t_k+1]
    CommandRecord cr;           ///< and its record
    bool waiting_road = false;  ///< road sample k+1 not there yet: the main thread waits for it
    bool done = false;
    std::exception_ptr failure;  ///< thrown in the listener, rethrown by run()
    road::RoadSample r0;         ///< road sample k
    PeriodTiming pt;
  };
  std::mutex mu;
  std::condition_variable cv;  // the listener wakes the main thread: done, failed, road missing
  std::optional<Lockstep> ls;  // under mu
  bool stopping = false;       // under mu: the listener is being removed
  bool listening = false;      // main thread only

  explicit Impl(PlantOptions opt)
      : o(std::move(opt)),
        part(o.domain, o.transport, o.name),
        rig(o.params, o.mode) {
    if (o.timing == idl::Timing::Lockstep)
      cmd_part = std::make_unique<idl::Participant>(o.domain, o.transport, o.name + "-cmd");
    const std::string set = idl::profile_set(o.timing);
    // Deadline and lifespan follow the control period (the file states them for 1 kHz).
    const std::optional<double> time_scale = idl::kProfileControlRate / o.params.simulation.control_rate;
    meas_w = part.writer<msg::Measurement, msg::MeasurementPubSubType>(
        idl::topic::measurement, idl::endpoint_profile(set, "measurement", true, o.transport), {}, time_scale);
    state_w = part.writer<msg::PlantState, msg::PlantStatePubSubType>(
        idl::topic::state, idl::endpoint_profile(set, "state", true, o.transport));
    status_w = part.writer<msg::Status, msg::StatusPubSubType>(idl::topic::status, "qcar.status.w");
    progress_w = part.writer<msg::Progress, msg::ProgressPubSubType>(idl::topic::progress, "qcar.progress.w");
    road_r = part.reader<msg::RoadSample, msg::RoadSamplePubSubType>(
        idl::topic::road, idl::endpoint_profile(set, "road", false, o.transport));
    cmd_r = (cmd_part ? *cmd_part : part).reader<msg::ActuatorCommand, msg::ActuatorCommandPubSubType>(
        idl::topic::command, idl::endpoint_profile(set, "command", false, o.transport), time_scale);
    h = 1.0 / o.params.simulation.control_rate;
    if (o.progress_every == 0) o.progress_every = o.timing == idl::Timing::Lockstep ? 30 : 1;
    spin = std::chrono::microseconds(std::llround(o.spin * 1e6));
  }

  void publish_status(bool force = false) {
    const auto now = Clock::now();
    if (!force && now - last_status < std::chrono::milliseconds(100)) return;
    last_status = now;
    msg::Status s;
    s.name(o.name);
    s.role("plant");
    s.state(pstate);
    s.seq(seq);
    s.late_commands(c.late_commands);
    s.missing_commands(c.missing_commands);
    s.rejected_samples(c.rejected_samples);
    s.fallback(fallback);
    s.active_controller(active_controller);
    status_w.write(s);
  }

  /// Tells the road the plant is at period k (it needs road samples from
  /// k + 1 on): every progress_every periods, and when it waits for one.
  void publish_progress(std::uint64_t k, bool force = false) {
    if (!force && k % o.progress_every != 0) return;
    msg::Progress p;
    p.rig(o.rig);
    p.seq(k);
    progress_w.write(p);
  }

  void set_state(msg::ProcessState st) {
    if (st == pstate) return;
    pstate = st;
    publish_status(true);
  }

  /// Takes every road sample received (valid ones kept by seq).
  void drain_road() {
    msg::RoadSample s;
    eprosima::fastdds::dds::SampleInfo info;
    while (road_r.take(s, &info)) {
      if (s.rig() != o.rig) continue;
      if (auto why = idl::invalid_reason(s); !why.empty()) {
        ++c.rejected_samples;
        std::fprintf(stderr, "qcar-plant: rejected road sample %llu: %s\n",
                     static_cast<unsigned long long>(s.seq()), why.c_str());
        continue;
      }
      if (s.seq() < seq) continue;
      road[s.seq()] = {road::RoadSample{s.seq(), s.t(), s.xr(), s.vr()}, idl::source_ns(info), idl::reception_ns(info)};
    }
  }

  /// Lockstep: blocks until road sample j is there.
  bool wait_road(std::uint64_t j) {
    auto last_msg = Clock::now();
    for (;;) {
      drain_road();
      if (road.count(j)) return true;
      if (idl::g_stop) return false;
      if (Clock::now() - last_msg > std::chrono::seconds(5)) {
        std::fprintf(stderr, "qcar-plant: waiting for road sample %llu on domain %d\n",
                     static_cast<unsigned long long>(j), o.domain);
        last_msg = Clock::now();
      }
      set_state(msg::ProcessState::WAITING);
      publish_status();
      publish_progress(seq, true);
      road_r.wait(std::chrono::milliseconds(50));
    }
  }

  static msg::Measurement to_msg(std::uint64_t rig_id, std::uint64_t k, const plant::Sensors& s) {
    msg::Measurement m;
    m.rig(rig_id);
    m.seq(k);
    m.t(s.t);
    m.xr(s.xr);
    m.xb(s.xb);
    m.xw(s.xw);
    m.vb(s.vb);
    m.vw(s.vw);
    m.fhyd(s.fhyd);
    m.p1(s.p1);
    m.p2(s.p2);
    m.ab(s.ab);
    m.xs(s.xs);
    return m;
  }

  void publish_state(std::uint64_t k, const plant::State& x, const CommandRecord& cr) {
    msg::PlantState p;
    p.rig(o.rig);
    p.seq(k);
    p.t(x.t);
    p.xb(x.xb);
    p.vb(x.vb);
    p.xw(x.xw);
    p.vw(x.vw);
    p.xr(x.xr);
    p.xs(x.xs);
    p.p1(x.p1);
    p.p2(x.p2);
    p.fhyd(x.fhyd);
    p.fsusp(x.fsusp);
    p.ffric(x.ffric);
    p.ab(x.ab);
    p.aw(x.aw);
    p.ua(x.ua);
    p.stuck(x.stuck ? 1 : 0);
    p.cmd_seq(cr.cmd_seq);
    p.controller(cr.controller);
    state_w.write(p);
  }

  /// Takes the commands received; returns true when command k is among them.
  /// Stale ones (seq < k) are dropped; with `late_ok`, a stale command for a
  /// period that had none counts as late.
  bool drain_commands(std::uint64_t k, msg::ActuatorCommand& out, std::int64_t& rx_ns, std::int64_t& tx_ns) {
    msg::ActuatorCommand cmd;
    eprosima::fastdds::dds::SampleInfo info;
    bool got = false;
    while (cmd_r.take(cmd, &info)) {
      if (cmd.rig() != o.rig) continue;
      if (auto why = idl::invalid_reason(cmd, o.params.servovalve.voltage_limit); !why.empty()) {
        ++c.rejected_samples;
        std::fprintf(stderr, "qcar-plant: rejected command for period %llu from controller %llu: %s\n",
                     static_cast<unsigned long long>(cmd.seq()), static_cast<unsigned long long>(cmd.controller()),
                     why.c_str());
        continue;
      }
      if (cmd.seq() == k) {
        out = cmd;
        rx_ns = idl::reception_ns(info);
        tx_ns = idl::source_ns(info);
        got = true;
      } else if (cmd.seq() < k && o.timing != idl::Timing::Lockstep && cmd.seq() + 1 == k) {
        ++c.late_commands;  // command k-1 after its budget: late, not lost
      }
    }
    return got;
  }

  void note_controller(std::uint64_t id) {
    if (id != active_controller) {
      if (active_controller != 0 || id == 0) ++c.controller_switches;
      std::fprintf(stderr, "qcar-plant: following controller %llu%s\n", static_cast<unsigned long long>(id),
                   id == 0 ? " (fallback: ua = 0)" : "");
      active_controller = id;
    }
  }

  /// Real time: sleeps to the absolute tick (clock_nanosleep TIMER_ABSTIME
  /// on the steady clock: no drift from re-computing a relative delay).
  static void sleep_until(Clock::time_point tick) {
    static_assert(std::is_same_v<Clock, std::chrono::steady_clock>);
    const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(tick.time_since_epoch()).count();
    const timespec ts{static_cast<time_t>(ns / 1000000000), static_cast<long>(ns % 1000000000)};
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR && !idl::g_stop) {
    }
  }

  /// Logs period k: the state before advancing, what the controller saw, the command.
  void log_period(PlantResult& res, std::uint64_t k, const plant::State& x, const plant::Sensors& s, double ua,
                  const CommandRecord& cr) {
    res.samples.push_back({x, s, ua});
    res.commands.push_back(cr);
    publish_state(k, x, cr);
  }

  /// Advances over [t_k, t_k+1] with road samples k (r0) and k+1 (r1) and ua
  /// held: the calls sim::run_closed_loop makes (hence bit-identical runs).
  void advance(const road::RoadSample& r0, const road::RoadSample& r1, double ua, std::uint64_t k) {
    rig.advance(sim::road_interval(r0, r1), sim::command_interval(r0.t, r1.t, ua));
    road.erase(road.begin(), road.upper_bound(k));
  }

  // ---- lockstep ---------------------------------------------------------

  /// Writes measurement k of the lockstep run (under mu).
  void send_measurement() {
    Lockstep& L = *ls;
    seq = L.k;
    L.pt = {};
    L.s = rig.sensors();
    L.m = to_msg(o.rig, L.k, L.s);
    L.have_cmd = false;
    L.pt.meas_tx = idl::realtime_ns();
    meas_w.write(L.m);
    L.sent = Clock::now();
  }

  /// Goes as far as the commands and road samples received allow (under mu):
  /// command k -> log period k -> road k+1 -> advance -> measurement k+1.
  /// Only the listener takes commands (`take_commands`): Fast DDS calls it
  /// holding the command reader's lock, which take() needs too, so a thread
  /// holding `mu` that called take() while a callback waits for `mu` would
  /// deadlock. The main thread only goes on from a road sample.
  void lockstep_progress(bool take_commands) {
    Lockstep& L = *ls;
    while (!L.done) {
      if (!L.have_cmd) {
        if (!take_commands) return;
        msg::ActuatorCommand cmd;
        std::int64_t rx = 0, tx = 0;
        if (!drain_commands(L.k, cmd, rx, tx)) return;
        L.have_cmd = true;
        L.ua = cmd.ua();
        L.cr = {cmd.seq(), cmd.controller(), true, false};
        L.pt.cmd_rx = rx;
        L.pt.cmd_tx = tx;
        L.pt.meas_rx = cmd.rx_ns();
        set_state(msg::ProcessState::RUNNING);
        note_controller(cmd.controller());
        if (L.k == L.periods) {
          log_period(*L.res, L.k, rig.state(), L.s, L.ua, L.cr);
          if (!o.timing_csv.empty()) L.res->timing.push_back(L.pt);
          L.done = true;
          cv.notify_all();
          return;
        }
      }
      drain_road();
      const auto it = road.find(L.k + 1);
      if (it == road.end()) {  // the main thread waits for it (never in a receive thread)
        if (!L.waiting_road) {
          L.waiting_road = true;
          publish_progress(L.k, true);  // the road may be waiting for news too
          cv.notify_all();
        }
        return;
      }
      L.waiting_road = false;
      const road::RoadSample r1 = it->second.sample;
      L.pt.road_tx = it->second.tx_ns;
      L.pt.road_rx = it->second.rx_ns;
      // Period k is logged once measurement k+1 is out: the controller
      // computes its answer while this thread does the bookkeeping.
      const std::uint64_t k = L.k;
      const plant::State xk = rig.state();
      const plant::Sensors sk = L.s;
      const PeriodTiming ptk = L.pt;
      advance(L.r0, r1, L.ua, k);
      L.r0 = r1;
      ++L.k;
      send_measurement();
      log_period(*L.res, k, xk, sk, L.ua, L.cr);
      if (!o.timing_csv.empty()) L.res->timing.push_back(ptk);
      publish_progress(L.k);
      publish_status();
    }
  }

  // Fast DDS's receive thread (cmd_part's): a command arrived.
  void on_data_available(eprosima::fastdds::dds::DataReader*) override {
    std::lock_guard<std::mutex> lock(mu);
    if (stopping || !ls || ls->done || ls->failure || idl::g_stop) return;
    try {
      lockstep_progress(true);
    } catch (...) {  // rethrown by run_lockstep() in the main thread
      ls->failure = std::current_exception();
      cv.notify_all();
    }
  }

  void stop_listening() { idl::stop_listening(cmd_r, mu, stopping, listening); }
  ~Impl() override { stop_listening(); }

  void run_lockstep(PlantResult& res, std::uint64_t periods, const road::RoadSample& r0);
  void run_realtime(PlantResult& res, std::uint64_t periods, road::RoadSample r0);
  PlantResult run();
};

void PlantNode::Impl::run_lockstep(PlantResult& res, std::uint64_t periods, const road::RoadSample& r0) {
  // The listener is there before measurement 0 goes out, so it sees every
  // command (a callback before ls exists returns at once).
  cmd_r.listen(this);
  listening = true;
  std::unique_lock<std::mutex> lock(mu);
  ls.emplace();
  Lockstep& L = *ls;
  L.res = &res;
  L.periods = periods;
  L.r0 = r0;
  send_measurement();
  auto waiting_msg = Clock::now();
  std::uint64_t waiting_k = 0;
  while (!L.done && !L.failure && !idl::g_stop) {
    if (L.waiting_road) lockstep_progress(false);
    if (L.done || L.failure) break;
    const auto now = Clock::now();
    if (L.k != waiting_k) {
      waiting_k = L.k;
      waiting_msg = now;
    }
    if (L.waiting_road) {
      if (now - waiting_msg > std::chrono::seconds(5)) {
        std::fprintf(stderr, "qcar-plant: waiting for road sample %llu on domain %d\n",
                     static_cast<unsigned long long>(L.k + 1), o.domain);
        waiting_msg = now;
        set_state(msg::ProcessState::WAITING);
      }
      publish_status();
      lock.unlock();
      road_r.wait(std::chrono::milliseconds(20));
      lock.lock();
      continue;
    }
    if (!L.have_cmd && now - L.sent > std::chrono::milliseconds(200)) {
      // Discovery race or a lost sample: ask again (a controller answers a
      // repeated seq with the same command).
      meas_w.write(L.m);
      ++c.resends;
      L.sent = now;
    }
    if (now - waiting_msg > std::chrono::seconds(5)) {
      std::fprintf(stderr, "qcar-plant: waiting for the command answering period %llu (domain %d)\n",
                   static_cast<unsigned long long>(L.k), o.domain);
      waiting_msg = now;
      set_state(msg::ProcessState::WAITING);
    }
    publish_status();
    cv.wait_for(lock, std::chrono::milliseconds(20),
                [&] { return L.done || L.failure || L.waiting_road || idl::g_stop; });
  }
  const bool done = L.done;
  const std::exception_ptr failure = L.failure;
  lock.unlock();
  stop_listening();
  if (failure) std::rethrow_exception(failure);
  res.interrupted = !done;
}

void PlantNode::Impl::run_realtime(PlantResult& res, std::uint64_t periods, road::RoadSample r0) {
  // A timer wakes this thread within 1 us of its tick instead of the
  // default 50 us slack Linux allows a normal thread.
  if (prctl(PR_SET_TIMERSLACK, 1UL) != 0)
    std::fprintf(stderr, "qcar-plant: warning: prctl(PR_SET_TIMERSLACK) failed; ticks may wake up to 50 us late\n");
  const auto tick0 = Clock::now() + std::chrono::milliseconds(20);
  const auto period = std::chrono::duration<double>(h);
  double held_ua = 0;
  std::uint64_t held_seq = 0, held_controller = 0;
  auto last_cmd_time = Clock::now();
  bool ever_cmd = false;

  for (std::uint64_t k = 0;; ++k) {
    seq = k;
    PeriodTiming pt;
    const auto tick = tick0 + std::chrono::duration_cast<Clock::duration>(period * static_cast<double>(k));
    sleep_until(tick);
    if (idl::g_stop) {
      res.interrupted = true;
      break;
    }

    // 1. sensors at t_k -> Measurement k
    const plant::Sensors s = rig.sensors();
    const msg::Measurement m = to_msg(o.rig, k, s);
    pt.meas_tx = idl::realtime_ns();
    meas_w.write(m);
    const auto sent = Clock::now();

    // 2. command k, until the budget's end. The budget runs from when
    // measurement k went out (no controller can answer earlier), so a tick
    // this thread woke up late for (the machine held it off) does not eat
    // the controller's time; it ends at the next tick at the latest.
    msg::ActuatorCommand cmd;
    std::int64_t cmd_rx = 0, cmd_tx = 0;
    CommandRecord cr;
    double ua = 0;
    const auto budget_end = std::min(sent + std::chrono::duration_cast<Clock::duration>(period * o.command_budget),
                                     tick + std::chrono::duration_cast<Clock::duration>(period));
    auto take_k = [&] { return drain_commands(k, cmd, cmd_rx, cmd_tx); };
    const auto to_budget = std::chrono::duration_cast<std::chrono::microseconds>(budget_end - Clock::now());
    bool got = idl::spin_take(take_k, std::max(std::chrono::microseconds(0), std::min(spin, to_budget)));
    while (!got) {  // then block until the budget's end
      const auto now = Clock::now();
      if (now >= budget_end) break;
      cmd_r.wait(std::chrono::duration_cast<std::chrono::microseconds>(budget_end - now));
      got = take_k();
    }
    const int alive = cmd_r.alive_writers();
    if (got) {
      held_ua = cmd.ua();
      held_seq = cmd.seq();
      held_controller = cmd.controller();
      last_cmd_time = Clock::now();
      ever_cmd = true;
    } else {
      ++c.missing_commands;
    }
    const bool silent = !ever_cmd || Clock::now() - last_cmd_time > std::chrono::duration<double>(o.fallback_after);
    const bool no_controller = alive == 0 || silent;
    if (no_controller && !got) {
      ua = 0;  // safe command: the valve at null
      cr = {0, 0, false, true};
      ++c.fallback_periods;
      if (!fallback)
        std::fprintf(stderr, "qcar-plant: no live controller at period %llu: fallback ua = 0\n",
                     static_cast<unsigned long long>(k));
      fallback = true;
      note_controller(0);
      set_state(msg::ProcessState::FALLBACK);
    } else {
      ua = held_ua;
      cr = {held_seq, held_controller, got, false};
      if (fallback)
        std::fprintf(stderr, "qcar-plant: controller %llu live again at period %llu\n",
                     static_cast<unsigned long long>(held_controller), static_cast<unsigned long long>(k));
      fallback = false;
      note_controller(held_controller);
      set_state(msg::ProcessState::RUNNING);
    }
    pt.cmd_rx = cmd_rx;
    pt.cmd_tx = cmd_tx;
    pt.meas_rx = cr.on_time ? cmd.rx_ns() : 0;

    // 3. log period k
    log_period(res, k, rig.state(), s, ua, cr);
    if (k == periods) {
      if (!o.timing_csv.empty()) res.timing.push_back(pt);
      break;
    }

    // 4. advance over [t_k, t_k+1]
    drain_road();
    road::RoadSample r1;
    if (auto it = road.find(k + 1); it != road.end()) {
      r1 = it->second.sample;
      pt.road_tx = it->second.tx_ns;
      pt.road_rx = it->second.rx_ns;
    } else {
      // road late: continue the last sample's slope (counted)
      ++c.missing_road;
      r1 = {k + 1, r0.t + h, r0.xr + r0.vr * h, r0.vr};
    }
    advance(r0, r1, ua, k);
    r0 = r1;
    publish_progress(k + 1);
    if (!o.timing_csv.empty()) res.timing.push_back(pt);
    if (Clock::now() > tick + std::chrono::duration_cast<Clock::duration>(period)) ++c.overruns;
    publish_status();
  }
}

PlantResult PlantNode::Impl::run() {
  PlantResult res;
  const auto periods = static_cast<std::uint64_t>(std::llround(o.duration * o.params.simulation.control_rate));
  if (periods < 1)
    throw std::invalid_argument(fmt::format("qcar-plant: duration {} s is shorter than one control period", o.duration));
  res.samples.reserve(periods + 1);
  res.commands.reserve(periods + 1);
  if (!o.timing_csv.empty()) res.timing.reserve(periods + 1);
  const bool lockstep = o.timing == idl::Timing::Lockstep;
  const auto wall0 = Clock::now();

  publish_status(true);
  if (!wait_road(0)) {
    res.interrupted = true;
    return res;
  }
  const road::RoadSample r0 = road.at(0).sample;
  rig.reset(r0.t, r0.xr);
  set_state(msg::ProcessState::RUNNING);
  if (lockstep)
    run_lockstep(res, periods, r0);
  else
    run_realtime(res, periods, r0);

  c.periods = res.samples.size();
  c.wall_s = std::chrono::duration<double>(Clock::now() - wall0).count();
  res.counters = c;
  // Samples the reliable (lockstep) writers still hold unacknowledged - a
  // recorder behind by up to the history depth - would go with the
  // participant: let them drain first, bounded (a dead reader is dropped
  // within the participant lease anyway).
  const eprosima::fastrtps::Duration_t kDrain(5, 0);
  meas_w.get()->wait_for_acknowledgments(kDrain);
  state_w.get()->wait_for_acknowledgments(kDrain);
  set_state(res.interrupted ? msg::ProcessState::FAILED : msg::ProcessState::FINISHED);
  // Let the status reach late readers before the participant goes.
  status_w.get()->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(0, 300000000));
  return res;
}

PlantNode::PlantNode(PlantOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {}
PlantNode::~PlantNode() = default;
PlantResult PlantNode::run() { return impl_->run(); }

void write_outputs(const PlantOptions& o, const PlantResult& r) {
  if (!o.out_csv.empty()) {
    sim::ClosedLoopResult cl;
    cl.samples = r.samples;
    cl.mode = o.mode;
    cl.control_rate = o.params.simulation.control_rate;
    cl.controller = "dds";
    auto d = sim::to_measured(cl, fmt::format("qcar-plant ({} over DDS)", idl::profile_set(o.timing)));
    // Columns beyond the format's: full state and which command was applied.
    const std::vector<std::string> extra = {"vb", "vw", "cmd_seq", "controller", "on_time", "fallback"};
    for (const auto& col : extra) {
      d.columns.push_back(col);
      d.data[col].reserve(r.samples.size());
    }
    for (std::size_t i = 0; i < r.samples.size(); ++i) {
      d.data["vb"].push_back(r.samples[i].sensors.vb);
      d.data["vw"].push_back(r.samples[i].sensors.vw);
      d.data["cmd_seq"].push_back(static_cast<double>(r.commands[i].cmd_seq));
      d.data["controller"].push_back(static_cast<double>(r.commands[i].controller));
      d.data["on_time"].push_back(r.commands[i].on_time ? 1 : 0);
      d.data["fallback"].push_back(r.commands[i].fallback ? 1 : 0);
    }
    recorder::write_measured_csv(o.out_csv, d);
  }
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
    j["wall_s"] = c.wall_s;
    j["steps_per_s"] = c.wall_s > 0 ? static_cast<double>(c.periods) / c.wall_s : 0.0;
    j["interrupted"] = r.interrupted;
    j["timing"] = idl::profile_set(o.timing);
    j["transport"] = idl::to_string(o.transport);
    const std::string tmp = o.summary_json + ".tmp";
    {
      std::ofstream f(tmp);
      f << j.dump(2) << "\n";
      if (!f) throw std::runtime_error("qcar-plant: cannot write " + tmp);
    }
    if (std::rename(tmp.c_str(), o.summary_json.c_str()) != 0)
      throw std::runtime_error("qcar-plant: cannot rename " + tmp + " to " + o.summary_json);
  }
  if (!o.timing_csv.empty()) {
    const std::string tmp = o.timing_csv + ".tmp";
    {
      std::ofstream f(tmp);
      f << "k,road_tx,road_rx,meas_tx,meas_rx,cmd_tx,cmd_rx\n";
      for (std::size_t k = 0; k < r.timing.size(); ++k) {
        const auto& t = r.timing[k];
        f << k << ',' << t.road_tx << ',' << t.road_rx << ',' << t.meas_tx << ',' << t.meas_rx << ',' << t.cmd_tx
          << ',' << t.cmd_rx << '\n';
      }
      if (!f) throw std::runtime_error("qcar-plant: cannot write " + tmp);
    }
    if (std::rename(tmp.c_str(), o.timing_csv.c_str()) != 0)
      throw std::runtime_error("qcar-plant: cannot rename " + tmp + " to " + o.timing_csv);
  }
}

}  // namespace qcar::plant_app
