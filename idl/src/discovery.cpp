// Discovery settings written into a copy of the profile file (discovery.h).
#include "qcar/idl/discovery.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "qcar/idl/dds.h"

namespace qcar::idl {

Discovery discovery_from_string(const std::string& s) {
  if (s == "multicast") return Discovery::Multicast;
  if (s == "peers") return Discovery::Peers;
  if (s == "server") return Discovery::Server;
  throw std::invalid_argument("unknown discovery '" + s + "' (expected multicast, peers or server)");
}

std::string to_string(Discovery d) {
  switch (d) {
    case Discovery::Multicast: return "multicast";
    case Discovery::Peers: return "peers";
    case Discovery::Server: return "server";
  }
  return "?";
}

namespace {
std::string locator(const std::string& ip, int port = 0) {
  std::string s = "<locator><udpv4><address>" + ip + "</address>";
  if (port > 0) s += "<port>" + std::to_string(port) + "</port>";
  return s + "</udpv4></locator>";
}
}  // namespace

std::string profiles_with_discovery(const std::string& xml, const DiscoverySettings& d, const std::string& origin) {
  const std::string profile = participant_profile(Transport::Udp);
  const auto p = xml.find("<participant profile_name=\"" + profile + "\"");
  if (p == std::string::npos) throw DdsError(origin + ": no participant profile '" + profile + "' to set discovery in");
  const auto end = xml.find("</participant>", p);
  const auto b0 = xml.find("<builtin>", p);
  const auto b1 = xml.find("</builtin>", p);
  if (end == std::string::npos || b0 == std::string::npos || b1 == std::string::npos || b0 > end || b1 > end)
    throw DdsError(origin + ": participant profile '" + profile + "' has no <builtin> element");
  const std::string builtin = xml.substr(b0 + 9, b1 - b0 - 9);
  // The shipped <discovery_config> (leases) is kept; the discovery settings go in beside it.
  std::string dc_inner;
  std::string rest = builtin;
  if (const auto d0 = builtin.find("<discovery_config>"), d1 = builtin.find("</discovery_config>");
      d0 != std::string::npos && d1 != std::string::npos && d1 > d0) {
    dc_inner = builtin.substr(d0 + 18, d1 - d0 - 18);
    rest = builtin.substr(0, d0) + builtin.substr(d1 + 19);
  }
  std::string added_dc, added_builtin;
  switch (d.mode) {
    case Discovery::Multicast:
      return xml;
    case Discovery::Peers:
      if (d.peers.empty()) throw DdsError("discovery 'peers': the initial-peers list is empty");
      added_builtin = "\n          <initialPeersList>";
      for (const auto& ip : d.peers) added_builtin += locator(ip);
      added_builtin += "</initialPeersList>";
      break;
    case Discovery::Server:
      if (d.server_ip.empty()) throw DdsError("discovery 'server': no server address");
      added_dc = std::string("\n            <discoveryProtocol>CLIENT</discoveryProtocol>") +
                 "<discoveryServersList><RemoteServer prefix=\"" + kDiscoveryServerPrefix +
                 "\"><metatrafficUnicastLocatorList>" + locator(d.server_ip, d.server_port) +
                 "</metatrafficUnicastLocatorList></RemoteServer></discoveryServersList>";
      break;
  }
  const std::string new_builtin = "<builtin>\n          <!-- discovery: " + to_string(d.mode) +
                                  " (written by qcar, qcar/idl/discovery.h) -->" + rest + "<discovery_config>" +
                                  added_dc + dc_inner + "</discovery_config>" + added_builtin + "\n        </builtin>";
  return xml.substr(0, b0) + new_builtin + xml.substr(b1 + 10);
}

void write_discovery_profiles(const std::string& shipped, const std::string& out, const DiscoverySettings& d) {
  std::ifstream f(shipped);
  if (!f) throw DdsError("profiles file '" + shipped + "': cannot open it");
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string text = profiles_with_discovery(ss.str(), d, shipped);
  const std::string tmp = out + ".tmp";
  {
    std::ofstream o(tmp, std::ios::trunc);
    o << text;
    o.flush();
    if (!o) throw DdsError("profiles file '" + out + "': cannot write it");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, out, ec);
  if (ec) throw DdsError("profiles file '" + out + "': " + ec.message());
}

}  // namespace qcar::idl
