// Parameter-set provenance: hash and differences (provenance.h).
#include "qcar/config/provenance.h"

#include <cstdint>
#include <map>
#include <sstream>

#include <fmt/format.h>

#include "qcar/config/load.h"

namespace qcar::config {

namespace {

/// (section.key, value text) in file order, from the to_toml layout.
std::vector<std::pair<std::string, std::string>> flat(const Params& p) {
  std::vector<std::pair<std::string, std::string>> out;
  std::istringstream in(to_toml(p));
  std::string section;
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    if (line[0] == '[') {
      section = line.substr(1, line.find(']') - 1);
      continue;
    }
    const auto eq = line.find(" = ");
    if (eq == std::string::npos) continue;
    out.emplace_back(section + "." + line.substr(0, eq), line.substr(eq + 3));
  }
  return out;
}

}  // namespace

std::string params_hash(const Params& p) {
  std::uint64_t h = 1469598103934665603ULL;
  std::istringstream in(to_toml(p));
  for (std::string line; std::getline(in, line);) {
    if (!line.empty() && line[0] == '#') continue;
    for (const unsigned char c : line + "\n") {
      h ^= c;
      h *= 1099511628211ULL;
    }
  }
  return fmt::format("fnv1a64:{:016x}", h);
}

std::vector<ParamDiff> params_diff(const Params& p, const Params& reference) {
  const auto a = flat(p);
  std::map<std::string, std::string> b;
  for (auto& [k, v] : flat(reference)) b[k] = v;
  std::vector<ParamDiff> out;
  for (const auto& [k, v] : a) {
    const auto it = b.find(k);
    if (it == b.end() || it->second != v) out.push_back({k, v, it == b.end() ? std::string() : it->second});
  }
  return out;
}

std::vector<ParamDiff> params_diff(const Params& p) {
  return params_diff(p, apply_preset(reference_params(), p.paper_design_applied ? Preset::PaperDesign : Preset::Table));
}

std::string diff_line(const std::vector<ParamDiff>& d) {
  std::string s;
  for (const auto& x : d) s += (s.empty() ? "" : "; ") + x.key + " = " + x.value;
  return s;
}

std::string overlay_from_diff_line(const std::string& line) {
  std::map<std::string, std::vector<std::string>> sections;
  std::vector<std::string> order;
  std::size_t pos = 0;
  while (pos < line.size()) {
    auto end = line.find("; ", pos);
    if (end == std::string::npos) end = line.size();
    const std::string item = line.substr(pos, end - pos);
    pos = end + 2;
    const auto eq = item.find(" = ");
    if (eq == std::string::npos) throw ConfigError(fmt::format("parameter differences '{}': '{}' is not KEY = VALUE", line, item));
    const std::string key = item.substr(0, eq);
    const auto dot = key.rfind('.');
    if (dot == std::string::npos) throw ConfigError(fmt::format("parameter differences: key '{}' has no section", key));
    const std::string sec = key.substr(0, dot);
    if (!sections.count(sec)) order.push_back(sec);
    sections[sec].push_back(key.substr(dot + 1) + " = " + item.substr(eq + 3));
  }
  std::string out;
  for (const auto& sec : order) {
    out += "[" + sec + "]\n";
    for (const auto& kv : sections[sec]) out += kv + "\n";
  }
  return out;
}

}  // namespace qcar::config
