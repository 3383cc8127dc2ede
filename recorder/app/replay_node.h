#pragma once
// qcar-replay's DDS adapter: publishes the messages of an MCAP recording
// back onto DDS with their original timing (log time), scaled by `speed`, or
// as fast as possible. Each channel's schema must name a qcar type
// (qcar::msg::*) whose omgidl text in the file parses and matches the
// generated type's member list; the recorded CDR bytes are deserialized with
// the generated type support and written, so the wire bytes are the
// recorded ones.
#include <cstdint>
#include <string>
#include <vector>

#include "qcar/idl/dds.h"

namespace qcar::recorder_app {

struct ReplayOptions {
  std::string file;
  int domain = 0;
  idl::Transport transport = idl::Transport::Shm;
  idl::Timing timing = idl::Timing::Lockstep;
  std::vector<std::string> topics;  ///< empty: every recorded qcar topic
  double speed = 1.0;               ///< time scale (2 = twice as fast; --speed)
  bool as_fast_as_possible = false;
  bool loop = false;
  double start = 0;                 ///< [s] after the first message
  int wait_readers = 0;             ///< wait (up to 20 s) for this many readers per topic first
  std::string name = "replay";
};

struct ReplayResult {
  std::uint64_t messages = 0;
  std::uint64_t loops = 0;
  double wall_s = 0;
  double recorded_s = 0;  ///< log-time span replayed
  bool interrupted = false;
};

ReplayResult replay(const ReplayOptions& o);

}  // namespace qcar::recorder_app
