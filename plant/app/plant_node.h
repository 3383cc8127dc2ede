#pragma once
// qcar-plant's DDS adapter: the simulated rig as a DDS participant.
//
// Publishes what the rig's sensors give (qcar/measurement), its ground truth
// for logging (qcar/state), its status (qcar/status) and its progress for the
// road's flow control (qcar/progress); reads the road
// (qcar/road) and the actuator command (qcar/command, EXCLUSIVE ownership:
// the strongest live controller). Each period runs the shared per-period
// functions of qcar::sim (loop.h), the same calls as the in-process loop:
//
//   Measurement k = sensors at t_k;  command k answers it;
//   advance over [t_k, t_k+1] with road_interval(road k, road k+1) and
//   command_interval(t_k, t_k+1, ua_k).
//
// Lockstep: waits for command k (any number of stale commands ignored), so
// a run is deterministic and bit-identical to `qcar simulate`; the command
// reader's listener runs the period (plant_node.cpp says why and how).
// Real time: paced by a steady clock at the control rate; command k is used
// if it arrives within the command budget, else the previous one is held
// (counted late/missing); with no live controller (liveliness lost, no
// matched writer, or nothing received for a liveliness lease) ua = 0 - the
// valve at null - and Status says FALLBACK.
#include <cstdint>
#include <string>
#include <vector>

#include "qcar/config/params.h"
#include "qcar/idl/dds.h"
#include "qcar/plant/rig.h"
#include "qcar/sim/loop.h"

namespace qcar::plant_app {

struct PlantOptions {
  config::Params params;
  plant::Mode mode = plant::Mode::Active;
  int domain = 0;
  std::uint64_t rig = 0;
  idl::Timing timing = idl::Timing::Lockstep;
  idl::Transport transport = idl::Transport::Shm;
  double duration = 0;          ///< [s]; periods = round(duration * control_rate)
  double command_budget = 0.5;  ///< real time: part of a period a command may take, from measurement k's write
  double fallback_after = 0.1;  ///< real time: [s] without any command -> fallback
  /// [s] real time: the wait for a command polls (yielding the CPU) before it blocks:
  /// catches the command as Fast DDS's receive thread stores it, instead of
  /// one more thread wake-up later (idl::spin_take). 0 (the default): block
  /// at once. Measured on this 2-core machine, polling lost in both modes
  /// (lockstep ~3 000 vs ~3 500 steps/s; at 1 kHz 2x the deadline misses):
  /// the poll takes a core the controller's and the road's threads need.
  double spin = 0;
  /// Periods between two qcar/progress samples (the road's flow control; the
  /// plant also writes one whenever it waits for a road sample). 0: by mode -
  /// 30 in lockstep (fewer, larger bursts of road samples: ~10 900 against
  /// ~9 600 steps/s with 8), 1 in real time (a burst of road samples is work
  /// the plant's receive thread does inside a period: at 1 kHz, 136-286
  /// missed commands in 8 s with 30, 44-88 with 1, measured side by side).
  std::uint64_t progress_every = 0;
  std::string out_csv;          ///< signals in the measured-data format (written at the end, atomically)
  std::string summary_json;     ///< counters and timing (written at the end, atomically)
  std::string timing_csv;       ///< raw per-period timestamps (qcar latency)
  std::string name = "plant";
};

/// Per-period record of the applied command.
struct CommandRecord {
  std::uint64_t cmd_seq = 0;     ///< seq of the command applied (== k when on time)
  std::uint64_t controller = 0;  ///< its controller id (0 = fallback)
  bool on_time = false;
  bool fallback = false;
};

/// Raw timestamps of one period [ns, CLOCK_REALTIME] (0 = not seen).
struct PeriodTiming {
  std::int64_t road_tx = 0, road_rx = 0;  ///< road sample k+1: written, received
  std::int64_t meas_tx = 0;               ///< measurement k written
  std::int64_t meas_rx = 0;               ///< ... received by the controller (echoed in the command)
  std::int64_t cmd_tx = 0, cmd_rx = 0;    ///< command k written, received
};

struct PlantCounters {
  std::uint64_t periods = 0;
  std::uint64_t late_commands = 0;      ///< command k arrived after its budget
  std::uint64_t missing_commands = 0;   ///< periods without command k in time (includes late)
  std::uint64_t fallback_periods = 0;
  std::uint64_t rejected_samples = 0;   ///< NaN / out-of-range road samples or commands
  std::uint64_t missing_road = 0;       ///< road sample not there when needed (real time)
  std::uint64_t overruns = 0;           ///< real time: a period's work ended after the next tick
  std::uint64_t resends = 0;            ///< lockstep: measurement re-sent after a silence
  std::uint64_t controller_switches = 0;
  double wall_s = 0;
};

struct PlantResult {
  std::vector<sim::LoopSample> samples;
  std::vector<CommandRecord> commands;
  std::vector<PeriodTiming> timing;
  PlantCounters counters;
  bool interrupted = false;
};

class PlantNode {
 public:
  explicit PlantNode(PlantOptions options);
  ~PlantNode();
  /// Runs to the end of the duration or a stop request (idl::g_stop).
  PlantResult run();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Writes result files named in the options (signals CSV, summary JSON, timing CSV).
void write_outputs(const PlantOptions& o, const PlantResult& r);

}  // namespace qcar::plant_app
