#include "replay_node.h"

#include "recorder_node.h"  // qcar_idl_text()

#include "qcar/idl/topics.h"

#include <algorithm>
#include <cstdio>
#include <chrono>
#include <memory>
#include <set>
#include <stdexcept>
#include <thread>

#include <fmt/format.h>

#include "qcar/recorder/cdr.h"
#include "qcar/recorder/mcap.h"

namespace qcar::recorder_app {

namespace mc = recorder::mcap;
namespace cdr = recorder::cdr;

namespace {

struct OutBase {
  virtual ~OutBase() = default;
  virtual void publish(const mc::Message& m) = 0;
  virtual int matched() const = 0;
  virtual void wait_acked() = 0;
  std::string topic;
};

template <class T, class PS>
struct Out : OutBase {
  idl::Writer<T> w;
  PS type;
  T sample;
  eprosima::fastrtps::rtps::SerializedPayload_t payload;
  Out(idl::Participant& p, const std::string& t, const std::string& profile)
      : w(p.writer<T, PS>(t, profile)), payload(type.m_typeSize) {
    topic = t;
  }
  void publish(const mc::Message& m) override {
    if (m.data.size() > payload.max_size)
      throw std::runtime_error(fmt::format("qcar-replay: a {}-byte {} message exceeds the type's {} bytes", m.data.size(),
                                           topic, payload.max_size));
    std::copy(m.data.begin(), m.data.end(), payload.data);
    payload.length = static_cast<std::uint32_t>(m.data.size());
    payload.pos = 0;
    if (!type.deserialize(&payload, &sample))
      throw std::runtime_error(fmt::format("qcar-replay: a recorded {} message (sequence {}) does not deserialize as {}",
                                           topic, m.sequence, type.getName()));
    w.write(sample);
  }
  int matched() const override { return w.matched(); }
  void wait_acked() override {
    const auto rc = w.get()->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(5, 0));
    if (rc != eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK)
      std::fprintf(stderr, "qcar-replay: warning: %s: not every sample was acknowledged within 5 s\n", topic.c_str());
  }
};

}  // namespace

ReplayResult replay(const ReplayOptions& o) {
  if (!(o.speed > 0)) throw std::invalid_argument(fmt::format("qcar-replay: --speed {} must be > 0", o.speed));
  const auto bytes = mc::load_file(o.file);
  const auto f = mc::read_all(bytes, o.file);  // bad input: McapError naming the offset
  if (f.scan.truncated) std::fprintf(stderr, "qcar-replay: note: %s\n", f.scan.truncation.c_str());
  for (const auto& t : o.topics) {
    bool found = false;
    for (const auto& [id, ch] : f.channels) found = found || ch.topic == t;
    if (!found) throw std::invalid_argument(fmt::format("qcar-replay: {}: no recorded topic '{}'", o.file, t));
  }

  const auto built = cdr::TypeSet::parse(qcar_idl_text(), "built-in qcar.idl");
  idl::Participant participant(o.domain, o.transport, o.name);
  std::map<std::uint16_t, std::unique_ptr<OutBase>> outs;
  const auto set = idl::profile_set(o.timing);
  for (const auto& [id, ch] : f.channels) {
    if (!o.topics.empty() && std::find(o.topics.begin(), o.topics.end(), ch.topic) == o.topics.end()) continue;
    const auto sit = f.schemas.find(ch.schema_id);
    if (sit == f.schemas.end() || ch.message_encoding != "cdr" || sit->second.encoding != "omgidl")
      throw std::invalid_argument(fmt::format("qcar-replay: {}: topic '{}' is not cdr with an omgidl schema", o.file,
                                              ch.topic));
    const auto* k = idl::find_topic_by_type(sit->second.name);
    if (!k)
      throw std::invalid_argument(fmt::format("qcar-replay: {}: topic '{}' has type '{}', not a qcar type", o.file,
                                              ch.topic, sit->second.name));
    // The file's own schema must describe the type this binary was built with.
    const auto ts = cdr::TypeSet::parse(std::string(sit->second.data.begin(), sit->second.data.end()),
                                        fmt::format("{} schema {}", o.file, sit->second.name));
    const auto& recorded = ts.find(sit->second.name);
    const auto& mine = built.find(sit->second.name);
    bool same = recorded.members.size() == mine.members.size();
    for (std::size_t i = 0; same && i < mine.members.size(); ++i)
      same = recorded.members[i].name == mine.members[i].name && recorded.members[i].kind == mine.members[i].kind;
    if (!same)
      throw std::invalid_argument(fmt::format("qcar-replay: {}: the recorded schema of {} differs from this build's "
                                              "type; replay with the qcar version that recorded it",
                                              o.file, sit->second.name));
    const std::string profile = idl::topic_profile(*k, set, true, o.transport);
    outs.emplace(id, idl::visit_topic_type(*k, [&]<class T, class PS>() -> std::unique_ptr<OutBase> {
                   return std::make_unique<Out<T, PS>>(participant, ch.topic, profile);
                 }));
  }
  if (outs.empty()) throw std::invalid_argument(fmt::format("qcar-replay: {}: nothing to replay", o.file));
  if (o.wait_readers > 0)
    for (auto& [id, out] : outs)
      if (!idl::wait_until([&] { return out->matched() >= o.wait_readers; }, std::chrono::seconds(20)))
        throw std::runtime_error(fmt::format("qcar-replay: topic {}: {} reader(s) did not appear within 20 s",
                                             out->topic, o.wait_readers));
  // A writer that has matched a reader does not mean the reader has matched
  // the writer yet: give discovery a moment so the first samples are not
  // dropped by a reader that does not know us.
  if (o.wait_readers > 0) std::this_thread::sleep_for(std::chrono::milliseconds(500));

  // Messages in log-time order (file order among equal times).
  std::vector<const mc::Message*> seq;
  for (const auto& m : f.messages)
    if (outs.count(m.channel_id)) seq.push_back(&m);
  std::stable_sort(seq.begin(), seq.end(), [](const auto* a, const auto* b) { return a->log_time < b->log_time; });
  ReplayResult res;
  if (seq.empty()) return res;
  const std::uint64_t first = seq.front()->log_time + static_cast<std::uint64_t>(o.start * 1e9);
  const auto begin = std::lower_bound(seq.begin(), seq.end(), first,
                                      [](const auto* m, std::uint64_t t) { return m->log_time < t; });
  if (begin == seq.end())
    throw std::invalid_argument(fmt::format("qcar-replay: --start {} s is after the last message", o.start));
  res.recorded_s = static_cast<double>(seq.back()->log_time - (*begin)->log_time) * 1e-9;
  const auto t_wall0 = std::chrono::steady_clock::now();
  do {
    const auto t0 = std::chrono::steady_clock::now();
    const std::uint64_t l0 = (*begin)->log_time;
    for (auto it = begin; it != seq.end() && !idl::g_stop.load(); ++it) {
      if (!o.as_fast_as_possible) {
        const double dt = static_cast<double>((*it)->log_time - l0) * 1e-9 / o.speed;
        std::this_thread::sleep_until(t0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                               std::chrono::duration<double>(dt)));
      }
      outs.at((*it)->channel_id)->publish(**it);
      ++res.messages;
    }
    ++res.loops;
  } while (o.loop && !idl::g_stop.load());
  res.interrupted = idl::g_stop.load();
  for (auto& [id, out] : outs) out->wait_acked();  // reliable readers get everything before we leave
  res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_wall0).count();
  return res;
}

}  // namespace qcar::recorder_app
