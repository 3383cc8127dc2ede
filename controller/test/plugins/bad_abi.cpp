// Test plugin: a law built for another ABI version (the loader must refuse it).
#include "qcar/sdk/law.h"

namespace {
void* create(const qcar_law_init*, char*, size_t) { return nullptr; }
double update(void*, const qcar_measurement*) { return 0; }
void destroy(void*) {}
}  // namespace

extern "C" __attribute__((visibility("default"))) const qcar_law_api* qcar_law_entry(void) {
  static const qcar_law_api api = {QCAR_LAW_ABI_VERSION + 1000u, "bad-abi", &create, &update, &destroy};
  return &api;
}
