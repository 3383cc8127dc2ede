// Recovery of a truncated MCAP file: re-read with the streaming reader,
// rewrite with chunks, indexes, summary and footer.
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>

#include "mcap_io.h"

namespace qcar::recorder::mcap {

namespace {
// Replays what the streaming reader finds into a Writer, keeping ids stable
// (schemas and channels are renumbered in the order they appear, which is
// the order the original writer assigned them).
struct Rewrite : Visitor {
  Writer& w;
  std::map<std::uint16_t, std::uint16_t> schema_id, channel_id;
  std::uint64_t messages = 0;
  explicit Rewrite(Writer& out) : w(out) {}
  void on_schema(const Schema& s) override {
    if (!schema_id.count(s.id)) schema_id[s.id] = w.add_schema(s.name, s.encoding, s.data);
  }
  void on_channel(const Channel& c) override {
    if (channel_id.count(c.id)) return;
    const std::uint16_t sid = c.schema_id == 0 ? 0 : schema_id.at(c.schema_id);
    channel_id[c.id] = w.add_channel(sid, c.topic, c.message_encoding, c.metadata);
  }
  void on_message(const MessageView& m) override {
    MessageView copy = m;
    copy.channel_id = channel_id.at(m.channel_id);
    w.write(copy);
    ++messages;
  }
  void on_metadata(const Metadata& m) override { w.add_metadata(m.name, m.metadata); }
};
}  // namespace

RecoverResult recover(const std::string& in, const std::string& out, WriterOptions options) {
  namespace fs = std::filesystem;
  const Bytes bytes = load_file(in);
  const fs::path target(out);
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  std::string tmp = (dir / fmt::format(".{}.recover.XXXXXX", target.filename().string())).string();
  const int fd = ::mkstemp(tmp.data());
  if (fd < 0)
    throw std::runtime_error(fmt::format("mcap::recover: cannot create a temporary file in '{}': {}", dir.string(),
                                         std::strerror(errno)));
  ::fchmod(fd, 0644);
  ::close(fd);
  RecoverResult res;
  try {
    Writer w(tmp, options);
    Rewrite rw(w);
    const auto sr = scan(bytes, rw, in);
    w.add_metadata("qcar.recover", {{"source", in},
                                    {"truncated", sr.truncated ? "true" : "false"},
                                    {"truncation", sr.truncation},
                                    {"messages_recovered", std::to_string(rw.messages)}});
    w.close();
    res.messages = rw.messages;
    res.chunks_in = sr.chunks;
    res.was_truncated = sr.truncated;
    res.truncation = sr.truncation;
  } catch (...) {
    ::unlink(tmp.c_str());
    throw;
  }
  if (::rename(tmp.c_str(), out.c_str()) != 0) {
    const int e = errno;
    ::unlink(tmp.c_str());
    throw std::runtime_error(fmt::format("mcap::recover: cannot rename into '{}': {}", out, std::strerror(e)));
  }
  return res;
}

}  // namespace qcar::recorder::mcap
