// Control laws from shared libraries (see plugin_law.h).
#include "qcar/controller/plugin_law.h"

#include <dlfcn.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>

#include <fmt/format.h>

#include "qcar/controller/hook_laws.h"

namespace qcar::controller {

namespace fs = std::filesystem;

std::string resolve_plugin_path(const std::string& path) {
  if (path.empty()) throw PluginError("plugin: no library given (expected plugin:PATH.so)");
  if (path.find('/') != std::string::npos) return path;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path p = exe.parent_path().parent_path() / "lib" / "qcar" / "laws" / path;
    if (fs::exists(p)) return p.string();
  }
  return path;  // dlopen's own search (LD_LIBRARY_PATH, ...) and its message
}

PluginLaw::PluginLaw(const std::string& path, const config::Params& params, const std::string& law_config)
    : path_(resolve_plugin_path(path)) {
  ::dlerror();
  void* h = ::dlopen(path_.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!h) {
    const char* e = ::dlerror();
    throw PluginError(fmt::format("plugin {}: cannot load: {}", path_, e ? e : "unknown dlopen error"));
  }
  lib_ = std::shared_ptr<void>(h, [](void* p) { ::dlclose(p); });
  auto entry = reinterpret_cast<qcar_law_entry_fn>(::dlsym(h, QCAR_LAW_ENTRY_SYMBOL));
  if (!entry)
    throw PluginError(fmt::format("plugin {}: no entry point {} (not a qcar control-law plugin?)", path_,
                                  QCAR_LAW_ENTRY_SYMBOL));
  api_ = entry();
  if (!api_) throw PluginError(fmt::format("plugin {}: {} returned no API", path_, QCAR_LAW_ENTRY_SYMBOL));
  if (api_->abi_version != QCAR_LAW_ABI_VERSION)
    throw PluginError(fmt::format("plugin {}: ABI version {}, this qcar loads ABI version {} (rebuild it against this SDK)",
                                  path_, api_->abi_version, QCAR_LAW_ABI_VERSION));
  if (!api_->create || !api_->update || !api_->destroy || !api_->name)
    throw PluginError(fmt::format("plugin {}: its API lacks create, update, destroy or name", path_));
  LawSetup setup(params, law_config);  // a bad config file: std::invalid_argument naming it
  char err[512] = {0};
  auto make = [&]() {
    void* l = api_->create(&setup.init(), err, sizeof err);
    if (!l)
      throw PluginError(fmt::format("plugin {} ({}): create failed: {}", path_, api_->name, err[0] ? err : "no reason given"));
    return l;
  };
  // Probe: a fresh instance answers a zero measurement; a non-finite answer refuses the plugin.
  {
    void* probe = make();
    const qcar_measurement zero{};
    const double ua = api_->update(probe, &zero);
    api_->destroy(probe);
    if (!std::isfinite(ua))
      throw PluginError(fmt::format("plugin {} ({}): non-finite command {} for a zero measurement", path_, api_->name, ua));
  }
  law_ = make();
}

PluginLaw::~PluginLaw() {
  if (law_) api_->destroy(law_);
}

std::string PluginLaw::name() const { return std::string("plugin:") + api_->name; }

Command PluginLaw::update(const Measurement& m) {
  const qcar_measurement s = to_sdk(m);
  const double ua = api_->update(law_, &s);
  if (std::isfinite(ua)) return {m.seq, m.t, ua};
  if (refused_++ == 0)
    std::fprintf(stderr, "plugin %s (%s): non-finite command at period %llu refused: ua = 0 applied instead (counted)\n",
                 path_.c_str(), api_->name, static_cast<unsigned long long>(m.seq));
  return {m.seq, m.t, 0.0, true};
}

}  // namespace qcar::controller
