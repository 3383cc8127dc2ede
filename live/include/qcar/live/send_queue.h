#pragma once
// One client's bounded send queue (qcar-live): what the server has for a
// client and the client has not taken yet.
//
// Frames come in priority levels (0 = lowest); the queue sends the highest
// level first, oldest first within a level. Message frames count against a
// byte bound; when a new frame does not fit, the oldest frames of the lowest
// level at or below the new frame's level are dropped to make room, and if
// that is not enough (the queue holds only more important frames) the new
// frame is dropped. So a client that cannot keep up loses the 1 kHz
// measurements first and still gets qcar/status. Every dropped frame is
// counted against its channel.
//
// A message frame that has waited longer than the queue's max age when its
// turn comes is dropped too (counted the same way): a client that keeps up
// on average but reads in bursts, or one a little too slow, sees the run as
// it is now, not seconds behind it.
//
// Control frames (serverInfo, advertise, status, time) are a level above
// every message and never count against the bound: they are few, a status is
// at most one a second, and a new time frame replaces the one still waiting.
// They are capped all the same (kMaxControl) so that a client that never
// reads cannot grow the queue without end.
//
// Not thread-safe: the server holds the client's lock around every call.
#include <cstddef>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace qcar::live {

using Bytes = std::vector<std::uint8_t>;

struct Frame {
  bool binary = true;
  bool control = false;        ///< serverInfo, advertise, status, time: not bounded, never dropped for data
  bool is_time = false;        ///< a time frame (replaced by a newer one while queued)
  std::uint32_t channel = 0;   ///< the channel of a message frame (drop counting)
  int priority = 0;            ///< message frames: higher is sent first and dropped last
  std::int64_t queued_ns = 0;  ///< when it was queued (steady clock), for the max age
  std::string head;            ///< header bytes (binary frames) or the whole text (text frames)
  std::shared_ptr<const Bytes> payload;  ///< shared by every client's copy of one sample
  std::size_t size() const { return head.size() + (payload ? payload->size() : 0); }
};

class SendQueue {
 public:
  static constexpr std::size_t kMaxControl = 256;

  /// max_age_ns <= 0: frames never age out.
  explicit SendQueue(std::size_t max_bytes, std::int64_t max_age_ns = 0) : max_bytes_(max_bytes), max_age_ns_(max_age_ns) {}

  /// Queues `f`; returns false when `f` itself was dropped.
  bool push(Frame f);
  /// The next frame to send (control first, then by priority), or nothing;
  /// message frames queued before now_ns - max age are dropped on the way.
  std::optional<Frame> pop(std::int64_t now_ns = 0);
  /// Drops every queued message frame (not counted: the client is going).
  void clear_messages();

  bool empty() const { return control_.empty() && data_bytes_ == 0 && data_count_ == 0; }
  std::size_t bytes() const { return data_bytes_; }
  std::size_t max_bytes() const { return max_bytes_; }
  std::size_t messages() const { return data_count_; }
  /// Message frames dropped per channel since the queue was made.
  const std::map<std::uint32_t, std::uint64_t>& dropped() const { return dropped_; }
  std::uint64_t dropped_total() const { return dropped_total_; }
  std::uint64_t control_dropped() const { return control_dropped_; }

 private:
  void drop(std::deque<Frame>& level);
  std::size_t max_bytes_;
  std::int64_t max_age_ns_;
  std::deque<Frame> control_;
  std::map<int, std::deque<Frame>> levels_;  // by priority
  std::size_t data_bytes_ = 0, data_count_ = 0;
  std::map<std::uint32_t, std::uint64_t> dropped_;
  std::uint64_t dropped_total_ = 0, control_dropped_ = 0;
};

}  // namespace qcar::live
