// --secure / --identity: pre-flight check, dds.sec.* properties, authentication log.
#include "qcar/security/secure.h"

#include <dirent.h>
#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <optional>
#include <thread>
#include <fstream>
#include <mutex>
#include <sstream>
#include <vector>

#include <CLI/CLI.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/rtps/participant/ParticipantDiscoveryInfo.h>

#include "qcar/idl/dds.h"
#include "qcar/security/keystore.h"

namespace qcar::security {

namespace {

std::atomic<std::uint64_t> g_refused{0}, g_authorized{0};

// ---- stalled handshakes -------------------------------------------------
// Fast DDS 2.9 (Debian 12) sometimes never completes the authentication
// handshake of a pair of secured participants: both discovered each other,
// neither (or one) ever reports the other authenticated, and the resends it
// makes every second change nothing. Measured: 2 of 15, 1 of 39 and 2 of 26
// five-participant `qcar run --secure` starts on one machine, over SHM and
// UDP, with rtps_protection ENCRYPT or NONE, with a 250 ms or a 3 s lease;
// the pairs were e.g. the plant's and the controller's command participants
// (both directions) or the road and the plant. A fresh participant (a new
// GUID) authenticates: a process that has not begun its work (idl::run_started)
// restarts itself when a secured peer it discovered has not authenticated
// within kStallAfter, at most kMaxRestarts times, saying so on stderr.
// kStallAfter is well above a slow handshake's time: with two secured runs
// at once on two cores, handshakes that took 3 s completed (restarting them
// at 3 s only started new slow ones).
constexpr auto kStallAfter = std::chrono::seconds(6);
constexpr int kMaxRestarts = 3;

struct Pending {
  std::string local, remote_name, remote_guid;
  std::chrono::steady_clock::time_point since;
};
std::mutex g_pending_mu;
std::map<std::pair<std::string, std::string>, Pending> g_pending;  // (local name, remote GUID)

std::string guid_text(const eprosima::fastrtps::rtps::GUID_t& g) {
  std::ostringstream s;
  s << g;
  return s.str();
}

void settle(const std::string& local, const std::string& guid) {
  std::lock_guard<std::mutex> lock(g_pending_mu);
  g_pending.erase({local, guid});
}

/// The oldest pending handshake older than `after`, if any.
std::optional<Pending> stalled(std::chrono::steady_clock::duration after) {
  std::lock_guard<std::mutex> lock(g_pending_mu);
  const auto now = std::chrono::steady_clock::now();
  std::optional<Pending> oldest;
  for (const auto& [k, p] : g_pending)
    if (now - p.since >= after && (!oldest || p.since < oldest->since)) oldest = p;
  return oldest;
}

/// Replaces this process by a fresh copy of itself (same pid, arguments,
/// environment and standard streams; every other descriptor closed).
void restart_self(int restart) {
  std::ifstream f("/proc/self/cmdline", std::ios::binary);
  std::vector<std::string> args;
  for (std::string a; std::getline(f, a, '\0');) args.push_back(a);
  if (args.empty()) return;
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  if (DIR* d = opendir("/proc/self/fd")) {
    while (dirent* e = readdir(d)) {
      const int fd = std::atoi(e->d_name);
      if (fd > 2 && fd != dirfd(d)) fcntl(fd, F_SETFD, FD_CLOEXEC);
    }
    closedir(d);
  }
  setenv("QCAR_SECURE_RESTART", std::to_string(restart).c_str(), 1);
  std::fflush(nullptr);
  execv("/proc/self/exe", argv.data());
  std::fprintf(stderr, "security: restarting this process failed: %s\n", std::strerror(errno));
}

/// Watches the pending handshakes of a secured process that has not begun its work.
void start_watchdog(const std::string& program) {
  const char* env = std::getenv("QCAR_SECURE_RESTART");
  const int restarts = env ? std::atoi(env) : 0;
  std::thread([program, restarts] {
    for (;;) {
      std::this_thread::sleep_for(std::chrono::milliseconds(250));
      if (idl::run_started()) return;
      const auto p = stalled(kStallAfter);
      if (!p) continue;
      if (restarts >= kMaxRestarts) {
        std::fprintf(stderr,
                     "%s: security: participant %s ('%s') has not authenticated with %s after %d restarts; "
                     "waiting on (Fast DDS 2.9's handshake stalled)\n",
                     program.c_str(), p->remote_guid.c_str(), p->remote_name.c_str(), p->local.c_str(), restarts);
        return;
      }
      std::fprintf(stderr,
                   "%s: security: participant %s ('%s') discovered by %s has not authenticated within %lld s "
                   "(Fast DDS 2.9's handshake stalled): restarting this process, which has not begun its work "
                   "(restart %d of %d)\n",
                   program.c_str(), p->remote_guid.c_str(), p->remote_name.c_str(), p->local.c_str(),
                   static_cast<long long>(std::chrono::duration_cast<std::chrono::seconds>(kStallAfter).count()),
                   restarts + 1, kMaxRestarts);
      restart_self(restarts + 1);
      return;
    }
  }).detach();
}

/// Logs the outcome of every remote participant's authentication; what
/// every participant's listener does besides (a dropped peer logged, a plant
/// that went noted: qcar/idl/plant_end.h) it inherits.
class AuthLog : public idl::DiscoveryLog {
 public:
  explicit AuthLog(std::string program) : program_(std::move(program)) {}
  void onParticipantAuthentication(eprosima::fastdds::dds::DomainParticipant* participant,
                                   eprosima::fastrtps::rtps::ParticipantAuthenticationInfo&& info) override {
    using Status = eprosima::fastrtps::rtps::ParticipantAuthenticationInfo::AUTHENTICATION_STATUS;
    std::ostringstream guid;
    guid << info.guid;
    const std::string local = participant ? participant->get_qos().name().to_string() : "?";
    settle(local, guid.str());
    if (info.status == Status::UNAUTHORIZED_PARTICIPANT) {
      ++g_refused;
      std::fprintf(stderr, "%s: security: participant %s refused by %s (authentication failed)\n", program_.c_str(),
                   guid.str().c_str(), local.c_str());
    } else {
      ++g_authorized;
      std::fprintf(stderr, "%s: security: participant %s authenticated by %s\n", program_.c_str(), guid.str().c_str(),
                   local.c_str());
    }
    std::fflush(stderr);
  }
  // A secured remote participant discovered is pending until its handshake
  // ends (authorized or refused) or it goes; an unsecured one (no identity
  // token) is not authenticated at all and never pending.
  void on_participant_discovery(eprosima::fastdds::dds::DomainParticipant* participant,
                                eprosima::fastrtps::rtps::ParticipantDiscoveryInfo&& info) override {
    using S = eprosima::fastrtps::rtps::ParticipantDiscoveryInfo;
    const std::string local = participant ? participant->get_qos().name().to_string() : "?";
    const std::string guid = guid_text(info.info.m_guid);
    if (info.status == S::DISCOVERED_PARTICIPANT && !info.info.identity_token_.class_id().empty()) {
      std::lock_guard<std::mutex> lock(g_pending_mu);
      g_pending.emplace(std::make_pair(local, guid),
                        Pending{local, info.info.m_participantName.to_string(), guid, std::chrono::steady_clock::now()});
    } else if (info.status == S::REMOVED_PARTICIPANT || info.status == S::DROPPED_PARTICIPANT) {
      settle(local, guid);
    }
    idl::DiscoveryLog::on_participant_discovery(participant, std::move(info));
  }

 private:
  std::string program_;
};

}  // namespace

void add_secure_options(CLI::App& app, SecureOptions& o) {
  app.add_option("--secure", o.keystore, "DDS Security keystore DIR (qcar keys init/add): authenticated, encrypted")
      ->check(CLI::ExistingDirectory);
  app.add_option("--identity", o.identity, "Identity in the keystore (default: the process's role)");
}

void enable_security(const SecureOptions& o, const std::string& default_identity, const std::string& program) {
  if (o.keystore.empty()) {
    if (!o.identity.empty()) throw SecurityError("--identity " + o.identity + " needs --secure DIR");
    return;
  }
  const std::string name = o.identity.empty() ? default_identity : o.identity;
  const IdentityFiles f = identity_files(o.keystore, name);
  const std::string role = verify_identity(f);
  static AuthLog* log = new AuthLog(program);  // lives as long as the process (participants may outlive main's scope)
  static std::once_flag watchdog;
  std::call_once(watchdog, [&] { start_watchdog(program); });
  idl::ParticipantExtras e;
  e.properties = participant_properties(f);
  e.listener = log;
  idl::set_participant_extras(std::move(e));
  std::fprintf(stderr, "%s: secured: identity %s (role %s) from %s\n", program.c_str(), name.c_str(),
               role.empty() ? "?" : role.c_str(), o.keystore.c_str());
}

std::uint64_t refused_participants() { return g_refused.load(); }
std::uint64_t authorized_participants() { return g_authorized.load(); }

void secure_child(const std::string& keystore, const std::string& name, std::vector<std::string>& args) {
  namespace fs = std::filesystem;
  if (keystore.empty()) return;
  if (!fs::exists(fs::path(keystore) / "ca" / "identity_ca.pem"))
    throw SecurityError("--secure " + keystore + ": not a keystore (no ca/identity_ca.pem; qcar keys init " + keystore +
                        ")");
  if (!fs::is_directory(fs::path(keystore) / "identities" / name)) {
    const std::string role = name.rfind("controller", 0) == 0 ? "controller" : name;
    throw SecurityError("keystore " + keystore + " has no identity '" + name + "' (create it: qcar keys add " +
                        keystore + " " + name + " --role " + role + ")");
  }
  verify_identity(identity_files(keystore, name));
  args.insert(args.end(), {"--secure", keystore, "--identity", name});
}

}  // namespace qcar::security
