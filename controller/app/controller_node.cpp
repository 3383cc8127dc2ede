// qcar-controller's DDS adapter (see controller_node.h).
#include "controller_node.h"

#include <unistd.h>

#include <chrono>
#include <cstdio>

#include "qcar/idl/validate.h"
#include "qcar/sim/loop.h"

namespace qcar::controller_app {

namespace msg = qcar::msg;
using Clock = std::chrono::steady_clock;

struct ControllerNode::Impl {
  ControllerOptions o;
  std::unique_ptr<controller::ControlLaw> law;
  idl::Participant part;
  idl::Reader<msg::Measurement> meas_r;
  idl::Writer<msg::ActuatorCommand> cmd_w;
  idl::Writer<msg::Status> status_w;
  idl::Reader<msg::Status> status_r;
  ControllerCounters c;
  bool have_last = false;
  msg::ActuatorCommand last;
  Clock::time_point last_status{};
  msg::ProcessState pstate = msg::ProcessState::STARTING;
  std::optional<double> scale;
  bool have_writer = false;

  /// The command writer is created on the first measurement: a stronger
  /// controller becomes the instance's owner as soon as the plant sees its
  /// live writer, so it must be able to answer by then (no takeover gap).
  void ensure_writer() {
    if (have_writer) return;
    // The ownership strength is the one QoS value set here: it is what makes
    // this process stronger or weaker than the others on the same topic.
    cmd_w = part.writer<msg::ActuatorCommand, msg::ActuatorCommandPubSubType>(
        idl::topic::command, idl::endpoint_profile(idl::profile_set(o.timing), "command", true, o.transport),
        o.strength, scale);
    have_writer = true;
  }

  explicit Impl(ControllerOptions opt)
      : o(std::move(opt)),
        law(controller::make_law(o.law, o.params)),
        part(o.domain, o.transport, o.name) {
    const std::string set = idl::profile_set(o.timing);
    // Deadline and lifespan follow the control period (the file states them for 1 kHz).
    const std::optional<double> time_scale = idl::kProfileControlRate / o.params.simulation.control_rate;
    meas_r = part.reader<msg::Measurement, msg::MeasurementPubSubType>(
        idl::topic::measurement, idl::endpoint_profile(set, "measurement", false, o.transport), time_scale);
    scale = time_scale;
    status_w = part.writer<msg::Status, msg::StatusPubSubType>(idl::topic::status, "qcar.status.w");
    status_r = part.reader<msg::Status, msg::StatusPubSubType>(idl::topic::status, "qcar.status.r");
  }

  void publish_status(bool force = false) {
    const auto now = Clock::now();
    if (!force && now - last_status < std::chrono::milliseconds(100)) return;
    last_status = now;
    msg::Status s;
    s.name(o.name);
    s.role("controller");
    s.state(pstate);
    s.seq(have_last ? last.seq() : 0);
    s.rejected_samples(c.rejected_samples);
    s.active_controller(o.id);
    s.strength(o.strength);
    status_w.write(s);
  }

  bool plant_finished() {
    msg::Status s;
    bool finished = false;
    while (status_r.take(s))
      if (std::string(s.role()) == "plant" && s.state() == msg::ProcessState::FINISHED) finished = true;
    return finished;
  }

  void answer(const msg::Measurement& m, std::int64_t rx_ns) {
    if (m.rig() != o.rig) return;
    if (auto why = idl::invalid_reason(m); !why.empty()) {
      ++c.rejected_samples;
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
    plant::Sensors s;
    s.t = m.t();
    s.xr = m.xr();
    s.xb = m.xb();
    s.xw = m.xw();
    s.vb = m.vb();
    s.vw = m.vw();
    s.fhyd = m.fhyd();
    s.p1 = m.p1();
    s.p2 = m.p2();
    s.ab = m.ab();
    s.xs = m.xs();
    const controller::Command u = law->update(sim::to_measurement(s, m.seq()));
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
    if (pstate != msg::ProcessState::RUNNING) {
      pstate = msg::ProcessState::RUNNING;
      publish_status(true);
    }
  }

  ControllerCounters run() {
    pstate = msg::ProcessState::WAITING;
    publish_status(true);
    msg::Measurement m;
    eprosima::fastdds::dds::SampleInfo info;
    auto last_check = Clock::now();
    while (!idl::g_stop) {
      meas_r.wait(std::chrono::milliseconds(50));
      while (meas_r.take(m, &info)) answer(m, idl::reception_ns(info));
      publish_status();
      if (o.exit_when_plant_finishes && Clock::now() - last_check > std::chrono::milliseconds(50)) {
        last_check = Clock::now();
        if (plant_finished()) break;
      }
    }
    pstate = msg::ProcessState::FINISHED;
    publish_status(true);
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
