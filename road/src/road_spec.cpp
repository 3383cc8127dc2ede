// RoadSpec: "step" | "iso:CLASS:KMH[:SEED]".
#include <cctype>
#include <charconv>
#include <cmath>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

#include <fmt/format.h>

#include "qcar/road/road.h"

namespace qcar::road {
namespace {

std::vector<std::string> split(const std::string& text, char sep) {
  std::vector<std::string> parts;
  std::string::size_type start = 0;
  for (;;) {
    const auto pos = text.find(sep, start);
    parts.push_back(text.substr(start, pos == std::string::npos ? std::string::npos : pos - start));
    if (pos == std::string::npos) break;
    start = pos + 1;
  }
  return parts;
}

[[noreturn]] void bad(const std::string& text, const std::string& why) {
  throw std::invalid_argument(fmt::format(
      "RoadSpec::parse: bad road \"{}\": {} (expected \"step\" or \"iso:CLASS:KMH[:SEED]\", "
      "e.g. iso:D:100:7)",
      text, why));
}

}  // namespace

RoadSpec RoadSpec::parse(const std::string& text) {
  RoadSpec spec;
  if (text == "step") {
    spec.kind = Kind::Step;
    return spec;
  }
  const auto parts = split(text, ':');
  if (parts.empty() || parts[0] != "iso") bad(text, "unknown road kind");
  if (parts.size() < 3 || parts.size() > 4) bad(text, "an ISO road needs a class and a speed");
  spec.kind = Kind::Iso;

  const std::string& cls = parts[1];
  if (cls.size() != 1 || std::toupper(static_cast<unsigned char>(cls[0])) < 'A' ||
      std::toupper(static_cast<unsigned char>(cls[0])) > 'E')
    bad(text, fmt::format("road class \"{}\" is not one of A..E", cls));
  spec.iso_class = static_cast<char>(std::toupper(static_cast<unsigned char>(cls[0])));

  const std::string& kmh = parts[2];
  double speed = 0;
  const auto r = std::from_chars(kmh.data(), kmh.data() + kmh.size(), speed);
  if (kmh.empty() || r.ec != std::errc() || r.ptr != kmh.data() + kmh.size() ||
      !std::isfinite(speed) || !(speed > 0))
    bad(text, fmt::format("speed \"{}\" is not a positive number of km/h", kmh));
  spec.speed_kmh = speed;

  if (parts.size() == 4) {
    const std::string& s = parts[3];
    std::uint64_t seed = 0;
    const auto rs = std::from_chars(s.data(), s.data() + s.size(), seed);
    if (s.empty() || rs.ec != std::errc() || rs.ptr != s.data() + s.size())
      bad(text, fmt::format("seed \"{}\" is not an unsigned integer", s));
    spec.seed = seed;
  }
  return spec;
}

std::string RoadSpec::to_string() const {
  if (kind == Kind::Step) return "step";
  return fmt::format("iso:{}:{}:{}", iso_class, speed_kmh, seed);
}

}  // namespace qcar::road
