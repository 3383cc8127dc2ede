// Tests of the MCAP writer, streaming and indexed readers, and recovery.
#include "qcar/recorder/mcap.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "qcar/test/support.h"

namespace mc = qcar::recorder::mcap;
namespace fs = std::filesystem;

namespace {

using qcar::test::TempDir;

const std::string kIdlA = "module qcar { struct PlantState { double t; double xb; double xw; }; };";
const std::string kIdlB = "module qcar { struct Command { double ua; }; };";

mc::ByteSpan as_bytes(const std::string& s) {
  return {reinterpret_cast<const std::uint8_t*>(s.data()), s.size()};
}

struct Recording {
  std::vector<mc::Message> messages;  // in write order
  std::vector<mc::Channel> channels;
  std::vector<mc::Schema> schemas;
};

// Writes n messages round-robin on three channels, log time step `dt_ns`,
// payload sizes 8..71 bytes from a fixed seed.
Recording write_file(const std::string& path, std::size_t n, std::uint64_t dt_ns, mc::WriterOptions opt = {},
                     bool close = true) {
  Recording rec;
  mc::Writer w(path, opt);
  const auto sa = w.add_schema("qcar::PlantState", "omgidl", as_bytes(kIdlA));
  const auto sb = w.add_schema("qcar::Command", "omgidl", as_bytes(kIdlB));
  rec.schemas = {{sa, "qcar::PlantState", "omgidl", mc::Bytes(kIdlA.begin(), kIdlA.end())},
                 {sb, "qcar::Command", "omgidl", mc::Bytes(kIdlB.begin(), kIdlB.end())}};
  const mc::KeyValues qos = {{"reliability", "RELIABLE"}, {"durability", "VOLATILE"}, {"history", "KEEP_LAST 100"}};
  const auto c1 = w.add_channel(sa, "qcar/plant/state", "cdr", qos);
  const auto c2 = w.add_channel(sb, "qcar/controller/command", "cdr", qos);
  const auto c3 = w.add_channel(sa, "qcar/plant/truth", "cdr", {});
  rec.channels = {{c1, sa, "qcar/plant/state", "cdr", qos},
                  {c2, sb, "qcar/controller/command", "cdr", qos},
                  {c3, sa, "qcar/plant/truth", "cdr", {}}};
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> len(8, 71), byte(0, 255);
  std::uint32_t seq[4] = {0, 0, 0, 0};
  for (std::size_t i = 0; i < n; ++i) {
    mc::Message m;
    m.channel_id = static_cast<std::uint16_t>(1 + i % 3);
    m.sequence = seq[m.channel_id]++;
    m.log_time = 1'000'000'000ull + i * dt_ns;
    m.publish_time = m.log_time - 1000;
    m.data.resize(static_cast<std::size_t>(len(rng)));
    for (auto& b : m.data) b = static_cast<std::uint8_t>(byte(rng));
    w.write(m);
    rec.messages.push_back(std::move(m));
  }
  w.add_metadata("qcar.losses", {{"qcar/plant/state", "0"}, {"qcar/controller/command", "0"}});
  if (close) w.close();
  return rec;
}

std::vector<mc::Message> sorted_by_time(std::vector<mc::Message> v) {
  std::stable_sort(v.begin(), v.end(), [](const auto& a, const auto& b) { return a.log_time < b.log_time; });
  return v;
}

void expect_mcap_error(const mc::Bytes& b, const std::string& fragment, std::optional<std::uint64_t> offset = {}) {
  try {
    mc::read_all(b, "bad.mcap");
    ADD_FAILURE() << "accepted a corrupt file; expected: " << fragment;
  } catch (const mc::McapError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(fragment), std::string::npos) << msg;
    EXPECT_NE(msg.find("bad.mcap"), std::string::npos) << msg;
    EXPECT_NE(msg.find("offset"), std::string::npos) << msg;
    if (offset) {
      EXPECT_EQ(e.offset(), *offset) << msg;
    }
  }
}

}  // namespace

TEST(Mcap, Crc32MatchesTheIeeeCheckValue) {
  EXPECT_EQ(mc::crc32(as_bytes("123456789")), 0xCBF43926u);  // the CRC-32/ISO-HDLC check value
  EXPECT_EQ(mc::crc32(as_bytes("")), 0u);
  // Incremental equals one-shot.
  const std::string s = "The quick brown fox jumps over the lazy dog";
  EXPECT_EQ(mc::crc32(as_bytes(s)), 0x414FA339u);
  EXPECT_EQ(mc::crc32(as_bytes(s.substr(13)), mc::crc32(as_bytes(s.substr(0, 13)))), 0x414FA339u);
}

TEST(Mcap, RoundTripManyMessagesSeveralChannelsAndChunks) {
  TempDir d;
  const auto path = d.file("rt.mcap");
  const auto rec = write_file(path, 6000, 100'000);  // 10 kHz for 0.6 s -> >= 6 chunks of 100 ms
  const auto bytes = mc::load_file(path);

  const auto f = mc::read_all(bytes, path);
  EXPECT_FALSE(f.scan.truncated) << f.scan.truncation;
  EXPECT_TRUE(f.scan.has_data_end);
  EXPECT_TRUE(f.scan.has_summary);
  EXPECT_EQ(f.scan.header.library, "qcar");
  EXPECT_EQ(f.scan.header.profile, "");
  ASSERT_EQ(f.messages.size(), rec.messages.size());
  for (std::size_t i = 0; i < rec.messages.size(); ++i) ASSERT_EQ(f.messages[i], rec.messages[i]) << i;
  ASSERT_EQ(f.channels.size(), 3u);
  for (const auto& c : rec.channels) EXPECT_EQ(f.channels.at(c.id), c);
  for (const auto& s : rec.schemas) EXPECT_EQ(f.schemas.at(s.id), s);
  ASSERT_EQ(f.metadata.size(), 1u);
  EXPECT_EQ(f.metadata[0].name, "qcar.losses");
  ASSERT_TRUE(f.scan.statistics.has_value());
  const auto& st = *f.scan.statistics;
  EXPECT_EQ(st.message_count, 6000u);
  EXPECT_EQ(st.channel_count, 3u);
  EXPECT_EQ(st.schema_count, 2u);
  EXPECT_EQ(st.metadata_count, 1u);
  EXPECT_EQ(st.channel_message_counts.at(1), 2000u);
  EXPECT_EQ(st.message_start_time, 1'000'000'000ull);
  EXPECT_EQ(st.message_end_time, 1'000'000'000ull + 5999ull * 100'000);
  EXPECT_GE(st.chunk_count, 6u);
  EXPECT_EQ(f.scan.chunks, st.chunk_count);
  EXPECT_EQ(f.scan.chunk_indexes.size(), st.chunk_count);

  // Indexed path: same messages, by time window and by channel.
  const mc::IndexedReader ir(bytes, path);
  EXPECT_EQ(ir.channels().size(), 3u);
  EXPECT_EQ(ir.schemas().size(), 2u);
  const auto all = ir.read_messages();
  EXPECT_EQ(all, sorted_by_time(rec.messages));
  const std::uint64_t t0 = 1'000'000'000ull + 1234ull * 100'000, t1 = 1'000'000'000ull + 4321ull * 100'000;
  const auto window = ir.read_messages(t0, t1, {2});
  std::vector<mc::Message> expect;
  for (const auto& m : rec.messages)
    if (m.channel_id == 2 && m.log_time >= t0 && m.log_time <= t1) expect.push_back(m);
  EXPECT_EQ(window, expect);
  ASSERT_EQ(ir.metadata_indexes().size(), 1u);
  EXPECT_EQ(ir.read_metadata(ir.metadata_indexes()[0]).metadata.at("qcar/plant/state"), "0");
  EXPECT_TRUE(mc::has_valid_summary(bytes));
}

TEST(Mcap, ChunksCloseOnDurationAndOnSize) {
  TempDir d;
  mc::WriterOptions opt;
  opt.chunk_duration_ns = 10'000'000;  // 10 ms
  write_file(d.file("dur.mcap"), 1000, 1'000'000, opt);  // 1 kHz for 1 s
  const auto b = mc::load_file(d.file("dur.mcap"));
  const mc::IndexedReader ir(b);
  ASSERT_EQ(ir.chunk_indexes().size(), 100u);
  for (const auto& ci : ir.chunk_indexes()) {
    EXPECT_LT(ci.message_end_time - ci.message_start_time, opt.chunk_duration_ns);
    EXPECT_EQ(ci.compression, "zstd");
    EXPECT_EQ(ci.message_index_offsets.size(), 3u);
  }
  mc::WriterOptions small;
  small.chunk_size = 4096;
  small.compression = "";
  write_file(d.file("size.mcap"), 3000, 1000, small);  // 3 ms total: size decides
  const auto b2 = mc::load_file(d.file("size.mcap"));
  const mc::IndexedReader ir2(b2);
  EXPECT_GT(ir2.chunk_indexes().size(), 20u);
  for (const auto& ci : ir2.chunk_indexes()) {
    EXPECT_LT(ci.uncompressed_size, 4096u + 200u);  // at most one message past the limit
    EXPECT_EQ(ci.compressed_size, ci.uncompressed_size);
  }
  EXPECT_EQ(mc::read_all(b2).messages.size(), 3000u);
}

TEST(Mcap, FlushIfDueClosesAQuietChunk) {
  TempDir d;
  const auto path = d.file("quiet.mcap");
  mc::Writer w(path);
  const auto c = w.add_channel(0, "t", "cdr");
  const std::uint8_t payload[4] = {1, 2, 3, 4};
  w.write(mc::MessageView{c, 0, 1000, 1000, payload});
  w.flush_if_due(1000 + 50'000'000);  // 50 ms later: not yet due
  EXPECT_EQ(w.stats().chunks, 0u);
  w.flush_if_due(1000 + 100'000'000);  // 100 ms: due
  EXPECT_EQ(w.stats().chunks, 1u);
  // Readable now, before close, by the streaming reader.
  const auto f = mc::read_all(mc::load_file(path));
  EXPECT_TRUE(f.scan.truncated);
  ASSERT_EQ(f.messages.size(), 1u);
  EXPECT_EQ(f.messages[0].data, mc::Bytes(payload, payload + 4));
  w.close();
}

TEST(Mcap, TruncationAtEveryOffsetKeepsEveryCompleteChunk) {
  TempDir d;
  mc::WriterOptions opt;
  opt.chunk_duration_ns = 5'000'000;
  const auto path = d.file("cut.mcap");
  const auto rec = write_file(path, 240, 500'000, opt);  // 120 ms -> 24 chunks
  const auto full = mc::load_file(path);
  const mc::IndexedReader ir(full);
  // Messages per chunk, in file order, from the index.
  std::vector<std::pair<std::uint64_t, std::size_t>> chunk_end_count;  // chunk end offset, messages up to it
  std::size_t total = 0;
  for (const auto& ci : ir.chunk_indexes()) {
    std::size_t in_chunk = 0;
    for (const auto& m : rec.messages)
      if (m.log_time >= ci.message_start_time && m.log_time <= ci.message_end_time) ++in_chunk;
    total += in_chunk;
    chunk_end_count.emplace_back(ci.chunk_start_offset + ci.chunk_length, total);
  }
  ASSERT_EQ(total, rec.messages.size());
  ASSERT_GE(chunk_end_count.size(), 20u);
  // Cut at every byte of the first chunks, around every chunk end, of the
  // summary and footer, and at every 5th byte elsewhere.
  std::vector<std::size_t> cuts;
  const std::uint64_t first_ends = chunk_end_count.at(2).first;
  const std::uint64_t summary = mc::read_all(full).scan.data_end;
  for (std::size_t cut = 0; cut < full.size(); ++cut) {
    bool near_end = false;
    for (const auto& ce : chunk_end_count) near_end = near_end || (cut + 16 >= ce.first && cut <= ce.first + 16);
    if (cut <= first_ends || cut + 64 >= summary || near_end || cut % 5 == 0) cuts.push_back(cut);
  }
  for (const std::size_t cut : cuts) {
    const mc::ByteSpan part = mc::ByteSpan(full).first(cut);
    if (cut == 0) {
      EXPECT_THROW(mc::read_all(part), mc::McapError);
      continue;
    }
    mc::McapFile f;
    try {
      f = mc::read_all(part, "cut");
    } catch (const std::exception& e) {
      FAIL() << "cut at " << cut << ": " << e.what();
    }
    EXPECT_TRUE(f.scan.truncated) << cut;
    std::size_t expected = 0;
    for (const auto& [end, count] : chunk_end_count)
      if (end <= cut) expected = count;
    ASSERT_EQ(f.messages.size(), expected) << "cut at " << cut;
    for (std::size_t i = 0; i < expected; ++i) ASSERT_EQ(f.messages[i], rec.messages[i]);
  }
}

TEST(Mcap, CorruptInputGivesErrorsNamingTheOffset) {
  TempDir d;
  mc::WriterOptions raw;
  raw.compression = "";
  const auto path = d.file("c.mcap");
  write_file(path, 600, 1'000'000, raw);
  const auto good = mc::load_file(path);
  const mc::IndexedReader ir(good);
  const auto& c2 = ir.chunk_indexes().at(2);

  {  // not MCAP at all
    const std::string text = "t,xr,xb,xw\n0,0,0,0\n";
    expect_mcap_error(mc::Bytes(text.begin(), text.end()), "expected leading magic", 0);
    expect_mcap_error(mc::Bytes(), "empty file", 0);
  }
  {  // damaged magic
    auto b = good;
    b[3] = 'X';
    expect_mcap_error(b, "magic", 0);
  }
  {  // a payload byte in an uncompressed chunk: CRC mismatch at that chunk
    auto b = good;
    b[c2.chunk_start_offset + c2.chunk_length - 5] ^= 0x40;
    expect_mcap_error(b, "Chunk CRC mismatch", c2.chunk_start_offset);
  }
  {  // opcode zeroed
    auto b = good;
    b[c2.chunk_start_offset] = 0;
    expect_mcap_error(b, "invalid opcode 0x00", c2.chunk_start_offset);
  }
  {  // Header replaced by another record type
    auto b = good;
    b[8] = 0x05;
    expect_mcap_error(b, "expected a Header record", 8);
  }
  {  // a summary byte: the Footer's summary CRC catches it
    auto b = good;
    const auto& f = mc::read_all(good).scan.footer;
    ASSERT_TRUE(f.has_value());
    b[f->summary_start + 20] ^= 0x01;
    EXPECT_THROW(mc::read_all(b, "bad.mcap"), mc::McapError);
    EXPECT_THROW(mc::IndexedReader(b, "bad.mcap"), mc::McapError);
  }
  {  // data section CRC in DataEnd catches a flipped MessageIndex byte
    auto b = good;
    const auto mi = c2.message_index_offsets.begin()->second;
    b[mi + 9 + 2 + 4 + 3] ^= 0x01;  // inside the first entry's log_time
    expect_mcap_error(b, "data section CRC mismatch");
    // ... and the indexed reader notices the entry does not match its Message.
    mc::ReadOptions no_crc;
    no_crc.verify_crcs = false;
    try {
      mc::IndexedReader(b, "bad.mcap", no_crc).read_messages();
      ADD_FAILURE() << "index mismatch not detected";
    } catch (const mc::McapError& e) {
      EXPECT_NE(std::string(e.what()).find("does not match"), std::string::npos) << e.what();
    }
  }
  {  // trailing garbage after the magic
    auto b = good;
    b.push_back(0);
    expect_mcap_error(b, "expected end of file", good.size());
  }
}

TEST(Mcap, ZstdChunkCorruptionIsDetected) {
  TempDir d;
  const auto path = d.file("z.mcap");
  write_file(path, 600, 1'000'000);
  const auto good = mc::load_file(path);
  const mc::IndexedReader ir(good);
  const auto& c1 = ir.chunk_indexes().at(1);
  for (const std::uint64_t k : {std::uint64_t{10}, c1.chunk_length / 2, c1.chunk_length - 3}) {
    auto b = good;
    b[c1.chunk_start_offset + k] ^= 0x10;
    try {
      mc::read_all(b, "bad.mcap");
      ADD_FAILURE() << "byte " << k << " of chunk 1 flipped, not detected";
    } catch (const mc::McapError& e) {
      // Either the chunk itself fails (zstd or its CRC), or the flipped bit
      // did not change the decompressed records and the DataEnd CRC catches it.
      const std::string msg = e.what();
      if (msg.find("data section CRC mismatch") == std::string::npos) {
        EXPECT_GE(e.offset(), c1.chunk_start_offset) << msg;
        EXPECT_LE(e.offset(), c1.chunk_start_offset + c1.chunk_length) << msg;
      }
    }
  }
}

TEST(Mcap, RandomMutationsNeverCrash) {
  TempDir d;
  mc::WriterOptions opt;
  opt.chunk_duration_ns = 20'000'000;
  const auto path = d.file("m.mcap");
  write_file(path, 200, 1'000'000, opt);
  const auto good = mc::load_file(path);
  std::mt19937 rng(2024);
  std::size_t errors = 0;
  for (int iter = 0; iter < 3000; ++iter) {
    auto b = good;
    const int flips = 1 + iter % 4;
    for (int k = 0; k < flips; ++k) b[rng() % b.size()] = static_cast<std::uint8_t>(rng());
    try {
      mc::read_all(b, "mut");
      mc::IndexedReader(b, "mut").read_messages();
    } catch (const mc::McapError&) {
      ++errors;
    }
  }
  EXPECT_GT(errors, 1000u);  // most mutations are detected (CRCs)
}

TEST(Mcap, RecoverRewritesATruncatedFileWithSummary) {
  TempDir d;
  mc::WriterOptions opt;
  opt.chunk_duration_ns = 10'000'000;
  const auto path = d.file("full.mcap");
  const auto rec = write_file(path, 900, 1'000'000, opt);
  auto bytes = mc::load_file(path);
  const mc::IndexedReader ir(bytes);
  const auto& c40 = ir.chunk_indexes().at(40);
  const auto cut = c40.chunk_start_offset + c40.chunk_length / 2;  // half-way into chunk 40
  bytes.resize(cut);
  const auto cut_path = d.file("cut.mcap");
  {
    std::ofstream(cut_path, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()),
                                                    static_cast<std::streamsize>(bytes.size()));
  }
  EXPECT_FALSE(mc::has_valid_summary(bytes));
  const auto before = mc::read_all(bytes);
  ASSERT_TRUE(before.scan.truncated);
  const std::size_t survived = before.messages.size();
  EXPECT_EQ(survived, 40u * 10u);  // 40 complete chunks of 10 messages

  const auto out = d.file("recovered.mcap");
  const auto r = mc::recover(cut_path, out);
  EXPECT_TRUE(r.was_truncated);
  EXPECT_EQ(r.messages, survived);
  const auto rb = mc::load_file(out);
  const mc::IndexedReader rir(rb, out);
  ASSERT_TRUE(rir.statistics().has_value());
  EXPECT_EQ(rir.statistics()->message_count, survived);
  EXPECT_EQ(rir.channels().size(), 3u);
  const auto msgs = rir.read_messages();
  ASSERT_EQ(msgs.size(), survived);
  for (std::size_t i = 0; i < survived; ++i) ASSERT_EQ(msgs[i], rec.messages[i]);
  const auto full = mc::read_all(rb, out);
  EXPECT_FALSE(full.scan.truncated);
  for (const auto& c : rec.channels) EXPECT_EQ(full.channels.at(c.id), c);  // QoS metadata kept

  // In place: same result, no temporary left.
  mc::recover(cut_path, cut_path);
  EXPECT_TRUE(mc::has_valid_summary(mc::load_file(cut_path)));
  std::size_t files = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(fs::path(cut_path).parent_path())) ++files;
  EXPECT_EQ(files, 3u);
}

TEST(Mcap, SigkilledWriterLeavesEveryCompleteChunk) {
  TempDir d;
  const auto path = d.file("killed.mcap");
  int ready[2];
  ASSERT_EQ(::pipe(ready), 0);
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    // Child: 10 chunks of 100 ms at 1 kHz, then half a chunk left open, then wait to be killed.
    ::close(ready[0]);
    mc::Writer w(path);
    const auto s = w.add_schema("qcar::Command", "omgidl", as_bytes(kIdlB));
    const auto c = w.add_channel(s, "qcar/controller/command", "cdr", {{"reliability", "RELIABLE"}});
    for (std::uint32_t i = 0; i < 1050; ++i) {
      const std::uint8_t payload[8] = {static_cast<std::uint8_t>(i), static_cast<std::uint8_t>(i >> 8)};
      w.write(mc::MessageView{c, i, i * 1'000'000ull, i * 1'000'000ull, payload});
    }
    const char one = 1;
    if (::write(ready[1], &one, 1) != 1) ::_exit(2);
    for (;;) ::pause();
  }
  ::close(ready[1]);
  char buf = 0;
  ASSERT_EQ(::read(ready[0], &buf, 1), 1);
  ::close(ready[0]);
  ASSERT_EQ(::kill(pid, SIGKILL), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFSIGNALED(status));

  const auto f = mc::read_all(mc::load_file(path), path);
  EXPECT_TRUE(f.scan.truncated);
  ASSERT_EQ(f.messages.size(), 1000u);  // the open 50-message chunk is lost, nothing else
  for (std::uint32_t i = 0; i < 1000; ++i) {
    ASSERT_EQ(f.messages[i].sequence, i);
    ASSERT_EQ(f.messages[i].data[0], static_cast<std::uint8_t>(i));
  }
  ASSERT_EQ(f.channels.size(), 1u);
  EXPECT_EQ(f.channels.begin()->second.metadata.at("reliability"), "RELIABLE");
}

TEST(Mcap, WriteErrorsAreReportedAtOnce) {
  // Unwritable path: at construction.
  try {
    mc::Writer w("/nonexistent-dir/x.mcap");
    ADD_FAILURE();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent-dir/x.mcap"), std::string::npos) << e.what();
  }
  // Full disk: /dev/full fails the very first write (magic + Header) with ENOSPC.
  if (fs::exists("/dev/full")) {
    try {
      mc::Writer w("/dev/full");
      ADD_FAILURE();
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("No space left"), std::string::npos) << e.what();
    }
  }
}

TEST(Mcap, WriterRejectsUnknownIds) {
  TempDir d;
  mc::Writer w(d.file("ids.mcap"));
  EXPECT_THROW(w.add_channel(3, "t", "cdr"), std::invalid_argument);
  const std::uint8_t p[1] = {0};
  EXPECT_THROW(w.write(mc::MessageView{1, 0, 0, 0, p}), std::invalid_argument);
  EXPECT_THROW(mc::Writer(d.file("x.mcap"), mc::WriterOptions{.profile = "", .library = "qcar", .compression = "lz5"}), std::invalid_argument);
}
