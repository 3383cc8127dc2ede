#pragma once
// How participants find each other across hosts, kept in XML (the profile
// file stays the only place for QoS and transport settings).
//
//   multicast  Fast DDS's default SPDP: multicast 239.255.0.1 on every
//              interface (works over the hosts' bridge, a LAN, a compose network)
//   peers      an initial-peers list: SPDP announcements unicast to every
//              listed address (the well-known ports of participant ids 0..3
//              per address), for networks that drop multicast
//   server     the Fast DDS Discovery Server (`fast-discovery-server`, Debian
//              package fastdds-tools): every participant a CLIENT of server 0
//              at ADDRESS:PORT; data still flows directly between them
//
// write_discovery_profiles() copies the shipped profile file and rewrites one
// participant profile in the copy, qcar.participant.udp: its <builtin> gets
// the peers list or the discovery-server client settings, everything else
// (leases, transports, every endpoint profile) stays as shipped. Processes
// are then started with `--profiles COPY`.
#include <string>
#include <vector>

namespace qcar::idl {

enum class Discovery { Multicast, Peers, Server };
Discovery discovery_from_string(const std::string& s);  ///< multicast|peers|server; throws std::invalid_argument
std::string to_string(Discovery d);

struct DiscoverySettings {
  Discovery mode = Discovery::Multicast;
  std::vector<std::string> peers;  ///< IPv4 addresses (peers)
  std::string server_ip;           ///< (server)
  int server_port = 11811;
};

/// The GUID prefix of discovery server id 0 (fast-discovery-server -i 0).
inline constexpr const char* kDiscoveryServerPrefix = "44.53.00.5f.45.50.52.4f.53.49.4d.41";

/// `xml` (a profile file's text, named `origin` in errors) with participant
/// profile qcar.participant.udp rewritten for `d`. Throws DdsError when the
/// text has no such profile or it has no <builtin>.
std::string profiles_with_discovery(const std::string& xml, const DiscoverySettings& d, const std::string& origin);

/// Reads `shipped`, writes the rewritten copy to `out` (atomically). Throws DdsError.
void write_discovery_profiles(const std::string& shipped, const std::string& out, const DiscoverySettings& d);

}  // namespace qcar::idl
