// qcar::bridge - the rig link: UDP frames between the PC
// (qcar-bridge) and a rig (qcar-rig-emulator or a real test rig).
//
// No DDS, no physics: POSIX UDP sockets only. The wire format is specified for a
// rig integrator in docs/rig-link.md (byte offsets, CRC parameters, sequence
// rules, timing, watchdog, worked example frames). In short: every frame is a
// 32-byte little-endian header, a fixed payload per type and a CRC-32 trailer.
// The rig is the master clock: it sends MEASUREMENT k every period, the PC
// answers with COMMAND seq = k.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace qcar::bridge {

// ---------------------------------------------------------------- frames ----

enum class FrameType : std::uint16_t { Measurement = 1, Command = 2, Hello = 3 };

inline constexpr std::uint32_t kMagic = 0x4B4E4C51;  // bytes 'Q','L','N','K'
inline constexpr std::uint16_t kVersion = 1;
inline constexpr std::size_t kHeaderSize = 32;
inline constexpr std::size_t kCrcSize = 4;
inline constexpr std::size_t kMeasurementPayloadSize = 112;
inline constexpr std::size_t kCommandPayloadSize = 56;
inline constexpr std::size_t kHelloPayloadSize = 16;
inline constexpr std::size_t kMeasurementFrameSize = 32 + 112 + 4;  // 148
inline constexpr std::size_t kCommandFrameSize = 32 + 56 + 4;       // 92
inline constexpr std::size_t kHelloFrameSize = 32 + 16 + 4;         // 52
/// Largest frame of version 1 (receive buffers are larger, so an oversize
/// datagram is seen whole and rejected as BadLength rather than truncated).
inline constexpr std::size_t kMaxFrameSize = kMeasurementFrameSize;

/// MEASUREMENT header flags.
inline constexpr std::uint32_t kFlagWatchdogTripped = 1u << 0;  // valve at null
inline constexpr std::uint32_t kFlagEmulator = 1u << 1;         // not a real rig
/// COMMAND cmd_flags.
inline constexpr std::uint32_t kCmdFlagRoadValid = 1u << 0;

/// Rig -> PC, once per rig period k. What qcar/measurement carries, SI units,
/// pressures absolute [Pa].
struct MeasurementFrame {
  std::uint64_t seq = 0;          // the rig's period k
  std::int64_t rig_time_ns = 0;   // rig clock at sampling
  std::uint32_t flags = 0;        // kFlagWatchdogTripped | kFlagEmulator
  std::uint64_t rig = 0;
  double t = 0, xr = 0, xb = 0, xw = 0, vb = 0, vw = 0, fhyd = 0, p1 = 0, p2 = 0, ab = 0, xs = 0;
  std::int64_t last_rtt_ns = -1;  // previous command: its measurement's send -> its arrival; -1 none
  std::uint64_t rejected_commands = 0;  // rig's count of invalid/stale command frames
  bool operator==(const MeasurementFrame&) const = default;
};

/// PC -> rig: the answer to measurement seq.
struct CommandFrame {
  std::uint64_t seq = 0;         // the k it answers
  std::int64_t rig_time_ns = 0;  // echo of the answered measurement's rig_time_ns
  std::uint64_t rig = 0;
  double ua = 0;                 // servovalve command [V]
  std::uint64_t controller = 0;  // id of the controller; 0 = fallback/none
  bool road_valid = false;       // cmd_flags bit0
  double road_t = 0, road_xr = 0, road_vr = 0;  // road sample k+1 (0 if not valid)
  bool operator==(const CommandFrame&) const = default;
};

/// PC -> rig until measurements arrive: tells the rig where to send.
struct HelloFrame {
  std::uint64_t rig = 0;
  std::uint32_t period_us = 0;  // requested period; 0: the rig's default
  bool operator==(const HelloFrame&) const = default;
};

/// CRC-32 IEEE 802.3 / zlib (reflected, poly 0xEDB88320, init and xorout
/// 0xFFFFFFFF); crc32("123456789") == 0xCBF43926.
std::uint32_t crc32(const std::uint8_t* data, std::size_t n);

std::vector<std::uint8_t> encode(const MeasurementFrame&);
std::vector<std::uint8_t> encode(const CommandFrame&);
std::vector<std::uint8_t> encode(const HelloFrame&);
/// Allocation-free variants: write exactly k*FrameSize bytes to `out`.
void encode_into(const MeasurementFrame&, std::uint8_t* out);
void encode_into(const CommandFrame&, std::uint8_t* out);
void encode_into(const HelloFrame&, std::uint8_t* out);

enum class DecodeError { None, TooShort, BadMagic, BadVersion, BadType, BadLength, BadCrc };
std::string to_string(DecodeError);

struct Decoded {
  DecodeError error = DecodeError::None;
  FrameType type{};
  MeasurementFrame measurement;  // valid when type == Measurement
  CommandFrame command;          // valid when type == Command
  HelloFrame hello;              // valid when type == Hello
};
/// Checks, in this order: n >= header+CRC (TooShort), magic, version, type,
/// payload_len == the type's payload and n == header+payload+CRC (BadLength),
/// CRC (BadCrc).
Decoded decode(const std::uint8_t* data, std::size_t n);

// ------------------------------------------------------------ link state ----

/// Sequence rules of a stream: accept only seq > last accepted.
struct LinkCounters {
  std::uint64_t received = 0;      // datagrams taken from the socket
  std::uint64_t accepted = 0;      // frames handed to the caller
  std::uint64_t crc_failed = 0;
  std::uint64_t malformed = 0;     // magic/version/type/length (also: wrong direction's type)
  std::uint64_t duplicate = 0;     // seq == last accepted
  std::uint64_t out_of_order = 0;  // seq < last accepted
  std::uint64_t stale = 0;         // command answering an older period than the rig's current
  std::uint64_t wrong_rig = 0;
  // Additions to the fixed set:
  std::uint64_t future = 0;       // rig: command answering a period the rig has not reached
  std::uint64_t hellos = 0;       // PC: HELLOs sent; rig: valid HELLOs received
  std::uint64_t send_failed = 0;  // sendto() errors (the frame is lost, the link goes on)
  /// Everything received that was neither accepted nor a valid HELLO.
  std::uint64_t rejected() const {
    return crc_failed + malformed + duplicate + out_of_order + stale + wrong_rig + future;
  }
  bool operator==(const LinkCounters&) const = default;
};

/// The verdict of the sequence rules on one frame.
enum class SeqVerdict { Accept, Duplicate, OutOfOrder };
/// "accept only seq > last accepted": the pure rule shared by both ends.
class SequenceFilter {
 public:
  SeqVerdict check(std::uint64_t seq) const;
  /// check() and, when accepted, remember seq.
  SeqVerdict take(std::uint64_t seq);
  bool any() const { return any_; }
  std::uint64_t last() const { return last_; }
  void reset() { any_ = false; last_ = 0; }

 private:
  bool any_ = false;
  std::uint64_t last_ = 0;
};

/// PC side (qcar-bridge): talks to a rig at "HOST:PORT".
class PcLink {
 public:
  /// Throws std::runtime_error naming host:port on a bad address or a socket error.
  PcLink(const std::string& rig_host_port, std::uint64_t rig, std::uint32_t period_us = 0);
  ~PcLink();
  PcLink(const PcLink&) = delete;
  PcLink& operator=(const PcLink&) = delete;

  /// Waits for the next valid, in-order measurement frame (sends HELLO every
  /// 100 ms while nothing has arrived yet); nullopt on timeout. Invalid frames
  /// are counted and skipped.
  std::optional<MeasurementFrame> wait_measurement(std::chrono::microseconds timeout);
  void send_command(const CommandFrame& c);
  /// Sends one HELLO now (wait_measurement does this by itself).
  void send_hello();
  const LinkCounters& counters() const;

  /// Round trip reported by the rig (last_rtt_ns), and the PC-side
  /// inter-arrival jitter of measurements (|inter-arrival - median
  /// inter-arrival|): median/p99/max in ns over the run so far.
  struct Timing {
    double rtt_p50_ns, rtt_p99_ns, rtt_max_ns, jitter_p50_ns, jitter_p99_ns, jitter_max_ns;
    std::uint64_t samples;  // accepted measurements
    // Additions: how many values each statistic is over (0: the figures are 0).
    std::uint64_t rtt_samples;     // measurements with last_rtt_ns >= 0
    std::uint64_t jitter_samples;  // inter-arrivals of consecutive seq (k-1, k)
  };
  Timing timing() const;
  int fd() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Rig side (qcar-rig-emulator, or a real rig's reference implementation).
class RigLink {
 public:
  /// "0.0.0.0:PORT" (or "127.0.0.1:PORT"); PORT 0 picks one (port() tells).
  /// Throws std::runtime_error naming host:port on a bad address or a socket error.
  RigLink(const std::string& bind_host_port, std::uint64_t rig);
  ~RigLink();
  RigLink(const RigLink&) = delete;
  RigLink& operator=(const RigLink&) = delete;

  std::uint16_t port() const;
  /// A valid HELLO or COMMAND has given the PC's address.
  bool has_peer() const;
  /// Waits up to `timeout` for a HELLO (to learn the peer); true at once when
  /// the peer is already known.
  bool wait_peer(std::chrono::milliseconds timeout);
  /// The period the last valid HELLO asked for (0: none or rig default).
  std::uint32_t requested_period_us() const;
  /// Stamps nothing: the caller fills seq and rig_time_ns; no-op without a
  /// peer. Fills last_rtt_ns and rejected_commands from the link when the
  /// caller leaves them at their defaults (-1 and 0).
  void send_measurement(const MeasurementFrame& m);
  /// Takes frames until a valid COMMAND answering `seq` arrives or `deadline`
  /// passes. Commands for older periods count as stale, repeats as duplicate;
  /// HELLOs update the peer.
  std::optional<CommandFrame> wait_command(std::uint64_t seq,
                                           std::chrono::steady_clock::time_point deadline);
  const LinkCounters& counters() const;
  /// Round trip of the last accepted command (measurement k sent -> command k
  /// arrived) in ns; -1 none yet.
  std::int64_t last_rtt_ns() const;
  int fd() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Rig-side watchdog: valve to null when no valid command for `periods` periods.
class Watchdog {
 public:
  explicit Watchdog(std::uint32_t periods);
  /// Call once per period with whether a valid command for this period
  /// arrived; returns true while tripped.
  bool update(bool valid_command);
  bool tripped() const;
  std::uint64_t trips() const;
  std::uint64_t recoveries() const;
  std::uint32_t periods() const;
  /// Consecutive periods without a valid command so far.
  std::uint32_t missing() const;

 private:
  std::uint32_t periods_;
  std::uint32_t missing_ = 0;
  bool tripped_ = false;
  std::uint64_t trips_ = 0, recoveries_ = 0;
};

// ----------------------------------------------------------------- relay ----

/// Faults per direction of the FaultRelay, seeded (deterministic for a given
/// datagram sequence).
struct RelayFaults {
  double loss = 0, duplicate = 0;
  double reorder = 0;  // hold one datagram and send it after the next (alone after 250 ms)
  double corrupt = 0;  // flip one byte
  std::uint64_t seed = 1;
};

/// A user-space UDP relay for tests and fault injection: listens on
/// `listen_port` (all interfaces; 0 picks one), forwards rig->PC and PC->rig
/// (it learns the PC from the datagrams on the listening port, the latest
/// sender wins; sends to the rig at `rig_host_port` from a second socket).
class FaultRelay {
 public:
  /// Runs a thread; the destructor stops it. Throws std::runtime_error naming
  /// the address on a bad address or a socket error.
  FaultRelay(std::uint16_t listen_port, const std::string& rig_host_port, RelayFaults to_pc,
             RelayFaults to_rig);
  ~FaultRelay();
  FaultRelay(const FaultRelay&) = delete;
  FaultRelay& operator=(const FaultRelay&) = delete;

  std::uint16_t port() const;
  void set_faults(RelayFaults to_pc, RelayFaults to_rig);  // thread-safe
  void set_blackout(bool on);                              // drop everything both ways
  struct Counts {
    std::uint64_t forwarded = 0;   // distinct datagrams passed on (a duplicate pair is one)
    std::uint64_t dropped = 0;     // lost on purpose (loss, blackout, no PC known yet)
    std::uint64_t duplicated = 0;  // extra copies sent
    std::uint64_t reordered = 0;   // held datagrams sent after the next one
    std::uint64_t corrupted = 0;   // datagrams with one byte flipped
    std::uint64_t send_failed = 0;  // addition: sendto() errors
  };
  /// Both directions together.
  Counts counts() const;
  /// One direction.
  Counts counts_to_pc() const;
  Counts counts_to_rig() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace qcar::bridge
