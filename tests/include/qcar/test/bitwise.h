#pragma once
// One comparison for the integration tests that a run over DDS equals the
// in-process closed loop (qcar simulate) bit for bit, column by column.
#include <cstddef>
#include <string>

#include <gtest/gtest.h>

#include "qcar/recorder/measured_csv.h"
#include "qcar/sim/closed_loop.h"

namespace qcar::test {

/// Every column of `d` that the in-process run `ref` also has (at least
/// five) equals it exactly, sample by sample; `what` names the data.
inline void compare_bitwise(const sim::ClosedLoopResult& ref, const recorder::MeasuredData& d,
                            const std::string& what = "signals") {
  ASSERT_EQ(d.rows(), ref.samples.size()) << what << ": rows";
  struct Col {
    const char* name;
    double (*get)(const sim::LoopSample&);
  };
  const Col cols[] = {
      {"t", [](const sim::LoopSample& s) { return s.sensors.t; }},
      {"xr", [](const sim::LoopSample& s) { return s.sensors.xr; }},
      {"xb", [](const sim::LoopSample& s) { return s.sensors.xb; }},
      {"xw", [](const sim::LoopSample& s) { return s.sensors.xw; }},
      {"ab", [](const sim::LoopSample& s) { return s.sensors.ab; }},
      {"vb", [](const sim::LoopSample& s) { return s.sensors.vb; }},
      {"vw", [](const sim::LoopSample& s) { return s.sensors.vw; }},
      {"ua", [](const sim::LoopSample& s) { return s.ua; }},
      {"fhyd", [](const sim::LoopSample& s) { return s.sensors.fhyd; }},
      {"p1", [](const sim::LoopSample& s) { return s.sensors.p1; }},
      {"p2", [](const sim::LoopSample& s) { return s.sensors.p2; }},
      {"xs", [](const sim::LoopSample& s) { return s.sensors.xs; }},
  };
  std::size_t compared = 0;
  for (const auto& c : cols) {
    if (!d.has(c.name)) continue;
    ++compared;
    const auto& v = d.col(c.name);
    std::size_t differ = 0, first = 0;
    for (std::size_t k = 0; k < v.size(); ++k)
      if (v[k] != c.get(ref.samples[k]) && differ++ == 0) first = k;  // exact equality of doubles
    EXPECT_EQ(differ, 0u) << what << ": column " << c.name << " differs at " << differ << " samples, first at k = "
                          << first << " (" << v[first] << " vs " << c.get(ref.samples[first]) << ")";
  }
  EXPECT_GE(compared, 5u) << what << ": too few columns compared";
}

}  // namespace qcar::test
