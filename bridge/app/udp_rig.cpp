// A rig behind the UDP rig link as the rig node's backend (see udp_rig.h).
#include "udp_rig.h"

#include <cmath>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

namespace qcar::bridge_app {

UdpRig::UdpRig(const std::string& rig_host_port, std::uint64_t rig, double control_rate)
    : link_(rig_host_port, rig, static_cast<std::uint32_t>(std::llround(1e6 / control_rate))),
      rig_(rig),
      where_(rig_host_port) {}

std::optional<loop::Sample> UdpRig::wait_sample(std::chrono::microseconds timeout) {
  const auto f = link_.wait_measurement(timeout);
  if (!f) return std::nullopt;
  loop::Sample s;
  s.seq = f->seq;
  s.t = f->t;
  s.xr = f->xr;
  s.xb = f->xb;
  s.xw = f->xw;
  s.vb = f->vb;
  s.vw = f->vw;
  s.fhyd = f->fhyd;
  s.p1 = f->p1;
  s.p2 = f->p2;
  s.ab = f->ab;
  s.xs = f->xs;
  rig_time_ns_ = f->rig_time_ns;
  const bool tripped = (f->flags & bridge::kFlagWatchdogTripped) != 0;
  if (tripped) ++watchdog_periods_;
  if (tripped && !watchdog_) ++watchdog_trips_;
  watchdog_ = tripped;
  last_ = s;
  return s;
}

void UdpRig::apply(std::uint64_t k, const loop::Decision& d, const road::RoadSample&, const road::RoadSample& r1) {
  bridge::CommandFrame c;
  c.seq = k;
  c.rig_time_ns = rig_time_ns_;
  c.rig = rig_;
  c.ua = d.ua;
  c.controller = d.controller;
  c.road_valid = true;
  c.road_t = r1.t;
  c.road_xr = r1.xr;
  c.road_vr = r1.vr;
  link_.send_command(c);
}

std::string UdpRig::summary_json() const {
  const auto& n = link_.counters();
  const auto t = link_.timing();
  nlohmann::json j;
  j["rig"] = where_;
  j["received"] = n.received;
  j["accepted"] = n.accepted;
  j["crc_failed"] = n.crc_failed;
  j["malformed"] = n.malformed;
  j["duplicate"] = n.duplicate;
  j["out_of_order"] = n.out_of_order;
  j["wrong_rig"] = n.wrong_rig;
  j["rejected"] = n.rejected();
  j["rtt_p50_us"] = t.rtt_p50_ns / 1e3;
  j["rtt_p99_us"] = t.rtt_p99_ns / 1e3;
  j["rtt_max_us"] = t.rtt_max_ns / 1e3;
  j["jitter_p50_us"] = t.jitter_p50_ns / 1e3;
  j["jitter_p99_us"] = t.jitter_p99_ns / 1e3;
  j["jitter_max_us"] = t.jitter_max_ns / 1e3;
  j["watchdog_periods"] = watchdog_periods_;
  j["watchdog_trips"] = watchdog_trips_;
  return j.dump();
}

std::string UdpRig::describe() const {
  const auto& n = link_.counters();
  return fmt::format("rig link {}: {} frames accepted, {} rejected", where_, n.accepted, n.rejected());
}

}  // namespace qcar::bridge_app
