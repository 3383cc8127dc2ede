// The sequence rule ("accept only seq > last accepted") and the rig-side
// watchdog (docs/rig-link.md, "Sequence rules" and "Watchdog").
#include <cstdint>
#include <stdexcept>

#include "qcar/bridge/rig_link.h"

namespace qcar::bridge {

SeqVerdict SequenceFilter::check(std::uint64_t seq) const {
  if (!any_ || seq > last_) return SeqVerdict::Accept;
  return seq == last_ ? SeqVerdict::Duplicate : SeqVerdict::OutOfOrder;
}

SeqVerdict SequenceFilter::take(std::uint64_t seq) {
  const SeqVerdict v = check(seq);
  if (v == SeqVerdict::Accept) {
    any_ = true;
    last_ = seq;
  }
  return v;
}

Watchdog::Watchdog(std::uint32_t periods) : periods_(periods) {
  if (periods == 0) throw std::invalid_argument("rig-link watchdog: periods must be at least 1");
}

bool Watchdog::update(bool valid_command) {
  if (valid_command) {
    missing_ = 0;
    if (tripped_) {
      tripped_ = false;
      ++recoveries_;
    }
  } else {
    if (missing_ != UINT32_MAX) ++missing_;
    if (!tripped_ && missing_ >= periods_) {
      tripped_ = true;
      ++trips_;
    }
  }
  return tripped_;
}
bool Watchdog::tripped() const { return tripped_; }
std::uint64_t Watchdog::trips() const { return trips_; }
std::uint64_t Watchdog::recoveries() const { return recoveries_; }
std::uint32_t Watchdog::periods() const { return periods_; }
std::uint32_t Watchdog::missing() const { return missing_; }

}  // namespace qcar::bridge
