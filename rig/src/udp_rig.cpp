// A rig behind the UDP rig link as the rig node's backend (see udp_rig.h).
#include "qcar/rig/udp_rig.h"

#include <cmath>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "qcar/convert/convert.h"

namespace qcar::rig {

UdpRig::UdpRig(const std::string& rig_host_port, std::uint64_t rig, double control_rate)
    : link_(rig_host_port, rig, static_cast<std::uint32_t>(std::llround(1e6 / control_rate))),
      rig_(rig),
      where_(rig_host_port) {}

std::optional<loop::Sample> UdpRig::wait_sample(std::chrono::microseconds timeout) {
  const auto f = link_.wait_measurement(timeout);
  if (!f) return std::nullopt;
  const loop::Sample s = convert::from_frame(*f);
  rig_time_ns_ = f->rig_time_ns;
  const bool tripped = (f->flags & bridge::kFlagWatchdogTripped) != 0;
  if (tripped) ++watchdog_periods_;
  if (tripped && !watchdog_) ++watchdog_trips_;
  watchdog_ = tripped;
  last_ = s;
  return s;
}

void UdpRig::apply(std::uint64_t k, const loop::Decision& d, const road::RoadSample&, const road::RoadSample& r1) {
  link_.send_command(convert::to_command_frame(k, rig_, rig_time_ns_, d, r1));
}

std::string UdpRig::summary_json() const {
  const auto& n = link_.counters();
  const auto t = link_.timing();
  nlohmann::json j;
  j["rig"] = where_;
  j.update(convert::to_json(n));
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

}  // namespace qcar::rig
