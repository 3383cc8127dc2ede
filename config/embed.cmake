# Writes a C++ file holding the reference parameter file as a string.
file(READ "${IN}" text)
file(WRITE "${OUT}" "// Generated from config/rig-parameters.toml. Do not edit.\n#include <string_view>\nnamespace qcar::config {\nstd::string_view reference_toml_text() {\n  static constexpr char kText[] = R\"QCARTOML(${text})QCARTOML\";\n  return {kText, sizeof(kText) - 1};\n}\n}  // namespace qcar::config\n")
