// qcar-rig-emulator: the rig physics (qcar::plant) in real time as the
// master of the UDP rig link (docs/rig-link.md) - it stands in for a real
// rig behind qcar-bridge. Its model need not be the nominal one: --params
// with [effects] hides effects in it (friction, delays, ...), --noise adds
// sensor noise, as a real rig's transducers would.
//
// Each period k (t_k = k h, the rig's own clock):
//   measurement frame k out (the sensors at t_k, noise added);
//   command frame k in, until `budget` of the period has passed (lockstep:
//   however long, the measurement re-sent every 200 ms);
//   the rig advanced over [t_k, t_{k+1}] with the command held and the road
//   through samples k and k+1 (the command frame carries sample k+1; without
//   one the last slope is continued); a watchdog puts the valve at null when
//   no valid command came for --watchdog periods, and says so in the
//   measurement frames' flags until commands come again.
// Exit codes: 2 bad input, 1 failure, 0 done or stopped by SIGTERM/SIGINT.
#include <sys/prctl.h>
#include <time.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <random>
#include <thread>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "qcar/bridge/rig_link.h"
#include "qcar/config/load.h"
#include "qcar/loop/loop.h"
#include "qcar/plant/rig.h"

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop = true; }

using Clock = std::chrono::steady_clock;

void sleep_until(Clock::time_point tick) {
  const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(tick.time_since_epoch()).count();
  const timespec ts{static_cast<time_t>(ns / 1000000000), static_cast<long>(ns % 1000000000)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR && !g_stop) {
  }
}

std::int64_t mono_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count();
}

struct Options {
  std::string bind = "0.0.0.0:47400", port_file, params_file, preset = "table", mode = "active", timing = "realtime";
  std::string summary;
  std::vector<double> road_start{0.0, 0.0, 0.0};  ///< road sample 0: t, xr, vr
  double rate = 0, duration = 0, budget = 0.9, noise = 0;
  std::uint64_t rig = 0, noise_seed = 1;
  std::uint32_t watchdog = 10;
};

}  // namespace

int main(int argc, char** argv) {
  namespace qb = qcar::bridge;
  CLI::App app{"qcar-rig-emulator - the rig physics in real time as master of the UDP rig link (docs/rig-link.md)"};
  Options o;
  app.add_option("--bind", o.bind, "HOST:PORT to listen on (PORT 0: any free port, see --port-file)")->capture_default_str();
  app.add_option("--port-file", o.port_file, "Write the bound port to this file once listening");
  app.add_option("--params", o.params_file, "Parameter file; its [effects] are the rig's hidden effects (default: the reference set)");
  app.add_option("--preset", o.preset, "table | paper-design")->check(CLI::IsMember({"table", "paper-design"}))->capture_default_str();
  app.add_option("--mode", o.mode, "passive | active")->check(CLI::IsMember({"passive", "active"}))->capture_default_str();
  app.add_option("--timing", o.timing,
                 "realtime (the rig's clock: a command late for its period is stale) | lockstep (waits for each "
                 "command: deterministic, for tests)")
      ->check(CLI::IsMember({"realtime", "lockstep"}))
      ->capture_default_str();
  app.add_option("--rate", o.rate, "Rig period rate [Hz] (default: what the PC's HELLO asks, else simulation.control_rate)")
      ->check(CLI::PositiveNumber);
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
  app.add_option("--rig", o.rig, "Rig id (frames of another rig are refused)")->capture_default_str();
  app.add_option("--summary", o.summary, "Write the emulator's counters (JSON) at the end");
  app.add_option("--road-start", o.road_start,
                 "Road sample 0 the run starts from: T,XR,VR [s, m, m/s] (the rig's base there, at rest; qcar run "
                 "passes its road's first sample)")
      ->delimiter(',')
      ->expected(3)
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  prctl(PR_SET_PDEATHSIG, SIGTERM);
  qcar::config::Params params;
  qcar::plant::Mode mode{};
  try {
    params = qcar::config::load_params(o.params_file, o.preset);
    mode = qcar::plant::mode_from_string(o.mode);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "qcar-rig-emulator: error: %s\n", e.what());
    return 2;
  }
  std::unique_ptr<qb::RigLink> link;
  try {
    link = std::make_unique<qb::RigLink>(o.bind, o.rig);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "qcar-rig-emulator: error: --bind %s: %s\n", o.bind.c_str(), e.what());
    return 2;
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  try {
    if (!o.port_file.empty()) {
      const std::string tmp = o.port_file + ".tmp";
      std::ofstream(tmp) << link->port() << "\n";
      if (std::rename(tmp.c_str(), o.port_file.c_str()) != 0)
        throw std::runtime_error("cannot write --port-file " + o.port_file);
    }
    std::fprintf(stderr, "qcar-rig-emulator: listening on port %u (rig %llu, %s, %s)\n", link->port(),
                 static_cast<unsigned long long>(o.rig), o.mode.c_str(), o.timing.c_str());
    while (!g_stop && !link->wait_peer(std::chrono::milliseconds(100))) {
    }
    if (g_stop) return 0;
    double rate = o.rate;
    if (rate <= 0 && link->requested_period_us() > 0) rate = 1e6 / link->requested_period_us();
    if (rate <= 0) rate = params.simulation.control_rate;
    const double h = 1.0 / rate;
    const bool lockstep = o.timing == "lockstep";
    const std::uint64_t periods =
        o.duration > 0 ? static_cast<std::uint64_t>(std::llround(o.duration * rate)) : ~std::uint64_t{0};

    qcar::plant::Rig rig(params, mode);
    // At rest in static equilibrium with the base at road sample 0 (as qcar-plant starts).
    qcar::road::RoadSample r0{0, o.road_start[0], o.road_start[1], o.road_start[2]};
    rig.reset(r0.t, r0.xr);
    qb::Watchdog wd(o.watchdog);
    std::mt19937_64 gen(o.noise_seed);
    std::normal_distribution<double> noise(0.0, o.noise > 0 ? o.noise : 1.0);
    double held_ua = 0;
    std::uint64_t commands = 0, missed = 0, tripped_periods = 0, k = 0;
    if (prctl(PR_SET_TIMERSLACK, 1UL) != 0) std::fprintf(stderr, "qcar-rig-emulator: warning: PR_SET_TIMERSLACK failed\n");
    const auto tick0 = Clock::now() + std::chrono::milliseconds(5);
    const auto period = std::chrono::duration<double>(h);
    for (;; ++k) {
      const auto tick = tick0 + std::chrono::duration_cast<Clock::duration>(period * static_cast<double>(k));
      if (!lockstep) sleep_until(tick);
      if (g_stop) break;
      const qcar::plant::Sensors s = rig.sensors();
      qb::MeasurementFrame m;
      m.seq = k;
      m.rig_time_ns = mono_ns();
      m.flags = qb::kFlagEmulator | (wd.tripped() ? qb::kFlagWatchdogTripped : 0u);
      m.rig = o.rig;
      m.t = s.t;
      m.xr = s.xr;
      m.xb = s.xb;
      m.xw = s.xw;
      if (o.noise > 0) {
        m.xr += noise(gen);
        m.xb += noise(gen);
        m.xw += noise(gen);
      }
      m.vb = s.vb;
      m.vw = s.vw;
      m.fhyd = s.fhyd;
      m.p1 = s.p1;
      m.p2 = s.p2;
      m.ab = s.ab;
      m.xs = s.xs;
      link->send_measurement(m);
      if (k >= periods) break;
      std::optional<qb::CommandFrame> cmd;
      if (lockstep) {
        while (!cmd && !g_stop) {
          cmd = link->wait_command(k, Clock::now() + std::chrono::milliseconds(200));
          if (!cmd) link->send_measurement(m);  // a lost frame, or a PC still starting
        }
        if (g_stop) break;
      } else {
        cmd = link->wait_command(k, tick + std::chrono::duration_cast<Clock::duration>(period * o.budget));
      }
      const bool tripped_before = wd.tripped();
      const bool tripped = wd.update(cmd.has_value());
      if (tripped && !tripped_before)
        std::fprintf(stderr, "qcar-rig-emulator: watchdog: no valid command for %u periods at period %llu: valve at null\n",
                     o.watchdog, static_cast<unsigned long long>(k));
      if (!tripped && tripped_before)
        std::fprintf(stderr, "qcar-rig-emulator: watchdog: commands again at period %llu\n",
                     static_cast<unsigned long long>(k));
      qcar::road::RoadSample r1{k + 1, r0.t + h, r0.xr + r0.vr * h, r0.vr};  // no road news: the last slope
      if (cmd) {
        ++commands;
        held_ua = cmd->ua;
        // Road sample k+1 only where it is the one for t_{k+1} (a PC that lost
        // periods may not have it yet): else the last slope goes on.
        if (cmd->road_valid && std::abs(cmd->road_t - (r0.t + h)) < 0.5 * h)
          r1 = {k + 1, cmd->road_t, cmd->road_xr, cmd->road_vr};
      } else {
        ++missed;
      }
      if (tripped) ++tripped_periods;
      rig.advance(qcar::loop::road_interval(r0, r1), tripped ? 0.0 : held_ua);  // command held (ZOH)
      r0 = r1;
    }
    const auto& n = link->counters();
    std::fprintf(stderr,
                 "qcar-rig-emulator: %llu periods, commands %llu, missed %llu, watchdog trips %llu (%llu periods at "
                 "null), link rejected %llu (stale %llu, duplicate %llu, out of order %llu, crc %llu)\n",
                 static_cast<unsigned long long>(k), static_cast<unsigned long long>(commands),
                 static_cast<unsigned long long>(missed), static_cast<unsigned long long>(wd.trips()),
                 static_cast<unsigned long long>(tripped_periods), static_cast<unsigned long long>(n.rejected()),
                 static_cast<unsigned long long>(n.stale), static_cast<unsigned long long>(n.duplicate),
                 static_cast<unsigned long long>(n.out_of_order), static_cast<unsigned long long>(n.crc_failed));
    if (!o.summary.empty()) {
      nlohmann::json j;
      j["periods"] = k;
      j["commands"] = commands;
      j["missed"] = missed;
      j["watchdog_trips"] = wd.trips();
      j["watchdog_recoveries"] = wd.recoveries();
      j["watchdog_periods"] = tripped_periods;
      j["received"] = n.received;
      j["accepted"] = n.accepted;
      j["crc_failed"] = n.crc_failed;
      j["malformed"] = n.malformed;
      j["duplicate"] = n.duplicate;
      j["out_of_order"] = n.out_of_order;
      j["stale"] = n.stale;
      j["future"] = n.future;
      j["wrong_rig"] = n.wrong_rig;
      const std::string tmp = o.summary + ".tmp";
      std::ofstream(tmp) << j.dump(2) << "\n";
      if (std::rename(tmp.c_str(), o.summary.c_str()) != 0) throw std::runtime_error("cannot write --summary " + o.summary);
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "qcar-rig-emulator: error: %s\n", e.what());
    return 1;
  }
}
