#pragma once
// The rig node: one rig as a DDS participant, with one of two backends -
// the simulated rig (qcar-plant: loop::SimRig) or a real rig behind the UDP
// rig link (qcar-bridge: the rig, or qcar-rig-emulator, is the master clock).
// A controller cannot tell the two apart: same topics, same QoS.
//
// Publishes what the rig's sensors give (qcar/measurement), its ground truth
// where there is one (qcar/state; the bridge publishes the state it knows:
// the sensors and the command applied), its status (qcar/status) and its
// progress for the road's flow control (qcar/progress); reads the road
// (qcar/road) and the controllers' answers (qcar/command, SHARED ownership:
// every controller's answer reaches the node, and the loop's Arbiter applies
// the strongest one that answered THIS period in time - docs/dds.md).
//
// The control period itself is qcar::loop's state machine; this node only
// moves samples between it and DDS:
//   Lockstep: the command reader's listener offers each answer to the loop,
//   which advances and writes measurement k+1 in that thread (no hand-over on
//   the critical path); the main thread waits for late road samples, re-sends
//   a measurement after a silence, publishes the status, and names a dead
//   peer (no controller or road left: PeerLost).
//   Real time (simulated rig): paced by a steady clock at the control rate;
//   real time (bridge): paced by the rig's measurements. Answers have a budget;
//   with none the last command is held, then the valve goes to null (FALLBACK).
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "qcar/config/params.h"
#include "qcar/idl/dds.h"
#include "qcar/loop/loop.h"
#include "qcar/loop/signals.h"
#include "qcar/plant/rig.h"

namespace qcar::rig {

struct PlantOptions {
  config::Params params;
  plant::Mode mode = plant::Mode::Active;
  int domain = 0;
  std::uint64_t rig = 0;
  idl::Timing timing = idl::Timing::Lockstep;
  idl::Transport transport = idl::Transport::Shm;
  double duration = 0;          ///< [s]; periods = round(duration * control_rate)
  double command_budget = 0.5;  ///< real time: part of a period an answer may take, from measurement k's write
  double fallback_after = 0.1;  ///< real time: [s] without any answer -> fallback
  /// Lockstep: [s] without a live controller (or road) before the run stops
  /// and names the dead peer (loop::PeerLost); a link down or a partition
  /// shorter than this is ridden out.
  double dead_after = 1.0;
  /// Periods between two qcar/progress samples (the road's flow control; the
  /// node also writes one whenever it waits for a road sample). 0: by mode -
  /// 30 in lockstep (fewer, larger bursts of road samples), 1 in real time (a
  /// burst of road samples is work the receive thread does inside a period).
  std::uint64_t progress_every = 0;
  /// Before period 0, wait until this many readers have matched
  /// qcar/measurement (`qcar run --record` passes its controllers and the
  /// recorder: a secured recorder authenticates after the others, and its
  /// recording then starts at period 0). 0: no wait.
  std::uint32_t wait_readers = 0;
  std::string out_csv;          ///< signals in the measured-data format (written as the run goes: loop::SignalsStream)
  std::string summary_json;     ///< counters and timing (written at the end, atomically)
  std::string timing_csv;       ///< raw per-period timestamps (qcar latency)
  std::string name = "plant";
  bool quiet = false;           ///< no progress line on stderr (about once a second of wall time otherwise)
  std::string backend = "sim";  ///< "sim" | "bridge" (summary, signals source)
};

/// Raw timestamps of one period [ns, CLOCK_REALTIME] (0 = not seen).
struct PeriodTiming {
  std::int64_t road_tx = 0, road_rx = 0;  ///< road sample k+1: written, received
  std::int64_t meas_tx = 0;               ///< measurement k written
  std::int64_t meas_rx = 0;               ///< ... received by the controller (echoed in the command)
  std::int64_t cmd_tx = 0, cmd_rx = 0;    ///< command k written, received
};

struct PlantCounters : loop::Counters {
  std::uint64_t rejected_samples = 0;   ///< NaN / out-of-range road samples or commands
  std::uint64_t overruns = 0;           ///< real time: a period's work ended after the next tick
  double wall_s = 0;
};

struct PlantResult {
  std::vector<PeriodTiming> timing;
  std::size_t signals_rows = 0;  ///< rows written to --out
  PlantCounters counters;
  bool interrupted = false;
  double drain_s = 0;        ///< [s] waiting at the end for every reliable reader's acknowledgement
  bool drain_acked = true;   ///< ... and they all came (false: 30 s passed)
};

/// A backend whose rig is its own master clock: the node waits for its
/// measurements (the bridge's UDP rig link).
class PushingBackend : public loop::RigBackend {
 public:
  bool pushes_samples() const override { return true; }
  loop::Sample sample() override { return last_; }
  /// The rig's next measurement, or nullopt after `timeout`.
  virtual std::optional<loop::Sample> wait_sample(std::chrono::microseconds timeout) = 0;
  /// The rig reports its own safe state (its watchdog has the valve at null).
  virtual bool rig_fallback() const { return false; }
  /// Extra summary fields (link counters, round trip), as JSON text of an object ("{}" if none).
  virtual std::string summary_json() const { return "{}"; }

 protected:
  loop::Sample last_;
};

class RigNode {
 public:
  /// `backend` outlives the node; a SimRig for qcar-plant, a PushingBackend for qcar-bridge.
  RigNode(PlantOptions options, loop::RigBackend& backend);
  ~RigNode();
  /// Runs to the end of the duration or a stop request (idl::g_stop).
  /// Throws loop::PeerLost when a lockstep run has no controller or road left.
  PlantResult run();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Writes the result files named in the options (summary JSON, timing CSV;
/// the signals CSV is written as the run goes).
void write_outputs(const PlantOptions& o, const PlantResult& r, const std::string& backend_summary = "{}");

}  // namespace qcar::rig
