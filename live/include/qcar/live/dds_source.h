#pragma once
// qcar-live's DDS side: one participant with a best-effort reader per qcar
// topic (profile qcar.live.r of qcar_profiles.xml), polled every few
// milliseconds; each sample is serialized back to its CDR bytes with the
// generated type support (encapsulation + body: what the writer sent, since
// qcar's types serialize deterministically) and handed to the Server.
//
// Best effort and volatile on purpose: a reliable writer never waits for
// this reader's acknowledgements (it is not in lockstep's acknowledgement
// set) and keeps no sample for it, so however slow qcar-live or its clients
// are, the loop does not see it; and the one profile matches every writer
// of every timing set, so qcar-live joins any run. What this reader misses (its
// history overwritten while the poll thread was held off, a sample the
// transport dropped) is counted from gaps in each writer's RTPS sequence
// numbers and reported to the clients as "lost before qcar-live".
//
// Decimation (`--rate TOPIC=HZ`): at most HZ samples a second of that topic
// are forwarded, by the samples' source timestamps (wall clock); the rest
// are skipped before any client queue (counted as decimated, not as lost).
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "qcar/idl/dds.h"
#include "qcar/live/server.h"

namespace qcar::live {

/// The IDL text of idl/qcar.idl (embedded at build time): every channel's omgidl schema.
const char* qcar_idl_text();

/// The default send-queue priority of a topic: qcar/status 2, qcar/progress 1, the data topics 0.
int default_priority(const std::string& topic);

/// One channel per topic (ids from 1 in the order given), omgidl schema and
/// cdr encoding; `priority` overrides default_priority. Throws
/// std::invalid_argument naming an unknown topic (and the known ones).
std::vector<Channel> make_channels(const std::vector<std::string>& topics, const std::map<std::string, int>& priority);

struct SourceOptions {
  int domain = 0;
  idl::Transport transport = idl::Transport::Shm;
  std::string name = "live";
  std::string profile = "qcar.live.r";     ///< the data_reader profile of every topic
  std::map<std::string, double> rate_hz;   ///< per-topic decimation (absent: every sample)
  int poll_ms = 5;                         ///< how often the readers are drained
};

struct SourceTopicStats {
  std::string topic;
  std::uint64_t received = 0;   ///< samples taken from the reader
  std::uint64_t forwarded = 0;  ///< handed to the server (while a client was subscribed)
  std::uint64_t decimated = 0;  ///< skipped by --rate
  std::uint64_t lost = 0;       ///< gaps in the writers' RTPS sequence numbers + DDS sample-lost
  /// Written before this reader matched the writer (the first sample from a
  /// writer had RTPS sequence number n > 1: n - 1). Fast DDS 2.9 replays no
  /// history to a best-effort reader, so a reader that matches after a
  /// lockstep run's first write misses those periods.
  std::uint64_t unmatched = 0;
};

class DdsSource {
 public:
  /// Readers for every channel of `server` (their topics are registry topics).
  DdsSource(SourceOptions o, Server& server);
  ~DdsSource();
  DdsSource(const DdsSource&) = delete;
  DdsSource& operator=(const DdsSource&) = delete;
  /// Drains the readers every poll_ms until `keep_going` returns false or idl::g_stop.
  void run(const std::function<bool()>& keep_going);
  std::vector<SourceTopicStats> stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace qcar::live
