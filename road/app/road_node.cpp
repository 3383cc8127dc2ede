// qcar-road's DDS adapter (see road_node.h).
#include "road_node.h"

#include "qcar/idl/plant_end.h"
#include "qcar/idl/topics.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>

namespace qcar::road_app {

namespace msg = qcar::msg;
using Clock = std::chrono::steady_clock;

// The plant's progress arrives every few periods on its own topic, so this
// process wakes up once per few periods, not once per period (reading
// every measurement, its receive thread would take a share of a lockstep
// run's CPU time on a small machine and delay the
// measurement's delivery to the controller). The main thread does every
// write: a reliable KEEP_ALL write may wait for acknowledgements, which the
// receive threads deliver.
struct RoadNode::Impl {
  RoadOptions o;
  std::unique_ptr<road::RoadSource> source;
  idl::Participant part;
  idl::Writer<msg::RoadSample> road_w;
  idl::Reader<msg::Progress> progress_r;
  idl::Writer<msg::Status> status_w;
  idl::Reader<msg::Status> status_r;
  std::deque<msg::RoadSample> window;  // published, not yet consumed by the plant
  std::uint64_t next_seq = 0;
  std::uint64_t plant_seq = 0;  ///< the plant's period from its status
  idl::PlantEnd plant_end;
  Clock::time_point last_status{};
  msg::ProcessState pstate = msg::ProcessState::STARTING;

  explicit Impl(RoadOptions opt)
      : o(std::move(opt)),
        source(road::make_road(o.spec, o.params, o.params.simulation.control_rate)),
        part(o.domain, o.transport, o.name),
        plant_end(std::chrono::milliseconds(std::llround(o.dead_after * 1000))) {
    using idl::TopicId;
    road_w = idl::open_writer<TopicId::Road>(part, o.timing);
    progress_r = idl::open_reader<TopicId::Progress>(part, o.timing);
    status_w = idl::open_writer<TopicId::Status>(part, o.timing);
    status_r = idl::open_reader<TopicId::Status>(part, o.timing);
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

  /// Takes the statuses that arrived: the plant's period and whether it ended.
  void poll_status() {
    msg::Status s;
    eprosima::fastdds::dds::SampleInfo info;
    while (status_r.take(s, &info)) {
      plant_end.see(s, info);
      if (std::string(s.role()) == "plant") plant_seq = std::max(plant_seq, s.seq());
    }
  }

  /// Whether the plant's run is over (its status said so, or its participant
  /// is gone); says why once.
  bool plant_ended() {
    poll_status();
    const auto why = plant_end.ended();
    if (why && !o.quiet) std::fprintf(stderr, "%s: %s: exiting\n", o.name.c_str(), why->c_str());
    return why.has_value();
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
      // A reliable history full for max_blocking_time (2 s) is a plant that
      // does not consume yet (restarting, or its reader still holding the
      // window sent again): wait on, until it does or its run is over. A
      // secured plant that restarted before period 0 left the road's history
      // full, and a throwing write ended the road (exit 1) in a soak run.
      while (!road_w.try_write(s)) {
        if (idl::g_stop || (o.exit_when_plant_finishes && plant_ended())) return;
      }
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

  /// Takes the progress samples that arrived; returns whether there was any
  /// of this rig, with the newest period in `seq`.
  bool take_progress(std::uint64_t& seq) {
    msg::Progress p;
    bool any = false;
    while (progress_r.take(p))
      if (p.rig() == o.rig) {
        seq = any ? std::max(seq, p.seq()) : p.seq();
        any = true;
      }
    return any;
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
    while (!idl::g_stop) {
      progress_r.wait(std::chrono::milliseconds(20));
      std::uint64_t heard = 0;
      if (take_progress(heard)) {
        if (heard >= consumed) {
          consumed = heard;
          if (consumed > 0) idl::note_run_started();  // the plant consumes: nothing restarts this process now
          slide_window(consumed);
        }
        last_progress = Clock::now();
      } else if (Clock::now() - last_progress > std::chrono::milliseconds(500)) {
        // No progress for 500 ms. The plant's status (10 Hz) also says which
        // period it is at; failing that, the plant may have missed the
        // window (a discovery race): send it again.
        poll_status();
        if (plant_seq > consumed) {
          consumed = plant_seq;
          slide_window(consumed);
        } else {
          // Best effort: a plant that holds the window already (it waits
          // for something else) leaves no room in the history - not an error.
          for (const auto& s : window)
            if (!road_w.try_write(s)) break;
        }
        last_progress = Clock::now();
      }
      publish_status();
      if (o.exit_when_plant_finishes && Clock::now() - last_check > std::chrono::milliseconds(50)) {
        last_check = Clock::now();
        if (plant_ended()) break;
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
