// qcar-plant's DDS adapter (see plant_node.h).
#include "plant_node.h"

#include <sys/prctl.h>
#include <time.h>
#include <unistd.h>

#include <chrono>
#include <cerrno>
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

struct PlantNode::Impl {
  PlantOptions o;
  idl::Participant part;
  idl::Writer<msg::Measurement> meas_w;
  idl::Writer<msg::PlantState> state_w;
  idl::Writer<msg::Status> status_w;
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

  explicit Impl(PlantOptions opt)
      : o(std::move(opt)),
        part(o.domain, o.transport, o.name),
        rig(o.params, o.mode) {
    const std::string set = idl::profile_set(o.timing);
    // Deadline and lifespan follow the control period (the file states them for 1 kHz).
    const std::optional<double> time_scale = idl::kProfileControlRate / o.params.simulation.control_rate;
    meas_w = part.writer<msg::Measurement, msg::MeasurementPubSubType>(
        idl::topic::measurement, idl::endpoint_profile(set, "measurement", true, o.transport), {}, time_scale);
    state_w = part.writer<msg::PlantState, msg::PlantStatePubSubType>(
        idl::topic::state, idl::endpoint_profile(set, "state", true, o.transport));
    status_w = part.writer<msg::Status, msg::StatusPubSubType>(idl::topic::status, "qcar.status.w");
    road_r = part.reader<msg::RoadSample, msg::RoadSamplePubSubType>(
        idl::topic::road, idl::endpoint_profile(set, "road", false, o.transport));
    cmd_r = part.reader<msg::ActuatorCommand, msg::ActuatorCommandPubSubType>(
        idl::topic::command, idl::endpoint_profile(set, "command", false, o.transport), time_scale);
    h = 1.0 / o.params.simulation.control_rate;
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

  PlantResult run();
};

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
  // Real time: a timer wakes this thread within 1 us of its tick instead of
  // the default 50 us slack Linux allows a normal thread.
  if (!lockstep && prctl(PR_SET_TIMERSLACK, 1UL) != 0)
    std::fprintf(stderr, "qcar-plant: warning: prctl(PR_SET_TIMERSLACK) failed; ticks may wake up to 50 us late\n");

  publish_status(true);
  if (!wait_road(0)) {
    res.interrupted = true;
    return res;
  }
  road::RoadSample r0 = road.at(0).sample;
  rig.reset(r0.t, r0.xr);

  set_state(msg::ProcessState::RUNNING);
  const auto tick0 = Clock::now() + std::chrono::milliseconds(lockstep ? 0 : 20);
  const auto period = std::chrono::duration<double>(h);
  double held_ua = 0;
  std::uint64_t held_seq = 0, held_controller = 0;
  auto last_cmd_time = Clock::now();
  bool ever_cmd = false;

  for (std::uint64_t k = 0;; ++k) {
    seq = k;
    PeriodTiming pt;
    const auto tick = tick0 + std::chrono::duration_cast<Clock::duration>(period * static_cast<double>(k));
    if (!lockstep) sleep_until(tick);
    if (idl::g_stop) {
      res.interrupted = true;
      break;
    }

    // 1. sensors at t_k -> Measurement k
    const plant::Sensors s = rig.sensors();
    const msg::Measurement m = to_msg(o.rig, k, s);
    pt.meas_tx = idl::realtime_ns();
    meas_w.write(m);

    // 2. command k
    msg::ActuatorCommand cmd;
    std::int64_t cmd_rx = 0, cmd_tx = 0;
    CommandRecord cr;
    double ua = 0;
    if (lockstep) {
      auto sent = Clock::now();
      auto waiting_msg = Clock::now();
      auto take_k = [&] { return drain_commands(k, cmd, cmd_rx, cmd_tx); };
      bool got = idl::spin_take(take_k, spin);  // then block (see PlantOptions::spin)
      while (!got && !idl::g_stop) {
        cmd_r.wait(std::chrono::milliseconds(20));
        got = take_k();
        if (got) break;
        const auto now = Clock::now();
        if (now - sent > std::chrono::milliseconds(200)) {  // discovery race or a lost sample: ask again
          meas_w.write(m);
          ++c.resends;
          sent = now;
        }
        if (now - waiting_msg > std::chrono::seconds(5)) {
          std::fprintf(stderr, "qcar-plant: waiting for the command answering period %llu (domain %d)\n",
                       static_cast<unsigned long long>(k), o.domain);
          waiting_msg = now;
          set_state(msg::ProcessState::WAITING);
        }
        publish_status();
      }
      if (!got) {
        res.interrupted = true;
        break;
      }
      set_state(msg::ProcessState::RUNNING);
      ua = cmd.ua();
      cr = {cmd.seq(), cmd.controller(), true, false};
      note_controller(cmd.controller());
    } else {
      const auto budget_end = tick + std::chrono::duration_cast<Clock::duration>(period * o.command_budget);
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
      const bool silent =
          !ever_cmd || Clock::now() - last_cmd_time > std::chrono::duration<double>(o.fallback_after);
      const bool no_controller = alive == 0 || silent;
      if (no_controller && !got) {
        ua = 0;  // safe command: the valve at null
        cr = {0, 0, false, true};
        ++c.fallback_periods;
        if (!fallback) std::fprintf(stderr, "qcar-plant: no live controller at period %llu: fallback ua = 0\n",
                                    static_cast<unsigned long long>(k));
        fallback = true;
        note_controller(0);
        set_state(msg::ProcessState::FALLBACK);
      } else {
        ua = held_ua;
        cr = {held_seq, held_controller, got, false};
        if (fallback) std::fprintf(stderr, "qcar-plant: controller %llu live again at period %llu\n",
                                   static_cast<unsigned long long>(held_controller), static_cast<unsigned long long>(k));
        fallback = false;
        note_controller(held_controller);
        set_state(msg::ProcessState::RUNNING);
      }
    }
    pt.cmd_rx = cmd_rx;
    pt.cmd_tx = cmd_tx;
    pt.meas_rx = cr.on_time ? cmd.rx_ns() : 0;

    // 3. log period k (state before advancing, what the controller saw, the command)
    res.samples.push_back({rig.state(), s, ua});
    res.commands.push_back(cr);
    publish_state(k, rig.state(), cr);

    if (k == periods) {
      if (!o.timing_csv.empty()) res.timing.push_back(pt);
      break;
    }

    // 4. advance over [t_k, t_k+1]
    road::RoadSample r1;
    if (lockstep) {
      if (!wait_road(k + 1)) {
        res.interrupted = true;
        break;
      }
    } else {
      drain_road();
    }
    if (auto it = road.find(k + 1); it != road.end()) {
      r1 = it->second.sample;
      pt.road_tx = it->second.tx_ns;
      pt.road_rx = it->second.rx_ns;
    } else {
      // real time, road late: continue the last sample's slope (counted)
      ++c.missing_road;
      r1 = {k + 1, r0.t + h, r0.xr + r0.vr * h, r0.vr};
    }
    rig.advance(sim::road_interval(r0, r1), sim::command_interval(r0.t, r1.t, ua));
    road.erase(road.begin(), road.upper_bound(k));
    r0 = r1;
    if (!o.timing_csv.empty()) res.timing.push_back(pt);
    if (!lockstep && Clock::now() > tick + std::chrono::duration_cast<Clock::duration>(period)) ++c.overruns;
    publish_status();
  }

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
