#pragma once
// Helpers of the campaign tests: run the real qcar executable, read files.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "qcar/test/support.h"

namespace qcar::campaign::test {

inline std::string qcar() { return QCAR_BIN_DIR "/qcar"; }

using qcar::test::slurp;
using qcar::test::spit;

struct Result {
  int status = -1;
  std::string out, err;
};

/// Runs a shell command line; its exit status, stdout and stderr.
inline Result sh(const std::string& cmd) {
  static int n = 0;
  const std::string err = std::filesystem::temp_directory_path() / ("qcar-campaign-test-" + std::to_string(getpid()) + "-" + std::to_string(++n) + ".err");
  Result r;
  FILE* p = popen((cmd + " 2>" + err).c_str(), "r");
  char buf[4096];
  for (std::size_t k; (k = std::fread(buf, 1, sizeof buf, p)) > 0;) r.out.append(buf, k);
  const int st = pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  r.err = slurp(err);
  std::filesystem::remove(err);
  return r;
}

/// "job-0007" for 7 (designs of up to 9999 jobs).
inline std::string fmt_id(int i) {
  char b[32];
  std::snprintf(b, sizeof b, "job-%04d", i);
  return b;
}

/// A fresh folder for one test, removed afterwards unless the test failed (to look into).
struct Scratch {
  explicit Scratch(const std::string& name)
      : path((std::filesystem::temp_directory_path() / ("qcar-campaign-" + name + "-" + std::to_string(getpid()))).string()) {
    std::filesystem::remove_all(path);
    std::filesystem::create_directories(path);
  }
  ~Scratch() {
    if (!::testing::Test::HasFailure()) {
      std::error_code ec;
      std::filesystem::remove_all(path, ec);
    }
  }
  Scratch(const Scratch&) = delete;
  Scratch& operator=(const Scratch&) = delete;
  std::string path;
};

/// Result files (jobs/*.json) in an output folder.
inline std::size_t result_count(const std::string& out) {
  std::size_t n = 0;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(out + "/jobs", ec))
    if (e.path().extension() == ".json") ++n;
  return n;
}

}  // namespace qcar::campaign::test
