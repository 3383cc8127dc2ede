// Rig-link frames: CRC-32, encoding and decoding (docs/rig-link.md, "Frames").
// Byte order is written out with shifts, so the code is right on any host.
#include "qcar/bridge/rig_link.h"

#include <array>
#include <bit>

namespace qcar::bridge {
namespace {

constexpr std::array<std::uint32_t, 256> make_crc_table() {
  std::array<std::uint32_t, 256> t{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int b = 0; b < 8; ++b) c = (c & 1u) ? (0xEDB88320u ^ (c >> 1)) : (c >> 1);
    t[i] = c;
  }
  return t;
}
constexpr auto kCrcTable = make_crc_table();

// ---- little-endian writers / readers ----
inline void put16(std::uint8_t* p, std::uint16_t v) {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
inline void put32(std::uint8_t* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
inline void put64(std::uint8_t* p, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
inline void puti64(std::uint8_t* p, std::int64_t v) { put64(p, static_cast<std::uint64_t>(v)); }
inline void putf64(std::uint8_t* p, double v) { put64(p, std::bit_cast<std::uint64_t>(v)); }

inline std::uint16_t get16(const std::uint8_t* p) {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
inline std::uint32_t get32(const std::uint8_t* p) {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}
inline std::uint64_t get64(const std::uint8_t* p) {
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
  return v;
}
inline std::int64_t geti64(const std::uint8_t* p) { return static_cast<std::int64_t>(get64(p)); }
inline double getf64(const std::uint8_t* p) { return std::bit_cast<double>(get64(p)); }

// Header offsets (docs/rig-link.md, "Header").
constexpr std::size_t kOffMagic = 0, kOffVersion = 4, kOffType = 6, kOffSeq = 8, kOffTime = 16,
                      kOffLen = 24, kOffFlags = 28;

void put_header(std::uint8_t* p, FrameType type, std::uint64_t seq, std::int64_t rig_time_ns,
                std::uint32_t payload_len, std::uint32_t flags) {
  put32(p + kOffMagic, kMagic);
  put16(p + kOffVersion, kVersion);
  put16(p + kOffType, static_cast<std::uint16_t>(type));
  put64(p + kOffSeq, seq);
  puti64(p + kOffTime, rig_time_ns);
  put32(p + kOffLen, payload_len);
  put32(p + kOffFlags, flags);
}

void put_crc(std::uint8_t* frame, std::size_t body) { put32(frame + body, crc32(frame, body)); }

std::size_t payload_size(std::uint16_t type) {
  switch (type) {
    case static_cast<std::uint16_t>(FrameType::Measurement): return kMeasurementPayloadSize;
    case static_cast<std::uint16_t>(FrameType::Command): return kCommandPayloadSize;
    case static_cast<std::uint16_t>(FrameType::Hello): return kHelloPayloadSize;
    default: return 0;
  }
}

}  // namespace

std::uint32_t crc32(const std::uint8_t* data, std::size_t n) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) c = kCrcTable[(c ^ data[i]) & 0xFFu] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

void encode_into(const MeasurementFrame& m, std::uint8_t* out) {
  put_header(out, FrameType::Measurement, m.seq, m.rig_time_ns, kMeasurementPayloadSize, m.flags);
  std::uint8_t* p = out + kHeaderSize;
  put64(p + 0, m.rig);
  const double v[11] = {m.t, m.xr, m.xb, m.xw, m.vb, m.vw, m.fhyd, m.p1, m.p2, m.ab, m.xs};
  for (int i = 0; i < 11; ++i) putf64(p + 8 + 8 * i, v[i]);
  puti64(p + 96, m.last_rtt_ns);
  put64(p + 104, m.rejected_commands);
  put_crc(out, kHeaderSize + kMeasurementPayloadSize);
}

void encode_into(const CommandFrame& c, std::uint8_t* out) {
  put_header(out, FrameType::Command, c.seq, c.rig_time_ns, kCommandPayloadSize, 0);
  std::uint8_t* p = out + kHeaderSize;
  put64(p + 0, c.rig);
  putf64(p + 8, c.ua);
  put64(p + 16, c.controller);
  put32(p + 24, c.road_valid ? kCmdFlagRoadValid : 0u);
  put32(p + 28, 0);
  putf64(p + 32, c.road_t);
  putf64(p + 40, c.road_xr);
  putf64(p + 48, c.road_vr);
  put_crc(out, kHeaderSize + kCommandPayloadSize);
}

void encode_into(const HelloFrame& h, std::uint8_t* out) {
  put_header(out, FrameType::Hello, 0, 0, kHelloPayloadSize, 0);
  std::uint8_t* p = out + kHeaderSize;
  put64(p + 0, h.rig);
  put32(p + 8, h.period_us);
  put32(p + 12, 0);
  put_crc(out, kHeaderSize + kHelloPayloadSize);
}

std::vector<std::uint8_t> encode(const MeasurementFrame& m) {
  std::vector<std::uint8_t> out(kMeasurementFrameSize);
  encode_into(m, out.data());
  return out;
}
std::vector<std::uint8_t> encode(const CommandFrame& c) {
  std::vector<std::uint8_t> out(kCommandFrameSize);
  encode_into(c, out.data());
  return out;
}
std::vector<std::uint8_t> encode(const HelloFrame& h) {
  std::vector<std::uint8_t> out(kHelloFrameSize);
  encode_into(h, out.data());
  return out;
}

std::string to_string(DecodeError e) {
  switch (e) {
    case DecodeError::None: return "none";
    case DecodeError::TooShort: return "too short";
    case DecodeError::BadMagic: return "bad magic";
    case DecodeError::BadVersion: return "bad version";
    case DecodeError::BadType: return "bad type";
    case DecodeError::BadLength: return "bad length";
    case DecodeError::BadCrc: return "bad CRC";
  }
  return "unknown decode error";
}

Decoded decode(const std::uint8_t* data, std::size_t n) {
  Decoded d;
  if (data == nullptr || n < kHeaderSize + kCrcSize) {
    d.error = DecodeError::TooShort;
    return d;
  }
  if (get32(data + kOffMagic) != kMagic) {
    d.error = DecodeError::BadMagic;
    return d;
  }
  if (get16(data + kOffVersion) != kVersion) {
    d.error = DecodeError::BadVersion;
    return d;
  }
  const std::uint16_t type = get16(data + kOffType);
  const std::size_t expect = payload_size(type);
  if (expect == 0) {
    d.error = DecodeError::BadType;
    return d;
  }
  const std::uint32_t len = get32(data + kOffLen);
  if (len != expect || n != kHeaderSize + expect + kCrcSize) {
    d.error = DecodeError::BadLength;
    return d;
  }
  const std::size_t body = kHeaderSize + expect;
  if (crc32(data, body) != get32(data + body)) {
    d.error = DecodeError::BadCrc;
    return d;
  }
  d.type = static_cast<FrameType>(type);
  const std::uint64_t seq = get64(data + kOffSeq);
  const std::int64_t rig_time = geti64(data + kOffTime);
  const std::uint32_t flags = get32(data + kOffFlags);
  const std::uint8_t* p = data + kHeaderSize;
  switch (d.type) {
    case FrameType::Measurement: {
      MeasurementFrame& m = d.measurement;
      m.seq = seq;
      m.rig_time_ns = rig_time;
      m.flags = flags;
      m.rig = get64(p + 0);
      double* v[11] = {&m.t, &m.xr, &m.xb, &m.xw, &m.vb, &m.vw, &m.fhyd, &m.p1, &m.p2, &m.ab, &m.xs};
      for (int i = 0; i < 11; ++i) *v[i] = getf64(p + 8 + 8 * i);
      m.last_rtt_ns = geti64(p + 96);
      m.rejected_commands = get64(p + 104);
      break;
    }
    case FrameType::Command: {
      CommandFrame& c = d.command;
      c.seq = seq;
      c.rig_time_ns = rig_time;
      c.rig = get64(p + 0);
      c.ua = getf64(p + 8);
      c.controller = get64(p + 16);
      c.road_valid = (get32(p + 24) & kCmdFlagRoadValid) != 0;
      c.road_t = getf64(p + 32);
      c.road_xr = getf64(p + 40);
      c.road_vr = getf64(p + 48);
      break;
    }
    case FrameType::Hello: {
      d.hello.rig = get64(p + 0);
      d.hello.period_us = get32(p + 8);
      break;
    }
  }
  return d;
}

}  // namespace qcar::bridge
