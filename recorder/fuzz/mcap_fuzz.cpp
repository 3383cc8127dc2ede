// libFuzzer harness for the MCAP readers: any input must give either a
// result or an McapError; any other exception, crash, leak or sanitizer
// report is a bug.
#include <cstddef>
#include <cstdint>

#include "qcar/recorder/mcap.h"

namespace mc = qcar::recorder::mcap;

namespace {
struct Touch : mc::Visitor {
  std::uint64_t sum = 0;
  void on_schema(const mc::Schema& s) override { sum += s.data.size() + s.name.size(); }
  void on_channel(const mc::Channel& c) override { sum += c.metadata.size() + c.topic.size(); }
  void on_message(const mc::MessageView& m) override {
    for (const auto b : m.data) sum += b;  // reads every payload byte (ASan checks the bounds)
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
