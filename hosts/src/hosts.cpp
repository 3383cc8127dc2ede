// Network namespaces on a bridge, faults, teardown (see hosts.h).
#include "qcar/hosts/hosts.h"

#include <fcntl.h>
#include <sched.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <exception>
#include <map>
#include <mutex>
#include <regex>
#include <set>
#include <sstream>

#include <fmt/format.h>

extern char** environ;

namespace qcar::hosts {

namespace {

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& a : v) s += (s.empty() ? "" : " ") + a;
  return s;
}

std::vector<std::string> words(const std::string& s) {
  std::istringstream in(s);
  std::vector<std::string> out;
  for (std::string w; in >> w;) out.push_back(w);
  return out;
}

std::vector<std::string> lines(const std::string& s) {
  std::istringstream in(s);
  std::vector<std::string> out;
  for (std::string l; std::getline(in, l);)
    if (!l.empty()) out.push_back(l);
  return out;
}

bool pid_alive(long pid) { return pid > 0 && (::kill(static_cast<pid_t>(pid), 0) == 0 || errno == EPERM); }

// Names of the networks (see hosts.h): the tag is "<pid>n<k>" or "u<name>".
const std::regex& ns_re() {
  static const std::regex re("^qcar(([0-9]+)n[0-9]+|u[A-Za-z0-9]+)-.+$");
  return re;
}
const std::regex& link_re() {
  static const std::regex re("^q[bv](([0-9]+)n[0-9]+|u[A-Za-z0-9]+?)(h[0-9]+)?$");
  return re;
}

std::vector<std::string> all_netns() {
  std::vector<std::string> out;
  for (const auto& l : lines(run_command({"ip", "netns", "list"}, false))) {
    const auto w = words(l);
    if (!w.empty()) out.push_back(w[0]);
  }
  return out;
}

std::vector<std::string> all_links() {
  std::vector<std::string> out;
  for (const auto& l : lines(run_command({"ip", "-o", "link", "show"}, false))) {
    // "12: qb123n0: <...>" or "13: qv123n0h1@if2: <...>"
    const auto w = words(l);
    if (w.size() < 2) continue;
    std::string n = w[1];
    if (!n.empty() && n.back() == ':') n.pop_back();
    if (const auto at = n.find('@'); at != std::string::npos) n = n.substr(0, at);
    out.push_back(n);
  }
  return out;
}

std::string fmt_p(double p) { return fmt::format("{:.6f}", p); }

}  // namespace

std::string run_command(const std::vector<std::string>& argv, bool check, int* exit_code) {
  if (argv.empty()) throw HostsError("run_command: empty command");
  int fds[2];
  if (pipe2(fds, O_CLOEXEC) != 0) throw HostsError(std::string("run_command: pipe: ") + std::strerror(errno));
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, fds[1], 1);
  posix_spawn_file_actions_adddup2(&fa, fds[1], 2);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  sigset_t none, all;
  sigemptyset(&none);
  sigfillset(&all);
  posix_spawnattr_setsigmask(&attr, &none);
  posix_spawnattr_setsigdefault(&attr, &all);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
  std::vector<std::string> store = argv;
  std::vector<char*> cargv;
  for (auto& s : store) cargv.push_back(s.data());
  cargv.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawnp(&pid, cargv[0], &fa, &attr, cargv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  posix_spawnattr_destroy(&attr);
  close(fds[1]);
  if (rc != 0) {
    close(fds[0]);
    throw HostsError(fmt::format("cannot run '{}': {}", argv[0], std::strerror(rc)));
  }
  std::string out;
  char buf[4096];
  for (;;) {
    const ssize_t n = read(fds[0], buf, sizeof buf);
    if (n > 0) out.append(buf, static_cast<std::size_t>(n));
    else if (n < 0 && errno == EINTR) continue;
    else break;
  }
  close(fds[0]);
  int st = 0;
  while (waitpid(pid, &st, 0) < 0 && errno == EINTR) {
  }
  const int code = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
  if (exit_code) *exit_code = code;
  if (check && code != 0)
    throw HostsError(fmt::format("'{}' failed (exit code {}): {}", join(argv), code, out));
  return out;
}

std::string unavailable_reason() {
  if (geteuid() != 0) return "not root (network namespaces, veths and bridges need CAP_NET_ADMIN: run as root)";
  int code = 0;
  try {
    run_command({"ip", "-V"}, false, &code);
  } catch (const HostsError& e) {
    return std::string("no `ip` command (Debian package iproute2): ") + e.what();
  }
  try {
    run_command({"iptables", "--version"}, false, &code);
    if (code != 0) return "`iptables --version` failed (Debian package iptables)";
  } catch (const HostsError& e) {
    return std::string("no `iptables` command (Debian package iptables): ") + e.what();
  }
  const std::string probe = fmt::format("qcar{}n99-probe", getpid());
  run_command({"ip", "netns", "del", probe}, false);
  const auto out = run_command({"ip", "netns", "add", probe}, false, &code);
  if (code != 0) return "cannot create a network namespace (`ip netns add`): " + out;
  run_command({"ip", "netns", "del", probe}, false);
  return {};
}

// ---------------------------------------------------------------- Fault

Fault::~Fault() { clear(); }

Fault::Fault(Fault&& o) noexcept
    : what_(std::move(o.what_)), undo_(std::move(o.undo_)), thread_(std::move(o.thread_)), stop_(std::move(o.stop_)) {
  o.undo_ = nullptr;
}

Fault& Fault::operator=(Fault&& o) noexcept {
  if (this != &o) {
    clear();
    what_ = std::move(o.what_);
    undo_ = std::move(o.undo_);
    o.undo_ = nullptr;
    thread_ = std::move(o.thread_);
    stop_ = std::move(o.stop_);
  }
  return *this;
}

void Fault::clear() {
  if (stop_) stop_->store(true);
  if (thread_.joinable()) thread_.join();
  if (undo_) {
    auto u = std::move(undo_);
    undo_ = nullptr;
    try {
      u();
    } catch (const std::exception& e) {
      std::fprintf(stderr, "qcar hosts: warning: undoing fault '%s': %s\n", what_.c_str(), e.what());
    }
  }
}

// ---------------------------------------------------------------- Network

Network::Network(const std::vector<std::string>& host_names, NetworkOptions opt) : teardown_(opt.teardown) {
  if (host_names.empty()) throw HostsError("a network needs at least one host");
  if (host_names.size() > 250) throw HostsError("at most 250 hosts on one network");
  if (const auto why = unavailable_reason(); !why.empty()) throw HostsError("cannot make test hosts: " + why);
  if (opt.user_name.empty()) {
    static std::atomic<int> counter{0};
    tag_ = fmt::format("{}n{}", getpid(), counter++ % 100);
  } else {
    if (opt.user_name.size() > 6 || !std::regex_match(opt.user_name, std::regex("[A-Za-z0-9]+")))
      throw HostsError(fmt::format("network name '{}': 1 to 6 letters or digits", opt.user_name));
    tag_ = "u" + opt.user_name;
  }
  prefix_ = "qcar" + tag_ + "-";
  bridge_ = "qb" + tag_;
  std::set<std::string> seen;
  for (std::size_t i = 0; i < host_names.size(); ++i) {
    const auto& n = host_names[i];
    if (n.empty() || !std::regex_match(n, std::regex("[A-Za-z0-9_.-]+")))
      throw HostsError(fmt::format("host name '{}': letters, digits, '_', '.', '-' only", n));
    if (!seen.insert(n).second) throw HostsError(fmt::format("host name '{}' given twice", n));
    hosts_.push_back(Host{n, prefix_ + n, fmt::format("{}.{}", opt.subnet, i + 1), fmt::format("qv{}h{}", tag_, i + 1)});
  }
  if (!opt.user_name.empty())
    for (const auto& ns : all_netns())
      if (ns.rfind(prefix_, 0) == 0) throw HostsError(fmt::format("a network '{}' exists already (qcar hosts down --name {})", opt.user_name, opt.user_name));
  if (teardown_) start_janitor();
  try {
    run_command({"ip", "link", "add", bridge_, "type", "bridge"});
    // No STP, no forwarding delay: the ports forward at once.
    run_command({"ip", "link", "set", bridge_, "type", "bridge", "stp_state", "0", "forward_delay", "0"});
    // Multicast reaches every port (no IGMP snooping: Fast DDS's groups flood).
    run_command({"ip", "link", "set", bridge_, "type", "bridge", "mcast_snooping", "0"});
    run_command({"ip", "link", "set", bridge_, "up"});
    for (const auto& h : hosts_) {
      run_command({"ip", "netns", "add", h.netns});
      run_command({"ip", "link", "add", h.veth, "type", "veth", "peer", "name", "eth0", "netns", h.netns});
      run_command({"ip", "link", "set", h.veth, "master", bridge_});
      run_command({"ip", "link", "set", h.veth, "up"});
      run_command({"ip", "-n", h.netns, "link", "set", "lo", "up"});
      run_command({"ip", "-n", h.netns, "addr", "add", h.ip + "/24", "dev", "eth0"});
      run_command({"ip", "-n", h.netns, "link", "set", "eth0", "up"});
      run_command({"ip", "-n", h.netns, "route", "add", "224.0.0.0/4", "dev", "eth0"});
    }
  } catch (...) {
    teardown();
    throw;
  }
}

Network::~Network() {
  if (teardown_) teardown();
}

void Network::start_janitor() {
  // The script waits for EOF on stdin (the pipe), then deletes the names.
  const std::string script = fmt::format(
      "trap '' INT TERM HUP; cat >/dev/null; "
      "for n in $(ip netns list | cut -d' ' -f1); do case $n in {}*) ip netns del $n;; esac; done; "
      "ip link del {} 2>/dev/null; exit 0",
      prefix_, bridge_);
  int fds[2];
  if (pipe2(fds, O_CLOEXEC) != 0) throw HostsError(std::string("janitor: pipe: ") + std::strerror(errno));
  const int devnull = open("/dev/null", O_RDWR | O_CLOEXEC);
  const pid_t pid = fork();
  if (pid < 0) {
    close(fds[0]);
    close(fds[1]);
    if (devnull >= 0) close(devnull);
    throw HostsError(std::string("janitor: fork: ") + std::strerror(errno));
  }
  if (pid == 0) {
    // Only async-signal-safe calls between fork and exec.
    setsid();
    dup2(fds[0], 0);
    if (devnull >= 0) {
      dup2(devnull, 1);
      dup2(devnull, 2);
    }
    sigset_t none;
    sigemptyset(&none);
    sigprocmask(SIG_SETMASK, &none, nullptr);
    execl("/bin/sh", "sh", "-c", script.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  close(fds[0]);
  if (devnull >= 0) close(devnull);
  janitor_fd_ = fds[1];
  janitor_pid_ = pid;
}

void Network::teardown() {
  if (torn_down_) return;
  torn_down_ = true;
  for (const auto& h : hosts_) run_command({"ip", "netns", "del", h.netns}, false);
  run_command({"ip", "link", "del", bridge_}, false);
  if (janitor_fd_ >= 0) {
    close(janitor_fd_);  // the janitor finds nothing left and exits
    janitor_fd_ = -1;
  }
  if (janitor_pid_ > 0) {
    int st = 0;
    while (waitpid(janitor_pid_, &st, 0) < 0 && errno == EINTR) {
    }
    janitor_pid_ = -1;
  }
}

const Host& Network::host(const std::string& name) const {
  for (const auto& h : hosts_)
    if (h.name == name) return h;
  std::string list;
  for (const auto& h : hosts_) list += (list.empty() ? "" : ", ") + h.name;
  throw HostsError(fmt::format("no host '{}' on network {} (hosts: {})", name, tag_, list));
}

std::vector<std::string> Network::exec_argv(const std::string& host_name, const std::string& path,
                                            const std::vector<std::string>& args) const {
  std::vector<std::string> v = {"ip", "netns", "exec", host(host_name).netns, path};
  v.insert(v.end(), args.begin(), args.end());
  return v;
}

std::string Network::exec(const std::string& host_name, const std::vector<std::string>& argv, bool check) const {
  std::vector<std::string> v = {"ip", "netns", "exec", host(host_name).netns};
  v.insert(v.end(), argv.begin(), argv.end());
  return run_command(v, check);
}

void Network::enter(const std::string& host_name) const {
  const std::string path = "/var/run/netns/" + host(host_name).netns;
  const int fd = open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw HostsError(fmt::format("open({}): {}", path, std::strerror(errno)));
  const int rc = setns(fd, CLONE_NEWNET);
  const int e = errno;
  close(fd);
  if (rc != 0) throw HostsError(fmt::format("setns({}): {}", path, std::strerror(e)));
}

void Network::in_host(const std::string& host_name, const std::function<void()>& fn) const {
  const std::string path = "/var/run/netns/" + host(host_name).netns;
  std::exception_ptr err;
  std::thread t([&] {
    try {
      const int fd = open(path.c_str(), O_RDONLY | O_CLOEXEC);
      if (fd < 0) throw HostsError(fmt::format("open({}): {}", path, std::strerror(errno)));
      const int rc = setns(fd, CLONE_NEWNET);
      const int e = errno;
      close(fd);
      if (rc != 0) throw HostsError(fmt::format("setns({}): {}", path, std::strerror(e)));
      fn();
    } catch (...) {
      err = std::current_exception();
    }
  });
  t.join();
  if (err) std::rethrow_exception(err);
}

Fault Network::iptables_fault(const std::string& what,
                              std::vector<std::pair<std::string, std::vector<std::string>>> rules) {
  // rules: (host, rule spec after the chain operation); added with -I, removed
  // with -D. The undo names the namespaces itself (no pointer to this
  // Network): a Fault that outlives its network undoes nothing, harmlessly.
  using Rules = std::vector<std::pair<std::string, std::vector<std::string>>>;
  Rules added;
  auto remove = [](const Rules& rs) {
    for (const auto& [ns, spec] : rs) {
      std::vector<std::string> v = {"ip", "netns", "exec", ns, "iptables", "-w", "-D"};
      v.insert(v.end(), spec.begin(), spec.end());
      run_command(v, false);
    }
  };
  try {
    for (const auto& [h, spec] : rules) {
      std::vector<std::string> v = {"iptables", "-w", "-I"};
      v.insert(v.end(), spec.begin(), spec.end());
      exec(h, v);
      added.emplace_back(host(h).netns, spec);
    }
  } catch (...) {
    remove(added);
    throw;
  }
  Fault f;
  f.what_ = what;
  f.undo_ = [remove, added] { remove(added); };
  return f;
}

namespace {
std::vector<std::string> port_match(const std::vector<int>& ports) {
  if (ports.empty()) return {};
  if (ports.size() > 15) throw HostsError("at most 15 UDP ports in one fault (iptables multiport)");
  std::string list;
  for (int port : ports) {
    if (!list.empty()) list += ',';
    list += std::to_string(port);
  }
  return {"-p", "udp", "-m", "multiport", "--dports", list};
}
std::vector<std::pair<std::string, std::vector<std::string>>> between_rules(const Host& a, const Host& b, double p,
                                                                             const std::vector<int>& ports = {}) {
  std::vector<std::string> stat = port_match(ports);
  if (p < 1.0) stat.insert(stat.end(), {"-m", "statistic", "--mode", "random", "--probability", fmt_p(p)});
  auto rule = [&](const Host& at, const Host& from) {
    std::vector<std::string> v = {"INPUT", "-s", from.ip};
    v.insert(v.end(), stat.begin(), stat.end());
    v.insert(v.end(), {"-j", "DROP"});
    return std::make_pair(at.name, v);
  };
  // Dropped once per direction, at the receiver: unicast and multicast alike
  // (a multicast datagram carries its sender's address).
  return {rule(b, a), rule(a, b)};
}
void check_p(double p, const std::string& what) {
  if (!(p >= 0.0 && p <= 1.0)) throw HostsError(fmt::format("{}: probability {} is not in [0, 1]", what, p));
}
}  // namespace

Fault Network::loss(const std::string& a, const std::string& b, double p, const std::vector<int>& udp_ports) {
  check_p(p, "loss");
  if (a == b) throw HostsError("loss: the two hosts are the same ('" + a + "')");
  return iptables_fault(fmt::format("loss {:.1f} % between {} and {}", p * 100, a, b),
                        between_rules(host(a), host(b), p, udp_ports));
}

Fault Network::partition(const std::string& a, const std::string& b) {
  if (a == b) throw HostsError("partition: the two hosts are the same ('" + a + "')");
  return iptables_fault(fmt::format("partition of {} and {}", a, b), between_rules(host(a), host(b), 1.0));
}

Fault Network::link_loss(const std::string& a, double p, const std::vector<int>& udp_ports) {
  check_p(p, "link_loss");
  const auto& h = host(a);
  std::vector<std::string> stat = port_match(udp_ports);
  stat.insert(stat.end(), {"-m", "statistic", "--mode", "random", "--probability", fmt_p(p), "-j", "DROP"});
  std::vector<std::string> in = {"INPUT", "-i", "eth0"}, out = {"OUTPUT", "-o", "eth0"};
  in.insert(in.end(), stat.begin(), stat.end());
  out.insert(out.end(), stat.begin(), stat.end());
  return iptables_fault(fmt::format("loss {:.1f} % on {}'s link", p * 100, a), {{h.name, in}, {h.name, out}});
}

Fault Network::block_multicast() {
  std::vector<std::pair<std::string, std::vector<std::string>>> rules;
  for (const auto& h : hosts_) {
    rules.push_back({h.name, {"OUTPUT", "-d", "239.255.0.0/16", "-j", "DROP"}});
    rules.push_back({h.name, {"INPUT", "-d", "239.255.0.0/16", "-j", "DROP"}});
  }
  return iptables_fault("multicast 239.255.0.0/16 blocked", rules);
}

Fault Network::burst_loss(const std::string& a, const std::string& b, std::chrono::milliseconds on,
                          std::chrono::milliseconds off, const std::vector<int>& udp_ports) {
  if (a == b) throw HostsError("burst_loss: the two hosts are the same ('" + a + "')");
  if (on.count() <= 0 || off.count() <= 0) throw HostsError("burst_loss: on and off must be > 0 ms");
  // One iptables-restore in b's namespace per toggle (b drops what comes
  // from a and what goes to a): one process, atomic, a few ms even on a
  // loaded machine, so the bursts keep their length.
  const Host& hb = host(b);
  const std::string ns = hb.netns, peer = host(a).ip;
  const std::string file = fmt::format("/tmp/{}burst-{}-{}", prefix_, a, b);
  std::string match;
  for (const auto& w : port_match(udp_ports)) match += " " + w;
  auto write_rules = [&](const std::string& path, const char* op) {
    FILE* f = std::fopen(path.c_str(), "w");
    if (!f) throw HostsError(fmt::format("burst_loss: cannot write {}: {}", path, std::strerror(errno)));
    std::fprintf(f, "*filter\n%s INPUT -s %s%s -j DROP\n%s OUTPUT -d %s%s -j DROP\nCOMMIT\n", op, peer.c_str(),
                 match.c_str(), op, peer.c_str(), match.c_str());
    std::fclose(f);
  };
  write_rules(file + ".on", "-I");
  write_rules(file + ".off", "-D");
  Fault f;
  f.what_ = fmt::format("burst loss between {} and {}: {} ms dropped every {} ms", a, b, on.count(),
                        (on + off).count());
  f.stop_ = std::make_shared<std::atomic<bool>>(false);
  auto stop = f.stop_;
  f.thread_ = std::thread([ns, file, on, off, stop] {
    auto sleep = [&](std::chrono::milliseconds d) {
      const auto end = std::chrono::steady_clock::now() + d;
      while (!stop->load() && std::chrono::steady_clock::now() < end)
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
    };
    auto restore = [&](const std::string& which) {
      return run_command({"ip", "netns", "exec", ns, "iptables-restore", "-w", "--noflush", file + which}, false);
    };
    while (!stop->load()) {
      restore(".on");
      sleep(on);
      restore(".off");
      sleep(off);
    }
    std::remove((file + ".on").c_str());
    std::remove((file + ".off").c_str());
  });
  return f;
}

void Network::link_down(const std::string& a) { run_command({"ip", "link", "set", host(a).veth, "down"}); }

void Network::link_up(const std::string& a) { run_command({"ip", "link", "set", host(a).veth, "up"}); }

Fault Network::link_down_for(const std::string& a, std::chrono::milliseconds down) {
  const std::string veth = host(a).veth;
  link_down(a);
  Fault f;
  f.what_ = fmt::format("{}'s link down for {} ms", a, down.count());
  f.stop_ = std::make_shared<std::atomic<bool>>(false);
  auto stop = f.stop_;
  f.thread_ = std::thread([veth, down, stop] {
    const auto end = std::chrono::steady_clock::now() + down;
    while (!stop->load() && std::chrono::steady_clock::now() < end)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    run_command({"ip", "link", "set", veth, "up"}, false);
  });
  return f;
}

// ---------------------------------------------------------------- listing, cleanup

std::vector<NetworkInfo> list_networks() {
  std::map<std::string, NetworkInfo> by_tag;
  std::smatch m;
  for (const auto& ns : all_netns())
    if (std::regex_match(ns, m, ns_re())) {
      auto& n = by_tag[m[1].str()];
      n.tag = m[1].str();
      n.namespaces.push_back(ns);
      if (m[2].matched) n.stale = !pid_alive(std::stol(m[2].str()));
    }
  for (const auto& l : all_links())
    if (std::regex_match(l, m, link_re())) {
      auto& n = by_tag[m[1].str()];
      n.tag = m[1].str();
      n.links.push_back(l);
      if (m[2].matched) n.stale = !pid_alive(std::stol(m[2].str()));
    }
  std::vector<NetworkInfo> out;
  for (auto& [t, n] : by_tag) out.push_back(std::move(n));
  return out;
}

std::vector<std::string> remove_network(const std::string& tag) {
  std::vector<std::string> removed;
  for (const auto& n : list_networks()) {
    if (tag.empty() ? !n.stale : n.tag != tag) continue;
    for (const auto& ns : n.namespaces) {
      run_command({"ip", "netns", "del", ns}, false);
      removed.push_back(ns);
    }
    // Bridge last: deleting a namespace deletes its veth pair.
    for (const auto& l : n.links)
      if (l.rfind("qv", 0) == 0) {
        run_command({"ip", "link", "del", l}, false);
      }
    for (const auto& l : n.links)
      if (l.rfind("qb", 0) == 0) {
        run_command({"ip", "link", "del", l}, false);
        removed.push_back(l);
      }
  }
  return removed;
}

std::vector<std::string> cleanup_stale() { return remove_network(""); }

}  // namespace qcar::hosts
