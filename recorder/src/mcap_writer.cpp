// MCAP writer: chunked, zstd-compressed, indexed, crash-safe per chunk.
#include <fcntl.h>
#include <unistd.h>
#include <zstd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>

#include "mcap_io.h"

namespace qcar::recorder::mcap {

using detail::Out;

namespace {
ZSTD_CCtx* cctx(void* p) { return static_cast<ZSTD_CCtx*>(p); }
}  // namespace

Writer::Writer(const std::string& path, WriterOptions options) : path_(path), opt_(std::move(options)) {
  if (opt_.compression != "zstd" && !opt_.compression.empty())
    throw std::invalid_argument(fmt::format("mcap::Writer: {}: unsupported compression '{}' (zstd or \"\")",
                                            path_, opt_.compression));
  if (opt_.chunk_size == 0)
    throw std::invalid_argument(fmt::format("mcap::Writer: {}: chunk_size must be > 0", path_));
  if (opt_.compression == "zstd") {
    zstd_ = ZSTD_createCCtx();
    if (!zstd_) throw std::runtime_error("mcap::Writer: ZSTD_createCCtx failed");
    const auto rc = ZSTD_CCtx_setParameter(cctx(zstd_), ZSTD_c_compressionLevel, opt_.zstd_level);
    if (ZSTD_isError(rc)) {
      ZSTD_freeCCtx(cctx(zstd_));
      throw std::invalid_argument(fmt::format("mcap::Writer: zstd level {}: {}", opt_.zstd_level,
                                              ZSTD_getErrorName(rc)));
    }
  }
  fd_ = ::open(path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) {
    const int e = errno;
    if (zstd_) ZSTD_freeCCtx(cctx(zstd_));
    throw std::runtime_error(fmt::format("mcap::Writer: cannot create '{}': {}", path_, std::strerror(e)));
  }
  Bytes b(kMagic, kMagic + sizeof kMagic);
  Out o(b);
  const auto r = o.begin_record(Op::Header);
  o.str(opt_.profile);
  o.str(opt_.library);
  o.end_record(r);
  try {
    write_out(b);
  } catch (...) {
    ::close(fd_);
    fd_ = -1;
    if (zstd_) ZSTD_freeCCtx(cctx(zstd_));
    throw;
  }
}

Writer::~Writer() {
  if (fd_ >= 0) {
    try {
      close();
    } catch (const std::exception& e) {
      std::fprintf(stderr, "mcap::Writer: closing '%s' failed: %s\n", path_.c_str(), e.what());
      ::close(fd_);
      fd_ = -1;
    }
  }
  if (zstd_) ZSTD_freeCCtx(cctx(zstd_));
}

void Writer::write_out(ByteSpan bytes) {
  if (fd_ < 0) throw std::logic_error(fmt::format("mcap::Writer: '{}' is closed", path_));
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t w = ::write(fd_, bytes.data() + done, bytes.size() - done);
    if (w < 0) {
      if (errno == EINTR) continue;
      throw std::runtime_error(fmt::format("mcap::Writer: write to '{}' at offset {} failed: {}", path_,
                                           offset_ + done, std::strerror(errno)));
    }
    done += static_cast<std::size_t>(w);
  }
  data_crc_ = crc32(bytes, data_crc_);
  offset_ += bytes.size();
  stats_.bytes_written = offset_;
}

std::uint16_t Writer::add_schema(const std::string& name, const std::string& encoding, ByteSpan data) {
  if (schemas_.size() >= 0xFFFF) throw std::length_error("mcap::Writer: too many schemas");
  Schema s{static_cast<std::uint16_t>(schemas_.size() + 1), name, encoding, Bytes(data.begin(), data.end())};
  Bytes b;
  Out o(b);
  detail::put_schema(o, s);
  write_out(b);
  schemas_.push_back(std::move(s));
  return schemas_.back().id;
}

std::uint16_t Writer::add_channel(std::uint16_t schema_id, const std::string& topic,
                                  const std::string& message_encoding, const KeyValues& metadata) {
  if (schema_id > schemas_.size())
    throw std::invalid_argument(fmt::format("mcap::Writer::add_channel: '{}': unknown schema id {}", topic,
                                            schema_id));
  if (channels_.size() >= 0xFFFF) throw std::length_error("mcap::Writer: too many channels");
  Channel c{static_cast<std::uint16_t>(channels_.size() + 1), schema_id, topic, message_encoding, metadata};
  Bytes b;
  Out o(b);
  detail::put_channel(o, c);
  write_out(b);
  channels_.push_back(std::move(c));
  return channels_.back().id;
}

void Writer::add_metadata(const std::string& name, const KeyValues& metadata) {
  Bytes b;
  Out o(b);
  detail::put_metadata(o, Metadata{name, metadata});
  const MetadataIndex idx{offset_, b.size(), name};
  write_out(b);
  metadata_indexes_.push_back(idx);
  ++statistics_.metadata_count;
}

void Writer::write(const MessageView& m) {
  if (m.channel_id == 0 || m.channel_id > channels_.size())
    throw std::invalid_argument(fmt::format("mcap::Writer::write: '{}': unknown channel id {}", path_,
                                            m.channel_id));
  if (chunk_messages_ > 0) {
    const auto lo = std::min(chunk_start_, m.log_time), hi = std::max(chunk_end_, m.log_time);
    if (hi - lo >= opt_.chunk_duration_ns) write_chunk();
  }
  Out o(chunk_);
  const std::uint64_t at = chunk_.size();
  const auto r = o.begin_record(Op::Message);
  o.u16(m.channel_id);
  o.u32(m.sequence);
  o.u64(m.log_time);
  o.u64(m.publish_time);
  o.raw(m.data);
  o.end_record(r);
  chunk_index_[m.channel_id].emplace_back(m.log_time, at);
  if (chunk_messages_ == 0) {
    chunk_start_ = chunk_end_ = m.log_time;
  } else {
    chunk_start_ = std::min(chunk_start_, m.log_time);
    chunk_end_ = std::max(chunk_end_, m.log_time);
  }
  ++chunk_messages_;
  ++stats_.messages;
  if (statistics_.message_count == 0) {
    statistics_.message_start_time = statistics_.message_end_time = m.log_time;
  } else {
    statistics_.message_start_time = std::min(statistics_.message_start_time, m.log_time);
    statistics_.message_end_time = std::max(statistics_.message_end_time, m.log_time);
  }
  ++statistics_.message_count;
  ++statistics_.channel_message_counts[m.channel_id];
  if (chunk_.size() >= opt_.chunk_size) write_chunk();
}

void Writer::flush_if_due(std::uint64_t now_ns) {
  if (chunk_messages_ > 0 && now_ns >= chunk_start_ && now_ns - chunk_start_ >= opt_.chunk_duration_ns)
    write_chunk();
}

void Writer::flush() {
  if (chunk_messages_ > 0) write_chunk();
}

void Writer::write_chunk() {
  // Chunk record (op 0x06) followed by one MessageIndex (op 0x07) per channel.
  const std::uint32_t crc = crc32(chunk_);
  Bytes compressed;
  ByteSpan records = chunk_;
  if (opt_.compression == "zstd") {
    compressed.resize(ZSTD_compressBound(chunk_.size()));
    const std::size_t n = ZSTD_compress2(cctx(zstd_), compressed.data(), compressed.size(), chunk_.data(),
                                         chunk_.size());
    if (ZSTD_isError(n))
      throw std::runtime_error(fmt::format("mcap::Writer: zstd compression failed: {}", ZSTD_getErrorName(n)));
    compressed.resize(n);
    records = compressed;
  }
  Bytes b;
  b.reserve(records.size() + 128 + chunk_index_.size() * 64);
  Out o(b);
  ChunkIndex ci;
  ci.chunk_start_offset = offset_;
  ci.message_start_time = chunk_start_;
  ci.message_end_time = chunk_end_;
  ci.compression = opt_.compression;
  ci.compressed_size = records.size();
  ci.uncompressed_size = chunk_.size();
  const auto r = o.begin_record(Op::Chunk);
  o.u64(chunk_start_);
  o.u64(chunk_end_);
  o.u64(chunk_.size());
  o.u32(crc);
  o.str(opt_.compression);
  o.u64(records.size());
  o.raw(records);
  o.end_record(r);
  ci.chunk_length = b.size();
  for (auto& [ch, entries] : chunk_index_) {
    std::stable_sort(entries.begin(), entries.end(),
                     [](const auto& a, const auto& c) { return a.first < c.first; });
    ci.message_index_offsets[ch] = offset_ + b.size();
    const auto mr = o.begin_record(Op::MessageIndex);
    o.u16(ch);
    const auto arr = o.begin_len32();
    for (const auto& [t, off] : entries) {
      o.u64(t);
      o.u64(off);
    }
    o.end_len32(arr);
    o.end_record(mr);
  }
  ci.message_index_length = b.size() - ci.chunk_length;
  write_out(b);  // one write(2): a kill leaves either the whole chunk or a truncated tail
  if (opt_.sync && ::fdatasync(fd_) != 0)
    throw std::runtime_error(fmt::format("mcap::Writer: fdatasync '{}' failed: {}", path_, std::strerror(errno)));
  stats_.uncompressed_bytes += chunk_.size();
  ++stats_.chunks;
  ++statistics_.chunk_count;
  chunk_indexes_.push_back(std::move(ci));
  chunk_.clear();
  chunk_index_.clear();
  chunk_messages_ = 0;
}

void Writer::close() {
  if (fd_ < 0) return;
  flush();
  Bytes b;
  Out o(b);
  // DataEnd (op 0x0F): CRC of every byte before it.
  const auto de = o.begin_record(Op::DataEnd);
  o.u32(data_crc_);
  o.end_record(de);
  write_out(b);
  b.clear();

  // Summary section, grouped by opcode, then Summary Offset records.
  const std::uint64_t summary_start = offset_;
  struct Group {
    Op op;
    std::uint64_t start, length;
  };
  std::vector<Group> groups;
  const auto group = [&](Op op, auto&& body) {
    const std::size_t before = b.size();
    body();
    if (b.size() > before) groups.push_back({op, summary_start + before, b.size() - before});
  };
  group(Op::Schema, [&] {
    for (const auto& s : schemas_) detail::put_schema(o, s);
  });
  group(Op::Channel, [&] {
    for (const auto& c : channels_) detail::put_channel(o, c);
  });
  statistics_.schema_count = static_cast<std::uint16_t>(schemas_.size());
  statistics_.channel_count = static_cast<std::uint32_t>(channels_.size());
  group(Op::Statistics, [&] { detail::put_statistics(o, statistics_); });
  group(Op::ChunkIndex, [&] {
    for (const auto& c : chunk_indexes_) detail::put_chunk_index(o, c);
  });
  group(Op::MetadataIndex, [&] {
    for (const auto& m : metadata_indexes_) detail::put_metadata_index(o, m);
  });
  const std::uint64_t summary_offset_start = summary_start + b.size();
  for (const auto& g : groups) {
    const auto r = o.begin_record(Op::SummaryOffset);
    o.u8(static_cast<std::uint8_t>(g.op));
    o.u64(g.start);
    o.u64(g.length);
    o.end_record(r);
  }
  // Footer (op 0x02): CRC from summary start through summary_offset_start.
  o.u8(static_cast<std::uint8_t>(Op::Footer));
  o.u64(20);  // the length must be in place before the CRC covers it
  o.u64(summary_start);
  o.u64(summary_offset_start);
  o.u32(crc32(b));
  o.raw(ByteSpan(kMagic, sizeof kMagic));
  write_out(b);
  if (::fsync(fd_) != 0)
    throw std::runtime_error(fmt::format("mcap::Writer: fsync '{}' failed: {}", path_, std::strerror(errno)));
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0)
    throw std::runtime_error(fmt::format("mcap::Writer: close '{}' failed: {}", path_, std::strerror(errno)));
}

}  // namespace qcar::recorder::mcap
