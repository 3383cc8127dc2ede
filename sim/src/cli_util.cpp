#include "qcar/sim/cli_util.h"

#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <unistd.h>

#include <fmt/format.h>

#include "qcar/config/load.h"
#include "qcar/sim/cli.h"

namespace qcar::sim {
namespace {
int g_exit_code = 0;
}

void set_exit_code(int code) { g_exit_code = code; }
int exit_code() { return g_exit_code; }

config::Params load_cli_params(const std::string& params_file, const std::string& preset) {
  try {
    return config::load_params(params_file, preset);
  } catch (const config::ConfigError& e) {
    throw UsageError(e.what());
  }
}

nlohmann::json to_json(const ResponseMetrics& m) {
  return {{"body_acceleration", {{"max", m.ab_max}, {"min", m.ab_min}, {"rms", m.ab_rms}}},
          {"suspension_displacement", {{"max", m.susp_max}, {"min", m.susp_min}, {"rms", m.susp_rms}}},
          {"tyre_deflection", {{"max", m.tyre_max}, {"min", m.tyre_min}, {"rms", m.tyre_rms}}},
          {"ua", {{"max", m.ua_max}, {"min", m.ua_min}}},
          {"fhyd", {{"max", m.fhyd_max}, {"min", m.fhyd_min}}},
          {"duration", m.duration}};
}

void write_file_atomic(const std::string& path, const std::string& text) {
  const std::string tmp = fmt::format("{}.tmp.{}", path, ::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error(fmt::format("cannot write '{}'", path));
    out << text;
    out.flush();
    if (!out) {
      std::remove(tmp.c_str());
      throw std::runtime_error(fmt::format("writing '{}' failed", path));
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw std::runtime_error(fmt::format("cannot move the output into '{}'", path));
  }
}

}  // namespace qcar::sim
