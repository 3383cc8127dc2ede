// Writes a few small valid MCAP files as the fuzzer's seed corpus.
#include <cstdio>
#include <string>
#include <vector>

#include "qcar/recorder/mcap.h"

namespace mc = qcar::recorder::mcap;

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s CORPUS_DIR\n", argv[0]);
    return 2;
  }
  const std::string dir = argv[1];
  const std::string idl =
      "module qcar { enum E { A, B }; struct In { short k; };\n"
      "struct S { @key unsigned long long rig; double x; E e; In in; string<8> name; boolean b;\n"
      "sequence<octet, 16> raw; float f[2]; sequence<In> ins; }; };";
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
      // CDR_LE: rig, x, e, in.k, name "ab", b, raw[2], f[2], ins[1]
      std::vector<std::uint8_t> p = {0, 1, 0, 0};
      const auto put = [&](std::uint64_t v, int n) {
        while ((p.size() - 4) % static_cast<std::size_t>(n) != 0) p.push_back(0);  // aligned from the body start
        for (int j = 0; j < n; ++j) p.push_back(static_cast<std::uint8_t>(v >> (8 * j)));
      };
      put(i, 8);
      put(0x3ff0000000000000ull, 8);
      put(i % 2, 4);
      put(7, 2);
      put(3, 4);
      p.push_back('a');
      p.push_back('b');
      p.push_back(0);
      p.push_back(1);
      put(2, 4);
      p.push_back(0xde);
      p.push_back(0xad);
      put(0x3f800000u, 4);
      put(0x40000000u, 4);
      put(1, 4);
      put(9, 2);
      w.write(mc::MessageView{i % 2 ? a : b, i, i * 1'000'000ull, i * 1'000'000ull, p});
    }
    w.add_metadata("m", {{"k", "v"}});
    w.close();
  }
  return 0;
}
