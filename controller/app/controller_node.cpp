// qcar-controller's DDS adapter (see controller_node.h).
#include "controller_node.h"

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <mutex>
#include <thread>

#include "qcar/convert/convert.h"
#include "qcar/idl/plant_end.h"
#include "qcar/idl/topics.h"
#include "qcar/idl/validate.h"

namespace qcar::controller_app {

namespace msg = qcar::msg;
using Clock = std::chrono::steady_clock;

// The answer is computed and written in Fast DDS's receive thread, from the
// measurement reader's on_data_available (as Fast DDS's own LatencyTest
// echoes): no hand-over to a thread of ours on the critical path. The main
// thread only answers until the command writer exists (it is created on the
// first measurement, see ensure_writer), then publishes the status and
// watches for the plant's end.
//
// Deadlock freedom: in lockstep the command writer is reliable KEEP_ALL, and
// write() waits (up to max_blocking_time) for the slowest reader - the
// recorder - to acknowledge. The acknowledgements reach a participant through
// its receive thread, the very thread that runs the listener. Such a command
// writer (reliable KEEP_ALL in its profile) therefore lives in a participant
// of its own (cmd_part): a write that waits inside the listener waits for
// another thread, which goes on processing acknowledgements. A keep-last
// writer (real time) never waits, and stays in the one participant: a second
// participant per controller also delays the plant's matching of a new,
// stronger controller's writer (a takeover gap of several periods). The listener holds only `mu`, which nothing
// else takes while writing, and the main thread never takes `mu` while a
// write of its own could wait.
struct ControllerNode::Impl : eprosima::fastdds::dds::DataReaderListener {
  ControllerOptions o;
  std::unique_ptr<controller::ControlLaw> law;
  idl::Participant part;                     // measurement reader, status (and a keep-last command writer)
  std::unique_ptr<idl::Participant> cmd_part;  // a command writer that may wait, alone (see above)
  idl::Reader<msg::Measurement> meas_r;
  idl::Writer<msg::ActuatorCommand> cmd_w;
  idl::Writer<msg::Status> status_w;
  idl::Reader<msg::Status> status_r;
  idl::PlantEnd plant_end;
  std::mutex mu;  // serialises answering (main thread before the listener, then the listener)
  ControllerCounters c;  // under mu
  bool have_last = false;  // under mu
  msg::ActuatorCommand last;  // under mu
  std::optional<double> scale;
  bool have_writer = false;  // under mu
  bool listening = false;  // main thread only
  // What the status says (read by the main thread without mu).
  std::atomic<std::uint64_t> st_seq{0}, st_rejected{0};
  std::atomic<msg::ProcessState> pstate{msg::ProcessState::STARTING};
  std::mutex status_mu;  // one status write at a time (state changes come from both threads)
  Clock::time_point last_status{};  // under status_mu
  std::atomic<bool> stopping{false}, failed{false};
  std::exception_ptr failure;  // under mu

  /// The command writer is created on the first measurement: a stronger
  /// controller becomes the instance's owner as soon as the plant sees its
  /// live writer, so it must be able to answer by then (no takeover gap).
  void ensure_writer() {
    if (have_writer) return;
    // The ownership strength is the one QoS value set here: it is what makes
    // this process stronger or weaker than the others on the same topic.
    cmd_w = idl::open_writer<idl::TopicId::Command>(cmd_part ? *cmd_part : part, o.timing, o.strength, scale);
    have_writer = true;
  }

  std::string cmd_profile() const {
    return idl::topic_profile(idl::topic_info(idl::TopicId::Command), o.timing, true, o.transport);
  }

  /// Whether write() on a writer of this profile can wait for readers
  /// (reliable and KEEP_ALL: a full history waits for acknowledgements).
  bool writer_may_wait(const std::string& profile) const {
    namespace dds = eprosima::fastdds::dds;
    const dds::DataWriterQos q = part.writer_qos(profile, " for topic " + std::string(idl::topic_info(idl::TopicId::Command).name));
    return q.reliability().kind == dds::RELIABLE_RELIABILITY_QOS && q.history().kind == dds::KEEP_ALL_HISTORY_QOS;
  }

  explicit Impl(ControllerOptions opt)
      : o(std::move(opt)),
        law(controller::make_law(o.law, o.params)),
        part(o.domain, o.transport, o.name) {
    plant_end = idl::PlantEnd(std::chrono::milliseconds(std::llround(o.dead_after * 1000)));
    if (writer_may_wait(cmd_profile())) cmd_part = std::make_unique<idl::Participant>(o.domain, o.transport, o.name + "-cmd");
    // Deadline and lifespan follow the control period (the file states them for 1 kHz).
    const std::optional<double> time_scale = idl::kProfileControlRate / o.params.simulation.control_rate;
    meas_r = idl::open_reader<idl::TopicId::Measurement>(part, o.timing, time_scale);
    scale = time_scale;
    status_w = idl::open_writer<idl::TopicId::Status>(part, o.timing);
    status_r = idl::open_reader<idl::TopicId::Status>(part, o.timing);
  }

  ~Impl() override { stop_listening(); }

  void publish_status(bool force = false) {
    std::lock_guard<std::mutex> lock(status_mu);
    const auto now = Clock::now();
    if (!force && now - last_status < std::chrono::milliseconds(100)) return;
    last_status = now;
    msg::Status s;
    s.name(o.name);
    s.role("controller");
    s.state(pstate.load());
    s.seq(st_seq.load());
    s.rejected_samples(st_rejected.load());
    s.active_controller(o.id);
    s.strength(o.strength);
    status_w.write(s);
  }

  void set_state(msg::ProcessState st) {
    if (pstate.exchange(st) != st) publish_status(true);
  }

  /// Whether the plant's run is over (its status said so, or its participant
  /// is gone); says why once.
  bool plant_ended() {
    msg::Status s;
    eprosima::fastdds::dds::SampleInfo info;
    while (status_r.take(s, &info)) plant_end.see(s, info);
    const auto why = plant_end.ended();
    if (why && !o.quiet) std::fprintf(stderr, "%s: %s: exiting\n", o.name.c_str(), why->c_str());
    return why.has_value();
  }

  /// Answers one measurement (under mu).
  void answer(const msg::Measurement& m, std::int64_t rx_ns) {
    if (m.rig() != o.rig) return;
    if (auto why = idl::invalid_reason(m); !why.empty()) {
      ++c.rejected_samples;
      st_rejected = c.rejected_samples;
      std::fprintf(stderr, "%s: rejected measurement %llu: %s (no command sent; the plant falls back)\n",
                   o.name.c_str(), static_cast<unsigned long long>(m.seq()), why.c_str());
      return;
    }
    ensure_writer();
    if (have_last && m.seq() == last.seq()) {  // the plant asked again: same answer
      ++c.repeats;
      last.rx_ns(rx_ns);
      cmd_w.write(last);
      return;
    }
    const controller::Measurement s = convert::from_measurement(m);  // the loop's one sample type
    const controller::Command u = law->update(s);
    msg::ActuatorCommand cmd;
    cmd.rig(o.rig);
    cmd.seq(u.seq);
    cmd.t(u.t);
    cmd.ua(u.ua);
    cmd.controller(o.id);
    cmd.strength(o.strength);
    cmd.rx_ns(rx_ns);
    cmd_w.write(cmd);
    last = cmd;
    have_last = true;
    ++c.answered;
    idl::note_run_started();
    st_seq = cmd.seq();
    set_state(msg::ProcessState::RUNNING);
  }

  /// Takes and answers every measurement received (under mu).
  void drain() {
    msg::Measurement m;
    eprosima::fastdds::dds::SampleInfo info;
    while (meas_r.take(m, &info)) answer(m, idl::reception_ns(info));
  }

  // Fast DDS's receive thread: a measurement arrived.
  void on_data_available(eprosima::fastdds::dds::DataReader*) override {
    std::lock_guard<std::mutex> lock(mu);
    if (stopping) return;
    try {
      drain();
    } catch (...) {  // reported by the main thread (run() rethrows it)
      failure = std::current_exception();
      stopping = true;
      failed = true;
    }
  }

  void stop_listening() { idl::stop_listening(meas_r, mu, stopping, listening); }

  ControllerCounters run() {
    set_state(msg::ProcessState::WAITING);
    auto last_check = Clock::now();
    while (!idl::g_stop && !failed) {
      if (!listening) {
        // Until the command writer exists the main thread answers (the writer
        // is created by the first valid measurement), then the listener does.
        meas_r.wait(std::chrono::milliseconds(50));
        std::lock_guard<std::mutex> lock(mu);
        drain();
        if (have_writer) {
          meas_r.listen(this);
          listening = true;
          drain();  // what arrived before the listener was there
        }
      } else {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
      publish_status();
      if (o.exit_when_plant_finishes && Clock::now() - last_check > std::chrono::milliseconds(50)) {
        last_check = Clock::now();
        if (plant_ended()) break;
      }
    }
    stop_listening();
    {
      std::lock_guard<std::mutex> lock(mu);
      if (failure) std::rethrow_exception(failure);
    }
    set_state(msg::ProcessState::FINISHED);
    std::lock_guard<std::mutex> lock(mu);
    return c;
  }
};

ControllerNode::ControllerNode(ControllerOptions options) {
  if (options.id == 0) options.id = static_cast<std::uint64_t>(getpid());
  if (options.name.empty()) options.name = "controller-" + std::to_string(options.id);
  impl_ = std::make_unique<Impl>(std::move(options));
}
ControllerNode::~ControllerNode() = default;
ControllerCounters ControllerNode::run() { return impl_->run(); }

}  // namespace qcar::controller_app
