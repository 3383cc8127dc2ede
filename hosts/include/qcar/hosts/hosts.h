#pragma once
// Test hosts on one Linux machine: network namespaces on a bridge (as root).
//
// A Network is a bridge in the root namespace and one network namespace per
// host, each with a veth pair (root side on the bridge, `eth0` inside), an
// IPv4 address on a private /24, loopback up and a multicast route, so
// processes started in two hosts talk over a real (virtual) Ethernet link:
// UDP unicast and multicast, nothing shared but the kernel.
//
// Names (unique per run): namespaces "qcar<tag>-<host>", the bridge
// "qb<tag>", veths "qv<tag>h<i>", where <tag> = "<pid>n<k>" (the owner's pid,
// k-th network of that process) or "u<name>" for a user's named network
// (`qcar hosts up --name NAME`, kept until `qcar hosts down`).
//
// Teardown on every exit path:
//   * RAII: ~Network() deletes the namespaces and the bridge;
//   * a janitor: a forked /bin/sh (own session, ignoring INT/TERM/HUP) that
//     blocks on a pipe whose write end only the owner holds, and deletes the
//     same names once the pipe closes: when the owner ends in any way,
//     SIGKILL and crashes included;
//   * cleanup_stale(): removes pid-tagged networks whose owner is dead.
//
// Faults (iptables inside a host's namespace; this kernel has no tc netem):
//   loss between two hosts or on one host's link (iptables -m statistic
//   --mode random), burst loss (a thread that adds and removes a DROP rule:
//   `on` dropped, `off` passed, repeatedly), a partition of two hosts, a
//   link down and back (the root side of the host's veth: the namespace
//   keeps its addresses and routes, it only loses carrier), multicast
//   blocked (239.255.0.0/16 dropped in every host). Each fault is a Fault
//   handle whose destructor (or clear()) undoes it.
//
// No DDS and no physics here: qcar run and the tests start their processes
// through exec_argv() (`ip netns exec`, which setns()es and execs in the
// same process, so the pid is the program's own).
#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace qcar::hosts {

class HostsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Runs argv (argv[0] looked up in PATH), stdout+stderr captured. Throws
/// HostsError naming the command, its exit code and its output when it fails
/// (unless `check` is false). Returns the output.
std::string run_command(const std::vector<std::string>& argv, bool check = true, int* exit_code = nullptr);

/// Why hosts cannot be made here ("" when they can): not root, no `ip`, no
/// `iptables`, or a namespace cannot be created.
std::string unavailable_reason();

struct Host {
  std::string name;   ///< as given ("plant", "controller-1", ...)
  std::string netns;  ///< namespace name (ip netns)
  std::string ip;     ///< IPv4 address on eth0
  std::string veth;   ///< root-namespace end of its veth (on the bridge)
};

class Network;

/// An injected fault; undone by clear() or the destructor.
class Fault {
 public:
  Fault() = default;
  ~Fault();
  Fault(Fault&& o) noexcept;
  Fault& operator=(Fault&& o) noexcept;
  Fault(const Fault&) = delete;
  Fault& operator=(const Fault&) = delete;
  void clear();
  bool active() const { return undo_ != nullptr || thread_.joinable(); }
  const std::string& what() const { return what_; }

 private:
  friend class Network;
  std::string what_;
  std::function<void()> undo_;
  std::thread thread_;
  std::shared_ptr<std::atomic<bool>> stop_;
};

struct NetworkOptions {
  /// "" : a pid-tagged network torn down with the object (and by the janitor);
  /// a name (1-6 letters/digits): the user's persistent network "u<name>".
  std::string user_name;
  /// false: neither the destructor nor a janitor removes it (qcar hosts up).
  bool teardown = true;
  std::string subnet = "10.231.0";  ///< hosts get <subnet>.<1..>/24
};

class Network {
 public:
  /// Creates the bridge and one host per name. Throws HostsError saying what
  /// failed (and removes what it had made).
  explicit Network(const std::vector<std::string>& host_names, NetworkOptions opt = {});
  ~Network();
  Network(const Network&) = delete;
  Network& operator=(const Network&) = delete;

  const std::string& tag() const { return tag_; }
  const std::string& prefix() const { return prefix_; }  ///< namespace prefix "qcar<tag>-"
  const std::string& bridge() const { return bridge_; }
  const std::vector<Host>& hosts() const { return hosts_; }
  const Host& host(const std::string& name) const;  ///< throws HostsError for an unknown name

  /// The argv that runs `path args...` inside `host` (ip netns exec NS path args).
  std::vector<std::string> exec_argv(const std::string& host, const std::string& path,
                                     const std::vector<std::string>& args) const;
  /// Runs fn in a thread that has entered host's network namespace and
  /// waits for it (a socket created there stays in that namespace); fn's
  /// exception is rethrown here.
  void in_host(const std::string& host, const std::function<void()>& fn) const;
  /// Moves the calling thread into host's network namespace (threads it
  /// creates later inherit it). For a process that is one of the hosts'
  /// programs itself (qcar latency's pinger); throws HostsError.
  void enter(const std::string& host) const;
  /// Runs a command inside the host (ip netns exec); output, throws on failure.
  std::string exec(const std::string& host, const std::vector<std::string>& argv, bool check = true) const;

  // --- faults ---
  /// Random loss with probability p in each direction between a and b.
  /// `udp_ports` not empty: only UDP datagrams to those ports (e.g. DDS user
  /// traffic, sparing discovery).
  Fault loss(const std::string& a, const std::string& b, double p, const std::vector<int>& udp_ports = {});
  /// Random loss with probability p of every packet in and out of host a.
  Fault link_loss(const std::string& a, double p, const std::vector<int>& udp_ports = {});
  /// Burst loss between a and b: everything dropped for `on`, passed for
  /// `off`, again and again (starting with a drop), until cleared.
  Fault burst_loss(const std::string& a, const std::string& b, std::chrono::milliseconds on,
                   std::chrono::milliseconds off, const std::vector<int>& udp_ports = {});
  /// Nothing passes between a and b (both directions) until cleared.
  Fault partition(const std::string& a, const std::string& b);
  /// Host a's link down now, up again after `down` (or when cleared).
  Fault link_down_for(const std::string& a, std::chrono::milliseconds down);
  void link_down(const std::string& a);
  void link_up(const std::string& a);
  /// Multicast (239.255.0.0/16, Fast DDS's discovery group) dropped in every host.
  Fault block_multicast();

  /// Deletes every namespace and the bridge (idempotent); the destructor calls it.
  void teardown();

 private:
  Fault iptables_fault(const std::string& what, std::vector<std::pair<std::string, std::vector<std::string>>> rules);
  void start_janitor();
  std::string tag_, prefix_, bridge_;
  std::vector<Host> hosts_;
  bool teardown_ = true, torn_down_ = false;
  int janitor_fd_ = -1;
  int janitor_pid_ = -1;
};

/// One qcar network found on this machine (qcar hosts list).
struct NetworkInfo {
  std::string tag;
  bool stale = false;  ///< pid-tagged and its owner is dead
  std::vector<std::string> namespaces;
  std::vector<std::string> links;  ///< bridge and veths in the root namespace
};
std::vector<NetworkInfo> list_networks();
/// Removes the network with this tag (or, with tag "", every pid-tagged
/// network whose owner is dead); returns the names removed.
std::vector<std::string> remove_network(const std::string& tag);
std::vector<std::string> cleanup_stale();

}  // namespace qcar::hosts
