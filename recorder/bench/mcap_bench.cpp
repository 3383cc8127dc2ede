// MCAP writer/reader throughput (Google Benchmark). Payloads are qcar-like
// CDR messages (encapsulation + 8-byte fields of smooth signals) so zstd
// sees realistic data. Files go to $TMPDIR.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "qcar/recorder/mcap.h"

namespace mc = qcar::recorder::mcap;
namespace fs = std::filesystem;

namespace {

std::string temp_file(const char* name) {
  return (fs::temp_directory_path() / (std::string("qcar_mcap_bench_") + std::to_string(::getpid()) + name)).string();
}

// A CDR_LE message of `fields` 8-byte fields: rig, seq, t, then smooth doubles.
void fill(std::vector<std::uint8_t>& p, std::size_t fields, std::uint64_t k, double rate_hz) {
  p.assign(4 + 8 * fields, 0);
  p[1] = 1;
  const auto put = [&](std::size_t i, auto v) { std::memcpy(p.data() + 4 + 8 * i, &v, 8); };
  put(0, std::uint64_t{1});
  put(1, k);
  const double t = static_cast<double>(k) / rate_hz;
  put(2, t);
  for (std::size_t i = 3; i < fields; ++i) put(i, 0.01 * std::sin(2.0 * M_PI * (1.0 + static_cast<double>(i)) * t));
}

// The four 1 kHz topics of a default run: road (5 fields), measurement (13),
// command (7), state (20).
constexpr std::size_t kFields[4] = {5, 13, 7, 20};

void write_run(const std::string& path, const mc::WriterOptions& opt, std::uint64_t periods, double rate_hz,
               std::uint64_t* bytes_in) {
  mc::Writer w(path, opt);
  std::uint16_t ch[4];
  const char* topics[4] = {"qcar/road", "qcar/measurement", "qcar/command", "qcar/state"};
  const std::uint8_t idl[] = "module qcar { module msg { struct X { double x; }; }; };";
  const auto s = w.add_schema("qcar::msg::X", "omgidl", mc::ByteSpan(idl, sizeof idl - 1));
  for (int i = 0; i < 4; ++i) ch[i] = w.add_channel(s, topics[i], "cdr", {{"reliability", "RELIABLE"}});
  std::vector<std::uint8_t> p;
  for (std::uint64_t k = 0; k < periods; ++k) {
    const auto t_ns = static_cast<std::uint64_t>(static_cast<double>(k) * 1e9 / rate_hz);
    for (int i = 0; i < 4; ++i) {
      fill(p, kFields[i], k, rate_hz);
      w.write(mc::MessageView{ch[i], static_cast<std::uint32_t>(k), t_ns + static_cast<std::uint64_t>(i),
                              t_ns + static_cast<std::uint64_t>(i), p});
      *bytes_in += p.size();
    }
  }
  w.close();
}

// Writes 2.5 s of a 4-topic run at `rate` periods/s (total rate 4x).
void BM_Write(benchmark::State& state, std::string compression, bool sync) {
  const auto path = temp_file("_w.mcap");
  mc::WriterOptions opt;
  opt.compression = compression;
  opt.sync = sync;
  const double rate = 2500.0;  // 4 topics -> 10 kHz total
  const std::uint64_t periods = 6250;
  std::uint64_t payload = 0, messages = 0;
  std::uintmax_t file = 0;
  for (auto _ : state) {
    write_run(path, opt, periods, rate, &payload);
    messages += 4 * periods;
    file = fs::file_size(path);
  }
  state.counters["msgs/s"] = benchmark::Counter(static_cast<double>(messages), benchmark::Counter::kIsRate);
  state.counters["payload_MB/s"] =
      benchmark::Counter(static_cast<double>(payload) / 1e6, benchmark::Counter::kIsRate);
  state.counters["file_bytes_per_sim_s"] = static_cast<double>(file) / (static_cast<double>(periods) / rate);
  state.counters["compression_ratio"] =
      static_cast<double>(payload) / static_cast<double>(state.iterations()) / static_cast<double>(file);
  fs::remove(path);
}
BENCHMARK_CAPTURE(BM_Write, zstd, std::string("zstd"), false)->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK_CAPTURE(BM_Write, none, std::string(""), false)->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK_CAPTURE(BM_Write, zstd_fdatasync, std::string("zstd"), true)->Unit(benchmark::kMillisecond)->MinTime(1.0);

// File size per simulated second of a default run (1 kHz control, 4 topics).
void BM_DefaultRunFileSize(benchmark::State& state) {
  const auto path = temp_file("_d.mcap");
  std::uint64_t payload = 0;
  std::uintmax_t file = 0;
  for (auto _ : state) {
    write_run(path, {}, 10000, 1000.0, &payload);  // 10 simulated seconds
    file = fs::file_size(path);
  }
  state.counters["file_bytes_per_sim_s"] = static_cast<double>(file) / 10.0;
  state.counters["payload_bytes_per_sim_s"] = static_cast<double>(payload) / static_cast<double>(state.iterations()) / 10.0;
  fs::remove(path);
}
BENCHMARK(BM_DefaultRunFileSize)->Unit(benchmark::kMillisecond)->Iterations(3);

// Streaming read (decompress, CRCs, every message visited).
void BM_ReadAll(benchmark::State& state) {
  const auto path = temp_file("_r.mcap");
  std::uint64_t payload = 0;
  write_run(path, {}, 6250, 2500.0, &payload);
  const auto bytes = mc::load_file(path);
  struct Count : mc::Visitor {
    std::uint64_t n = 0, b = 0;
    void on_message(const mc::MessageView& m) override {
      ++n;
      b += m.data.size();
    }
  };
  std::uint64_t messages = 0, data = 0;
  for (auto _ : state) {
    Count c;
    mc::scan(bytes, c);
    messages += c.n;
    data += c.b;
  }
  state.counters["msgs/s"] = benchmark::Counter(static_cast<double>(messages), benchmark::Counter::kIsRate);
  state.counters["payload_MB/s"] = benchmark::Counter(static_cast<double>(data) / 1e6, benchmark::Counter::kIsRate);
  fs::remove(path);
}
BENCHMARK(BM_ReadAll)->Unit(benchmark::kMillisecond)->MinTime(1.0);

}  // namespace

BENCHMARK_MAIN();
