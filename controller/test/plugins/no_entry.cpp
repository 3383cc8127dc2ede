// Test plugin: a shared library without the entry point qcar_law_entry.
extern "C" __attribute__((visibility("default"))) double qcar_something_else(double x) { return 2 * x; }
