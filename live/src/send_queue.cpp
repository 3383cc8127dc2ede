#include "qcar/live/send_queue.h"

namespace qcar::live {

void SendQueue::drop(std::deque<Frame>& level) {
  const Frame& f = level.front();
  data_bytes_ -= f.size();
  --data_count_;
  ++dropped_[f.channel];
  ++dropped_total_;
  level.pop_front();
}

bool SendQueue::push(Frame f) {
  if (f.control) {
    if (f.is_time)
      for (auto& c : control_)
        if (c.is_time) {
          c = std::move(f);  // only the newest time matters
          return true;
        }
    if (control_.size() >= kMaxControl) {
      // A client that has not read its last 256 control frames: the oldest
      // status or time goes (serverInfo and advertise were sent long ago).
      control_.pop_front();
      ++control_dropped_;
    }
    control_.push_back(std::move(f));
    return true;
  }
  const std::size_t need = f.size();
  if (need > max_bytes_) {
    ++dropped_[f.channel];
    ++dropped_total_;
    return false;
  }
  // Make room from the least important level at or below this frame's, oldest first.
  for (auto it = levels_.begin(); data_bytes_ + need > max_bytes_ && it != levels_.end() && it->first <= f.priority;) {
    if (it->second.empty()) {
      ++it;
      continue;
    }
    drop(it->second);
  }
  if (data_bytes_ + need > max_bytes_) {  // only more important frames are queued
    ++dropped_[f.channel];
    ++dropped_total_;
    return false;
  }
  data_bytes_ += need;
  ++data_count_;
  levels_[f.priority].push_back(std::move(f));
  return true;
}

std::optional<Frame> SendQueue::pop(std::int64_t now_ns) {
  if (!control_.empty()) {
    Frame f = std::move(control_.front());
    control_.pop_front();
    return f;
  }
  for (auto it = levels_.rbegin(); it != levels_.rend(); ++it) {
    if (max_age_ns_ > 0 && now_ns > 0)
      while (!it->second.empty() && now_ns - it->second.front().queued_ns > max_age_ns_) drop(it->second);
    if (it->second.empty()) continue;
    Frame f = std::move(it->second.front());
    it->second.pop_front();
    data_bytes_ -= f.size();
    --data_count_;
    return f;
  }
  return std::nullopt;
}

void SendQueue::clear_messages() {
  levels_.clear();
  data_bytes_ = 0;
  data_count_ = 0;
}

}  // namespace qcar::live
