// --secure / --identity: pre-flight check, dds.sec.* properties, authentication log.
#include "qcar/security/secure.h"

#include <cstdio>
#include <filesystem>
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
