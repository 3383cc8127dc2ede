#pragma once
// A closed-loop run's signals: what every period logged, and the same in the
// measured-data format (docs/measured-data-format.md) - the sensors' view,
// with input_hold = zoh in active mode since ua is a held command. Shared by
// `qcar simulate` and the rig node, so both write the same file.
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "qcar/loop/loop.h"
#include "qcar/recorder/measured_csv.h"

namespace qcar::loop {

/// One logged sample of a closed-loop run (at t_k, before advancing).
struct LoopSample {
  plant::State state;      ///< ground truth (zero where the backend has none)
  plant::Sensors sensors;  ///< what the controller saw
  double ua = 0;           ///< command k (as applied over [t_k, t_k+1], before the rig's limit)
  double vr = 0;           ///< [m/s] the road's velocity at t_k (with sensors.xr: the road input exactly)
};

inline LoopSample to_sample(const PeriodRecord& r) {
  return {r.has_truth ? r.truth : plant::State{}, r.sensors, r.decision.ua, r.vr};
}

/// The run's signals in the measured-data format. With `road_velocity` the
/// road's own velocity is a `vr` column: a re-simulation (qcar simulate
/// --inputs, qcar diagnose) then has the road input exactly, not a
/// reconstruction from differences. Without it (a rig's measured road,
/// whose velocity the node does not know) there is none.
recorder::MeasuredData to_measured(const std::vector<LoopSample>& samples, plant::Mode mode, double control_rate,
                                   const std::string& controller, const std::string& source, bool road_velocity = true);

/// A run's signals written as it runs: the measured-data header, then one complete row per
/// period, flushed at least every `flush_every` of wall time, into
/// PATH.partial; finish() renames it to PATH (atomic on a normal end). A
/// process killed mid-run leaves PATH.partial with every period up to its
/// last flush. Columns: the format's (to_measured) and vb, vw, cmd_seq,
/// controller, on_time, fallback (which command drove each period).
class SignalsStream {
 public:
  SignalsStream(const std::string& path, plant::Mode mode, double control_rate, const std::string& controller,
                const std::string& source, bool road_velocity = true,
                std::chrono::milliseconds flush_every = std::chrono::milliseconds(100));
  ~SignalsStream();
  SignalsStream(const SignalsStream&) = delete;
  SignalsStream& operator=(const SignalsStream&) = delete;
  /// Appends period r (throws naming the file if it cannot be written or a value is not finite).
  void append(const PeriodRecord& r);
  /// Flushes, closes and renames PATH.partial to PATH.
  void finish();
  std::size_t rows() const { return rows_; }
  const std::string& partial_path() const { return partial_; }

 private:
  void flush();
  std::string path_, partial_;
  bool active_;
  bool vr_;  // a vr column (the road's own velocity)
  std::FILE* f_ = nullptr;
  std::string buf_;
  std::size_t rows_ = 0;
  std::chrono::milliseconds every_;
  std::chrono::steady_clock::time_point last_flush_;
};

}  // namespace qcar::loop
