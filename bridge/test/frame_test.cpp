// Frames, CRC, sequence rule and watchdog (no sockets). The golden frames are
// the worked examples of docs/rig-link.md, typed in from the tables there
// (offsets, little-endian, IEEE-754 bit patterns); the CRCs were computed
// with zlib.crc32, not with qcar::bridge::crc32.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <set>
#include <vector>

#include "qcar/bridge/rig_link.h"

namespace qb = qcar::bridge;
using Bytes = std::vector<std::uint8_t>;

namespace {

// docs/rig-link.md, "Worked example: MEASUREMENT"
const Bytes kGoldenMeasurement = {
    0x51, 0x4c, 0x4e, 0x4b, 0x01, 0x00, 0x01, 0x00, 0x2a, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
    0x00, 0xca, 0x9a, 0x3b, 0x00, 0x00, 0x00, 0x00, 0x70, 0x00, 0x00, 0x00, 0x02, 0x00, 0x00, 0x00,
    0x01, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xe0, 0x3f,
    0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xd0, 0x3f, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xc0, 0xbf,
    0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xb0, 0x3f, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xf0, 0x3f,
    0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xc0, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x90, 0x40,
    0x00, 0x00, 0x00, 0x00, 0x80, 0x84, 0x3e, 0x41, 0x00, 0x00, 0x00, 0x00, 0x00, 0x6a, 0xf8, 0x40,
    0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x23, 0x40, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
    0x90, 0xd0, 0x03, 0x00, 0x00, 0x00, 0x00, 0x00, 0x03, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
    0x11, 0x6d, 0x1c, 0xa7};

// docs/rig-link.md, "Worked example: COMMAND"
const Bytes kGoldenCommand = {
    0x51, 0x4c, 0x4e, 0x4b, 0x01, 0x00, 0x02, 0x00, 0x2a, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
    0x00, 0xca, 0x9a, 0x3b, 0x00, 0x00, 0x00, 0x00, 0x38, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
    0x01, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xf8, 0xbf,
    0x07, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
    0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xe8, 0x3f, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xd0, 0x3f,
    0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xe0, 0xbf, 0x6d, 0xcb, 0xf7, 0xd1};

// docs/rig-link.md, "Worked example: HELLO"
const Bytes kGoldenHello = {
    0x51, 0x4c, 0x4e, 0x4b, 0x01, 0x00, 0x03, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
    0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x10, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
    0x01, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xe8, 0x03, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
    0xb5, 0x9b, 0x33, 0x14};

// The values the worked examples are made of.
qb::MeasurementFrame example_measurement() {
  qb::MeasurementFrame m;
  m.seq = 42;
  m.rig_time_ns = 1'000'000'000;
  m.flags = qb::kFlagEmulator;
  m.rig = 1;
  m.t = 0.5;
  m.xr = 0.25;
  m.xb = -0.125;
  m.xw = 0.0625;
  m.vb = 1.0;
  m.vw = -2.0;
  m.fhyd = 1024.0;
  m.p1 = 2.0e6;
  m.p2 = 1.0e5;
  m.ab = 9.5;
  m.xs = 0.0;
  m.last_rtt_ns = 250'000;
  m.rejected_commands = 3;
  return m;
}
qb::CommandFrame example_command() {
  qb::CommandFrame c;
  c.seq = 42;
  c.rig_time_ns = 1'000'000'000;
  c.rig = 1;
  c.ua = -1.5;
  c.controller = 7;
  c.road_valid = true;
  c.road_t = 0.75;
  c.road_xr = 0.25;
  c.road_vr = -0.5;
  return c;
}
qb::HelloFrame example_hello() { return qb::HelloFrame{1, 1000}; }

std::uint32_t le32(const Bytes& b, std::size_t off) {
  return b[off] | (b[off + 1] << 8) | (b[off + 2] << 16) | (static_cast<std::uint32_t>(b[off + 3]) << 24);
}

qb::DecodeError decode_error(const Bytes& b) { return qb::decode(b.data(), b.size()).error; }

/// `b` with its CRC trailer recomputed (to reach the checks behind the CRC).
Bytes recrc(Bytes b) {
  const std::uint32_t c = qb::crc32(b.data(), b.size() - 4);
  for (int i = 0; i < 4; ++i) b[b.size() - 4 + i] = static_cast<std::uint8_t>(c >> (8 * i));
  return b;
}

}  // namespace

TEST(Crc32, CheckValueOf123456789) {
  const char* s = "123456789";
  EXPECT_EQ(qb::crc32(reinterpret_cast<const std::uint8_t*>(s), 9), 0xCBF43926u);
}

TEST(Crc32, KnownZlibValues) {
  EXPECT_EQ(qb::crc32(nullptr, 0), 0x00000000u);
  const std::uint8_t a = 'a';
  EXPECT_EQ(qb::crc32(&a, 1), 0xE8B7BE43u);
  const std::string fox = "The quick brown fox jumps over the lazy dog";
  EXPECT_EQ(qb::crc32(reinterpret_cast<const std::uint8_t*>(fox.data()), fox.size()), 0x414FA339u);
}

TEST(Crc32, GoldenTrailersAreTheCrcOfHeaderAndPayload) {
  for (const Bytes* b : {&kGoldenMeasurement, &kGoldenCommand, &kGoldenHello})
    EXPECT_EQ(qb::crc32(b->data(), b->size() - 4), le32(*b, b->size() - 4));
}

TEST(FrameSizes, MatchTheSpecification) {
  EXPECT_EQ(qb::kMeasurementFrameSize, 148u);
  EXPECT_EQ(qb::kCommandFrameSize, 92u);
  EXPECT_EQ(qb::kHelloFrameSize, 52u);
  EXPECT_EQ(kGoldenMeasurement.size(), qb::kMeasurementFrameSize);
  EXPECT_EQ(kGoldenCommand.size(), qb::kCommandFrameSize);
  EXPECT_EQ(kGoldenHello.size(), qb::kHelloFrameSize);
}

TEST(Golden, MeasurementEncodesByteExact) {
  EXPECT_EQ(qb::encode(example_measurement()), kGoldenMeasurement);
}
TEST(Golden, CommandEncodesByteExact) { EXPECT_EQ(qb::encode(example_command()), kGoldenCommand); }
TEST(Golden, HelloEncodesByteExact) { EXPECT_EQ(qb::encode(example_hello()), kGoldenHello); }

TEST(Golden, EncodeIntoWritesTheSameBytes) {
  std::uint8_t buf[qb::kMeasurementFrameSize + 1];
  buf[qb::kMeasurementFrameSize] = 0xAA;  // must stay untouched
  qb::encode_into(example_measurement(), buf);
  EXPECT_EQ(Bytes(buf, buf + qb::kMeasurementFrameSize), kGoldenMeasurement);
  EXPECT_EQ(buf[qb::kMeasurementFrameSize], 0xAA);
}

TEST(Golden, MeasurementDecodes) {
  const qb::Decoded d = qb::decode(kGoldenMeasurement.data(), kGoldenMeasurement.size());
  ASSERT_EQ(d.error, qb::DecodeError::None);
  EXPECT_EQ(d.type, qb::FrameType::Measurement);
  EXPECT_EQ(d.measurement, example_measurement());
  EXPECT_EQ(d.measurement.p1, 2.0e6);
  EXPECT_EQ(d.measurement.last_rtt_ns, 250'000);
}
TEST(Golden, CommandDecodes) {
  const qb::Decoded d = qb::decode(kGoldenCommand.data(), kGoldenCommand.size());
  ASSERT_EQ(d.error, qb::DecodeError::None);
  EXPECT_EQ(d.type, qb::FrameType::Command);
  EXPECT_EQ(d.command, example_command());
}
TEST(Golden, HelloDecodes) {
  const qb::Decoded d = qb::decode(kGoldenHello.data(), kGoldenHello.size());
  ASSERT_EQ(d.error, qb::DecodeError::None);
  EXPECT_EQ(d.type, qb::FrameType::Hello);
  EXPECT_EQ(d.hello, example_hello());
}

TEST(Golden, CommandWithoutRoadHasZeroFlags) {
  qb::CommandFrame c = example_command();
  c.road_valid = false;
  const Bytes b = qb::encode(c);
  EXPECT_EQ(le32(b, 56), 0u);  // cmd_flags
  EXPECT_EQ(le32(b, 60), 0u);  // reserved
  EXPECT_FALSE(qb::decode(b.data(), b.size()).command.road_valid);
}

TEST(Golden, ReservedFieldsAndUnknownFlagBitsAreIgnoredOnReceive) {
  Bytes c = kGoldenCommand;
  c[60] = 0x55;      // COMMAND reserved
  c[56] |= 0x80;     // undefined cmd_flags bit
  c = recrc(c);
  const qb::Decoded d = qb::decode(c.data(), c.size());
  ASSERT_EQ(d.error, qb::DecodeError::None);
  EXPECT_EQ(d.command, example_command());
  Bytes h = kGoldenHello;
  h[44] = 0x01;  // HELLO reserved
  h = recrc(h);
  EXPECT_EQ(qb::decode(h.data(), h.size()).hello, example_hello());
}

TEST(RoundTrip, ExtremeValuesSurviveBitForBit) {
  qb::MeasurementFrame m;
  m.seq = std::numeric_limits<std::uint64_t>::max();
  m.rig_time_ns = std::numeric_limits<std::int64_t>::min();
  m.flags = 0xFFFFFFFFu;
  m.rig = 0x0102030405060708ull;
  m.t = -0.0;
  m.xr = std::numeric_limits<double>::denorm_min();
  m.xb = std::numeric_limits<double>::max();
  m.xw = std::numeric_limits<double>::lowest();
  m.vb = std::numeric_limits<double>::infinity();
  m.p1 = 101325.0;
  m.last_rtt_ns = -1;
  m.rejected_commands = 1ull << 63;
  const Bytes b = qb::encode(m);
  EXPECT_EQ(b[32], 0x08);  // rig is little-endian: least significant byte first
  EXPECT_EQ(b[39], 0x01);
  const qb::Decoded d = qb::decode(b.data(), b.size());
  ASSERT_EQ(d.error, qb::DecodeError::None);
  EXPECT_EQ(d.measurement, m);
  EXPECT_TRUE(std::signbit(d.measurement.t));
}

// ---------------------------------------------------------- decode errors --

TEST(DecodeErrors, TooShort) {
  EXPECT_EQ(qb::decode(nullptr, 0).error, qb::DecodeError::TooShort);
  EXPECT_EQ(qb::decode(kGoldenHello.data(), 35).error, qb::DecodeError::TooShort);
  EXPECT_EQ(qb::decode(kGoldenHello.data(), 0).error, qb::DecodeError::TooShort);
}

TEST(DecodeErrors, BadMagic) {
  Bytes b = kGoldenCommand;
  b[3] = 'L';  // "QLNL"
  EXPECT_EQ(decode_error(recrc(b)), qb::DecodeError::BadMagic);
  Bytes be = kGoldenCommand;  // the magic written big-endian
  be[0] = 0x4B; be[1] = 0x4E; be[2] = 0x4C; be[3] = 0x51;
  EXPECT_EQ(decode_error(be), qb::DecodeError::BadMagic);
}

TEST(DecodeErrors, BadVersion) {
  Bytes b = kGoldenMeasurement;
  b[4] = 2;
  EXPECT_EQ(decode_error(recrc(b)), qb::DecodeError::BadVersion);
  b[4] = 0;
  b[5] = 1;  // 256
  EXPECT_EQ(decode_error(recrc(b)), qb::DecodeError::BadVersion);
}

TEST(DecodeErrors, BadType) {
  for (std::uint8_t t : {0, 4, 0xFF}) {
    Bytes b = kGoldenHello;
    b[6] = t;
    EXPECT_EQ(decode_error(recrc(b)), qb::DecodeError::BadType) << int(t);
  }
}

TEST(DecodeErrors, BadLength) {
  // payload_len that disagrees with the type
  Bytes b = kGoldenCommand;
  b[24] = 0x70;  // 112: a measurement's payload length on a command
  EXPECT_EQ(decode_error(recrc(b)), qb::DecodeError::BadLength);
  // the right payload_len, one byte too many in the datagram
  Bytes longer = kGoldenHello;
  longer.push_back(0);
  EXPECT_EQ(decode_error(recrc(longer)), qb::DecodeError::BadLength);
  // a datagram cut short after the header
  EXPECT_EQ(qb::decode(kGoldenMeasurement.data(), 100).error, qb::DecodeError::BadLength);
  // a command's type on a measurement's body
  Bytes swapped = kGoldenMeasurement;
  swapped[6] = 2;
  EXPECT_EQ(decode_error(recrc(swapped)), qb::DecodeError::BadLength);
}

TEST(DecodeErrors, BadCrcOnAnySingleByteChange) {
  for (const Bytes* g : {&kGoldenMeasurement, &kGoldenCommand, &kGoldenHello}) {
    // Every byte behind the checked header fields, and the trailer itself.
    for (std::size_t i = 8; i < g->size(); ++i) {
      if (i >= 24 && i < 28) continue;  // payload_len: BadLength, tested above
      Bytes b = *g;
      b[i] ^= 0x01;
      EXPECT_EQ(decode_error(b), qb::DecodeError::BadCrc) << "byte " << i;
    }
  }
}

TEST(DecodeErrors, ChecksRunInTheDocumentedOrder) {
  Bytes b = kGoldenMeasurement;
  b[0] ^= 0xFF;  // bad magic
  b[4] = 9;      // bad version
  b[40] ^= 1;    // bad CRC
  EXPECT_EQ(decode_error(b), qb::DecodeError::BadMagic);
  b[0] ^= 0xFF;
  EXPECT_EQ(decode_error(b), qb::DecodeError::BadVersion);
  b[4] = 1;
  EXPECT_EQ(decode_error(b), qb::DecodeError::BadCrc);
}

TEST(DecodeErrors, ToStringNamesEveryError) {
  std::set<std::string> names;
  for (auto e : {qb::DecodeError::None, qb::DecodeError::TooShort, qb::DecodeError::BadMagic,
                 qb::DecodeError::BadVersion, qb::DecodeError::BadType, qb::DecodeError::BadLength,
                 qb::DecodeError::BadCrc})
    names.insert(qb::to_string(e));
  EXPECT_EQ(names.size(), 7u);
  EXPECT_EQ(qb::to_string(qb::DecodeError::BadCrc), "bad CRC");
}

// ---------------------------------------------------------- sequence rule --

TEST(SequenceFilter, AcceptsOnlyIncreasingSeq) {
  qb::SequenceFilter f;
  EXPECT_FALSE(f.any());
  EXPECT_EQ(f.take(0), qb::SeqVerdict::Accept);  // the first frame, even seq 0
  EXPECT_EQ(f.take(0), qb::SeqVerdict::Duplicate);
  EXPECT_EQ(f.take(5), qb::SeqVerdict::Accept);  // a gap is fine (lost frames)
  EXPECT_EQ(f.take(5), qb::SeqVerdict::Duplicate);
  EXPECT_EQ(f.take(3), qb::SeqVerdict::OutOfOrder);
  EXPECT_EQ(f.take(4), qb::SeqVerdict::OutOfOrder);
  EXPECT_EQ(f.last(), 5u);
  EXPECT_EQ(f.check(6), qb::SeqVerdict::Accept);
  EXPECT_EQ(f.last(), 5u);  // check() remembers nothing
  EXPECT_EQ(f.take(6), qb::SeqVerdict::Accept);
  f.reset();
  EXPECT_EQ(f.take(1), qb::SeqVerdict::Accept);
}

// --------------------------------------------------------------- watchdog --

TEST(Watchdog, TripsOnTheNthMissingPeriodAndRecoversOnAValidCommand) {
  qb::Watchdog w(3);
  EXPECT_EQ(w.periods(), 3u);
  EXPECT_FALSE(w.update(false));
  EXPECT_FALSE(w.update(false));
  EXPECT_EQ(w.missing(), 2u);
  EXPECT_TRUE(w.update(false));  // the third missing period
  EXPECT_TRUE(w.tripped());
  EXPECT_EQ(w.trips(), 1u);
  EXPECT_TRUE(w.update(false));  // stays tripped, counts no new trip
  EXPECT_EQ(w.trips(), 1u);
  EXPECT_FALSE(w.update(true));  // one valid command recovers
  EXPECT_FALSE(w.tripped());
  EXPECT_EQ(w.recoveries(), 1u);
  EXPECT_EQ(w.missing(), 0u);
}

TEST(Watchdog, AValidCommandResetsTheCount) {
  qb::Watchdog w(3);
  for (int i = 0; i < 10; ++i) {
    EXPECT_FALSE(w.update(false));
    EXPECT_FALSE(w.update(false));
    EXPECT_FALSE(w.update(true));
  }
  EXPECT_EQ(w.trips(), 0u);
  EXPECT_EQ(w.recoveries(), 0u);
}

TEST(Watchdog, CountsEveryTripAndRecovery) {
  qb::Watchdog w(1);
  EXPECT_TRUE(w.update(false));
  EXPECT_FALSE(w.update(true));
  EXPECT_TRUE(w.update(false));
  EXPECT_TRUE(w.update(false));
  EXPECT_FALSE(w.update(true));
  EXPECT_FALSE(w.update(true));
  EXPECT_EQ(w.trips(), 2u);
  EXPECT_EQ(w.recoveries(), 2u);
}

TEST(Watchdog, ZeroPeriodsIsRefused) { EXPECT_THROW(qb::Watchdog(0), std::invalid_argument); }
