#pragma once
// MCAP (https://mcap.dev/spec, major version 0) writer and reader, written
// against the specification; no MCAP library is packaged for Debian 12.
//
// File layout written here:
//   Magic Header [Schema|Channel|Metadata|Chunk MessageIndex*]* DataEnd
//   Schema* Channel* Statistics ChunkIndex* MetadataIndex* SummaryOffset* Footer Magic
// Schemas, channels and metadata go straight into the data section (outside
// chunks) and are flushed at once; messages go into zstd chunks. A chunk is
// closed when its log-time span reaches `chunk_duration_ns` or its records
// reach `chunk_size`, and is then written with its MessageIndex records in
// one write(2) (optionally fdatasync), so a SIGKILLed writer leaves a file
// whose every complete chunk a streaming reader reads.
//
// Every multi-byte integer is little-endian; strings/maps/arrays carry a
// uint32 byte-length prefix; CRC32 is the IEEE 802.3 / zlib CRC
// (reflected polynomial 0xEDB88320, init and final xor 0xFFFFFFFF).

#include <cstdint>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

namespace qcar::recorder::mcap {

using Bytes = std::vector<std::uint8_t>;
using ByteSpan = std::span<const std::uint8_t>;
using KeyValues = std::map<std::string, std::string>;

inline constexpr std::uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};

enum class Op : std::uint8_t {
  Header = 0x01,
  Footer = 0x02,
  Schema = 0x03,
  Channel = 0x04,
  Message = 0x05,
  Chunk = 0x06,
  MessageIndex = 0x07,
  ChunkIndex = 0x08,
  Attachment = 0x09,
  AttachmentIndex = 0x0A,
  Statistics = 0x0B,
  Metadata = 0x0C,
  MetadataIndex = 0x0D,
  SummaryOffset = 0x0E,
  DataEnd = 0x0F,
};
const char* op_name(std::uint8_t op);

/// A malformed file: names the origin, the byte offset and what was expected.
class McapError : public std::runtime_error {
 public:
  McapError(const std::string& origin, std::uint64_t offset, const std::string& what);
  std::uint64_t offset() const { return offset_; }

 private:
  std::uint64_t offset_;
};

/// IEEE CRC32; `crc` is the running value (0 to start).
std::uint32_t crc32(ByteSpan data, std::uint32_t crc = 0);

struct Header {
  std::string profile;
  std::string library;
};

struct Schema {
  std::uint16_t id = 0;
  std::string name;
  std::string encoding;
  Bytes data;
  bool operator==(const Schema&) const = default;
};

struct Channel {
  std::uint16_t id = 0;
  std::uint16_t schema_id = 0;
  std::string topic;
  std::string message_encoding;
  KeyValues metadata;
  bool operator==(const Channel&) const = default;
};

/// A message as seen while reading: `data` is valid only during the callback.
struct MessageView {
  std::uint16_t channel_id = 0;
  std::uint32_t sequence = 0;
  std::uint64_t log_time = 0;
  std::uint64_t publish_time = 0;
  ByteSpan data;
};

struct Message {
  std::uint16_t channel_id = 0;
  std::uint32_t sequence = 0;
  std::uint64_t log_time = 0;
  std::uint64_t publish_time = 0;
  Bytes data;
  bool operator==(const Message&) const = default;
};

struct Metadata {
  std::string name;
  KeyValues metadata;
  bool operator==(const Metadata&) const = default;
};

struct Statistics {
  std::uint64_t message_count = 0;
  std::uint16_t schema_count = 0;
  std::uint32_t channel_count = 0;
  std::uint32_t attachment_count = 0;
  std::uint32_t metadata_count = 0;
  std::uint32_t chunk_count = 0;
  std::uint64_t message_start_time = 0;
  std::uint64_t message_end_time = 0;
  std::map<std::uint16_t, std::uint64_t> channel_message_counts;
  bool operator==(const Statistics&) const = default;
};

struct ChunkIndex {
  std::uint64_t message_start_time = 0;
  std::uint64_t message_end_time = 0;
  std::uint64_t chunk_start_offset = 0;
  std::uint64_t chunk_length = 0;
  std::map<std::uint16_t, std::uint64_t> message_index_offsets;
  std::uint64_t message_index_length = 0;
  std::string compression;
  std::uint64_t compressed_size = 0;
  std::uint64_t uncompressed_size = 0;
};

struct MetadataIndex {
  std::uint64_t offset = 0;
  std::uint64_t length = 0;
  std::string name;
};

struct Footer {
  std::uint64_t summary_start = 0;
  std::uint64_t summary_offset_start = 0;
  std::uint32_t summary_crc = 0;
};

// ---------------------------------------------------------------- writer

struct WriterOptions {
  std::string profile;                  ///< "" : qcar's schemas are omgidl, not a ROS 2 profile
  std::string library = "qcar";
  std::string compression = "zstd";     ///< "zstd" or "" (none)
  int zstd_level = 1;                   ///< zstd's fastest level keeps up with 10 kHz easily
  std::uint64_t chunk_duration_ns = 100'000'000;  ///< close a chunk once it spans this log time
  std::uint64_t chunk_size = 1u << 20;  ///< ... or once its uncompressed records reach this
  bool sync = false;                    ///< fdatasync after every chunk (durable against power loss)
};

/// Counters of what has been written so far.
struct WriterStats {
  std::uint64_t messages = 0;
  std::uint64_t chunks = 0;
  std::uint64_t bytes_written = 0;         ///< file size so far
  std::uint64_t uncompressed_bytes = 0;    ///< sum of chunk record sizes before compression
};

class Writer {
 public:
  /// Creates/truncates `path` and writes magic + Header at once, so an
  /// unwritable path fails here. Every later write error throws at once.
  explicit Writer(const std::string& path, WriterOptions options = {});
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;
  /// Closes the file properly if close() was not called (errors go to stderr).
  ~Writer();

  /// Returns the new schema's id (1, 2, ...). Written and flushed at once.
  std::uint16_t add_schema(const std::string& name, const std::string& encoding, ByteSpan data);
  /// Returns the new channel's id (1, 2, ...); schema_id 0 = no schema.
  std::uint16_t add_channel(std::uint16_t schema_id, const std::string& topic,
                            const std::string& message_encoding, const KeyValues& metadata = {});
  /// Appends a message to the open chunk; closes the chunk first if the
  /// message would make it span chunk_duration_ns, after it if it is full.
  void write(const MessageView& m);
  void write(const Message& m) { write(MessageView{m.channel_id, m.sequence, m.log_time, m.publish_time, m.data}); }
  /// A Metadata record (e.g. loss counts), written outside chunks at once.
  void add_metadata(const std::string& name, const KeyValues& metadata);
  /// Closes the open chunk if it has reached chunk_duration_ns at `now_ns`
  /// (call it from a timer so a quiet topic never holds data back).
  void flush_if_due(std::uint64_t now_ns);
  /// Closes and writes the open chunk now (if any).
  void flush();
  /// Writes DataEnd, the summary, Footer and magic; fsyncs; closes.
  void close();
  bool is_open() const { return fd_ >= 0; }

  const WriterStats& stats() const { return stats_; }
  const std::string& path() const { return path_; }

 private:
  void write_out(ByteSpan bytes);  // write(2) all or throw
  void write_chunk();

  std::string path_;
  WriterOptions opt_;
  int fd_ = -1;
  std::uint64_t offset_ = 0;
  std::uint32_t data_crc_ = 0;
  WriterStats stats_;

  std::vector<Schema> schemas_;
  std::vector<Channel> channels_;
  std::vector<ChunkIndex> chunk_indexes_;
  std::vector<MetadataIndex> metadata_indexes_;
  Statistics statistics_;

  // The open chunk.
  Bytes chunk_;
  std::uint64_t chunk_start_ = 0, chunk_end_ = 0;
  std::size_t chunk_messages_ = 0;
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunk_index_;
  void* zstd_ = nullptr;  // ZSTD_CCtx*
};

// ---------------------------------------------------------------- reader

struct ReadOptions {
  /// Refuse chunks claiming more than this many uncompressed bytes (guards
  /// memory against a corrupt size field).
  std::uint64_t max_chunk_uncompressed = 256ull << 20;
  bool verify_crcs = true;
};

/// Receives records in file order; the default implementations ignore them.
class Visitor {
 public:
  virtual ~Visitor() = default;
  virtual void on_header(const Header&) {}
  virtual void on_schema(const Schema&) {}
  virtual void on_channel(const Channel&) {}
  virtual void on_message(const MessageView&) {}
  virtual void on_metadata(const Metadata&) {}
};

/// What a streaming read found.
struct ScanResult {
  Header header;
  bool truncated = false;          ///< the file ends before its Footer and magic
  std::string truncation;          ///< where and why (empty if not truncated)
  std::uint64_t data_end = 0;      ///< offset just after the last complete data-section record
  bool has_data_end = false;
  bool has_summary = false;        ///< summary section read (Footer summary_start != 0)
  std::uint64_t messages = 0;
  std::uint64_t chunks = 0;
  std::optional<Statistics> statistics;  ///< from the summary, if present
  std::vector<ChunkIndex> chunk_indexes;
  std::vector<MetadataIndex> metadata_indexes;
  std::optional<Footer> footer;
};

/// Streaming read, record by record, decompressing chunks and verifying
/// CRCs. A file that merely ends early (killed writer) is read up to its
/// last complete record and reported as truncated; anything malformed
/// throws McapError naming the offset. `origin` is used in messages.
ScanResult scan(ByteSpan file, Visitor& visitor, const std::string& origin = "<buffer>",
                const ReadOptions& options = {});

/// The content of a file read entirely into memory.
struct McapFile {
  ScanResult scan;
  std::map<std::uint16_t, Schema> schemas;
  std::map<std::uint16_t, Channel> channels;
  std::vector<Message> messages;  ///< in file order
  std::vector<Metadata> metadata;
};
McapFile read_all(ByteSpan file, const std::string& origin = "<buffer>", const ReadOptions& options = {});

/// Reads a whole file into memory; throws std::runtime_error naming the path.
Bytes load_file(const std::string& path);

/// Summary-based (indexed) access; needs a complete file with a summary.
class IndexedReader {
 public:
  /// Reads Footer and summary section (CRC-checked); throws McapError if
  /// the file has no valid footer or summary.
  IndexedReader(ByteSpan file, std::string origin = "<buffer>", ReadOptions options = {});

  const Header& header() const { return header_; }
  const std::map<std::uint16_t, Schema>& schemas() const { return schemas_; }
  const std::map<std::uint16_t, Channel>& channels() const { return channels_; }
  const std::optional<Statistics>& statistics() const { return statistics_; }
  const std::vector<ChunkIndex>& chunk_indexes() const { return chunk_indexes_; }
  const std::vector<MetadataIndex>& metadata_indexes() const { return metadata_indexes_; }
  /// Reads a Metadata record through its index.
  Metadata read_metadata(const MetadataIndex& index) const;

  /// Messages with start <= log_time <= end on `channels` (all if empty),
  /// located through ChunkIndex and MessageIndex records, in log-time order
  /// (file order among equal times).
  std::vector<Message> read_messages(std::uint64_t start = 0,
                                     std::uint64_t end = std::numeric_limits<std::uint64_t>::max(),
                                     const std::set<std::uint16_t>& channels = {}) const;

 private:
  ByteSpan file_;
  std::string origin_;
  ReadOptions opt_;
  Header header_;
  Footer footer_;
  std::map<std::uint16_t, Schema> schemas_;
  std::map<std::uint16_t, Channel> channels_;
  std::optional<Statistics> statistics_;
  std::vector<ChunkIndex> chunk_indexes_;
  std::vector<MetadataIndex> metadata_indexes_;
};

/// True if `file` ends with a Footer and magic whose summary can be read.
bool has_valid_summary(ByteSpan file);

// ---------------------------------------------------------------- recover

struct RecoverResult {
  std::uint64_t messages = 0;
  std::uint64_t chunks_in = 0;
  bool was_truncated = false;
  std::string truncation;
};

/// Reads `in` (truncated or complete) with the streaming reader and writes
/// every recovered schema, channel, metadata and message to `out` with
/// chunks, indexes, summary and footer. `out` may equal `in`: the result is
/// written to a temporary file and renamed, so nothing partial is left.
RecoverResult recover(const std::string& in, const std::string& out, WriterOptions options = {});

}  // namespace qcar::recorder::mcap
