#pragma once
// What qcar-plant's and qcar-bridge's mains share: the rig node's options on
// top of the node skeleton (qcar/idl/node.h), the run and the outputs.
#include <functional>
#include <memory>
#include <string>

#include "qcar/config/load.h"
#include "qcar/idl/node.h"
#include "qcar/rig/rig_node.h"

namespace qcar::rig {

/// The rig node's own options (beyond the skeleton's), bound to `o`.
inline void add_rig_options(CLI::App& app, PlantOptions& o, std::string& mode, double& duration) {
  app.add_option("--mode", mode, "passive | active")->check(CLI::IsMember({"passive", "active"}))->capture_default_str();
  app.add_option("--duration", duration, "Run length [s] (default: the step road's duration)");
  app.add_option("--budget", o.command_budget, "Real time: part of a period an answer may take, from the measurement's write")
      ->check(CLI::Range(0.05, 1.0))
      ->capture_default_str();
  app.add_option("--fallback-after", o.fallback_after, "Real time: [s] without any answer before ua = 0 (the valve at null)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--dead-after", o.dead_after,
                 "Lockstep: [s] without a live controller or road before the run stops and names the dead process "
                 "(a link down or a partition shorter than this is ridden out)")
      ->check(CLI::Range(0.1, 3600.0))
      ->capture_default_str();
  app.add_option("--wait-readers", o.wait_readers,
                 "Before period 0, wait until N readers have matched qcar/measurement (qcar run --record: its "
                 "controllers and the recorder, so that a secured recording starts at period 0)")
      ->check(CLI::Range(0, 64));
  app.add_option("--progress-every", o.progress_every,
                 "Periods between two qcar/progress samples (the road's flow control); default 30 in lockstep, 1 in "
                 "real time")
      ->check(CLI::Range(1, 1000));
  app.add_option("--out", o.out_csv,
                 "Write the signals (measured-data CSV) as the run goes: FILE.partial, flushed every 100 ms, renamed "
                 "to FILE at the end");
  app.add_option("--summary", o.summary_json, "Write counters and timing (JSON) at the end");
  app.add_option("--timing-csv", o.timing_csv, "Write raw per-period timestamps (CSV) at the end");
}

/// The skeleton's options into `o` (the `prepare` step: throws on bad input).
inline void take_node_options(const idl::NodeOptions& c, PlantOptions& o, const std::string& mode, double duration) {
  o.params = config::load_params(c.params, c.preset);
  if (c.rate > 0) o.params.simulation.control_rate = c.rate;
  o.mode = plant::mode_from_string(mode);
  o.domain = c.domain;
  o.rig = c.rig;
  o.name = c.name;
  o.quiet = c.quiet;
  o.timing = c.timing_mode();
  o.transport = c.transport_mode();
  o.duration = duration > 0 ? duration : o.params.step_road.duration;
}

/// Runs the node on `backend`, writes the outputs, prints the one-line account.
/// 0 done, 130 stopped; loop::PeerLost and other failures are thrown (exit 1).
inline int run_rig_node(const idl::Node& node, const PlantOptions& o, loop::RigBackend& backend,
                        const std::function<std::string()>& backend_summary, const std::function<std::string()>& extra) {
  PlantResult r;
  {
    RigNode rn(o, backend);
    r = rn.run();
  }
  write_outputs(o, r, backend_summary ? backend_summary() : "{}");
  const auto& c = r.counters;
  node.note(fmt::format("{}: {} periods in {:.3f} s ({:.0f} steps/s), commands late {}, missing {}, fallback "
                        "periods {}, rejected samples {}, takeovers {}{}",
                        r.interrupted ? "stopped" : "finished", c.periods, c.wall_s,
                        c.wall_s > 0 ? static_cast<double>(c.periods) / c.wall_s : 0.0, c.late_commands,
                        c.missing_commands, c.fallback_periods, c.rejected_samples, c.takeovers,
                        extra ? "; " + extra() : std::string()));
  return r.interrupted ? idl::kExitStopped : idl::kExitOk;
}

}  // namespace qcar::rig
