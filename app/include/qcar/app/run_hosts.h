#pragma once
// `qcar run --hosts netns`: every process of the run on a host of its own
// (a network namespace on a bridge, qcar/hosts/hosts.h), over UDP, with the
// run's discovery written into a per-run copy of the profile file
// (qcar/idl/discovery.h):
//   multicast  the default: SPDP multicast over the bridge
//   peers      multicast dropped in every host (as on a network without it);
//              an initial-peers list of every host's address
//   server     multicast dropped; fast-discovery-server (fastdds-tools) on a
//              host "discovery" of its own, every participant its client
// Everything is removed when the object goes (the network's janitor removes
// it when qcar run is killed).
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "qcar/hosts/hosts.h"
#include "qcar/idl/discovery.h"
#include "qcar/idl/launch.h"

namespace qcar::app {

class RunHosts {
 public:
  /// One host per role; the profile copy goes to dir/profiles.xml. Throws
  /// hosts::HostsError or idl::DdsError saying what failed.
  RunHosts(const std::vector<std::string>& roles, idl::Discovery discovery, const std::string& shipped_profiles,
           const std::string& dir);
  ~RunHosts();
  const std::string& profiles() const { return profiles_; }
  const hosts::Network& network() const { return *net_; }
  hosts::Network& network() { return *net_; }
  /// Starts `binary args` on role's host (ip netns exec), output to log.
  idl::Process spawn(const std::string& role, const std::string& binary, const std::vector<std::string>& args,
                     const std::string& log) const;
  nlohmann::json to_json() const;
  std::string describe() const;  ///< one line: discovery and host -> address

 private:
  idl::Discovery discovery_;
  std::unique_ptr<hosts::Network> net_;
  hosts::Fault no_multicast_;
  idl::Process server_;
  std::string profiles_;
};

/// The path of an executable in PATH (or the well-known sbin dirs); "" if none.
std::string which(const std::string& name);

}  // namespace qcar::app
