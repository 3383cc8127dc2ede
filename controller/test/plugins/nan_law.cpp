// Test plugin: ua = -gain Xb' (a plain skyhook on the valve), but NaN from
// period nan_from on (nan_from = 0: already for the loader's probe).
#include <limits>

#include "qcar/sdk/law.hpp"

namespace {

class NanLaw final : public qcar::sdk::Law {
 public:
  NanLaw(const qcar_law_init&, const qcar::sdk::Config& cfg)
      : gain_(cfg.get("gain", 100.0)), from_(static_cast<unsigned long long>(cfg.get("nan_from", 500))) {
    cfg.check_known({"gain", "nan_from"});
  }
  double update(const qcar_measurement& m) override {
    return m.seq >= from_ ? std::numeric_limits<double>::quiet_NaN() : -gain_ * m.vb;
  }

 private:
  double gain_;
  unsigned long long from_;
};

}  // namespace

QCAR_LAW_PLUGIN("nan-after", NanLaw)
