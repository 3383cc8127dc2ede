#pragma once
// The control period, in one place: the state machine every closed loop of
// qcar runs - `qcar simulate` (in-process), `qcar-plant` (lockstep and real
// time over DDS), the benchmarks and `qcar-bridge` (a real rig, or the rig
// emulator, behind the UDP rig link).
//
// Period k, t_k = k h, h = 1 / control_rate:
//   1. measurement k out: the rig's sensors at t_k        (RigBackend::sample)
//                          go to the controller(s)          (ControllerPort::request)
//   2. command k in:       the answers to period k are arbitrated (Arbiter):
//                          the strongest controller that answered in time
//   3. advance to t_{k+1}: the rig over [t_k, t_{k+1}] with the road through
//                          samples k and k+1 (cubic Hermite) and command k held
//                          (a true zero-order hold, convention 9)  (RigBackend::apply)
//   4. period k logged:    PeriodRecord to the sink (signals, state topic)
//
// The machine has no thread and no clock of its own: it is driven by events
// (an answer arrived: offer(); time passed: tick(now)), so a DDS listener can
// push answers into it as well as a plain loop can call it, and unit tests
// drive it with fake ports and fake time. Lockstep waits for the answer to
// period k (deterministic: a lockstep run over DDS equals the in-process run
// bit for bit); real time gives the answers a budget and holds or falls back
// (valve at null) when none arrives.
#include <array>
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "qcar/plant/rig.h"
#include "qcar/road/road.h"

namespace qcar::loop {

/// The one sample type: what the rig's transducers report at t_k, with k.
using Sample = plant::Sensors;

/// A controller's answer to one period.
struct Answer {
  std::uint64_t seq = 0;         ///< the period (measurement) it answers
  double ua = 0;                 ///< servovalve command [V]
  std::uint64_t controller = 0;  ///< controller id (never 0)
  std::int64_t strength = 0;     ///< its strength: the strongest answer in time wins
  double arrived = 0;            ///< [s] on the driver's clock, when it arrived
  std::int64_t rx_ns = 0, tx_ns = 0, meas_rx_ns = 0;  ///< timestamps for latency legs (0: unknown)
};

/// What period k applies over [t_k, t_{k+1}].
struct Decision {
  double ua = 0;                 ///< the command applied
  std::uint64_t cmd_seq = 0;     ///< seq of the answer applied (== k when on time)
  std::uint64_t controller = 0;  ///< its controller (0: fallback, the valve at null)
  bool on_time = false;          ///< an answer to period k itself
  bool fallback = false;
};

/// Counters of a run (the plant's summary).
struct Counters {
  std::uint64_t periods = 0;
  std::uint64_t late_commands = 0;     ///< answer to k-1 arriving in period k
  std::uint64_t missing_commands = 0;  ///< real time: periods without an answer in time
  std::uint64_t fallback_periods = 0;
  std::uint64_t missing_road = 0;      ///< real time: road sample k+1 not there (extrapolated)
  std::uint64_t resends = 0;           ///< lockstep: measurement re-sent after a silence
  std::uint64_t controller_switches = 0;
  std::uint64_t takeovers = 0;         ///< a weaker controller's answer applied because the stronger one missed
  std::uint64_t rejected_commands = 0; ///< answers the driver refused (not finite, out of range)
  std::uint64_t rig_dark_spells = 0;   ///< a rig that pushes its samples went quiet for rig_dark_after
};

enum class Timing { Lockstep, Realtime };

struct Config {
  Timing timing = Timing::Lockstep;
  double period = 1e-3;          ///< h [s]
  std::uint64_t periods = 0;     ///< K: periods 0..K are logged, K advances
  /// Real time: part of a period an answer may take, from measurement k's
  /// write (it ends at the next tick at the latest).
  double budget = 0.5;
  /// Real time: [s] without any answer before the valve goes to null.
  double fallback_after = 0.1;
  /// Real time, before the first answer: true, the valve at null is a
  /// fallback at once (a plant with no controller yet); false, the valve is
  /// at null and fallback_after counts from the start, as a rig's watchdog
  /// counts periods without a command from its first.
  bool fallback_from_start = true;
  /// Lockstep: [s] an answer from a weaker controller waits for a stronger
  /// one that answered the previous period, before it is applied (a hot
  /// standby replacing a dead primary). Same law, same answer: the run stays
  /// bit for bit equal to the in-process one.
  double lockstep_grace = 0.05;
  /// Lockstep: [s] of silence before measurement k is re-sent.
  double resend_after = 0.2;
  /// Lockstep: [s] without any answer, and no live controller left: the run
  /// fails naming the controller and the period (PeerLost). <= 0: never.
  double dead_after = 1.0;
  /// A rig that pushes its samples (it is the master clock), silent for this
  /// long [s] after its first sample: no command can reach it either, so its
  /// watchdog has the valve at null - the loop says so (Loop::rig_dark()).
  double rig_dark_after = 0.1;
  /// ... and silent for this long [s]: the rig is gone, the run fails naming
  /// it (PeerLost). A real rig sends every period. <= 0: never.
  double rig_dead_after = 5.0;
};

/// A dead or missing peer ended the run (names it and the period).
class PeerLost : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The rig behind the loop: the simulated plant::Rig, or a real rig (or the
/// emulator) behind the UDP rig link.
class RigBackend {
 public:
  virtual ~RigBackend() = default;
  /// At rest at road sample 0.
  virtual void reset(const road::RoadSample& r0) = 0;
  /// Whether measurements come from the rig by themselves (a rig that is
  /// its own master clock: the driver hands them in with Loop::on_sample).
  virtual bool pushes_samples() const { return false; }
  /// The sensors now, at t_k (a pulling backend).
  virtual Sample sample() = 0;
  /// Ground truth at t_k, where the backend has one (the simulation).
  virtual const plant::State* truth() const { return nullptr; }
  /// A one-line account of the rig for messages (a link, an address).
  virtual std::string describe() const { return {}; }
  /// Command k over [t_k, t_{k+1}], road samples k and k+1.
  virtual void apply(std::uint64_t k, const Decision& d, const road::RoadSample& r0, const road::RoadSample& r1) = 0;
};

/// The simulated rig: plant::Rig advanced with the road as a cubic Hermite
/// through the two samples and the command held (Rig::advance's ZOH form).
class SimRig final : public RigBackend {
 public:
  explicit SimRig(plant::Rig& rig) : rig_(rig) {}
  void reset(const road::RoadSample& r0) override { rig_.reset(r0.t, r0.xr); }
  Sample sample() override { return rig_.sensors(); }
  const plant::State* truth() const override { return &rig_.state(); }
  void apply(std::uint64_t k, const Decision& d, const road::RoadSample& r0, const road::RoadSample& r1) override;

 private:
  plant::Rig& rig_;
};

/// The road interval [r0, r1]: the cubic Hermite through both samples'
/// values and slopes (C1 across periods).
plant::Hermite road_interval(const road::RoadSample& a, const road::RoadSample& b);

/// Where the controllers are. request() sends measurement k; an in-process
/// port answers at once (the returned Answer), a remote one later (the
/// driver calls Loop::offer when the answer arrives).
class ControllerPort {
 public:
  virtual ~ControllerPort() = default;
  virtual std::optional<Answer> request(const Sample& m) = 0;
  /// Lockstep after a silence: send measurement k again (a controller
  /// answers a repeated seq with the same command).
  virtual void resend(const Sample& m) { request(m); }
  /// Controllers that are alive as far as the transport knows (-1: unknown).
  virtual int live_controllers() const { return -1; }
  /// A controller's name for messages ("controller 1234 (controller-1234)").
  virtual std::string describe(std::uint64_t id) const { return "controller " + std::to_string(id); }
};

/// Where the road samples are. road(j) is sample j if it is there.
class RoadFeed {
 public:
  virtual ~RoadFeed() = default;
  virtual std::optional<road::RoadSample> road(std::uint64_t j) = 0;
  /// Whether a road generator is still there (-1: unknown).
  virtual int live_roads() const { return -1; }
};

/// A road source (road::make_road) as a feed: samples in order, each once.
class GeneratedRoad final : public RoadFeed {
 public:
  explicit GeneratedRoad(road::RoadSource& src) : src_(src) {}
  std::optional<road::RoadSample> road(std::uint64_t j) override;

 private:
  road::RoadSource& src_;
  std::array<std::optional<road::RoadSample>, 4> have_{};  ///< sample j in slot j % 4
  std::uint64_t next_ = 0;
};

/// Road samples taken beforehand (benchmarks, tests): sample j is samples[j].
class SampledRoad final : public RoadFeed {
 public:
  explicit SampledRoad(const std::vector<road::RoadSample>& samples) : s_(samples) {}
  std::optional<road::RoadSample> road(std::uint64_t j) override {
    if (j >= s_.size()) return std::nullopt;
    return s_[j];
  }

 private:
  const std::vector<road::RoadSample>& s_;
};

/// One logged period (at t_k, before advancing).
struct PeriodRecord {
  std::uint64_t k = 0;
  Sample sensors;            ///< measurement k, as sent
  bool has_truth = false;    ///< the backend has a ground truth (the simulation)
  plant::State truth;        ///< ground truth at t_k
  double vr = 0;             ///< [m/s] the road's velocity at t_k (road sample k's own; its xr is sensors.xr)
  Decision decision;
  Answer answer;             ///< the answer applied (timestamps), if on time
  double sent = 0;           ///< [s] driver clock: measurement k went out
  double decided = 0;        ///< [s] driver clock: period k decided
};

/// Arbitration between controllers, one period at a time.
///
/// The answer applied to period k is the strongest answer TO PERIOD k that
/// arrived in time; a controller that answered period k-1 is "expected", and
/// the period is decided early as soon as the strongest expected controller
/// has answered. So a standby takes over in the very period its primary
/// first misses (real time: at the budget's end; lockstep: after the grace),
/// and no period falls back while any controller answers. With no answer in
/// time (real time) the previous command is held while some controller has
/// answered within fallback_after, else the valve goes to null (fallback).
class Arbiter {
 public:
  explicit Arbiter(const Config& c) : c_(c) {}
  void begin(std::uint64_t k, double now);
  /// An answer (to any period); answers to other periods than the current
  /// one are dropped (an answer to k-1 in period k counts as late).
  void offer(const Answer& a);
  /// The strongest expected controller has answered period k.
  bool settled() const;
  /// Any answer to period k so far.
  bool answered() const { return best_.has_value(); }
  /// How many controllers answered period k so far.
  int answers() const { return answers_; }
  /// The strongest answer to period k so far.
  const std::optional<Answer>& best() const { return best_; }
  /// Decides period k. `live` is what the transport says of live
  /// controllers (-1 unknown, 0 none: fallback at once without an answer).
  Decision decide(double now, int live);
  std::uint64_t current() const { return k_; }
  /// The controller that answered most recently (0: none yet), its last period.
  std::uint64_t last_controller() const { return last_id_; }
  std::uint64_t last_answered() const { return last_seq_; }
  const Counters& counters() const { return n_; }
  Counters& counters() { return n_; }

 private:
  struct Known {
    std::int64_t strength = 0;
    std::uint64_t last_seq = 0;
    bool answered_any = false;
  };
  Config c_;
  std::uint64_t k_ = 0;
  double begun_ = 0;
  double first_begun_ = -1;  ///< when period 0 (the first) began
  std::optional<Answer> best_;
  std::map<std::uint64_t, Known> known_;  ///< controllers seen, by id
  // What is held between periods (real time).
  bool have_held_ = false;
  Decision held_;
  double last_answer_time_ = 0;
  std::uint64_t last_id_ = 0, last_seq_ = 0;
  std::uint64_t following_ = 0;  ///< controller of the last decision (0: fallback / none)
  bool decided_ = false;         ///< period k is decided
  int answers_ = 0;              ///< controllers that answered period k
  std::uint64_t last_late_ = ~0ULL, last_on_time_ = ~0ULL;  ///< periods counted late / answered in time
  Counters n_;
};

/// The period state machine (see the file comment).
class Loop {
 public:
  using Sink = std::function<void(const PeriodRecord&)>;
  /// Called when the machine waits for road sample j (the driver may ask the road for it).
  using RoadWait = std::function<void(std::uint64_t j)>;

  Loop(const Config& c, RigBackend& rig, ControllerPort& port, RoadFeed& road, Sink sink, RoadWait on_road_wait = {});

  /// Takes road sample 0 (false while it is not there yet: call again), resets the rig.
  /// A pulling backend's measurement 0 goes out at once in lockstep, at the first tick in real time.
  bool start(double now);
  /// Real time: the tick of period k (at `tick`, now >= tick) is due (pulling
  /// backend): sample and send measurement k. The budget ends at the next tick at the latest.
  void emit(double now, double tick);
  /// A pushing backend's measurement k (the rig's clock).
  void on_sample(const Sample& s, double now);
  /// An answer arrived.
  void offer(const Answer& a, double now);
  /// A pushing backend's wait for its next sample ended without one: the
  /// rig-silence rules (Config::rig_dark_after, rig_dead_after; PeerLost).
  void rig_silent(double now);
  /// The pushing rig has been silent for rig_dark_after (until its next sample).
  bool rig_dark() const { return rig_dark_; }
  /// Time passed: budget ends, the lockstep grace, a road sample that came, resends.
  void tick(double now);

  bool started() const { return started_; }
  bool done() const { return done_; }
  /// The period whose answer is awaited (or the next to be emitted).
  std::uint64_t k() const { return k_; }
  /// Whether measurement k is out and its answer awaited.
  bool awaiting() const { return phase_ == Phase::Awaiting; }
  bool waiting_road() const { return phase_ == Phase::Road; }
  /// When the driver must call tick() next (real time: the budget's end; lockstep:
  /// grace or resend); nullopt: only an event (answer, sample) moves the machine.
  std::optional<double> next_deadline() const;
  /// When measurement k was sent.
  double sent_at() const { return sent_; }
  const Counters& counters() const { return arb_.counters(); }
  Counters& counters() { return arb_.counters(); }
  const Arbiter& arbiter() const { return arb_; }

 private:
  enum class Phase { Idle, Awaiting, Decided, Road, Done };
  void send(const Sample& s, double now);
  void handle(const Answer& a, double now);
  void decide(double now);
  void advance(double now);
  void pump(double now);
  double budget_end() const;

  Config c_;
  RigBackend& rig_;
  ControllerPort& port_;
  RoadFeed& road_;
  Sink sink_;
  RoadWait on_road_wait_;
  Arbiter arb_;
  Phase phase_ = Phase::Idle;
  bool started_ = false, done_ = false;
  std::uint64_t k_ = 0;
  road::RoadSample r0_;
  Sample m_;                 ///< measurement k
  double tick_ = 0;          ///< real time: period k's tick
  double sent_ = 0;          ///< when measurement k went out
  double last_resend_ = 0;
  double first_answer_ = 0;  ///< when the first answer to period k arrived
  double road_wait_ = 0;     ///< lockstep: since when road sample k+1 is awaited
  double last_sample_ = 0;   ///< a pushing rig's last sample arrived (driver clock)
  bool rig_dark_ = false;
  bool have_sample_ = false; ///< the pushing rig has sent a sample
  PeriodRecord rec_;         ///< period k, decided, not yet logged
  std::optional<Answer> immediate_;  ///< an in-process answer, handled by pump()
};

/// The in-process controller: a control law called at once.
class LawPort final : public ControllerPort {
 public:
  /// `law_update(m)` returns the command for measurement m (the law's ua).
  LawPort(std::function<double(const Sample&)> law_update, std::uint64_t id = 1, std::int64_t strength = 10)
      : update_(std::move(law_update)), id_(id), strength_(strength) {}
  std::optional<Answer> request(const Sample& m) override {
    return Answer{m.seq, update_(m), id_, strength_, 0, 0, 0, 0};
  }

 private:
  std::function<double(const Sample&)> update_;
  std::uint64_t id_;
  std::int64_t strength_;
};

/// A plain loop: a pulling backend and an in-process port, lockstep, to the
/// end (throws std::runtime_error if the road feed runs dry).
void run_plain(Loop& loop);

}  // namespace qcar::loop
