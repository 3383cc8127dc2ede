#pragma once
// qcar-recorder's DDS adapter: subscribes to the qcar topics with the same
// reader profiles as their consumers, re-serializes each sample with its
// generated type support (the CDR bytes of the wire: encapsulation + body;
// qcar's plain types serialize deterministically) and writes them to MCAP
// through qcar::recorder::mcap::Writer. Losses are counted per topic from
// gaps in each writer's RTPS sequence numbers and from DDS's sample-lost
// status (payload seq repeats and skips per rig are counted apart), and written
// into the file's metadata ("qcar.recorder" record) when it closes.
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "qcar/idl/dds.h"
#include "qcar/recorder/mcap.h"

namespace qcar::recorder_app {

/// The line qcar-recorder prints on stderr once every reader exists and the
/// file is open (what `qcar run` waits for before starting the writers).
inline constexpr const char* kReadyLine = "qcar-recorder: ready:";

/// The IDL text of idl/qcar.idl (embedded at build time).
const char* qcar_idl_text();

struct RecorderOptions {
  int domain = 0;
  idl::Transport transport = idl::Transport::Shm;
  idl::Timing timing = idl::Timing::Lockstep;
  std::vector<std::string> topics;      ///< empty: every qcar topic
  std::string out;                      ///< FILE.mcap
  recorder::mcap::WriterOptions writer; ///< chunk duration, sync, compression
  double duration = -1;                 ///< [s]; < 0: until SIGINT/SIGTERM
  std::string name = "recorder";
  std::int32_t history_depth = 8192;    ///< reader history per instance (>= 0.8 s at 10 kHz)
  int batch_us = 0;                     ///< after a wake-up, wait this long before draining (fewer wake-ups)
  int take_max = 0;                     ///< samples taken per topic per wake-up (0: all it holds)
  std::map<std::string, std::string> provenance;  ///< written as the "qcar.provenance" metadata record (if any)
  /// End 0.5 s after the plant's run is over (its status says FINISHED or
  /// FAILED, or its participant is gone: qcar/idl/plant_end.h; needs
  /// qcar/status among the topics). false: --stay (until --duration or a signal).
  bool exit_when_plant_ends = true;
  /// [s] a plant dropped on its lease may take to come back. Longer than the
  /// road's and the controllers' (0.5 s): what a recorder that ends too soon
  /// loses is the rest of the recording (its own link down for 1 s ended it,
  /// 1248 of 2001 periods lost, in HostsLockstep.LinkDownOneSecond...).
  double dead_after = 5.0;
};

struct TopicCounters {
  std::string topic;
  std::uint64_t messages = 0;
  std::uint64_t seq_gaps = 0;       ///< samples lost: gaps in a writer's RTPS sequence numbers
  std::uint64_t seq_backwards = 0;  ///< payload seq not after the previous one of its rig (sent again)
  std::uint64_t seq_skips = 0;      ///< payload seq jumping ahead (the writer skipped, e.g. an unanswered period)
  std::uint64_t dds_lost = 0;       ///< DDS sample-lost status total
  /// Joined late: samples each writer wrote before the first one this
  /// recorder got (RTPS sequence numbers 1.. below it), which the writer no
  /// longer held when the recorder matched it - not a loss on the way.
  std::uint64_t before_join = 0;
  /// The first period (payload seq) recorded of any rig; periods before it
  /// were not recorded (none: the recorder saw period 0 or the topic has no periods).
  std::optional<std::uint64_t> first_period;
  double max_lag_s = 0;             ///< log_time - publish_time
  double mean_lag_s = 0;
};

struct RecorderResult {
  std::vector<TopicCounters> topics;
  std::uint64_t messages = 0;
  std::uint64_t bytes = 0;
  double wall_s = 0;
  bool interrupted = false;
  std::string plant_end;  ///< why the recording ended with the plant's run (empty: it did not)
};

class RecorderNode {
 public:
  explicit RecorderNode(RecorderOptions o);
  ~RecorderNode();
  RecorderNode(const RecorderNode&) = delete;
  RecorderNode& operator=(const RecorderNode&) = delete;
  /// Records until the duration passes or g_stop; closes the file properly.
  RecorderResult run();

 private:
  struct Impl;
  Impl* impl_;
};

/// Every qcar topic the recorder knows: "qcar/road", ... (for --topics; the
/// topic registry, qcar/idl/topics.h).
std::vector<std::string> known_topics();

}  // namespace qcar::recorder_app
