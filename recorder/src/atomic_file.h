#pragma once
// Atomic file replacement: write a temporary file in the target's directory,
// fsync it, rename it over the target, fsync the directory. On any error the
// temporary is removed and nothing is left at `path`.
#include <string>
#include <string_view>

namespace qcar::recorder {

/// Throws std::runtime_error naming `who`, the path and the cause.
void write_file_atomically(const std::string& path, std::string_view bytes, const std::string& who);

}  // namespace qcar::recorder
