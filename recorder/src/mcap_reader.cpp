// MCAP readers: streaming (tolerates truncation) and indexed (via summary).
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zstd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <tuple>

#include "mcap_io.h"

namespace qcar::recorder::mcap {

using detail::In;

namespace {

constexpr std::uint64_t kRecordPrefix = 9;  // opcode + uint64 length
constexpr std::uint64_t kFooterRecord = kRecordPrefix + 20;

std::string hex(ByteSpan b) {
  std::string s;
  for (std::size_t i = 0; i < b.size() && i < 16; ++i) s += fmt::format("{}{:02X}", i ? " " : "", b[i]);
  return s;
}

void check_magic(ByteSpan file, std::uint64_t at, const std::string& origin, const char* which) {
  const ByteSpan m = file.subspan(static_cast<std::size_t>(at), std::min<std::size_t>(8, file.size() - at));
  if (m.size() < 8 || std::memcmp(m.data(), kMagic, 8) != 0)
    throw McapError(origin, at,
                    fmt::format("expected {} magic 89 4D 43 41 50 30 0D 0A, found {}{}", which,
                                m.empty() ? "end of file" : hex(m), m.size() < 8 && !m.empty() ? " (short)" : ""));
}

/// Decompresses (or copies) a Chunk's records and verifies their CRC.
Bytes chunk_records(In& in, std::uint64_t chunk_offset, const std::string& origin, const ReadOptions& opt,
                    std::uint64_t* start_time = nullptr, std::uint64_t* end_time = nullptr) {
  const auto t0 = in.u64("message_start_time");
  const auto t1 = in.u64("message_end_time");
  if (start_time) *start_time = t0;
  if (end_time) *end_time = t1;
  const auto usize = in.u64("uncompressed_size");
  const auto crc = in.u32("uncompressed_crc");
  const auto compression = in.str("compression");
  const auto clen_at = in.abs();
  const auto clen = in.u64("records length");
  const auto records = in.take(clen, "records");
  if (usize > opt.max_chunk_uncompressed)
    throw McapError(origin, chunk_offset,
                    fmt::format("Chunk claims {} uncompressed bytes, above the reader's limit of {}", usize,
                                opt.max_chunk_uncompressed));
  Bytes out;
  if (compression.empty()) {
    if (usize != clen)
      throw McapError(origin, clen_at,
                      fmt::format("uncompressed Chunk: records length {} differs from uncompressed_size {}", clen,
                                  usize));
    out.assign(records.begin(), records.end());
  } else if (compression == "zstd") {
    const auto frame = ZSTD_getFrameContentSize(records.data(), records.size());
    if (frame == ZSTD_CONTENTSIZE_ERROR)
      throw McapError(origin, clen_at + 8, "Chunk records are not a zstd frame");
    if (frame != ZSTD_CONTENTSIZE_UNKNOWN && frame != usize)
      throw McapError(origin, clen_at + 8,
                      fmt::format("zstd frame holds {} bytes, Chunk uncompressed_size says {}", frame, usize));
    out.resize(static_cast<std::size_t>(usize));
    // One decompression context per thread: creating one per chunk costs more than the chunk.
    struct DCtx {
      ZSTD_DCtx* p = ZSTD_createDCtx();
      ~DCtx() { ZSTD_freeDCtx(p); }
    };
    thread_local DCtx dctx;
    if (!dctx.p) throw std::runtime_error("mcap: ZSTD_createDCtx failed");
    const auto n = ZSTD_decompressDCtx(dctx.p, out.data(), out.size(), records.data(), records.size());
    if (ZSTD_isError(n))
      throw McapError(origin, clen_at + 8, fmt::format("zstd decompression failed: {}", ZSTD_getErrorName(n)));
    if (n != usize)
      throw McapError(origin, clen_at + 8,
                      fmt::format("zstd gave {} bytes, Chunk uncompressed_size says {}", n, usize));
  } else {
    throw McapError(origin, clen_at - 4 - compression.size(),
                    fmt::format("unsupported Chunk compression '{}' (this reader knows zstd and none)", compression));
  }
  if (opt.verify_crcs && crc != 0) {
    const auto got = crc32(out);
    if (got != crc)
      throw McapError(origin, chunk_offset,
                      fmt::format("Chunk CRC mismatch: records hash to {:08x}, Chunk says {:08x}", got, crc));
  }
  return out;
}

/// Where a walk over records stopped.
struct WalkEnd {
  std::uint64_t pos = 0;     ///< absolute offset after the last record handled
  bool truncated = false;    ///< a record ran past the end of the range
};

/// Walks records of a byte range: calls f(opcode, content In, record offset,
/// end offset) until it returns false. Every length is checked against the
/// range; with `tolerate_truncation` a record running past the end stops the
/// walk (reported in WalkEnd), otherwise it is an error.
template <typename F>
WalkEnd walk(ByteSpan range, std::uint64_t base, const std::string& origin, const std::string& where,
             bool tolerate_truncation, F&& f) {
  const std::string at_where = where.empty() ? std::string("file") : where;
  std::uint64_t pos = 0;
  while (pos < range.size()) {
    const std::uint64_t left = range.size() - pos;
    if (left < kRecordPrefix) {
      if (tolerate_truncation) return {base + pos, true};
      throw McapError(origin, base + pos,
                      fmt::format("{}: {} bytes left, too few for a record header (9 bytes)", at_where, left));
    }
    const std::uint8_t op = range[static_cast<std::size_t>(pos)];
    const std::uint64_t len = detail::load_le(range.data() + pos + 1, 8);
    if (op == 0) throw McapError(origin, base + pos, fmt::format("{}: invalid opcode 0x00", at_where));
    if (len > left - kRecordPrefix) {
      if (tolerate_truncation) return {base + pos, true};
      throw McapError(origin, base + pos,
                      fmt::format("{}: {} record of length {} runs past the end ({} bytes left)", at_where,
                                  op_name(op), len, left - kRecordPrefix));
    }
    In in(range.subspan(static_cast<std::size_t>(pos + kRecordPrefix), static_cast<std::size_t>(len)),
          base + pos + kRecordPrefix, origin, op_name(op), base + pos, where.empty() ? nullptr : &where);
    const std::uint64_t next = pos + kRecordPrefix + len;
    if (!f(op, in, base + pos, base + next)) return {base + next, false};
    pos = next;
  }
  return {base + pos, false};
}

/// Schemas and channels seen so far; a chunk's first (validating) pass
/// uses a child registry over the file's, so nothing is copied.
struct Registry {
  const Registry* parent = nullptr;
  std::map<std::uint16_t, Schema> schemas;
  std::map<std::uint16_t, Channel> channels;

  const Schema* find_schema(std::uint16_t id) const {
    if (const auto it = schemas.find(id); it != schemas.end()) return &it->second;
    return parent ? parent->find_schema(id) : nullptr;
  }
  const Channel* find_channel(std::uint16_t id) const {
    if (const auto it = channels.find(id); it != channels.end()) return &it->second;
    return parent ? parent->find_channel(id) : nullptr;
  }
  /// Returns true if the schema is new.
  bool schema(const Schema& s, std::uint64_t at, const std::string& origin) {
    if (s.id == 0) return false;  // spec: a schema with id 0 is invalid and ignored
    if (const auto* old = find_schema(s.id)) {
      if (!(*old == s)) throw McapError(origin, at, fmt::format("Schema id {} redefined with different content", s.id));
      return false;
    }
    schemas.emplace(s.id, s);
    return true;
  }
  /// Returns true if the channel is new.
  bool channel(const Channel& c, std::uint64_t at, const std::string& origin) {
    if (c.schema_id != 0 && !find_schema(c.schema_id))
      throw McapError(origin, at,
                      fmt::format("Channel {} ('{}') refers to schema {} which no earlier Schema record defines",
                                  c.id, c.topic, c.schema_id));
    if (const auto* old = find_channel(c.id)) {
      if (!(*old == c)) throw McapError(origin, at, fmt::format("Channel id {} redefined with different content", c.id));
      return false;
    }
    channels.emplace(c.id, c);
    return true;
  }
  void message(const MessageView& m, std::uint64_t at, const std::string& origin) const {
    if (!find_channel(m.channel_id))
      throw McapError(origin, at,
                      fmt::format("Message on channel {} which no earlier Channel record defines", m.channel_id));
  }
};

/// One streaming read: what scan() has seen so far, and one step per kind
/// of record that needs more than a line.
struct Scanner {
  ByteSpan file;
  Visitor& v;
  const std::string& origin;
  const ReadOptions& opt;
  ScanResult res;
  Registry reg;
  bool header_seen = false, in_summary = false, footer_seen = false;
  std::uint64_t summary_start = 0;

  Scanner(ByteSpan f, Visitor& visitor, const std::string& from, const ReadOptions& options)
      : file(f), v(visitor), origin(from), opt(options) {}
  /// The walk's callback: false after the Footer (the last record).
  bool record(std::uint8_t op, In& in, std::uint64_t at, std::uint64_t next);
  void footer(In& in, std::uint64_t at);
  void chunk(In& in, std::uint64_t at);
  void data_end(In& in, std::uint64_t at, std::uint64_t next);
  /// Truncation, or the trailing magic and the end of file, after the walk.
  void finish(const WalkEnd& end);
};

bool Scanner::record(std::uint8_t op, In& in, std::uint64_t at, std::uint64_t next) {
  if (!header_seen) {
    if (op != static_cast<std::uint8_t>(Op::Header))
      throw McapError(origin, at, fmt::format("expected a Header record (op 0x01) after the magic, found {} "
                                              "(op 0x{:02X})", op_name(op), op));
    res.header = detail::get_header(in);
    v.on_header(res.header);
    header_seen = true;
    res.data_end = next;
    return true;
  }
  switch (static_cast<Op>(op)) {
    case Op::Header:
      throw McapError(origin, at, "a second Header record");
    case Op::Footer:
      footer(in, at);
      return false;  // the Footer is the last record
    case Op::Schema: {
      const auto s = detail::get_schema(in);
      if (reg.schema(s, at, origin) && !in_summary) v.on_schema(s);
      break;
    }
    case Op::Channel: {
      const auto c = detail::get_channel(in);
      if (reg.channel(c, at, origin) && !in_summary) v.on_channel(c);
      break;
    }
    case Op::Message: {
      if (in_summary) throw McapError(origin, at, "Message record in the summary section");
      const auto m = detail::get_message(in);
      reg.message(m, at, origin);
      v.on_message(m);
      ++res.messages;
      break;
    }
    case Op::Chunk:
      chunk(in, at);
      break;
    case Op::MessageIndex:
    case Op::Attachment:
      if (in_summary) throw McapError(origin, at, fmt::format("{} record in the summary section", op_name(op)));
      break;  // message indexes serve the indexed reader; qcar writes no attachments
    case Op::Metadata:
      if (in_summary) throw McapError(origin, at, "Metadata record in the summary section");
      v.on_metadata(detail::get_metadata(in));
      break;
    case Op::DataEnd:
      data_end(in, at, next);
      return true;
    case Op::Statistics:
      if (!in_summary) throw McapError(origin, at, "Statistics record in the data section");
      res.statistics = detail::get_statistics(in);
      break;
    case Op::ChunkIndex:
      if (!in_summary) throw McapError(origin, at, "ChunkIndex record in the data section");
      res.chunk_indexes.push_back(detail::get_chunk_index(in));
      break;
    case Op::MetadataIndex:
      if (!in_summary) throw McapError(origin, at, "MetadataIndex record in the data section");
      res.metadata_indexes.push_back(detail::get_metadata_index(in));
      break;
    case Op::AttachmentIndex:
    case Op::SummaryOffset:
      if (!in_summary) throw McapError(origin, at, fmt::format("{} record in the data section", op_name(op)));
      break;
    default:
      break;  // unknown and extension records are skipped, as the spec says
  }
  if (!in_summary) res.data_end = next;
  return true;
}

void Scanner::footer(In& in, std::uint64_t at) {
  res.footer = detail::get_footer(in);
  footer_seen = true;
  const auto& f = *res.footer;
  if (f.summary_start != 0) {
    if (!in_summary || f.summary_start != summary_start)
      throw McapError(origin, at, fmt::format("Footer summary_start {} does not point at the summary (which "
                                              "begins at {})", f.summary_start,
                                              in_summary ? std::to_string(summary_start) : "nowhere"));
    if (opt.verify_crcs && f.summary_crc != 0) {
      // CRC from the summary start through the Footer's summary_offset_start field.
      const auto span = file.subspan(static_cast<std::size_t>(f.summary_start),
                                     static_cast<std::size_t>(at + kRecordPrefix + 16 - f.summary_start));
      const auto got = crc32(span);
      if (got != f.summary_crc)
        throw McapError(origin, at, fmt::format("summary CRC mismatch: bytes hash to {:08x}, Footer says "
                                                "{:08x}", got, f.summary_crc));
    }
  }
}

void Scanner::chunk(In& in, std::uint64_t at) {
  if (in_summary) throw McapError(origin, at, "Chunk record in the summary section");
  const auto records = chunk_records(in, at, origin, opt);
  const std::string where =
      fmt::format("Chunk at offset {} (inner offsets count from the start of its uncompressed records)", at);
  // First pass validates every inner record, so a bad chunk delivers nothing; second pass delivers.
  Registry probe{&reg, {}, {}};
  std::vector<std::tuple<std::uint8_t, std::uint64_t, std::uint64_t>> inner;  // op, content begin, end
  walk(records, 0, origin, where, false, [&](std::uint8_t iop, In& r, std::uint64_t iat, std::uint64_t inext) {
    switch (static_cast<Op>(iop)) {
      case Op::Schema: probe.schema(detail::get_schema(r), iat, origin); break;
      case Op::Channel: probe.channel(detail::get_channel(r), iat, origin); break;
      case Op::Message: probe.message(detail::get_message(r), iat, origin); break;
      default:
        if (iop < 0x80)
          throw McapError(origin, iat, fmt::format("{}: {} record (op 0x{:02X}) is not allowed in a Chunk",
                                                   where, op_name(iop), iop));
    }
    inner.emplace_back(iop, iat + kRecordPrefix, inext);
    return true;
  });
  for (const auto& [iop, begin, stop] : inner) {
    In r(ByteSpan(records).subspan(static_cast<std::size_t>(begin), static_cast<std::size_t>(stop - begin)),
         begin, origin, where);
    switch (static_cast<Op>(iop)) {
      case Op::Schema: {
        const auto s = detail::get_schema(r);
        if (reg.schema(s, begin, origin)) v.on_schema(s);
        break;
      }
      case Op::Channel: {
        const auto c = detail::get_channel(r);
        if (reg.channel(c, begin, origin)) v.on_channel(c);
        break;
      }
      case Op::Message:
        v.on_message(detail::get_message(r));
        ++res.messages;
        break;
      default: break;
    }
  }
  ++res.chunks;
}

void Scanner::data_end(In& in, std::uint64_t at, std::uint64_t next) {
  if (in_summary) throw McapError(origin, at, "a second DataEnd record");
  const auto crc = in.u32("data_section_crc");
  if (opt.verify_crcs && crc != 0) {
    const auto got = crc32(file.subspan(0, static_cast<std::size_t>(at)));
    if (got != crc)
      throw McapError(origin, at, fmt::format("data section CRC mismatch: bytes hash to {:08x}, DataEnd says "
                                              "{:08x}", got, crc));
  }
  res.has_data_end = true;
  in_summary = true;
  summary_start = next;
  res.data_end = next;
}

void Scanner::finish(const WalkEnd& end) {
  if (!header_seen) {
    res.truncated = true;
    res.truncation = fmt::format("file ends at offset {} inside the Header record", file.size());
    return;
  }
  if (end.truncated) {
    res.truncated = true;
    res.truncation = fmt::format("file (size {}) ends inside the record at offset {}; complete data up to offset {}",
                                 file.size(), end.pos, res.data_end);
  } else if (!footer_seen) {
    res.truncated = true;
    res.truncation = fmt::format("file ends at offset {} without a Footer record", file.size());
  } else {
    // Footer, trailing magic, end of file.
    if (end.pos + 8 > file.size()) {
      if (std::memcmp(file.data() + end.pos, kMagic, static_cast<std::size_t>(file.size() - end.pos)) != 0)
        check_magic(file, end.pos, origin, "trailing");
      res.truncated = true;
      res.truncation = fmt::format("file ends at offset {} inside the trailing magic", file.size());
    } else {
      check_magic(file, end.pos, origin, "trailing");
      if (end.pos + 8 != file.size())
        throw McapError(origin, end.pos + 8,
                        fmt::format("expected end of file after the trailing magic, found {} more bytes",
                                    file.size() - end.pos - 8));
    }
  }
  res.has_summary = footer_seen && res.footer->summary_start != 0;
}

}  // namespace

ScanResult scan(ByteSpan file, Visitor& v, const std::string& origin, const ReadOptions& opt) {
  if (file.empty()) throw McapError(origin, 0, "empty file: expected MCAP magic 89 4D 43 41 50 30 0D 0A");
  if (file.size() < 8) {
    ScanResult res;
    if (std::memcmp(file.data(), kMagic, file.size()) != 0) check_magic(file, 0, origin, "leading");
    res.truncated = true;
    res.truncation = fmt::format("file ends at offset {} inside the leading magic", file.size());
    return res;
  }
  check_magic(file, 0, origin, "leading");
  Scanner s(file, v, origin, opt);
  s.res.data_end = 8;
  const auto end = walk(file.subspan(8), 8, origin, "", true,
                        [&](std::uint8_t op, In& in, std::uint64_t at, std::uint64_t next) {
                          return s.record(op, in, at, next);
                        });
  s.finish(end);
  return s.res;
}

namespace {
struct CollectAll : Visitor {
  McapFile& f;
  explicit CollectAll(McapFile& out) : f(out) {}
  void on_schema(const Schema& s) override { f.schemas.emplace(s.id, s); }
  void on_channel(const Channel& c) override { f.channels.emplace(c.id, c); }
  void on_message(const MessageView& m) override {
    f.messages.push_back(Message{m.channel_id, m.sequence, m.log_time, m.publish_time, Bytes(m.data.begin(), m.data.end())});
  }
  void on_metadata(const Metadata& m) override { f.metadata.push_back(m); }
};
}  // namespace

McapFile read_all(ByteSpan file, const std::string& origin, const ReadOptions& options) {
  McapFile f;
  CollectAll c(f);
  f.scan = scan(file, c, origin, options);
  return f;
}

Bytes load_file(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw std::runtime_error(fmt::format("mcap: cannot open '{}': {}", path, std::strerror(errno)));
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    const int e = errno;
    ::close(fd);
    throw std::runtime_error(fmt::format("mcap: '{}' is not a regular file{}", path,
                                         e ? std::string(": ") + std::strerror(e) : std::string()));
  }
  Bytes b(static_cast<std::size_t>(st.st_size));
  std::size_t done = 0;
  while (done < b.size()) {
    const ssize_t r = ::read(fd, b.data() + done, b.size() - done);
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) {
      const int e = errno;
      ::close(fd);
      throw std::runtime_error(fmt::format("mcap: reading '{}' failed: {}", path, std::strerror(e)));
    }
    if (r == 0) break;  // the file shrank meanwhile
    done += static_cast<std::size_t>(r);
  }
  b.resize(done);
  ::close(fd);
  return b;
}

IndexedReader::IndexedReader(ByteSpan file, std::string origin, ReadOptions options)
    : file_(file), origin_(std::move(origin)), opt_(options) {
  const std::uint64_t n = file_.size();
  if (n < 8 + kRecordPrefix + 8 + kFooterRecord + 8)
    throw McapError(origin_, 0, fmt::format("file of {} bytes is too short to hold a Footer", n));
  check_magic(file_, 0, origin_, "leading");
  check_magic(file_, n - 8, origin_, "trailing");
  const std::uint64_t fat = n - 8 - kFooterRecord;
  if (file_[static_cast<std::size_t>(fat)] != static_cast<std::uint8_t>(Op::Footer) ||
      detail::load_le(file_.data() + fat + 1, 8) != 20)
    throw McapError(origin_, fat, "expected a Footer record (op 0x02, length 20) before the trailing magic");
  In fin(file_.subspan(static_cast<std::size_t>(fat + kRecordPrefix), 20), fat + kRecordPrefix, origin_, "Footer");
  footer_ = detail::get_footer(fin);
  // Header, right after the leading magic.
  {
    if (file_[8] != static_cast<std::uint8_t>(Op::Header))
      throw McapError(origin_, 8, "expected a Header record (op 0x01) after the magic");
    const auto len = detail::load_le(file_.data() + 9, 8);
    if (len > n - 8 - kRecordPrefix)
      throw McapError(origin_, 8, fmt::format("Header length {} runs past the end of the file", len));
    In hin(file_.subspan(8 + kRecordPrefix, static_cast<std::size_t>(len)), 8 + kRecordPrefix, origin_, "Header");
    header_ = detail::get_header(hin);
  }
  if (footer_.summary_start == 0) throw McapError(origin_, fat, "the Footer says the file has no summary section");
  if (footer_.summary_start < 8 || footer_.summary_start > fat)
    throw McapError(origin_, fat, fmt::format("Footer summary_start {} lies outside the file's records (8..{})",
                                              footer_.summary_start, fat));
  if (opt_.verify_crcs && footer_.summary_crc != 0) {
    const auto got = crc32(file_.subspan(static_cast<std::size_t>(footer_.summary_start),
                                         static_cast<std::size_t>(fat + kRecordPrefix + 16 - footer_.summary_start)));
    if (got != footer_.summary_crc)
      throw McapError(origin_, fat, fmt::format("summary CRC mismatch: bytes hash to {:08x}, Footer says {:08x}", got,
                                                footer_.summary_crc));
  }
  const std::uint64_t sum_end = footer_.summary_offset_start != 0 ? footer_.summary_offset_start : fat;
  if (sum_end < footer_.summary_start || sum_end > fat)
    throw McapError(origin_, fat, fmt::format("Footer summary_offset_start {} lies outside the summary ({}..{})",
                                              footer_.summary_offset_start, footer_.summary_start, fat));
  walk(file_.subspan(static_cast<std::size_t>(footer_.summary_start),
                     static_cast<std::size_t>(sum_end - footer_.summary_start)),
       footer_.summary_start, origin_, "summary section", false,
       [&](std::uint8_t op, In& in, std::uint64_t at, std::uint64_t) {
         switch (static_cast<Op>(op)) {
           case Op::Schema: {
             auto s = detail::get_schema(in);
             if (s.id != 0) schemas_[s.id] = std::move(s);
             break;
           }
           case Op::Channel: {
             auto c = detail::get_channel(in);
             if (c.schema_id != 0 && !schemas_.count(c.schema_id))
               throw McapError(origin_, at, fmt::format("summary Channel {} refers to unknown schema {}", c.id,
                                                        c.schema_id));
             channels_[c.id] = std::move(c);
             break;
           }
           case Op::Statistics: statistics_ = detail::get_statistics(in); break;
           case Op::ChunkIndex: chunk_indexes_.push_back(detail::get_chunk_index(in)); break;
           case Op::MetadataIndex: metadata_indexes_.push_back(detail::get_metadata_index(in)); break;
           case Op::AttachmentIndex: break;
           default:
             if (op < 0x80)
               throw McapError(origin_, at, fmt::format("{} record (op 0x{:02X}) is not allowed in the summary section",
                                                        op_name(op), op));
         }
         return true;
       });
  for (const auto& ci : chunk_indexes_) {
    if (ci.chunk_start_offset < 8 || ci.chunk_start_offset > footer_.summary_start ||
        ci.chunk_length > footer_.summary_start - ci.chunk_start_offset || ci.chunk_length < kRecordPrefix)
      throw McapError(origin_, ci.chunk_start_offset,
                      fmt::format("ChunkIndex points at a chunk of length {} at offset {} outside the data section",
                                  ci.chunk_length, ci.chunk_start_offset));
    for (const auto& [ch, off] : ci.message_index_offsets)
      if (!channels_.count(ch))
        throw McapError(origin_, off, fmt::format("ChunkIndex names channel {} which the summary does not define", ch));
  }
}

Metadata IndexedReader::read_metadata(const MetadataIndex& mi) const {
  if (mi.offset < 8 || mi.offset >= file_.size() || mi.length > file_.size() - mi.offset || mi.length < kRecordPrefix)
    throw McapError(origin_, mi.offset, fmt::format("MetadataIndex '{}' points outside the file", mi.name));
  if (file_[static_cast<std::size_t>(mi.offset)] != static_cast<std::uint8_t>(Op::Metadata) ||
      detail::load_le(file_.data() + mi.offset + 1, 8) != mi.length - kRecordPrefix)
    throw McapError(origin_, mi.offset, fmt::format("MetadataIndex '{}': expected a Metadata record of length {}",
                                                    mi.name, mi.length));
  In in(file_.subspan(static_cast<std::size_t>(mi.offset + kRecordPrefix), static_cast<std::size_t>(mi.length - kRecordPrefix)),
        mi.offset + kRecordPrefix, origin_, "Metadata");
  return detail::get_metadata(in);
}

std::vector<Message> IndexedReader::read_messages(std::uint64_t start, std::uint64_t end,
                                                  const std::set<std::uint16_t>& channels) const {
  struct Item {
    std::uint64_t log_time;
    std::size_t chunk;
    std::uint64_t offset;  // within the chunk's records: file order
    Message m;
  };
  std::vector<Item> items;
  for (std::size_t k = 0; k < chunk_indexes_.size(); ++k) {
    const auto& ci = chunk_indexes_[k];
    if (ci.message_end_time < start || ci.message_start_time > end) continue;
    bool wanted = channels.empty();
    for (const auto& [ch, off] : ci.message_index_offsets) wanted = wanted || channels.count(ch);
    if (!wanted) continue;
    const std::uint64_t at = ci.chunk_start_offset;
    if (file_[static_cast<std::size_t>(at)] != static_cast<std::uint8_t>(Op::Chunk) ||
        detail::load_le(file_.data() + at + 1, 8) != ci.chunk_length - kRecordPrefix)
      throw McapError(origin_, at, fmt::format("ChunkIndex: expected a Chunk record of length {} here", ci.chunk_length));
    In cin(file_.subspan(static_cast<std::size_t>(at + kRecordPrefix), static_cast<std::size_t>(ci.chunk_length - kRecordPrefix)),
           at + kRecordPrefix, origin_, fmt::format("Chunk record at offset {}", at));
    const Bytes records = chunk_records(cin, at, origin_, opt_);
    const std::string where = fmt::format("Chunk at offset {} (uncompressed)", at);
    for (const auto& [ch, mi_off] : ci.message_index_offsets) {
      if (!channels.empty() && !channels.count(ch)) continue;
      // MessageIndex record (op 0x07) for channel ch.
      if (mi_off >= file_.size() || file_.size() - mi_off < kRecordPrefix ||
          file_[static_cast<std::size_t>(mi_off)] != static_cast<std::uint8_t>(Op::MessageIndex))
        throw McapError(origin_, mi_off, fmt::format("expected the MessageIndex record of channel {} here", ch));
      const auto len = detail::load_le(file_.data() + mi_off + 1, 8);
      if (len > file_.size() - mi_off - kRecordPrefix)
        throw McapError(origin_, mi_off, fmt::format("MessageIndex of length {} runs past the end of the file", len));
      In min(file_.subspan(static_cast<std::size_t>(mi_off + kRecordPrefix), static_cast<std::size_t>(len)),
             mi_off + kRecordPrefix, origin_, fmt::format("MessageIndex record at offset {}", mi_off));
      if (const auto got = min.u16("channel_id"); got != ch)
        min.fail(fmt::format("expected channel {}, found {}", ch, got));
      const auto bytes = min.u32("records");
      In arr(min.take(bytes, "records"), min.abs() - bytes, origin_, "MessageIndex records");
      while (!arr.done()) {
        const auto t = arr.u64("log_time");
        const auto off = arr.u64("offset");
        if (t < start || t > end) continue;
        if (off > records.size() || records.size() - off < kRecordPrefix || records[static_cast<std::size_t>(off)] !=
                                                                               static_cast<std::uint8_t>(Op::Message))
          throw McapError(origin_, off, fmt::format("{}: MessageIndex of channel {} points at no Message record", where, ch));
        const auto mlen = detail::load_le(records.data() + off + 1, 8);
        if (mlen > records.size() - off - kRecordPrefix)
          throw McapError(origin_, off, fmt::format("{}: Message record runs past the chunk's end", where));
        In mr(ByteSpan(records).subspan(static_cast<std::size_t>(off + kRecordPrefix), static_cast<std::size_t>(mlen)),
              off + kRecordPrefix, origin_, where);
        const auto m = detail::get_message(mr);
        if (m.channel_id != ch || m.log_time != t)
          throw McapError(origin_, off, fmt::format("{}: MessageIndex entry (channel {}, time {}) does not match the "
                                                    "Message (channel {}, time {})", where, ch, t, m.channel_id, m.log_time));
        items.push_back(Item{t, k, off,
                             Message{m.channel_id, m.sequence, m.log_time, m.publish_time, Bytes(m.data.begin(), m.data.end())}});
      }
    }
  }
  std::sort(items.begin(), items.end(), [](const Item& a, const Item& b) {
    return std::tie(a.log_time, a.chunk, a.offset) < std::tie(b.log_time, b.chunk, b.offset);
  });
  std::vector<Message> out;
  out.reserve(items.size());
  for (auto& i : items) out.push_back(std::move(i.m));
  return out;
}

bool has_valid_summary(ByteSpan file) {
  try {
    IndexedReader r(file);
    return true;
  } catch (const McapError&) {
    return false;
  }
}

}  // namespace qcar::recorder::mcap
