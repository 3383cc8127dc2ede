// MCAP record layouts (https://mcap.dev/spec "Records"), CRC32, errors.
#include <array>

#include "mcap_io.h"

namespace qcar::recorder::mcap {

McapError::McapError(const std::string& origin, std::uint64_t offset, const std::string& what)
    : std::runtime_error(fmt::format("mcap: {}: offset {}: {}", origin, offset, what)), offset_(offset) {}

const char* op_name(std::uint8_t op) {
  switch (op) {
    case 0x01: return "Header";
    case 0x02: return "Footer";
    case 0x03: return "Schema";
    case 0x04: return "Channel";
    case 0x05: return "Message";
    case 0x06: return "Chunk";
    case 0x07: return "MessageIndex";
    case 0x08: return "ChunkIndex";
    case 0x09: return "Attachment";
    case 0x0A: return "AttachmentIndex";
    case 0x0B: return "Statistics";
    case 0x0C: return "Metadata";
    case 0x0D: return "MetadataIndex";
    case 0x0E: return "SummaryOffset";
    case 0x0F: return "DataEnd";
    default: return op == 0 ? "invalid opcode 0x00" : (op >= 0x80 ? "extension record" : "unknown record");
  }
}

namespace {
// Slicing-by-8 tables for the reflected IEEE polynomial.
struct CrcTables {
  std::array<std::array<std::uint32_t, 256>, 8> t{};
  CrcTables() {
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1u) ? (0xEDB88320u ^ (c >> 1)) : (c >> 1);
      t[0][i] = c;
    }
    for (std::uint32_t i = 0; i < 256; ++i)
      for (std::size_t s = 1; s < 8; ++s) t[s][i] = (t[s - 1][i] >> 8) ^ t[0][t[s - 1][i] & 0xFFu];
  }
};
const CrcTables& tables() {
  static const CrcTables tab;
  return tab;
}
}  // namespace

std::uint32_t crc32(ByteSpan data, std::uint32_t crc) {
  const auto& t = tables().t;
  std::uint32_t c = ~crc;
  const std::uint8_t* p = data.data();
  std::size_t n = data.size();
  while (n >= 8) {
    const std::uint32_t lo = c ^ (static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
                                  (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24));
    c = t[7][lo & 0xFFu] ^ t[6][(lo >> 8) & 0xFFu] ^ t[5][(lo >> 16) & 0xFFu] ^ t[4][lo >> 24] ^ t[3][p[4]] ^
        t[2][p[5]] ^ t[1][p[6]] ^ t[0][p[7]];
    p += 8;
    n -= 8;
  }
  while (n--) c = t[0][(c ^ *p++) & 0xFFu] ^ (c >> 8);
  return ~c;
}

namespace detail {

void put_schema(Out& o, const Schema& s) {
  const auto r = o.begin_record(Op::Schema);
  o.u16(s.id);
  o.str(s.name);
  o.str(s.encoding);
  o.bytes32(s.data);
  o.end_record(r);
}

void put_channel(Out& o, const Channel& c) {
  const auto r = o.begin_record(Op::Channel);
  o.u16(c.id);
  o.u16(c.schema_id);
  o.str(c.topic);
  o.str(c.message_encoding);
  o.kv(c.metadata);
  o.end_record(r);
}

void put_metadata(Out& o, const Metadata& m) {
  const auto r = o.begin_record(Op::Metadata);
  o.str(m.name);
  o.kv(m.metadata);
  o.end_record(r);
}

void put_statistics(Out& o, const Statistics& s) {
  const auto r = o.begin_record(Op::Statistics);
  o.u64(s.message_count);
  o.u16(s.schema_count);
  o.u32(s.channel_count);
  o.u32(s.attachment_count);
  o.u32(s.metadata_count);
  o.u32(s.chunk_count);
  o.u64(s.message_start_time);
  o.u64(s.message_end_time);
  o.map16_64(s.channel_message_counts);
  o.end_record(r);
}

void put_chunk_index(Out& o, const ChunkIndex& c) {
  const auto r = o.begin_record(Op::ChunkIndex);
  o.u64(c.message_start_time);
  o.u64(c.message_end_time);
  o.u64(c.chunk_start_offset);
  o.u64(c.chunk_length);
  o.map16_64(c.message_index_offsets);
  o.u64(c.message_index_length);
  o.str(c.compression);
  o.u64(c.compressed_size);
  o.u64(c.uncompressed_size);
  o.end_record(r);
}

void put_metadata_index(Out& o, const MetadataIndex& m) {
  const auto r = o.begin_record(Op::MetadataIndex);
  o.u64(m.offset);
  o.u64(m.length);
  o.str(m.name);
  o.end_record(r);
}

Header get_header(In& in) {
  Header h;
  h.profile = in.str("profile");
  h.library = in.str("library");
  return h;
}

Schema get_schema(In& in) {
  Schema s;
  s.id = in.u16("id");
  s.name = in.str("name");
  s.encoding = in.str("encoding");
  s.data = in.bytes32("data");
  return s;
}

Channel get_channel(In& in) {
  Channel c;
  c.id = in.u16("id");
  c.schema_id = in.u16("schema_id");
  c.topic = in.str("topic");
  c.message_encoding = in.str("message_encoding");
  c.metadata = in.kv("metadata");
  return c;
}

MessageView get_message(In& in) {
  MessageView m;
  m.channel_id = in.u16("channel_id");
  m.sequence = in.u32("sequence");
  m.log_time = in.u64("log_time");
  m.publish_time = in.u64("publish_time");
  m.data = in.rest();
  return m;
}

Metadata get_metadata(In& in) {
  Metadata m;
  m.name = in.str("name");
  m.metadata = in.kv("metadata");
  return m;
}

Statistics get_statistics(In& in) {
  Statistics s;
  s.message_count = in.u64("message_count");
  s.schema_count = in.u16("schema_count");
  s.channel_count = in.u32("channel_count");
  s.attachment_count = in.u32("attachment_count");
  s.metadata_count = in.u32("metadata_count");
  s.chunk_count = in.u32("chunk_count");
  s.message_start_time = in.u64("message_start_time");
  s.message_end_time = in.u64("message_end_time");
  s.channel_message_counts = in.map16_64("channel_message_counts");
  return s;
}

ChunkIndex get_chunk_index(In& in) {
  ChunkIndex c;
  c.message_start_time = in.u64("message_start_time");
  c.message_end_time = in.u64("message_end_time");
  c.chunk_start_offset = in.u64("chunk_start_offset");
  c.chunk_length = in.u64("chunk_length");
  c.message_index_offsets = in.map16_64("message_index_offsets");
  c.message_index_length = in.u64("message_index_length");
  c.compression = in.str("compression");
  c.compressed_size = in.u64("compressed_size");
  c.uncompressed_size = in.u64("uncompressed_size");
  return c;
}

MetadataIndex get_metadata_index(In& in) {
  MetadataIndex m;
  m.offset = in.u64("offset");
  m.length = in.u64("length");
  m.name = in.str("name");
  return m;
}

Footer get_footer(In& in) {
  Footer f;
  f.summary_start = in.u64("summary_start");
  f.summary_offset_start = in.u64("summary_offset_start");
  f.summary_crc = in.u32("summary_crc");
  return f;
}

}  // namespace detail
}  // namespace qcar::recorder::mcap
