// Each conversion once, every field with a value of its own (a swapped or a
// dropped pair of fields fails), both ways where there are two.
#include "qcar/convert/convert.h"

#include <gtest/gtest.h>

namespace qv = qcar::convert;

namespace {

// Field i gets 1.5 * (i + 1) + 0.0625 * i*i: distinct, exactly representable.
qcar::loop::Sample distinct_sample() {
  qcar::loop::Sample s;
  s.seq = 4711;
  int i = 0;
#define QCAR_FILL(f) s.f = 1.5 * (i + 1) + 0.0625 * i * i, ++i;
  QCAR_SAMPLE_FIELDS(QCAR_FILL)
#undef QCAR_FILL
  return s;
}

void expect_same(const qcar::loop::Sample& a, const qcar::loop::Sample& b) {
  EXPECT_EQ(a.seq, b.seq);
#define QCAR_EQ(f) EXPECT_EQ(a.f, b.f) << #f;
  QCAR_SAMPLE_FIELDS(QCAR_EQ)
#undef QCAR_EQ
}

}  // namespace

TEST(Convert, SampleFieldsAreDistinctInTheFixture) {
  const auto s = distinct_sample();
  const double v[] = {s.t, s.xr, s.xb, s.xw, s.vb, s.vw, s.fhyd, s.p1, s.p2, s.ab, s.xs};
  for (std::size_t i = 0; i < std::size(v); ++i)
    for (std::size_t j = i + 1; j < std::size(v); ++j) EXPECT_NE(v[i], v[j]) << i << " " << j;
}

TEST(Convert, MeasurementRoundTripKeepsEveryField) {
  const auto s = distinct_sample();
  const auto m = qv::to_measurement(7, s);
  EXPECT_EQ(m.rig(), 7u);
  EXPECT_EQ(m.seq(), 4711u);
  EXPECT_EQ(m.xr(), s.xr);
  EXPECT_EQ(m.xb(), s.xb);
  EXPECT_EQ(m.xw(), s.xw);
  EXPECT_EQ(m.p1(), s.p1);
  EXPECT_EQ(m.p2(), s.p2);
  EXPECT_EQ(m.xs(), s.xs);
  expect_same(qv::from_measurement(m), s);
}

TEST(Convert, FrameRoundTripKeepsEveryFieldThroughTheWire) {
  const auto s = distinct_sample();
  const auto f = qv::to_frame(s, 9, qcar::bridge::kFlagEmulator, 123456789);
  EXPECT_EQ(f.rig, 9u);
  EXPECT_EQ(f.flags, qcar::bridge::kFlagEmulator);
  EXPECT_EQ(f.rig_time_ns, 123456789);
  EXPECT_EQ(f.vb, s.vb);
  EXPECT_EQ(f.vw, s.vw);
  EXPECT_EQ(f.fhyd, s.fhyd);
  EXPECT_EQ(f.ab, s.ab);
  // Encoded and decoded as the link does: the frame layout keeps each field too.
  const auto bytes = qcar::bridge::encode(f);
  const auto d = qcar::bridge::decode(bytes.data(), bytes.size());
  ASSERT_EQ(d.error, qcar::bridge::DecodeError::None);
  expect_same(qv::from_frame(d.measurement), s);
}

TEST(Convert, CommandFrameCarriesTheDecisionAndRoadSampleKPlusOne) {
  qcar::loop::Decision d{-0.75, 41, 1234, true, false};
  const qcar::road::RoadSample r1{42, 0.042, 0.0125, -0.25};
  const auto c = qv::to_command_frame(41, 3, 999, d, r1);
  EXPECT_EQ(c.seq, 41u);
  EXPECT_EQ(c.rig, 3u);
  EXPECT_EQ(c.rig_time_ns, 999);
  EXPECT_EQ(c.ua, -0.75);
  EXPECT_EQ(c.controller, 1234u);
  const auto a = qv::answer_of(c, 5);
  EXPECT_EQ(a.seq, 41u);
  EXPECT_EQ(a.ua, -0.75);
  EXPECT_EQ(a.strength, 5);
  EXPECT_EQ(a.controller, qv::kLinkController);
  const auto r = qv::road_of(c, 0.041, 0.001);
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->index, 42u);
  EXPECT_EQ(r->t, 0.042);
  EXPECT_EQ(r->xr, 0.0125);
  EXPECT_EQ(r->vr, -0.25);
  // Not the sample of t_{k+1}, or not valid: none.
  EXPECT_FALSE(qv::road_of(c, 0.030, 0.001).has_value());
  auto invalid = c;
  invalid.road_valid = false;
  EXPECT_FALSE(qv::road_of(invalid, 0.041, 0.001).has_value());
}

TEST(Convert, StateIsTheTruthWhereThereIsOneElseTheSensors) {
  qcar::loop::PeriodRecord r;
  r.k = 17;
  r.sensors = distinct_sample();
  r.decision = {0.5, 16, 77, false, false};
  r.has_truth = true;
  r.truth = {0.017, 1, 2, 3, 4, 5, 6, 7e5, 8e5, 9, 10, 11, 12, 13, 0.25, true};
  auto p = qv::to_state(2, r);
  EXPECT_EQ(p.rig(), 2u);
  EXPECT_EQ(p.seq(), 17u);
  EXPECT_EQ(p.t(), 0.017);
  EXPECT_EQ(p.xb(), 1);
  EXPECT_EQ(p.vb(), 2);
  EXPECT_EQ(p.xw(), 3);
  EXPECT_EQ(p.vw(), 4);
  EXPECT_EQ(p.xr(), 5);
  EXPECT_EQ(p.xs(), 6);
  EXPECT_EQ(p.p1(), 7e5);
  EXPECT_EQ(p.p2(), 8e5);
  EXPECT_EQ(p.fhyd(), 9);
  EXPECT_EQ(p.fsusp(), 10);
  EXPECT_EQ(p.ffric(), 11);
  EXPECT_EQ(p.ab(), 12);
  EXPECT_EQ(p.aw(), 13);
  EXPECT_EQ(p.ua(), 0.25);
  EXPECT_EQ(p.stuck(), 1u);
  EXPECT_EQ(p.cmd_seq(), 16u);
  EXPECT_EQ(p.controller(), 77u);
  r.has_truth = false;
  p = qv::to_state(2, r);
  EXPECT_EQ(p.xb(), r.sensors.xb);
  EXPECT_EQ(p.xw(), r.sensors.xw);
  EXPECT_EQ(p.xs(), r.sensors.xs);
  EXPECT_EQ(p.ab(), r.sensors.ab);
  EXPECT_EQ(p.ua(), 0.5);  // the command sent
}

TEST(Convert, LinkCountersToJsonNameEveryCounter) {
  qcar::bridge::LinkCounters n;
  n.received = 1;
  n.accepted = 2;
  n.crc_failed = 3;
  n.malformed = 4;
  n.duplicate = 5;
  n.out_of_order = 6;
  n.stale = 7;
  n.future = 8;
  n.wrong_rig = 9;
  n.hellos = 10;
  n.send_failed = 11;
  const auto j = qv::to_json(n);
  EXPECT_EQ(j["received"], 1);
  EXPECT_EQ(j["accepted"], 2);
  EXPECT_EQ(j["crc_failed"], 3);
  EXPECT_EQ(j["malformed"], 4);
  EXPECT_EQ(j["duplicate"], 5);
  EXPECT_EQ(j["out_of_order"], 6);
  EXPECT_EQ(j["stale"], 7);
  EXPECT_EQ(j["future"], 8);
  EXPECT_EQ(j["wrong_rig"], 9);
  EXPECT_EQ(j["hellos"], 10);
  EXPECT_EQ(j["send_failed"], 11);
  EXPECT_EQ(j["rejected"], 3 + 4 + 5 + 6 + 7 + 8 + 9);
}
