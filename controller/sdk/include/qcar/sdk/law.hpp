// qcar control-law SDK, C++ side: write a class, export it with one macro.
//
//   #include <qcar/sdk/law.hpp>
//   class MyLaw final : public qcar::sdk::Law {
//    public:
//     MyLaw(const qcar_law_init& init, const qcar::sdk::Config& cfg)
//         : gain_(cfg.get("gain", 1.0)), limit_(init.voltage_limit) { cfg.check_known({"gain"}); }
//     double update(const qcar_measurement& m) override { return qcar::sdk::clamp(-gain_ * m.vb, limit_); }
//    private:
//     double gain_, limit_;
//   };
//   QCAR_LAW_PLUGIN("my-law", MyLaw)
//
// Header only: a plugin needs nothing else from qcar (find_package(qcar),
// target qcar::sdk). An exception thrown by the constructor becomes the
// loader's error message; update() must not throw (it is noexcept across
// the C boundary: an exception there terminates the process).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <initializer_list>
#include <stdexcept>
#include <string>

#include "qcar/sdk/law.h"

namespace qcar::sdk {

/// The law config's numbers, looked up by key.
class Config {
 public:
  explicit Config(const qcar_law_init& init) : init_(&init) {}
  bool has(const std::string& key) const { return find(key) != nullptr; }
  double get(const std::string& key, double fallback) const {
    const qcar_law_param* p = find(key);
    return p ? p->value : fallback;
  }
  /// Throws std::invalid_argument naming the first key not in `known` (and the file).
  void check_known(std::initializer_list<const char*> known) const {
    for (std::size_t i = 0; i < init_->n_params; ++i) {
      const std::string k = init_->params[i].key;
      if (std::none_of(known.begin(), known.end(), [&](const char* n) { return k == n; })) {
        std::string list;
        for (const char* n : known) list += (list.empty() ? "" : ", ") + std::string(n);
        throw std::invalid_argument("law config " + std::string(init_->config_path) + ": unknown key '" + k +
                                    "' (known: " + list + ")");
      }
    }
  }

 private:
  const qcar_law_param* find(const std::string& key) const {
    for (std::size_t i = 0; i < init_->n_params; ++i)
      if (key == init_->params[i].key) return &init_->params[i];
    return nullptr;
  }
  const qcar_law_init* init_;
};

/// ua limited to +-limit (the D/A range).
inline double clamp(double ua, double limit) { return std::clamp(ua, -limit, limit); }

class Law {
 public:
  virtual ~Law() = default;
  /// ua_k [V] for measurement k.
  virtual double update(const qcar_measurement& m) = 0;
};

namespace detail {
template <class L>
void* create(const qcar_law_init* init, char* error, std::size_t error_size) {
  try {
    if (init->abi_version != QCAR_LAW_ABI_VERSION)
      throw std::runtime_error("built for ABI " + std::to_string(QCAR_LAW_ABI_VERSION) + ", loader has " +
                               std::to_string(init->abi_version));
    const Config cfg(*init);
    return static_cast<Law*>(new L(*init, cfg));
  } catch (const std::exception& e) {
    if (error && error_size) std::snprintf(error, error_size, "%s", e.what());
  } catch (...) {
    if (error && error_size) std::snprintf(error, error_size, "unknown exception");
  }
  return nullptr;
}
inline double update(void* law, const qcar_measurement* m) { return static_cast<Law*>(law)->update(*m); }
inline void destroy(void* law) { delete static_cast<Law*>(law); }
}  // namespace detail

}  // namespace qcar::sdk

/// Exports CLASS (constructed from (const qcar_law_init&, const qcar::sdk::Config&))
/// as the plugin's law under NAME.
#define QCAR_LAW_PLUGIN(NAME, CLASS)                                                                     \
  extern "C" __attribute__((visibility("default"))) const qcar_law_api* qcar_law_entry(void) {           \
    static const qcar_law_api api = {QCAR_LAW_ABI_VERSION, NAME, &::qcar::sdk::detail::create<CLASS>,    \
                                     &::qcar::sdk::detail::update, &::qcar::sdk::detail::destroy};       \
    return &api;                                                                                         \
  }
