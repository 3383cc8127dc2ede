#pragma once
// What every cross-process integration test needs: the binaries under test,
// a fresh directory per test (kept when the test fails, for its logs), files
// read and written whole, argument lists, and a bounded wait for a child.
// Each test target defines QCAR_BIN_DIR and QCAR_PROFILES_FILE.
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <functional>
#include <thread>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "qcar/idl/launch.h"

namespace qcar::test {

/// A qcar binary of this build (idl::find_binary with the build tree's bin/).
inline std::string bin(const std::string& name) { return idl::find_binary(name, QCAR_BIN_DIR); }

/// A fresh directory for one test's files: PREFIX<pid>_<test name>[_<n>],
/// removed at the end unless the test failed.
struct TempDir {
  std::filesystem::path path;
  explicit TempDir(const std::string& prefix = "qcar_test_") {
    static int made = 0;  // a second directory in the same test gets a number
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path = std::filesystem::temp_directory_path() /
           (prefix + std::to_string(getpid()) + "_" + (info ? info->name() : "none") +
            (made++ ? "_" + std::to_string(made) : std::string()));
    std::filesystem::remove_all(path);
    std::filesystem::create_directories(path);
  }
  ~TempDir() {
    if (!::testing::Test::HasFailure()) std::filesystem::remove_all(path);
  }
  std::string operator/(const std::string& f) const { return (path / f).string(); }
  std::string file(const std::string& f) const { return *this / f; }
};

inline std::string slurp(const std::string& path) {
  std::ifstream f(path);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

inline void spit(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

/// --domain N --profiles FILE: what every DDS process of a test gets.
inline std::vector<std::string> common(int domain) {
  return {"--domain", std::to_string(domain), "--profiles", QCAR_PROFILES_FILE};
}

inline std::vector<std::string> operator+(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

/// The child's exit code; a child still running after `timeout` is a test
/// failure, and is stopped (SIGTERM, then SIGKILL).
/// Polls `pred` every 20 ms for up to `timeout`: a test waits for a condition, never for a fixed time.
inline bool eventually(const std::function<bool()>& pred, std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return pred();
}

inline int wait_ok(idl::Process& p, std::chrono::milliseconds timeout) {
  auto c = p.wait(timeout);
  if (!c) {
    ADD_FAILURE() << p.name() << " did not exit within " << timeout.count() << " ms";
    return p.stop();
  }
  return *c;
}

}  // namespace qcar::test
