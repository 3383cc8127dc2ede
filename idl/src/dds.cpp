// The DDS helper layer: profiles, participants, checked entity creation.
#include "qcar/idl/dds.h"
#include "qcar/idl/plant_end.h"
#include "qcar/idl/shm.h"

#include <fcntl.h>
#include <sched.h>
#include <sys/file.h>
#include <unistd.h>

#include <csignal>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/log/Log.hpp>
#include <fastdds/rtps/participant/ParticipantDiscoveryInfo.h>
#include <fastdds/dds/core/status/LivelinessChangedStatus.hpp>
#include <fastdds/dds/core/status/DeadlineMissedStatus.hpp>
#include <fastdds/dds/core/status/PublicationMatchedStatus.hpp>
#include <fastdds/dds/core/status/StatusMask.hpp>
#include <fastdds/dds/core/status/SubscriptionMatchedStatus.hpp>

namespace qcar::idl {

namespace dds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

std::atomic<bool> g_stop{false};

namespace {

void check(ReturnCode_t rc, const std::string& what) {
  if (rc != ReturnCode_t::RETCODE_OK)
    throw DdsError(what + " failed (Fast DDS return code " + std::to_string(rc()) + ")");
}

std::string exe_dir() {
  std::error_code ec;
  auto p = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::string{} : p.parent_path().string();
}

void on_stop_signal(int) { g_stop.store(true); }

}  // namespace

Transport transport_from_string(const std::string& s) {
  if (s == "shm") return Transport::Shm;
  if (s == "udp") return Transport::Udp;
  if (s == "datasharing") return Transport::DataSharing;
  throw std::invalid_argument("unknown transport '" + s + "' (expected shm, udp or datasharing)");
}

Timing timing_from_string(const std::string& s) {
  if (s == "lockstep") return Timing::Lockstep;
  if (s == "realtime") return Timing::Realtime;
  if (s == "realtime_reliable") return Timing::RealtimeReliable;
  throw std::invalid_argument("unknown QoS set '" + s + "' (expected lockstep, realtime or realtime_reliable)");
}

std::string to_string(Transport t) {
  switch (t) {
    case Transport::Shm: return "shm";
    case Transport::Udp: return "udp";
    case Transport::DataSharing: return "datasharing";
  }
  return "?";
}

std::string profile_set(Timing t) {
  switch (t) {
    case Timing::Lockstep: return "lockstep";
    case Timing::Realtime: return "realtime";
    case Timing::RealtimeReliable: return "realtime_reliable";
  }
  return "?";
}

namespace {
ParticipantExtras& extras_storage() {
  static ParticipantExtras e;
  return e;
}
}  // namespace
void set_participant_extras(ParticipantExtras extras) { extras_storage() = std::move(extras); }
const ParticipantExtras& participant_extras() { return extras_storage(); }

namespace {
/// What Fast DDS 2.9 cannot do with DDS Security, refused before it fails obscurely.
void check_secured(const dds::DomainParticipantQos& q, Transport t, const std::string& name) {
  using eprosima::fastrtps::rtps::DiscoveryProtocol_t;
  if (t == Transport::DataSharing)
    throw DdsError("Participant '" + name +
                   "': data-sharing delivery cannot be secured (Fast DDS 2.9 fails the writes); use --transport shm "
                   "or udp with --secure");
  const auto dp = q.wire_protocol().builtin.discovery_config.discoveryProtocol;
  if (dp == DiscoveryProtocol_t::CLIENT || dp == DiscoveryProtocol_t::SERVER || dp == DiscoveryProtocol_t::BACKUP ||
      dp == DiscoveryProtocol_t::SUPER_CLIENT)
    throw DdsError("Participant '" + name +
                   "': Fast DDS 2.9's Discovery Server has no security; a secured run without multicast uses "
                   "initial peers (docs/security.md)");
}
}  // namespace

std::string participant_profile(Transport t) { return "qcar.participant." + to_string(t); }

std::string endpoint_profile(const std::string& set, const std::string& topic_key, bool writer, Transport transport) {
  std::string p = set + "." + topic_key + (writer ? ".w" : ".r");
  if (transport == Transport::DataSharing) p += ".ds";
  return p;
}

std::string find_profiles_file(const std::string& flag) {
  namespace fs = std::filesystem;
  if (!flag.empty()) {
    if (!fs::exists(flag)) throw DdsError("profiles file '" + flag + "' (from --profiles) does not exist");
    return flag;
  }
  if (const char* env = std::getenv("QCAR_PROFILES"); env && *env) {
    if (!fs::exists(env)) throw DdsError(std::string("profiles file '") + env + "' (from $QCAR_PROFILES) does not exist");
    return env;
  }
  std::vector<std::string> tried;
  const std::string dir = exe_dir();
  if (!dir.empty()) {
    tried.push_back(dir + "/../share/qcar/qcar_profiles.xml");
    tried.push_back(dir + "/qcar_profiles.xml");
  }
#ifdef QCAR_DATA_DIR
  tried.push_back(std::string(QCAR_DATA_DIR) + "/qcar_profiles.xml");
#endif
  for (const auto& p : tried)
    if (fs::exists(p)) return fs::weakly_canonical(p).string();
  std::string msg = "no QoS profiles file found (give --profiles FILE or set QCAR_PROFILES); tried:";
  for (const auto& p : tried) msg += " " + p;
  throw DdsError(msg);
}

namespace {
/// QCAR_DDS_LOG=error|warning|info: Fast DDS's own log on stdout at that
/// verbosity (default error; Debian's build has the info level compiled out).
void apply_dds_log_env() {
  const char* v = std::getenv("QCAR_DDS_LOG");
  if (!v || !*v) return;
  using eprosima::fastdds::dds::Log;
  const std::string s(v);
  if (s == "error") Log::SetVerbosity(Log::Error);
  else if (s == "warning") Log::SetVerbosity(Log::Warning);
  else if (s == "info") Log::SetVerbosity(Log::Info);
  else throw DdsError("QCAR_DDS_LOG='" + s + "': expected error, warning or info");
}
}  // namespace

void load_profiles(const std::string& path) {
  static std::mutex m;
  static std::set<std::string> loaded;
  std::lock_guard<std::mutex> lock(m);
  if (loaded.empty()) apply_dds_log_env();
  if (loaded.count(path)) return;
  check(dds::DomainParticipantFactory::get_instance()->load_XML_profiles_file(path),
        "load_profiles(): loading QoS profiles file '" + path + "'");
  loaded.insert(path);
}

std::int64_t realtime_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

std::int64_t source_ns(const dds::SampleInfo& info) {
  return static_cast<std::int64_t>(info.source_timestamp.seconds()) * 1000000000LL +
         static_cast<std::int64_t>(info.source_timestamp.nanosec());
}

std::int64_t reception_ns(const dds::SampleInfo& info) {
  return static_cast<std::int64_t>(info.reception_timestamp.seconds()) * 1000000000LL +
         static_cast<std::int64_t>(info.reception_timestamp.nanosec());
}

namespace {
std::atomic<std::uint64_t> g_dropped{0};
std::atomic<std::int64_t> g_teardown_deadline_ns{0};  // steady clock; 0: none
std::atomic<int> g_teardown_code{0};

std::int64_t steady_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}
}  // namespace

void arm_teardown_deadline(std::chrono::milliseconds after, int exit_code) {
  static std::once_flag started;
  std::call_once(started, [] {
    std::thread([] {
      for (;;) {
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
        const std::int64_t d = g_teardown_deadline_ns.load();
        if (d != 0 && steady_ns() > d) {
          std::fprintf(stderr, "qcar: warning: the DDS teardown did not finish in time (Fast DDS); exiting with %d\n",
                       g_teardown_code.load());
          std::fflush(nullptr);
          _exit(g_teardown_code.load());
        }
      }
    }).detach();
  });
  g_teardown_code = exit_code;
  g_teardown_deadline_ns = steady_ns() + std::chrono::duration_cast<std::chrono::nanoseconds>(after).count();
}

void disarm_teardown_deadline() { g_teardown_deadline_ns = 0; }

namespace {
std::atomic<bool> g_run_started{false};
}  // namespace
void note_run_started() { g_run_started.store(true); }
bool run_started() { return g_run_started.load(); }

void DiscoveryLog::on_participant_discovery(dds::DomainParticipant* participant,
                                            eprosima::fastrtps::rtps::ParticipantDiscoveryInfo&& info) {
  using Status = eprosima::fastrtps::rtps::ParticipantDiscoveryInfo::DISCOVERY_STATUS;
  if (info.status == Status::CHANGED_QOS_PARTICIPANT) return;  // nothing else is looked at, on Fast DDS's discovery thread
  const std::string remote = info.info.m_participantName.to_string();
  // Who went (plant_end.h: the processes serving a plant end when it goes).
  std::ostringstream prefix;
  prefix << info.info.m_guid.guidPrefix;
  if (info.status == Status::DISCOVERED_PARTICIPANT)
    note_participant_back(prefix.str());
  else
    note_participant_gone(prefix.str(), info.status == Status::DROPPED_PARTICIPANT);
  // Only a drop and a discovery after it are logged.
  if (info.status != Status::DROPPED_PARTICIPANT && info.status != Status::DISCOVERED_PARTICIPANT) return;
  static std::mutex mu;
  static std::set<std::pair<std::string, std::string>> dropped;  // (local, remote) dropped and not back yet
  const std::string local = participant ? participant->get_qos().name().to_string() : "?";
  std::lock_guard<std::mutex> lock(mu);
  if (info.status == Status::DROPPED_PARTICIPANT) {
    ++g_dropped;
    dropped.insert({local, remote});
    std::fprintf(stderr, "%s: DDS participant '%s' dropped: its lease expired (the process died or stalled, or the "
                 "network lost it)\n", local.c_str(), remote.c_str());
  } else if (info.status == Status::DISCOVERED_PARTICIPANT && dropped.erase({local, remote}) > 0) {
    std::fprintf(stderr, "%s: DDS participant '%s' is back (discovered again after its lease expired)\n",
                 local.c_str(), remote.c_str());
  } else {
    return;
  }
  std::fflush(stderr);
}

std::uint64_t DiscoveryLog::dropped() { return g_dropped.load(); }

Participant::Participant(int domain, Transport transport, const std::string& name)
    : transport_(transport), name_(name) {
  auto* factory = dds::DomainParticipantFactory::get_instance();
  const std::string profile = participant_profile(transport);
  dds::DomainParticipantQos pqos;
  check(factory->get_participant_qos_from_profile(profile, pqos),
        "Participant '" + name + "': participant profile '" + profile + "' (is the profiles file loaded?)");
  pqos.name(name);
  const ParticipantExtras& extras = participant_extras();
  if (!extras.properties.empty()) check_secured(pqos, transport, name);  // docs/security.md: Fast DDS 2.9's limits
  for (const auto& [key, value] : extras.properties) pqos.properties().properties().emplace_back(key, value);
  static DiscoveryLog* plain_log = new DiscoveryLog();  // lives as long as the process (as the participants may)
  participant_ = factory->create_participant(static_cast<dds::DomainId_t>(domain), pqos,
                                             extras.listener ? extras.listener : plain_log, dds::StatusMask::none());
  if (!participant_)
    throw DdsError("Participant '" + name + "': create_participant(domain " + std::to_string(domain) +
                   ", profile " + profile + ") returned nullptr");
  publisher_ = participant_->create_publisher(dds::PUBLISHER_QOS_DEFAULT);
  if (!publisher_) throw DdsError("Participant '" + name + "': create_publisher() returned nullptr");
  subscriber_ = participant_->create_subscriber(dds::SUBSCRIBER_QOS_DEFAULT);
  if (!subscriber_) throw DdsError("Participant '" + name + "': create_subscriber() returned nullptr");
}

Participant::~Participant() {
  // Best effort in a destructor: report, never throw.
  if (!participant_) return;
  arm_teardown_deadline(std::chrono::seconds(5), std::uncaught_exceptions() > 0 ? 1 : (g_stop.load() ? 130 : 0));
  for (auto* w : writers_) publisher_->delete_datawriter(w);
  for (auto* r : readers_) subscriber_->delete_datareader(r);
  participant_->delete_publisher(publisher_);
  participant_->delete_subscriber(subscriber_);
  for (auto* t : topics_) participant_->delete_topic(t);
  const auto rc = dds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  if (rc != ReturnCode_t::RETCODE_OK)
    std::fprintf(stderr, "qcar: warning: delete_participant('%s') returned %u\n", name_.c_str(), rc());
  disarm_teardown_deadline();
}

dds::Topic* Participant::topic_impl(const std::string& name, dds::TypeSupport type) {
  const std::string type_name = type.get_type_name();
  if (!participant_->find_type(type_name).empty()) {
    // registered already
  } else {
    check(type.register_type(participant_), "Participant '" + name_ + "': register_type(" + type_name + ")");
  }
  for (auto* t : topics_)
    if (t->get_name() == name) {
      if (t->get_type_name() != type_name)
        throw DdsError("Participant '" + name_ + "': topic " + name + " exists with type " + t->get_type_name() +
                       ", not " + type_name);
      return t;
    }
  auto* t = participant_->create_topic(name, type_name, dds::TOPIC_QOS_DEFAULT);
  if (!t) throw DdsError("Participant '" + name_ + "': create_topic(" + name + ", " + type_name + ") returned nullptr");
  topics_.push_back(t);
  return t;
}

namespace {
eprosima::fastrtps::Duration_t scaled(const eprosima::fastrtps::Duration_t& d, double k) {
  if (d == eprosima::fastrtps::c_TimeInfinite) return d;
  const double s = (static_cast<double>(d.seconds) + static_cast<double>(d.nanosec) * 1e-9) * k;
  const auto sec = static_cast<std::int32_t>(s);
  const auto ns = static_cast<std::uint32_t>((s - sec) * 1e9 + 0.5);
  return eprosima::fastrtps::Duration_t(sec, ns);
}
}  // namespace

dds::DataWriterQos Participant::writer_qos(const std::string& profile, const std::string& what_for) const {
  dds::DataWriterQos q;
  check(publisher_->get_datawriter_qos_from_profile(profile, q),
        "Participant '" + name_ + "': data writer profile '" + profile + "'" + what_for);
  return q;
}

dds::DataWriter* Participant::writer_impl(dds::Topic* t, const std::string& profile,
                                          std::optional<std::uint32_t> strength, std::optional<double> time_scale) {
  dds::DataWriterQos q = writer_qos(profile, " for topic " + t->get_name());
  if (strength) q.ownership_strength().value = *strength;
  if (time_scale) {
    q.deadline().period = scaled(q.deadline().period, *time_scale);
    q.lifespan().duration = scaled(q.lifespan().duration, *time_scale);
  }
  auto* w = publisher_->create_datawriter(t, q);
  if (!w)
    throw DdsError("Participant '" + name_ + "': create_datawriter(topic " + t->get_name() + ", profile " + profile +
                   ") returned nullptr");
  writers_.push_back(w);
  return w;
}

dds::DataReader* Participant::reader_impl(dds::Topic* t, const std::string& profile, std::optional<double> time_scale) {
  dds::DataReaderQos q;
  check(subscriber_->get_datareader_qos_from_profile(profile, q),
        "Participant '" + name_ + "': data reader profile '" + profile + "' for topic " + t->get_name());
  if (time_scale) q.deadline().period = scaled(q.deadline().period, *time_scale);
  auto* r = subscriber_->create_datareader(t, q);
  if (!r)
    throw DdsError("Participant '" + name_ + "': create_datareader(topic " + t->get_name() + ", profile " + profile +
                   ") returned nullptr");
  readers_.push_back(r);
  return r;
}

int writer_matched(dds::DataWriter* w, const std::string& topic) {
  dds::PublicationMatchedStatus st;
  check(w->get_publication_matched_status(st), "DataWriter::get_publication_matched_status() on topic " + topic);
  return st.current_count;
}

int reader_matched(dds::DataReader* r, const std::string& topic) {
  dds::SubscriptionMatchedStatus st;
  check(r->get_subscription_matched_status(st), "DataReader::get_subscription_matched_status() on topic " + topic);
  return st.current_count;
}

int reader_alive_writers(dds::DataReader* r, const std::string& topic) {
  dds::LivelinessChangedStatus st;
  check(r->get_liveliness_changed_status(st), "DataReader::get_liveliness_changed_status() on topic " + topic);
  return st.alive_count;
}

int reader_deadline_misses(dds::DataReader* r, const std::string& topic) {
  dds::RequestedDeadlineMissedStatus st;
  check(r->get_requested_deadline_missed_status(st),
        "DataReader::get_requested_deadline_missed_status() on topic " + topic);
  return st.total_count;
}

void reader_set_listener(dds::DataReader* r, dds::DataReaderListener* l, const std::string& topic) {
  check(r->set_listener(l, l ? dds::StatusMask::data_available() : dds::StatusMask::none()),
        "DataReader::set_listener() on topic " + topic);
}

void yield_cpu() { sched_yield(); }

bool wait_until(const std::function<bool()>& pred, std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    if (pred()) return true;
    if (g_stop.load() || std::chrono::steady_clock::now() >= end) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

void install_stop_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

namespace {
/// Reserves `domain` for this process (flock on /tmp/qcar-domains/D.lock,
/// kept open until the process ends); false if another open file holds it.
bool reserve_domain(int domain) {
  static const std::string dir = [] {
    const std::string d = (std::filesystem::temp_directory_path() / "qcar-domains").string();
    std::error_code ec;
    std::filesystem::create_directories(d, ec);
    std::filesystem::permissions(d, std::filesystem::perms::all, std::filesystem::perm_options::add, ec);
    return d;
  }();
  const std::string path = dir + "/" + std::to_string(domain) + ".lock";
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0666);
  if (fd < 0) return true;  // cannot reserve (read-only /tmp): fall back to the shared-memory check alone
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    ::close(fd);
    return false;
  }
  return true;  // fd stays open: the reservation lasts as long as the process
}
}  // namespace

int private_domain(int offset) {
  // Start where the pid points (parallel tests start apart), then take the
  // first domain nobody else reserved and without a live SHM port, clearing
  // what dead runs left there (see shm.h: a stale port can silently swallow a
  // live peer's messages).
  static std::once_flag swept;
  std::call_once(swept, [] { shm::remove_dead_segments(); });
  static std::mutex mu;
  std::lock_guard<std::mutex> lock(mu);
  const int start = static_cast<int>((getpid() + offset) % 200);
  for (int k = 0; k < 200; ++k) {
    const int domain = 1 + (start + k) % 200;
    if (shm::domain_has_files(domain)) shm::clear_domain(domain);  // removes them only when nobody holds the domain
    if (shm::domain_has_files(domain)) continue;
    if (reserve_domain(domain)) return domain;
  }
  return 1 + start;  // every domain busy: share one, as before
}

}  // namespace qcar::idl
