// qcar-road's DDS adapter (see road_node.h).
#include "road_node.h"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <mutex>

namespace qcar::road_app {

namespace msg = qcar::msg;
using Clock = std::chrono::steady_clock;

// The plant's progress is taken in Fast DDS's receive thread (the
// measurement reader's on_data_available), which only notes the newest seq
// and wakes the main thread when the window ahead of the plant is down to
// half: one wake-up of this process's main thread per window/2 periods, not
// one per period, on a machine whose two cores the plant and the controller
// need. The main thread does every write (a reliable KEEP_ALL write may wait
// for acknowledgements, which that receive thread delivers).
struct RoadNode::Impl : eprosima::fastdds::dds::DataReaderListener {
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
  // Progress heard by the listener (under mu).
  std::mutex mu;
  std::condition_variable cv;
  bool heard_any = false;
  std::uint64_t heard = 0;           ///< newest measurement seq of this rig
  Clock::time_point heard_at{};      ///< when a measurement of this rig last arrived
  std::uint64_t wake_seq = 0;        ///< wake the main thread once heard >= wake_seq
  bool stopping = false;             // under mu: the listener is being removed
  bool listening = false;            // main thread only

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

  ~Impl() override { stop_listening(); }

  // Fast DDS's receive thread: measurements arrived.
  void on_data_available(eprosima::fastdds::dds::DataReader*) override {
    std::lock_guard<std::mutex> lock(mu);
    if (stopping) return;
    msg::Measurement m;
    std::uint64_t top = 0;
    bool any = false;
    try {
      while (meas_r.take(m))
        if (m.rig() == o.rig) {
          top = any ? std::max(top, m.seq()) : m.seq();
          any = true;
        }
    } catch (const std::exception& e) {  // progress is also followed through the plant's status
      std::fprintf(stderr, "qcar-road: %s\n", e.what());
    }
    if (!any) return;
    heard = heard_any ? std::max(heard, top) : top;
    heard_any = true;
    heard_at = Clock::now();
    if (heard >= wake_seq) cv.notify_one();
  }

  void stop_listening() { idl::stop_listening(meas_r, mu, stopping, listening); }

  std::uint64_t run() {
    meas_r.listen(this);
    listening = true;
    pstate = msg::ProcessState::WAITING;
    publish_status(true);
    if (!road_w.wait_matched(1, std::chrono::hours(24))) return 0;
    pstate = msg::ProcessState::RUNNING;
    publish_status(true);
    std::uint64_t consumed = 0;  // the plant is at t_consumed: it no longer needs samples < consumed
    publish_up_to(o.window);
    auto last_progress = Clock::now();
    auto last_check = Clock::now();
    while (!idl::g_stop) {
      bool any = false;
      std::uint64_t h = 0;
      Clock::time_point at;
      {
        std::unique_lock<std::mutex> lock(mu);
        // Woken when the plant is half a window from the last sample published.
        wake_seq = next_seq > o.window / 2 ? next_seq - o.window / 2 : 0;
        cv.wait_for(lock, std::chrono::milliseconds(20), [&] { return heard_any && heard >= wake_seq; });
        any = heard_any;
        h = heard;
        at = heard_at;
      }
      if (any && h >= consumed && at > last_progress) {
        consumed = h;
        last_progress = at;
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
    stop_listening();
    pstate = msg::ProcessState::FINISHED;
    publish_status(true);
    return next_seq;
  }
};

RoadNode::RoadNode(RoadOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {}
RoadNode::~RoadNode() = default;
std::uint64_t RoadNode::run() { return impl_->run(); }

}  // namespace qcar::road_app
