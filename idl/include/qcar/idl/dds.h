#pragma once
// A thin layer over Fast DDS 2.9 (the fastrtps v2 DDS API) for qcar's processes.
//
//  * The XML profile file is the only place QoS is defined: participants,
//    readers and writers are created from profile names. The one value set
//    in code is the command writer's ownership strength (it is per process).
//  * Every Fast DDS result is checked: create_* returning nullptr,
//    ReturnCode_t != RETCODE_OK, write() returning false all throw DdsError
//    naming the entity, the topic and the profile.
//  * RAII: a Participant deletes everything it created, in order.
//
// Topic types are the fastddsgen-generated qcar::msg types (qcar.idl); the
// generated headers are in the build tree and included as "qcar.h" /
// "qcarPubSubTypes.h".

#include <algorithm>
#include <atomic>
#include <chrono>
#include <functional>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include "qcar.h"
#include "qcarPubSubTypes.h"

namespace qcar::idl {

class DdsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Topic names (one per type; see docs/dds.md).
namespace topic {
inline constexpr const char* road = "qcar/road";
inline constexpr const char* measurement = "qcar/measurement";
inline constexpr const char* command = "qcar/command";
inline constexpr const char* state = "qcar/state";
inline constexpr const char* status = "qcar/status";
inline constexpr const char* progress = "qcar/progress";
inline constexpr const char* ping = "qcar/bench/ping";
inline constexpr const char* pong = "qcar/bench/pong";
}  // namespace topic

/// The control rate the profile file's deadline and lifespan values are
/// written for (1 ms periods); see Participant::writer's time_scale.
inline constexpr double kProfileControlRate = 1000.0;

enum class Transport { Shm, Udp, DataSharing };
Transport transport_from_string(const std::string& s);  ///< shm|udp|datasharing, throws std::invalid_argument
std::string to_string(Transport t);

/// Timing mode of a run: selects the endpoint profile set.
enum class Timing { Lockstep, Realtime, RealtimeReliable };
/// lockstep|realtime|realtime_reliable (the --qos / --timing values), throws std::invalid_argument
Timing timing_from_string(const std::string& s);
std::string profile_set(Timing t);  ///< "lockstep" | "realtime" | "realtime_reliable"

/// The profile file to load: `flag` if not empty, else $QCAR_PROFILES, else
/// <dir of executable>/../share/qcar/qcar_profiles.xml, else the build tree's
/// copy. Throws DdsError listing what was tried when none exists.
std::string find_profiles_file(const std::string& flag);

/// Loads the XML profile file (once per process; a second call with the
/// same path is a no-op). Throws DdsError naming the file.
void load_profiles(const std::string& path);

/// Endpoint profile name: "<set>.<topic>.<w|r>[.ds]".
std::string endpoint_profile(const std::string& set, const std::string& topic_key, bool writer,
                             Transport transport);

/// Nanoseconds of CLOCK_REALTIME (the clock of Fast DDS source timestamps).
std::int64_t realtime_ns();
/// A SampleInfo's source timestamp in ns.
std::int64_t source_ns(const eprosima::fastdds::dds::SampleInfo& info);
/// A SampleInfo's reception timestamp in ns.
std::int64_t reception_ns(const eprosima::fastdds::dds::SampleInfo& info);

class Participant;

void yield_cpu();  ///< sched_yield()

/// Calls `try_take` (which takes what has arrived and says whether it got
/// what it waits for) until it returns true (true) or `spin` has passed
/// (false), with sched_yield() between calls. A thread blocked in
/// Reader::wait is woken by Fast DDS's receive thread: one more scheduler
/// hand-over, tens of microseconds on a loaded 2-core machine, on every
/// sample. Polling takes the sample as soon as the receive thread stores it;
/// sched_yield() leaves the core to any other runnable thread (the receive
/// threads among them), and the bound keeps an idle process from burning a
/// core: the caller blocks in Reader::wait after it. (It polls with take():
/// DataReader::get_unread_count() of Fast DDS 2.9 trips an assertion on an
/// EXCLUSIVE-ownership reader.)
template <class F>
bool spin_take(F&& try_take, std::chrono::microseconds spin) {
  const auto until = std::chrono::steady_clock::now() + spin;
  for (;;) {
    if (try_take()) return true;
    if (std::chrono::steady_clock::now() >= until) return false;
    yield_cpu();
  }
}

/// A typed writer created by Participant::writer.
template <class T>
class Writer {
 public:
  Writer() = default;
  Writer(eprosima::fastdds::dds::DataWriter* w, std::string topic) : w_(w), topic_(std::move(topic)) {}

  /// Throws DdsError if Fast DDS refuses the sample (write() == false).
  void write(const T& sample) {
    if (!try_write(sample)) throw DdsError("DataWriter::write() failed on topic " + topic_);
  }
  /// write(), false if Fast DDS refuses the sample (a reliable history full
  /// for max_blocking_time).
  bool try_write(const T& sample) { return w_->write(const_cast<T*>(&sample)); }
  /// Number of matched readers.
  int matched() const;
  /// Waits until at least n readers are matched; false on timeout.
  bool wait_matched(int n, std::chrono::milliseconds timeout) const;
  eprosima::fastdds::dds::DataWriter* get() const { return w_; }
  const std::string& topic() const { return topic_; }

 private:
  eprosima::fastdds::dds::DataWriter* w_ = nullptr;
  std::string topic_;
};

/// A typed reader created by Participant::reader.
template <class T>
class Reader {
 public:
  Reader() = default;
  Reader(eprosima::fastdds::dds::DataReader* r, std::string topic) : r_(r), topic_(std::move(topic)) {}

  /// Takes the next valid sample (skipping disposals); false when none is left.
  bool take(T& sample, eprosima::fastdds::dds::SampleInfo* info_out = nullptr) {
    eprosima::fastdds::dds::SampleInfo info;
    for (;;) {
      const auto rc = r_->take_next_sample(&sample, &info);
      if (rc == eprosima::fastrtps::types::ReturnCode_t::RETCODE_NO_DATA) return false;
      if (rc != eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK)
        throw DdsError("DataReader::take_next_sample() failed on topic " + topic_ + " (code " +
                       std::to_string(rc()) + ")");
      if (info.valid_data) {
        if (info_out) *info_out = info;
        return true;
      }
    }
  }
  /// Blocks until unread data is available or the timeout passes.
  bool wait(std::chrono::microseconds timeout) {
    const auto s = std::chrono::duration_cast<std::chrono::seconds>(timeout);
    const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(timeout - s);
    return r_->wait_for_unread_message(
        eprosima::fastrtps::Duration_t(static_cast<std::int32_t>(s.count()), static_cast<std::uint32_t>(ns.count())));
  }
  /// Installs `listener` for data_available only (nullptr removes it). Its
  /// on_data_available runs in Fast DDS's receive thread: it must not block
  /// on anything that thread has to deliver (see docs/dds.md).
  void listen(eprosima::fastdds::dds::DataReaderListener* listener);
  /// Number of matched writers.
  int matched() const;
  /// Number of matched writers whose liveliness is currently asserted.
  int alive_writers() const;
  /// Cumulative requested-deadline misses reported by Fast DDS.
  int deadline_misses() const;
  bool wait_matched(int n, std::chrono::milliseconds timeout) const;
  eprosima::fastdds::dds::DataReader* get() const { return r_; }
  const std::string& topic() const { return topic_; }

 private:
  eprosima::fastdds::dds::DataReader* r_ = nullptr;
  std::string topic_;
};

/// One DomainParticipant with one publisher and one subscriber; owns every
/// topic, writer and reader it creates.
class Participant {
 public:
  /// profile: "qcar.participant.<shm|udp|datasharing>" (see participant_profile()).
  Participant(int domain, Transport transport, const std::string& name);
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  Transport transport() const { return transport_; }

  /// Registers the type T (once) and creates or finds the topic.
  template <class PubSubType>
  eprosima::fastdds::dds::Topic* topic(const std::string& name) {
    return topic_impl(name, eprosima::fastdds::dds::TypeSupport(new PubSubType()));
  }

  /// Writer from profile `profile` (full name). `strength`, if given, sets the
  /// ownership strength (the only QoS set in code; see the header comment).
  /// `time_scale`, if given, multiplies the profile's deadline period and
  /// lifespan: the file states them for the default 1 kHz control period,
  /// and they follow --rate (time_scale = 1000 Hz / rate).
  template <class T, class PubSubType>
  Writer<T> writer(const std::string& topic_name, const std::string& profile,
                   std::optional<std::uint32_t> strength = {}, std::optional<double> time_scale = {}) {
    auto* t = topic<PubSubType>(topic_name);
    return Writer<T>(writer_impl(t, profile, strength, time_scale), topic_name);
  }
  template <class T, class PubSubType>
  Reader<T> reader(const std::string& topic_name, const std::string& profile,
                   std::optional<double> time_scale = {}) {
    auto* t = topic<PubSubType>(topic_name);
    return Reader<T>(reader_impl(t, profile, time_scale), topic_name);
  }

  eprosima::fastdds::dds::DomainParticipant* get() const { return participant_; }

  /// The QoS of data writer profile `profile` (DdsError naming it if the
  /// loaded profiles have none; `what_for` completes that message).
  eprosima::fastdds::dds::DataWriterQos writer_qos(const std::string& profile, const std::string& what_for = {}) const;

 private:
  eprosima::fastdds::dds::Topic* topic_impl(const std::string& name, eprosima::fastdds::dds::TypeSupport type);
  eprosima::fastdds::dds::DataWriter* writer_impl(eprosima::fastdds::dds::Topic* t, const std::string& profile,
                                                  std::optional<std::uint32_t> strength,
                                                  std::optional<double> time_scale);
  eprosima::fastdds::dds::DataReader* reader_impl(eprosima::fastdds::dds::Topic* t, const std::string& profile,
                                                  std::optional<double> time_scale);

  Transport transport_;
  std::string name_;
  eprosima::fastdds::dds::DomainParticipant* participant_ = nullptr;
  eprosima::fastdds::dds::Publisher* publisher_ = nullptr;
  eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;
  std::vector<eprosima::fastdds::dds::Topic*> topics_;
  std::vector<eprosima::fastdds::dds::DataWriter*> writers_;
  std::vector<eprosima::fastdds::dds::DataReader*> readers_;
};

std::string participant_profile(Transport t);

/// A bound on the middleware's teardown. Fast DDS 2.9 now and then does not
/// return from deleting a participant, or from its own static destructors
/// at exit (seen about once in 50 runs: the process had written everything
/// and printed its summary, and hung there). Armed while a Participant is
/// deleted and once a node's work is done: if the deadline passes, the
/// process says so on stderr and ends with `exit_code` (_exit: its files
/// are complete and closed by then). Disarmed when a deletion returns.
void arm_teardown_deadline(std::chrono::milliseconds after, int exit_code);
void disarm_teardown_deadline();

/// The process has begun its work (a plant past its first period, a road
/// whose samples the plant consumes, a controller that answered, a recorder
/// that recorded): from then on nothing may restart it (qcar::security's
/// stalled-handshake watchdog restarts only a process that has not).
void note_run_started();
bool run_started();

/// The participant listener every Participant has: it logs, on stderr, a
/// remote participant whose lease expired (DROPPED: the process died or
/// stalled, or the network lost it; a participant that leaves properly is
/// not logged), and notes every remote participant that goes or comes back
/// (qcar/idl/plant_end.h: the processes serving a plant end when it goes).
class DiscoveryLog : public eprosima::fastdds::dds::DomainParticipantListener {
 public:
  void on_participant_discovery(eprosima::fastdds::dds::DomainParticipant* participant,
                                eprosima::fastrtps::rtps::ParticipantDiscoveryInfo&& info) override;
  /// Participants dropped on lease expiry, by every Participant of this process.
  static std::uint64_t dropped();
};

/// What every Participant created afterwards gets besides its profile: extra
/// properties (qcar::security's nine dds.sec.* entries, per process because
/// they name the process's own files) and a listener for participant events
/// (authentication; StatusMask::none(), so no entity status is routed to it).
struct ParticipantExtras {
  std::vector<std::pair<std::string, std::string>> properties;
  /// nullptr: a DiscoveryLog (security's authentication log is one too).
  eprosima::fastdds::dds::DomainParticipantListener* listener = nullptr;
};
void set_participant_extras(ParticipantExtras extras);
const ParticipantExtras& participant_extras();

// Non-template parts of Writer/Reader (status queries), explicit for the qcar types.
int writer_matched(eprosima::fastdds::dds::DataWriter* w, const std::string& topic);
int reader_matched(eprosima::fastdds::dds::DataReader* r, const std::string& topic);
int reader_alive_writers(eprosima::fastdds::dds::DataReader* r, const std::string& topic);
int reader_deadline_misses(eprosima::fastdds::dds::DataReader* r, const std::string& topic);
void reader_set_listener(eprosima::fastdds::dds::DataReader* r, eprosima::fastdds::dds::DataReaderListener* l,
                         const std::string& topic);
/// Polls pred every 10 ms until true (true), the timeout or a stop request (false).
bool wait_until(const std::function<bool()>& pred, std::chrono::milliseconds timeout);

template <class T>
int Writer<T>::matched() const { return writer_matched(w_, topic_); }
template <class T>
bool Writer<T>::wait_matched(int n, std::chrono::milliseconds timeout) const {
  return wait_until([&] { return matched() >= n; }, timeout);
}
template <class T>
int Reader<T>::matched() const { return reader_matched(r_, topic_); }
template <class T>
int Reader<T>::alive_writers() const { return reader_alive_writers(r_, topic_); }
template <class T>
int Reader<T>::deadline_misses() const { return reader_deadline_misses(r_, topic_); }
template <class T>
void Reader<T>::listen(eprosima::fastdds::dds::DataReaderListener* listener) {
  reader_set_listener(r_, listener, topic_);
}
template <class T>
bool Reader<T>::wait_matched(int n, std::chrono::milliseconds timeout) const {
  return wait_until([&] { return matched() >= n; }, timeout);
}

/// Removes a reader's listener so that none of its callbacks runs after this
/// returns: `stopping` is set under `mu`, which every callback holds while it
/// works (one under way ends first; one that starts later sees `stopping`
/// and returns at once), then the listener is removed. `listening` says
/// whether one is installed (the caller's thread only).
template <class T, class Flag>
void stop_listening(Reader<T>& reader, std::mutex& mu, Flag& stopping, bool& listening) {
  if (!listening) return;
  {
    std::lock_guard<std::mutex> lock(mu);
    stopping = true;
  }
  reader.listen(nullptr);
  listening = false;
}

/// Process-wide stop flag set by SIGINT/SIGTERM (install_stop_handlers()).
extern std::atomic<bool> g_stop;
void install_stop_handlers();

/// A private domain id for tests and `qcar run`, in 1..200: from
/// 1 + (pid + offset) % 200 on, the first domain that no other live process
/// has reserved and where none holds a shared-memory port; the dead files of
/// the chosen domain are removed (qcar/idl/shm.h). The domain stays reserved
/// for this process's lifetime (an flock()ed file under /tmp/qcar-domains):
/// a run over UDP leaves no shared-memory files, and two parallel tests on
/// one domain over UDP would discover each other's processes by multicast (a
/// lockstep plant matching another test's controllers stalls). Each call
/// reserves another domain.
int private_domain(int offset = 0);

}  // namespace qcar::idl
