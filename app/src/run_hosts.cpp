// qcar run --hosts netns (see run_hosts.h).
#include "qcar/app/run_hosts.h"

#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <thread>

#include <fmt/format.h>

#include "qcar/idl/dds.h"

namespace qcar::app {


std::string which(const std::string& name) {
  std::string path = std::getenv("PATH") ? std::getenv("PATH") : "";
  path += ":/usr/sbin:/sbin:/usr/bin:/bin";
  std::istringstream in(path);
  for (std::string d; std::getline(in, d, ':');) {
    if (d.empty()) continue;
    const std::string p = d + "/" + name;
    if (access(p.c_str(), X_OK) == 0) return p;
  }
  return {};
}

RunHosts::RunHosts(const std::vector<std::string>& roles, idl::Discovery discovery,
                   const std::string& shipped_profiles, const std::string& dir)
    : discovery_(discovery) {
  std::vector<std::string> names = roles;
  if (discovery == idl::Discovery::Server) names.push_back("discovery");
  hosts::cleanup_stale();  // what a qcar run killed before its janitor ran may have left
  net_ = std::make_unique<hosts::Network>(names);
  idl::DiscoverySettings ds;
  ds.mode = discovery;
  if (discovery != idl::Discovery::Multicast) no_multicast_ = net_->block_multicast();
  if (discovery == idl::Discovery::Peers)
    for (const auto& h : net_->hosts()) ds.peers.push_back(h.ip);
  if (discovery == idl::Discovery::Server) {
    const std::string exe = which("fast-discovery-server");
    if (exe.empty())
      throw idl::DdsError("discovery 'server': no fast-discovery-server in PATH (Debian package fastdds-tools)");
    ds.server_ip = net_->host("discovery").ip;
    const auto argv = net_->exec_argv("discovery", exe, {"-i", "0", "-l", ds.server_ip, "-p", std::to_string(ds.server_port)});
    server_ = idl::Process(which(argv[0]), std::vector<std::string>(argv.begin() + 1, argv.end()),
                           (std::filesystem::path(dir) / "discovery-server.log").string());
    // The server binds its port within milliseconds; a client that pings
    // earlier pings again (every 450 ms by default). Fail early if it died.
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    if (!server_.running())
      throw idl::DdsError(fmt::format("fast-discovery-server exited with code {} (log: {}/discovery-server.log)",
                                      server_.exit_code().value_or(-1), dir));
  }
  profiles_ = (std::filesystem::path(dir) / "profiles.xml").string();
  idl::write_discovery_profiles(shipped_profiles, profiles_, ds);
}

RunHosts::~RunHosts() {
  if (server_.pid() > 0) server_.stop(std::chrono::milliseconds(1000));
}

idl::Process RunHosts::spawn(const std::string& role, const std::string& binary,
                             const std::vector<std::string>& args, const std::string& log) const {
  const auto argv = net_->exec_argv(role, binary, args);
  const std::string ip = which(argv[0]);
  if (ip.empty()) throw hosts::HostsError("no `ip` command (Debian package iproute2)");
  return idl::Process(ip, std::vector<std::string>(argv.begin() + 1, argv.end()), log);
}

nlohmann::json RunHosts::to_json() const {
  nlohmann::json j;
  j["kind"] = "netns";
  j["discovery"] = idl::to_string(discovery_);
  j["network"] = net_->tag();
  for (const auto& h : net_->hosts()) j["hosts"][h.name] = {{"netns", h.netns}, {"ip", h.ip}};
  return j;
}

std::string RunHosts::describe() const {
  std::string s = fmt::format("hosts netns (network {}, discovery {}):", net_->tag(), idl::to_string(discovery_));
  for (const auto& h : net_->hosts()) s += fmt::format(" {} {}", h.name, h.ip);
  return s;
}

}  // namespace qcar::app
