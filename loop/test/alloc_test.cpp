// The control period allocates nothing once running: qcar::loop driven in
// process with the simulated rig (plant::Rig, SUNDIALS-free fixed step), the
// real PA law, a generated ISO road and the signals file (SignalsStream),
// with every heap allocation of the process counted over 10,000 periods
// after a warm-up of 1,000.
//
// The counter interposes malloc, calloc, realloc and the aligned allocators
// of this executable (ELF symbol interposition: the C++ runtime's operator
// new, Eigen, fmt and libc all come through them), forwarding to glibc's
// own __libc_* entry points. It counts only while `g_counting` is set, which
// the loop's sink switches on at period 1,000 and off at period 11,000, so
// the window covers whole periods: emit, law, arbitration, the rig's step,
// the road, and the sink.
//
// What it does not cover (docs/realtime.md): the DDS side of qcar-plant /
// qcar-controller (Fast DDS's own write/take paths), which run in other
// processes.
#include <malloc.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <vector>

#include <gtest/gtest.h>

#include "qcar/config/load.h"
#include "qcar/controller/law.h"
#include "qcar/loop/loop.h"
#include "qcar/loop/signals.h"
#include "qcar/road/road.h"

extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
}

namespace {
std::atomic<bool> g_counting{false};
std::atomic<std::uint64_t> g_allocations{0};
inline void count() {
  if (g_counting.load(std::memory_order_relaxed)) {
    g_allocations.fetch_add(1, std::memory_order_relaxed);
    // QCAR_ALLOC_TRAP=1 under a debugger: stop at the first counted allocation (its backtrace names it).
    if (std::getenv("QCAR_ALLOC_TRAP")) __builtin_trap();
  }
}
}  // namespace

extern "C" {
void* malloc(std::size_t n) {
  count();
  return __libc_malloc(n);
}
void* calloc(std::size_t a, std::size_t b) {
  count();
  return __libc_calloc(a, b);
}
void* realloc(void* p, std::size_t n) {
  count();
  return __libc_realloc(p, n);
}
void* memalign(std::size_t a, std::size_t n) {
  count();
  return __libc_memalign(a, n);
}
void* aligned_alloc(std::size_t a, std::size_t n) {
  count();
  return __libc_memalign(a, n);
}
int posix_memalign(void** out, std::size_t a, std::size_t n) {
  count();
  void* p = __libc_memalign(a, n);
  if (!p) return ENOMEM;
  *out = p;
  return 0;
}
}

namespace ql = qcar::loop;

namespace {

constexpr std::uint64_t kWarmup = 1000, kCounted = 10000;

struct Window {
  std::uint64_t allocations = 0;
  std::uint64_t periods = 0;
};

/// Runs the lockstep loop for kWarmup + kCounted + 10 periods with `sink`
/// called for every period, counting allocations in [kWarmup, kWarmup + kCounted).
template <class Sink>
Window run_counted(const std::string& road_spec, Sink&& extra) {
  const auto params = qcar::config::reference_params();
  auto law = qcar::controller::make_law("pa", params);
  qcar::plant::Rig rig(params, qcar::plant::Mode::Active);
  ql::SimRig backend(rig);
  ql::LawPort port([&](const ql::Sample& m) { return law->update(m).ua; });
  auto src = qcar::road::make_road(qcar::road::RoadSpec::parse(road_spec), params, 1000.0);
  ql::GeneratedRoad feed(*src);
  ql::Config c;
  c.timing = ql::Timing::Lockstep;
  c.period = 1e-3;
  c.periods = kWarmup + kCounted + 10;
  Window w;
  ql::Loop lp(c, backend, port, feed, [&](const ql::PeriodRecord& r) {
    if (r.k == kWarmup) {
      g_allocations = 0;
      g_counting = true;
    }
    if (r.k == kWarmup + kCounted) {
      g_counting = false;
      w.allocations = g_allocations.load();
      w.periods = kCounted;
    }
    extra(r);
  });
  ql::run_plain(lp);
  g_counting = false;
  return w;
}

}  // namespace

// The counter counts: a period that allocates (a sink pushing into a growing
// vector) is seen, so a zero below is a measurement.
TEST(LoopAllocations, TheCounterSeesAnAllocatingSink) {
  std::vector<std::vector<double>> grown;
  const auto w = run_counted("step", [&](const ql::PeriodRecord& r) { grown.push_back({r.sensors.xb}); });
  EXPECT_EQ(w.periods, kCounted);
  EXPECT_GE(w.allocations, kCounted);  // one inner vector per period at least
}

// The period itself (law, arbitration, rig step, road) allocates nothing,
// with a step road and with a generated ISO road.
TEST(LoopAllocations, TenThousandPeriodsAfterWarmupAllocateNothing) {
  for (const char* road : {"step", "iso:D:100:3"}) {
    double sum = 0;
    const auto w = run_counted(road, [&](const ql::PeriodRecord& r) { sum += r.decision.ua; });
    EXPECT_EQ(w.periods, kCounted) << road;
    EXPECT_EQ(w.allocations, 0u) << road << ": " << w.allocations << " allocations in " << kCounted << " periods";
    EXPECT_TRUE(std::isfinite(sum));
  }
}

// With the signals file written (SignalsStream, as qcar-plant and qcar
// simulate write it) the period still allocates nothing.
TEST(LoopAllocations, WithTheSignalsFileThePeriodAllocatesNothing) {
  const auto path = std::filesystem::temp_directory_path() / ("qcar_alloc_test_" + std::to_string(::getpid()) + ".csv");
  std::uint64_t allocations = 0;
  {
    ql::SignalsStream out(path.string(), qcar::plant::Mode::Active, 1000.0, "pa", "alloc_test");
    const auto w = run_counted("iso:D:100:3", [&](const ql::PeriodRecord& r) { out.append(r); });
    allocations = w.allocations;
    out.finish();
    EXPECT_EQ(out.rows(), kWarmup + kCounted + 11);
  }
  std::filesystem::remove(path);
  EXPECT_EQ(allocations, 0u) << allocations << " allocations in " << kCounted << " periods";
}
