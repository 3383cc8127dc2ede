// libFuzzer harness for the MCAP readers and the omgidl/CDR decoder that
// `qcar record cat|export` apply to a file's schemas and messages: any input
// must give either a result or an McapError / CdrError; any other
// exception, crash, leak or sanitizer report is a bug.
#include <cstddef>
#include <cstdint>
#include <map>
#include <string>

#include "qcar/recorder/cdr.h"
#include "qcar/recorder/mcap.h"

namespace mc = qcar::recorder::mcap;

namespace {
namespace cdr = qcar::recorder::cdr;

struct Touch : mc::Visitor {
  std::uint64_t sum = 0;
  std::map<std::uint16_t, cdr::TypeSet> types;  // per schema id, when its IDL parses
  std::map<std::uint16_t, std::string> type_names;
  std::map<std::uint16_t, std::uint16_t> channel_schema;
  void on_schema(const mc::Schema& s) override {
    sum += s.data.size() + s.name.size();
    try {
      types.emplace(s.id, cdr::TypeSet::parse(std::string(s.data.begin(), s.data.end())));
      type_names[s.id] = s.name;
    } catch (const cdr::CdrError&) {
    }
  }
  void on_channel(const mc::Channel& c) override {
    sum += c.metadata.size() + c.topic.size();
    channel_schema[c.id] = c.schema_id;
  }
  void on_message(const mc::MessageView& m) override {
    for (const auto b : m.data) sum += b;  // reads every payload byte (ASan checks the bounds)
    const auto it = types.find(channel_schema[m.channel_id]);
    if (it == types.end()) return;
    try {
      const auto& st = it->second.find(type_names[it->first]);
      sum += cdr::decode(it->second, st, m.data).size();
    } catch (const cdr::CdrError&) {
    }
  }
  void on_metadata(const mc::Metadata& m) override { sum += m.metadata.size(); }
};
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const mc::ByteSpan file(data, size);
  mc::ReadOptions opt;
  opt.max_chunk_uncompressed = 16u << 20;  // keep a lying size field from exhausting the fuzzer's memory
  Touch t;
  try {
    mc::scan(file, t, "fuzz", opt);
  } catch (const mc::McapError&) {
  }
  // The CRCs stop most mutations early; read the index path with them off too.
  for (const bool crcs : {true, false}) {
    opt.verify_crcs = crcs;
    try {
      const mc::IndexedReader r(file, "fuzz", opt);
      for (const auto& m : r.read_messages()) t.sum += m.data.size();
      for (const auto& mi : r.metadata_indexes()) t.sum += r.read_metadata(mi).metadata.size();
    } catch (const mc::McapError&) {
    }
  }
  try {
    opt.verify_crcs = false;
    mc::scan(file, t, "fuzz", opt);
  } catch (const mc::McapError&) {
  }
  return 0;
}
