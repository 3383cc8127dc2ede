// qcar hosts up|down|list (see cli.h, hosts.h).
#include "qcar/hosts/cli.h"

#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "qcar/hosts/hosts.h"

namespace qcar::hosts {

namespace {
struct HostsCliOptions {
  std::string name = "lab";
  std::vector<std::string> hosts;
  int count = 0;
  bool all = false, stale = false;
};
}  // namespace

void add_hosts_command(CLI::App& app) {
  auto* grp = app.add_subcommand("hosts", "Test hosts: network namespaces on a bridge (as root; see docs/hosts.md)");
  grp->require_subcommand(1);
  auto o = std::make_shared<HostsCliOptions>();

  auto* up = grp->add_subcommand("up", "Create a named network of hosts, kept until `qcar hosts down`");
  up->add_option("--name", o->name, "Network name (1-6 letters/digits; namespaces qcaru<NAME>-<host>)");
  up->add_option("hosts", o->hosts, "Host names (default: host1..hostN with -n)");
  up->add_option("-n,--count", o->count, "Number of hosts when no names are given")->check(CLI::Range(1, 250));
  up->callback([o] {
    auto names = o->hosts;
    if (names.empty()) {
      if (o->count <= 0) throw CLI::ValidationError("qcar hosts up", "give host names or -n N");
      for (int i = 1; i <= o->count; ++i) names.push_back(fmt::format("host{}", i));
    } else if (o->count > 0 && static_cast<std::size_t>(o->count) != names.size()) {
      throw CLI::ValidationError("qcar hosts up", fmt::format("-n {} but {} names given", o->count, names.size()));
    }
    NetworkOptions opt;
    opt.user_name = o->name;
    opt.teardown = false;
    Network net(names, opt);
    fmt::print("network {} (bridge {}):\n", net.tag(), net.bridge());
    for (const auto& h : net.hosts()) fmt::print("  {:<16} {:<28} {}\n", h.name, h.netns, h.ip);
    fmt::print("run a program on a host:  ip netns exec {} PROGRAM ...\n", net.hosts().front().netns);
    fmt::print("remove:                   qcar hosts down --name {}\n", o->name);
  });

  auto* down = grp->add_subcommand("down", "Remove a named network (--name), every stale one (--stale) or all (--all)");
  down->add_option("--name", o->name, "Network name given to `qcar hosts up`");
  down->add_flag("--stale", o->stale, "Remove the networks of qcar processes that have died");
  down->add_flag("--all", o->all, "Remove every qcar network, live owners included");
  down->callback([o, down] {
    std::vector<std::string> removed;
    if (o->all) {
      for (const auto& n : list_networks()) {
        auto r = remove_network(n.tag);
        removed.insert(removed.end(), r.begin(), r.end());
      }
    } else if (o->stale) {
      removed = cleanup_stale();
    } else {
      if (down->count("--name") == 0) throw CLI::ValidationError("qcar hosts down", "give --name NAME, --stale or --all");
      removed = remove_network("u" + o->name);
      if (removed.empty()) throw HostsError(fmt::format("qcar hosts down: no network named '{}'", o->name));
    }
    for (const auto& r : removed) fmt::print("removed {}\n", r);
    if (removed.empty()) fmt::print("nothing to remove\n");
  });

  auto* list = grp->add_subcommand("list", "List the qcar networks on this machine");
  list->callback([] {
    const auto nets = list_networks();
    if (nets.empty()) fmt::print("no qcar networks\n");
    for (const auto& n : nets) {
      fmt::print("{}{}: {} host(s)\n", n.tag, n.stale ? " (stale: its owner is dead; qcar hosts down --stale)" : "",
                 n.namespaces.size());
      for (const auto& ns : n.namespaces) {
        int code = 0;
        const auto addr = run_command({"ip", "-n", ns, "-4", "-o", "addr", "show", "dev", "eth0"}, false, &code);
        std::string ip = "?";
        if (const auto p = addr.find("inet "); p != std::string::npos) ip = addr.substr(p + 5, addr.find(' ', p + 5) - p - 5);
        fmt::print("  {:<28} {}\n", ns, ip);
      }
    }
  });
}

}  // namespace qcar::hosts
