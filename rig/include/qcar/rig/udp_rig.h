#pragma once
// The rig node's second backend: a rig behind the UDP rig link
// (docs/rig-link.md). The rig is the master clock - its measurement frames
// pace the loop (a PushingBackend) - and each decided period goes back as a
// command frame answering the rig's sequence number, with the road sample
// k+1 for a rig whose base actuator follows qcar's road.
#include <string>

#include "qcar/bridge/rig_link.h"
#include "qcar/rig/rig_node.h"

namespace qcar::rig {

class UdpRig final : public rig::PushingBackend {
 public:
  UdpRig(const std::string& rig_host_port, std::uint64_t rig, double control_rate);
  void reset(const road::RoadSample&) override {}  // a real rig is where it is
  std::optional<loop::Sample> wait_sample(std::chrono::microseconds timeout) override;
  void apply(std::uint64_t k, const loop::Decision& d, const road::RoadSample& r0, const road::RoadSample& r1) override;
  bool rig_fallback() const override { return watchdog_; }
  std::string summary_json() const override;
  std::string describe() const override;
  const bridge::PcLink& link() const { return link_; }

 private:
  bridge::PcLink link_;
  std::uint64_t rig_;
  std::string where_;
  std::int64_t rig_time_ns_ = 0;  ///< of the measurement being answered
  bool watchdog_ = false;         ///< the rig says its watchdog has the valve at null
  std::uint64_t watchdog_periods_ = 0, watchdog_trips_ = 0;
};

}  // namespace qcar::rig
