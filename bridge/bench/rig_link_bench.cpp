// rig_link_bench: what the rig link costs per period on this machine.
//   encode/decode of a MEASUREMENT and a COMMAND, CRC-32 over a measurement
//   frame's body, and the loopback round trip measurement k -> command k
//   (single thread: sockets and kernel only; PC thread: plus a thread wake-up,
//   as qcar-bridge and the emulator are separate processes), how late a
//   wait returns after its deadline, and a 1 kHz rig with the link's own round
//   trip and jitter statistics (PcLink::timing()).
#include <benchmark/benchmark.h>
#include <sys/prctl.h>

#include <algorithm>
#include <atomic>
#include <thread>

#include "qcar/bridge/rig_link.h"

namespace qb = qcar::bridge;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

namespace {

qb::MeasurementFrame sample(std::uint64_t k) {
  qb::MeasurementFrame m;
  m.seq = k;
  m.rig_time_ns = static_cast<std::int64_t>(k) * 1'000'000;
  m.rig = 1;
  m.t = 1e-3 * static_cast<double>(k);
  m.xr = 0.01;
  m.xb = 0.02;
  m.xw = 0.015;
  m.p1 = 2.1e6;
  m.p2 = 1.9e6;
  return m;
}

void BM_Crc32MeasurementBody(benchmark::State& s) {
  const auto f = qb::encode(sample(1));
  for (auto _ : s) benchmark::DoNotOptimize(qb::crc32(f.data(), f.size() - 4));
  s.SetBytesProcessed(static_cast<std::int64_t>(s.iterations() * (f.size() - 4)));
}
BENCHMARK(BM_Crc32MeasurementBody);

void BM_EncodeMeasurement(benchmark::State& s) {
  std::uint8_t buf[qb::kMeasurementFrameSize];
  qb::MeasurementFrame m = sample(1);
  for (auto _ : s) {
    ++m.seq;
    qb::encode_into(m, buf);
    benchmark::DoNotOptimize(buf);
  }
}
BENCHMARK(BM_EncodeMeasurement);

void BM_DecodeMeasurement(benchmark::State& s) {
  const auto f = qb::encode(sample(1));
  for (auto _ : s) benchmark::DoNotOptimize(qb::decode(f.data(), f.size()));
}
BENCHMARK(BM_DecodeMeasurement);

void BM_EncodeCommand(benchmark::State& s) {
  std::uint8_t buf[qb::kCommandFrameSize];
  qb::CommandFrame c;
  c.rig = 1;
  c.ua = 0.5;
  for (auto _ : s) {
    ++c.seq;
    qb::encode_into(c, buf);
    benchmark::DoNotOptimize(buf);
  }
}
BENCHMARK(BM_EncodeCommand);

void BM_DecodeCommand(benchmark::State& s) {
  qb::CommandFrame c;
  c.rig = 1;
  c.ua = 0.5;
  const auto f = qb::encode(c);
  for (auto _ : s) benchmark::DoNotOptimize(qb::decode(f.data(), f.size()));
}
BENCHMARK(BM_DecodeCommand);

qb::CommandFrame answer(const qb::MeasurementFrame& m) {
  qb::CommandFrame c;
  c.seq = m.seq;
  c.rig_time_ns = m.rig_time_ns;
  c.rig = m.rig;
  c.ua = 0.1;
  return c;
}

/// Rig sends measurement k, PC receives and answers, rig takes command k: one thread.
void BM_LoopbackRoundTripSingleThread(benchmark::State& s) {
  qb::RigLink rig("127.0.0.1:0", 1);
  qb::PcLink pc("127.0.0.1:" + std::to_string(rig.port()), 1);
  pc.send_hello();
  if (!rig.wait_peer(2000ms)) {
    s.SkipWithError("no HELLO");
    return;
  }
  std::uint64_t k = 0;
  for (auto _ : s) {
    const auto m = sample(++k);
    rig.send_measurement(m);
    auto got = pc.wait_measurement(1s);
    if (!got) {
      s.SkipWithError("measurement lost");
      return;
    }
    pc.send_command(answer(*got));
    if (!rig.wait_command(k, Clock::now() + 1s)) {
      s.SkipWithError("command lost");
      return;
    }
  }
  s.counters["rig_rtt_last_us"] = static_cast<double>(rig.last_rtt_ns()) / 1e3;
}
BENCHMARK(BM_LoopbackRoundTripSingleThread)->UseRealTime();

/// The same with the PC on its own thread (a wake-up each way).
void BM_LoopbackRoundTripPcThread(benchmark::State& s) {
  qb::RigLink rig("127.0.0.1:0", 1);
  qb::PcLink pc("127.0.0.1:" + std::to_string(rig.port()), 1);
  std::atomic<bool> stop{false};
  std::thread pc_thread([&] {
    while (!stop) {
      if (auto m = pc.wait_measurement(20ms)) pc.send_command(answer(*m));
    }
  });
  if (!rig.wait_peer(2000ms)) {
    stop = true;
    pc_thread.join();
    s.SkipWithError("no HELLO");
    return;
  }
  std::uint64_t k = 0, lost = 0;
  for (auto _ : s) {
    rig.send_measurement(sample(++k));
    if (!rig.wait_command(k, Clock::now() + 100ms)) ++lost;
  }
  stop = true;
  pc_thread.join();
  const auto t = pc.timing();
  s.counters["lost"] = static_cast<double>(lost);
  s.counters["rtt_p50_us"] = t.rtt_p50_ns / 1e3;
  s.counters["rtt_p99_us"] = t.rtt_p99_ns / 1e3;
  s.counters["rtt_max_us"] = t.rtt_max_ns / 1e3;
}
BENCHMARK(BM_LoopbackRoundTripPcThread)->UseRealTime();

/// How late wait_command returns after its deadline when no command comes
/// (the rig's period would slip by this much); arg 1: timer slack 1 ns
/// instead of Linux's default 50 us.
void BM_WaitCommandDeadlineOvershoot(benchmark::State& s) {
  const unsigned long slack = static_cast<unsigned long>(::prctl(PR_GET_TIMERSLACK));
  if (s.range(0) == 1) ::prctl(PR_SET_TIMERSLACK, 1UL);
  qb::RigLink rig("127.0.0.1:0", 1);
  std::vector<double> late_us;
  std::uint64_t k = 0;
  for (auto _ : s) {
    const auto deadline = Clock::now() + 500us;
    benchmark::DoNotOptimize(rig.wait_command(++k, deadline));
    late_us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - deadline).count());
  }
  std::sort(late_us.begin(), late_us.end());
  s.counters["late_p50_us"] = late_us[late_us.size() / 2];
  s.counters["late_p99_us"] = late_us[late_us.size() * 99 / 100];
  ::prctl(PR_SET_TIMERSLACK, slack);
}
BENCHMARK(BM_WaitCommandDeadlineOvershoot)->Arg(0)->Arg(1)->UseRealTime()->Iterations(2000);

/// A 1 kHz rig (deadline = end of the period) and a PC thread answering:
/// 2000 periods; the link's own round trip and jitter statistics.
void BM_Link1kHz(benchmark::State& s) {
  for (auto _ : s) {
    qb::RigLink rig("127.0.0.1:0", 1);
    qb::PcLink pc("127.0.0.1:" + std::to_string(rig.port()), 1, 1000);
    std::atomic<bool> stop{false};
    std::thread pc_thread([&] {
      while (!stop)
        if (auto m = pc.wait_measurement(20ms)) pc.send_command(answer(*m));
    });
    if (!rig.wait_peer(2000ms)) {
      stop = true;
      pc_thread.join();
      s.SkipWithError("no HELLO");
      return;
    }
    qb::Watchdog wd(10);
    std::uint64_t missed = 0;
    auto deadline = Clock::now();
    for (std::uint64_t k = 1; k <= 2000; ++k) {
      deadline += 1ms;
      qb::MeasurementFrame m = sample(k);
      m.rig_time_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                          Clock::now().time_since_epoch()).count();
      rig.send_measurement(m);
      const bool ok = rig.wait_command(k, deadline).has_value();
      missed += !ok;
      wd.update(ok);
      std::this_thread::sleep_until(deadline);
    }
    stop = true;
    pc_thread.join();
    const auto t = pc.timing();
    s.counters["missed"] = static_cast<double>(missed);
    s.counters["wd_trips"] = static_cast<double>(wd.trips());
    s.counters["rtt_p50_us"] = t.rtt_p50_ns / 1e3;
    s.counters["rtt_p99_us"] = t.rtt_p99_ns / 1e3;
    s.counters["rtt_max_us"] = t.rtt_max_ns / 1e3;
    s.counters["jit_p50_us"] = t.jitter_p50_ns / 1e3;
    s.counters["jit_p99_us"] = t.jitter_p99_ns / 1e3;
    s.counters["jit_max_us"] = t.jitter_max_ns / 1e3;
  }
}
BENCHMARK(BM_Link1kHz)->UseRealTime()->Iterations(1)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
