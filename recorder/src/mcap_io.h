#pragma once
// Little-endian serialization helpers for MCAP records (private).
#include <cstring>
#include <string>
#include <string_view>

#include <fmt/format.h>

#include "qcar/recorder/mcap.h"

namespace qcar::recorder::mcap::detail {

/// Appends little-endian fields to a byte buffer.
class Out {
 public:
  explicit Out(Bytes& b) : b_(b) {}
  void u8(std::uint8_t v) { b_.push_back(v); }
  void u16(std::uint16_t v) { le(v, 2); }
  void u32(std::uint32_t v) { le(v, 4); }
  void u64(std::uint64_t v) { le(v, 8); }
  void raw(ByteSpan s) { b_.insert(b_.end(), s.begin(), s.end()); }
  void raw(std::string_view s) { b_.insert(b_.end(), s.begin(), s.end()); }
  void str(std::string_view s) {
    u32(checked32(s.size()));
    raw(s);
  }
  void bytes32(ByteSpan s) {
    u32(checked32(s.size()));
    raw(s);
  }
  void kv(const KeyValues& m) {
    const std::size_t at = begin_len32();
    for (const auto& [k, v] : m) {
      str(k);
      str(v);
    }
    end_len32(at);
  }
  void map16_64(const std::map<std::uint16_t, std::uint64_t>& m) {
    u32(checked32(m.size() * 10));
    for (const auto& [k, v] : m) {
      u16(k);
      u64(v);
    }
  }
  /// Starts a record: opcode + placeholder length; returns the position.
  std::size_t begin_record(Op op) {
    u8(static_cast<std::uint8_t>(op));
    const std::size_t at = b_.size();
    u64(0);
    return at;
  }
  void end_record(std::size_t at) { patch(at, b_.size() - at - 8, 8); }
  std::size_t begin_len32() {
    const std::size_t at = b_.size();
    u32(0);
    return at;
  }
  void end_len32(std::size_t at) { patch(at, checked32(b_.size() - at - 4), 4); }
  std::size_t size() const { return b_.size(); }

 private:
  static std::uint32_t checked32(std::size_t n) {
    if (n > 0xFFFFFFFFu) throw std::length_error("mcap: field longer than 4 GiB");
    return static_cast<std::uint32_t>(n);
  }
  void le(std::uint64_t v, int n) {
    for (int i = 0; i < n; ++i) b_.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
  }
  void patch(std::size_t at, std::uint64_t v, int n) {
    for (int i = 0; i < n; ++i) b_[at + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(v >> (8 * i));
  }
  Bytes& b_;
};

/// Bounds-checked little-endian reader over a span; `base` is the absolute
/// offset of span[0] for messages, `where` names the enclosing region.
class In {
 public:
  In(ByteSpan s, std::uint64_t base, const std::string& origin, std::string where)
      : s_(s), base_(base), origin_(origin), where_(std::move(where)) {}
  /// Cheap form for the hot path: the description is formatted only on failure.
  In(ByteSpan s, std::uint64_t base, const std::string& origin, const char* kind, std::uint64_t record_at,
     const std::string* prefix)
      : s_(s), base_(base), origin_(origin), kind_(kind), record_at_(record_at), prefix_(prefix) {}

  std::uint8_t u8(const char* field) { return static_cast<std::uint8_t>(le(1, field)); }
  std::uint16_t u16(const char* field) { return static_cast<std::uint16_t>(le(2, field)); }
  std::uint32_t u32(const char* field) { return static_cast<std::uint32_t>(le(4, field)); }
  std::uint64_t u64(const char* field) { return le(8, field); }
  ByteSpan take(std::uint64_t n, const char* field) {
    need(n, field);
    const auto out = s_.subspan(pos_, static_cast<std::size_t>(n));
    pos_ += static_cast<std::size_t>(n);
    return out;
  }
  std::string str(const char* field) {
    const auto n = u32(field);
    const auto b = take(n, field);
    return std::string(b.begin(), b.end());
  }
  Bytes bytes32(const char* field) {
    const auto n = u32(field);
    const auto b = take(n, field);
    return Bytes(b.begin(), b.end());
  }
  KeyValues kv(const char* field) {
    const auto n = u32(field);
    In sub = *this;
    sub.s_ = take(n, field);
    sub.base_ = base_ + pos_ - n;
    sub.pos_ = 0;
    KeyValues m;
    while (!sub.done()) {
      auto k = sub.str(field);
      auto v = sub.str(field);
      m[std::move(k)] = std::move(v);
    }
    return m;
  }
  std::map<std::uint16_t, std::uint64_t> map16_64(const char* field) {
    const auto n = u32(field);
    In sub = *this;
    sub.s_ = take(n, field);
    sub.base_ = base_ + pos_ - n;
    sub.pos_ = 0;
    std::map<std::uint16_t, std::uint64_t> m;
    while (!sub.done()) {
      const auto k = sub.u16(field);
      m[k] = sub.u64(field);
    }
    return m;
  }
  ByteSpan rest() { return take(s_.size() - pos_, "data"); }
  bool done() const { return pos_ == s_.size(); }
  std::size_t pos() const { return pos_; }
  std::uint64_t abs() const { return base_ + pos_; }
  [[noreturn]] void fail(const std::string& what) const { throw McapError(origin_, abs(), describe() + ": " + what); }
  std::string describe() const {
    if (!kind_) return where_;
    return fmt::format("{}{}{} record at offset {}", prefix_ ? *prefix_ : std::string(), prefix_ ? ": " : "", kind_,
                       record_at_);
  }

 private:
  void need(std::uint64_t n, const char* field) const {
    if (n > s_.size() - pos_)
      fail(fmt::format("field '{}' needs {} bytes but only {} remain in the record", field, n,
                       s_.size() - pos_));
  }
  std::uint64_t le(int n, const char* field) {
    need(static_cast<std::uint64_t>(n), field);
    std::uint64_t v = 0;
    for (int i = 0; i < n; ++i) v |= static_cast<std::uint64_t>(s_[pos_ + static_cast<std::size_t>(i)]) << (8 * i);
    pos_ += static_cast<std::size_t>(n);
    return v;
  }
  ByteSpan s_;
  std::size_t pos_ = 0;
  std::uint64_t base_;
  const std::string& origin_;
  std::string where_;
  const char* kind_ = nullptr;
  std::uint64_t record_at_ = 0;
  const std::string* prefix_ = nullptr;
};

inline std::uint64_t load_le(const std::uint8_t* p, int n) {
  std::uint64_t v = 0;
  for (int i = 0; i < n; ++i) v |= static_cast<std::uint64_t>(p[i]) << (8 * i);
  return v;
}

// Record (de)serialization shared by writer, reader and recover.
void put_schema(Out& o, const Schema& s);
void put_channel(Out& o, const Channel& c);
void put_metadata(Out& o, const Metadata& m);
void put_statistics(Out& o, const Statistics& s);
void put_chunk_index(Out& o, const ChunkIndex& c);
void put_metadata_index(Out& o, const MetadataIndex& m);

Header get_header(In& in);
Schema get_schema(In& in);
Channel get_channel(In& in);
MessageView get_message(In& in);
Metadata get_metadata(In& in);
Statistics get_statistics(In& in);
ChunkIndex get_chunk_index(In& in);
MetadataIndex get_metadata_index(In& in);
Footer get_footer(In& in);

}  // namespace qcar::recorder::mcap::detail
