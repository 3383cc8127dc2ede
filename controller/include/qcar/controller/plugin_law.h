#pragma once
// A control law from a shared library built against the SDK (qcar/sdk/law.h):
//   --law plugin:PATH.so [--law-config FILE.toml]
// PATH with a '/' is taken as given; a bare file name is looked up in the
// plugin directory next to the executable, <bin>/../lib/qcar/laws/ (where
// the build tree and `cmake --install` put qcar's example plugins).
//
// Refused, with a PluginError naming the file: a library that does not load
// (dlopen), lacks the entry point qcar_law_entry, has another ABI version,
// whose create() fails, or whose first answer (to a zero measurement, on a
// probe instance) is not finite. At run time a non-finite answer is never
// applied: the command is the fallback ua = 0 (the valve at null, what the
// plant falls back to), marked Command::refused, and counted (refused()).
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>

#include "qcar/controller/law.h"
#include "qcar/controller/law_setup.h"
#include "qcar/sdk/law.h"

namespace qcar::controller {

class PluginError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// Where a plugin named by `path` is looked for (see above).
std::string resolve_plugin_path(const std::string& path);

class PluginLaw final : public ControlLaw {
 public:
  PluginLaw(const std::string& path, const config::Params& params, const std::string& law_config);
  ~PluginLaw() override;
  PluginLaw(const PluginLaw&) = delete;
  PluginLaw& operator=(const PluginLaw&) = delete;

  Command update(const Measurement& m) override;
  /// "plugin:" + the name the library gives.
  std::string name() const override;
  const std::string& path() const { return path_; }
  /// Non-finite answers refused so far (each replaced by ua = 0).
  std::uint64_t refused() const { return refused_; }

 private:
  std::string path_;
  std::shared_ptr<void> lib_;  // dlclose last
  const qcar_law_api* api_ = nullptr;
  void* law_ = nullptr;
  std::uint64_t refused_ = 0;
};

}  // namespace qcar::controller
