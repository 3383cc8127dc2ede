// qcar-rig-emulator: the simulated rig (qcar::plant) behind the rig side of
// the UDP rig link (docs/rig-link.md): it stands in for a real rig behind
// qcar-bridge. Its model need not be the nominal one: --params with
// [effects] hides effects in it (friction, delays, ...), --noise adds sensor
// noise, as a real rig's transducers would.
//
// The period is qcar::loop's, as for every rig: the PC behind the link is
// the loop's one controller (LinkPort: measurement frame k out, command
// frame k in), the road comes in the command frames (LinkRoad: sample k+1
// with command k, else the last slope continued), and the rig's watchdog is
// the loop's fallback: the command is held while commands come, and after
// --watchdog periods without one the valve goes to null (the measurement
// frames' flags say so until commands come again). Real time: the rig's
// clock, a command late for its period is stale. Lockstep: each command is
// awaited, the measurement re-sent after a silence.
// Common options and exit codes: the node skeleton (qcar/idl/node.h).
#include <sys/prctl.h>
#include <time.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <random>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "qcar/bridge/rig_link.h"
#include "qcar/cli/params.h"
#include "qcar/convert/convert.h"
#include "qcar/idl/node.h"
#include "qcar/loop/loop.h"
#include "qcar/plant/rig.h"

namespace {

namespace qb = qcar::bridge;
namespace ql = qcar::loop;
namespace qi = qcar::idl;
using Clock = std::chrono::steady_clock;

double now_s() { return std::chrono::duration<double>(Clock::now().time_since_epoch()).count(); }
Clock::time_point at(double s) {
  return Clock::time_point(std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s)));
}
std::int64_t mono_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count();
}
void sleep_until(double s) {
  const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(at(s).time_since_epoch()).count();
  const timespec ts{static_cast<time_t>(ns / 1000000000), static_cast<long>(ns % 1000000000)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR && !qi::g_stop) {
  }
}

struct Options {
  std::string bind = "0.0.0.0:47400", port_file, mode = "active", summary;
  std::vector<double> road_start{0.0, 0.0, 0.0};  ///< road sample 0: t, xr, vr
  double duration = 0, budget = 0.9, noise = 0;
  std::uint64_t noise_seed = 1;
  std::uint32_t watchdog = 10;
};

/// The simulated rig with transducer noise (white, Gaussian) on xr, xb, xw.
class NoisyRig final : public ql::RigBackend {
 public:
  NoisyRig(qcar::plant::Rig& rig, double sd, std::uint64_t seed) : sim_(rig), sd_(sd), gen_(seed), n_(0.0, sd > 0 ? sd : 1.0) {}
  void reset(const qcar::road::RoadSample& r0) override { sim_.reset(r0); }
  ql::Sample sample() override {
    ql::Sample s = sim_.sample();
    if (sd_ > 0) {
      s.xr += n_(gen_);
      s.xb += n_(gen_);
      s.xw += n_(gen_);
    }
    return s;
  }
  const qcar::plant::State* truth() const override { return sim_.truth(); }
  void apply(std::uint64_t k, const ql::Decision& d, const qcar::road::RoadSample& r0,
             const qcar::road::RoadSample& r1) override {
    sim_.apply(k, d, r0, r1);
  }

 private:
  ql::SimRig sim_;
  double sd_;
  std::mt19937_64 gen_;
  std::normal_distribution<double> n_;
};

/// The road as the PC sends it: sample k+1 with command k; where command k
/// brought none (lost, late, or a PC without it yet) the last slope goes on.
class LinkRoad final : public ql::RoadFeed {
 public:
  LinkRoad(const qcar::road::RoadSample& r0, double h) : h_(h) { have_[0] = r0; }
  void put(const qcar::road::RoadSample& r) { have_.emplace(r.index, r); }
  std::optional<qcar::road::RoadSample> road(std::uint64_t j) override {
    if (auto it = have_.find(j); it != have_.end()) return it->second;
    const auto prev = have_.find(j - 1);
    if (j == 0 || prev == have_.end()) return std::nullopt;
    const auto& p = prev->second;
    ++extrapolated_;
    const qcar::road::RoadSample r{j, p.t + h_, p.xr + p.vr * h_, p.vr};
    have_[j] = r;
    while (have_.size() > 4) have_.erase(have_.begin());
    return r;
  }
  std::uint64_t extrapolated() const { return extrapolated_; }

 private:
  double h_;
  std::map<std::uint64_t, qcar::road::RoadSample> have_;
  std::uint64_t extrapolated_ = 0;
};

/// The PC behind the link as the loop's controller port.
class LinkPort final : public ql::ControllerPort {
 public:
  LinkPort(qb::RigLink& link, std::uint64_t rig) : link_(link), rig_(rig) {}
  std::optional<ql::Answer> request(const ql::Sample& m) override {
    last_ = qcar::convert::to_frame(m, rig_, qb::kFlagEmulator | (tripped ? qb::kFlagWatchdogTripped : 0u), mono_ns());
    link_.send_measurement(last_);
    return std::nullopt;
  }
  void resend(const ql::Sample&) override { link_.send_measurement(last_); }  // a lost frame, or a PC still starting
  std::string describe(std::uint64_t) const override { return "the PC behind the rig link"; }
  bool tripped = false;  ///< the watchdog has the valve at null (the last period fell back)

 private:
  qb::RigLink& link_;
  std::uint64_t rig_;
  qb::MeasurementFrame last_;
};

/// The rig's account of a run (the summary and the last line).
struct Account {
  std::uint64_t trips = 0, recoveries = 0;
};

void write_port_file(const std::string& file, std::uint16_t port) {
  if (!file.empty()) qcar::cli::write_file_atomic(file, std::to_string(port) + "\n");
}

/// Periods until the end (--duration of rig time), or until stopped.
std::uint64_t periods_of(double duration, double rate) {
  return duration > 0 ? static_cast<std::uint64_t>(std::llround(duration * rate)) : ~std::uint64_t{0} - 1;
}

/// Drives the loop: measurement k at each tick (real time) or at once
/// (lockstep), command frames offered as they come, the loop's deadlines as
/// the waits' bounds. Returns when measurement K is out, or when stopped.
void drive(ql::Loop& loop, qb::RigLink& link, LinkRoad& road, bool lockstep, double h, std::uint64_t K) {
  const double t0 = now_s() + 0.005;
  if (!loop.start(lockstep ? now_s() : t0)) throw std::logic_error("the road's first sample is missing");
  while (!qi::g_stop) {
    const std::uint64_t k = loop.k();
    if (!lockstep && !loop.awaiting()) {
      const double tick = t0 + static_cast<double>(k) * h;
      sleep_until(tick);
      if (qi::g_stop) break;
      loop.emit(now_s(), tick);
    }
    if (k >= K) break;  // measurement K is the run's last: it answers nothing
    const double deadline = loop.next_deadline().value_or(now_s() + 0.2);
    if (auto c = link.wait_command(k, at(std::min(deadline, now_s() + 0.1)))) {
      const double t_k = road.road(k)->t;
      if (auto r1 = qcar::convert::road_of(*c, t_k, h)) road.put(*r1);
      loop.offer(qcar::convert::answer_of(*c), now_s());
    } else {
      loop.tick(now_s());
    }
  }
}

nlohmann::json summary_of(const ql::Counters& c, const Account& a, const LinkRoad& road, const qb::LinkCounters& n) {
  nlohmann::json j;
  j["periods"] = c.periods;
  j["commands"] = c.periods - c.missing_commands;
  j["missed"] = c.missing_commands;
  j["watchdog_trips"] = a.trips;
  j["watchdog_recoveries"] = a.recoveries;
  j["watchdog_periods"] = c.fallback_periods;
  j["road_extrapolated"] = road.extrapolated();
  j["resends"] = c.resends;
  j.update(qcar::convert::to_json(n));
  return j;
}

int run(const qi::Node& node, const Options& o, qb::RigLink& link) {
  const auto& no = node.options();
  const qcar::config::Params params = qcar::cli::load_params(no.params, no.preset);
  node.note(fmt::format("listening on port {} (rig {}, {}, {})", link.port(), no.rig, o.mode, no.timing));
  while (!qi::g_stop && !link.wait_peer(std::chrono::milliseconds(100))) {
  }
  if (qi::g_stop) return qi::kExitStopped;
  double rate = no.rate;
  if (rate <= 0 && link.requested_period_us() > 0) rate = 1e6 / link.requested_period_us();
  if (rate <= 0) rate = params.simulation.control_rate;
  const double h = 1.0 / rate;
  const bool lockstep = no.timing_mode() == qi::Timing::Lockstep;

  qcar::plant::Rig rig(params, qcar::plant::mode_from_string(o.mode));
  NoisyRig backend(rig, o.noise, o.noise_seed);
  LinkRoad road({0, o.road_start[0], o.road_start[1], o.road_start[2]}, h);
  LinkPort port(link, no.rig);
  ql::Config c;
  c.timing = lockstep ? ql::Timing::Lockstep : ql::Timing::Realtime;
  c.period = h;
  c.periods = periods_of(o.duration, rate);
  c.budget = o.budget;
  c.fallback_after = o.watchdog * h;  // the watchdog: this many periods without a command,
  c.fallback_from_start = false;      // counted from the rig's first period
  c.dead_after = 0;                   // a rig waits for its PC; SIGTERM ends it
  Account acc;
  ql::Loop loop(c, backend, port, road, [&](const ql::PeriodRecord& r) {
    if (r.decision.fallback == port.tripped) return;
    port.tripped = r.decision.fallback;
    (port.tripped ? acc.trips : acc.recoveries) += 1;
    node.note(port.tripped ? fmt::format("watchdog: no valid command for {} periods at period {}: valve at null",
                                         o.watchdog, r.k)
                           : fmt::format("watchdog: commands again at period {}", r.k));
  });
  if (prctl(PR_SET_TIMERSLACK, 1UL) != 0) node.note("warning: PR_SET_TIMERSLACK failed");
  drive(loop, link, road, lockstep, h, c.periods);
  const auto& n = loop.counters();
  const auto j = summary_of(n, acc, road, link.counters());
  node.note(fmt::format("{} periods, commands {}, missed {}, watchdog trips {} ({} periods at null), link rejected {}",
                        n.periods, j["commands"].get<std::uint64_t>(), n.missing_commands, acc.trips,
                        n.fallback_periods, link.counters().rejected()));
  if (!o.summary.empty()) qcar::cli::write_file_atomic(o.summary, j.dump(2) + "\n");
  return qi::kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  qi::NodeOptions defaults;
  defaults.name = "rig-emulator";
  defaults.timing = "realtime";
  qi::Node node("qcar-rig-emulator",
                "qcar-rig-emulator - the simulated rig as the rig side of the UDP rig link (docs/rig-link.md); "
                "--timing lockstep waits for each command (deterministic, for tests)",
                qi::kTiming | qi::kParams | qi::kPreset | qi::kRate | qi::kRig | qi::kQuiet, defaults);
  Options o;
  auto& app = node.app();
  app.add_option("--bind", o.bind, "HOST:PORT to listen on (PORT 0: any free port, see --port-file)")->capture_default_str();
  app.add_option("--port-file", o.port_file, "Write the bound port to this file once listening");
  app.add_option("--mode", o.mode, "passive | active")->check(CLI::IsMember({"passive", "active"}))->capture_default_str();
  app.add_option("--duration", o.duration, "[s] of rig time after the PC's first HELLO (default: until SIGTERM)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--budget", o.budget, "Part of a period the command may take before the period goes on without it")
      ->check(CLI::Range(0.05, 0.99))
      ->capture_default_str();
  app.add_option("--watchdog", o.watchdog, "Periods without a valid command before the valve goes to null")
      ->check(CLI::Range(1u, 100000u))
      ->capture_default_str();
  app.add_option("--noise", o.noise, "Sensor noise on xr, xb, xw: standard deviation [m] (white, Gaussian)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--noise-seed", o.noise_seed, "Seed of the sensor noise")->capture_default_str();
  app.add_option("--summary", o.summary, "Write the emulator's counters (JSON) at the end");
  app.add_option("--road-start", o.road_start,
                 "Road sample 0 the run starts from: T,XR,VR [s, m, m/s] (the rig's base there, at rest; qcar run "
                 "passes its road's first sample)")
      ->delimiter(',')
      ->expected(3)
      ->capture_default_str();
  std::unique_ptr<qb::RigLink> link;
  return node.run(
      argc, argv,
      [&] {
        (void)qcar::cli::load_params(node.options().params, node.options().preset);
        try {
          link = std::make_unique<qb::RigLink>(o.bind, node.options().rig);
        } catch (const std::exception& e) {
          throw qi::BadInput(fmt::format("--bind {}: {}", o.bind, e.what()));
        }
        write_port_file(o.port_file, link->port());
      },
      [&] { return run(node, o, *link); });
}
