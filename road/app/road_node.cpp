// qcar-road's DDS adapter (see road_node.h).
#include "road_node.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <deque>

namespace qcar::road_app {

namespace msg = qcar::msg;
using Clock = std::chrono::steady_clock;

struct RoadNode::Impl {
  RoadOptions o;
  std::unique_ptr<road::RoadSource> source;
  idl::Participant part;
  idl::Writer<msg::RoadSample> road_w;
  idl::Reader<msg::Measurement> meas_r;
  idl::Writer<msg::Status> status_w;
  idl::Reader<msg::Status> status_r;
  std::deque<msg::RoadSample> window;  // published, not yet consumed by the plant
  std::uint64_t next_seq = 0;
  std::uint64_t plant_seq = 0;  ///< the plant's period from its status
  bool plant_done = false;
  Clock::time_point last_status{};
  msg::ProcessState pstate = msg::ProcessState::STARTING;

  explicit Impl(RoadOptions opt)
      : o(std::move(opt)),
        source(road::make_road(o.spec, o.params, o.params.simulation.control_rate)),
        part(o.domain, o.transport, o.name) {
    const std::string set = idl::profile_set(o.timing);
    road_w = part.writer<msg::RoadSample, msg::RoadSamplePubSubType>(
        idl::topic::road, idl::endpoint_profile(set, "road", true, o.transport));
    // Progress only: a deadline 3600 periods long, so this reader matches any
    // plant and never reports a miss.
    meas_r = part.reader<msg::Measurement, msg::MeasurementPubSubType>(
        idl::topic::measurement, idl::endpoint_profile(set, "measurement", false, o.transport), 3600.0);
    status_w = part.writer<msg::Status, msg::StatusPubSubType>(idl::topic::status, "qcar.status.w");
    status_r = part.reader<msg::Status, msg::StatusPubSubType>(idl::topic::status, "qcar.status.r");
  }

  void publish_status(bool force = false) {
    const auto now = Clock::now();
    if (!force && now - last_status < std::chrono::milliseconds(100)) return;
    last_status = now;
    msg::Status s;
    s.name(o.name);
    s.role("road");
    s.state(pstate);
    s.seq(next_seq);
    status_w.write(s);
  }

  /// Takes the statuses that arrived: the plant's period and whether it finished.
  void poll_status() {
    msg::Status s;
    while (status_r.take(s)) {
      if (std::string(s.role()) != "plant") continue;
      plant_seq = std::max(plant_seq, s.seq());
      if (s.state() == msg::ProcessState::FINISHED) plant_done = true;
    }
  }

  bool plant_finished() {
    poll_status();
    return plant_done;
  }

  void publish_up_to(std::uint64_t last) {
    while (next_seq <= last) {
      const road::RoadSample r = source->next();
      msg::RoadSample s;
      s.rig(o.rig);
      s.seq(r.index);
      s.t(r.t);
      s.xr(r.xr);
      s.vr(r.vr);
      road_w.write(s);
      window.push_back(s);
      ++next_seq;
    }
  }

  /// The plant is at period `consumed`: drop the samples before it from the
  /// window and publish ahead to the window's length.
  void slide_window(std::uint64_t consumed) {
    while (!window.empty() && window.front().seq() < consumed) window.pop_front();
    publish_up_to(consumed + o.window);
  }

  std::uint64_t run() {
    pstate = msg::ProcessState::WAITING;
    publish_status(true);
    if (!road_w.wait_matched(1, std::chrono::hours(24))) return 0;
    pstate = msg::ProcessState::RUNNING;
    publish_status(true);
    std::uint64_t consumed = 0;  // the plant is at t_consumed: it no longer needs samples < consumed
    publish_up_to(o.window);
    auto last_progress = Clock::now();
    auto last_check = Clock::now();
    msg::Measurement m;
    while (!idl::g_stop) {
      meas_r.wait(std::chrono::milliseconds(20));
      bool progressed = false;
      while (meas_r.take(m))
        if (m.rig() == o.rig && m.seq() >= consumed) {
          consumed = m.seq();
          progressed = true;
        }
      if (progressed) {
        last_progress = Clock::now();
        slide_window(consumed);
      } else if (Clock::now() - last_progress > std::chrono::milliseconds(500)) {
        // No measurement for 500 ms. The plant's status (its own topic, 10 Hz)
        // also says which period it is at: a measurement stream that never
        // reaches this reader (once seen under load: the plant waited for
        // the sample after the first window for ever) must not stall the run.
        poll_status();
        if (plant_seq > consumed) {
          consumed = plant_seq;
          slide_window(consumed);
        } else {
          for (const auto& s : window) road_w.write(s);  // the plant may have missed them: again
        }
        last_progress = Clock::now();
      }
      publish_status();
      if (o.exit_when_plant_finishes && Clock::now() - last_check > std::chrono::milliseconds(50)) {
        last_check = Clock::now();
        if (plant_finished()) break;
      }
    }
    pstate = msg::ProcessState::FINISHED;
    publish_status(true);
    return next_seq;
  }
};

RoadNode::RoadNode(RoadOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {}
RoadNode::~RoadNode() = default;
std::uint64_t RoadNode::run() { return impl_->run(); }

}  // namespace qcar::road_app
