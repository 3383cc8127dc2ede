// Writes a few small valid MCAP files as the fuzzer's seed corpus.
#include <cstdio>
#include <string>

#include "qcar/recorder/mcap.h"

namespace mc = qcar::recorder::mcap;

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s CORPUS_DIR\n", argv[0]);
    return 2;
  }
  const std::string dir = argv[1];
  const std::string idl = "module qcar { struct S { double x; }; };";
  for (int k = 0; k < 3; ++k) {
    mc::WriterOptions opt;
    opt.compression = k == 1 ? "" : "zstd";
    opt.chunk_duration_ns = 2'000'000;
    mc::Writer w(dir + "/seed" + std::to_string(k) + ".mcap", opt);
    const auto s = w.add_schema("qcar::S", "omgidl",
                                mc::ByteSpan(reinterpret_cast<const std::uint8_t*>(idl.data()), idl.size()));
    const auto a = w.add_channel(s, "a", "cdr", {{"reliability", "RELIABLE"}});
    const auto b = w.add_channel(0, "b", "cdr");
    for (std::uint32_t i = 0; i < 10u * static_cast<std::uint32_t>(k + 1); ++i) {
      const std::uint8_t p[6] = {0, 1, 0, 0, static_cast<std::uint8_t>(i), static_cast<std::uint8_t>(k)};
      w.write(mc::MessageView{i % 2 ? a : b, i, i * 1'000'000ull, i * 1'000'000ull, p});
    }
    w.add_metadata("m", {{"k", "v"}});
    w.close();
  }
  return 0;
}
