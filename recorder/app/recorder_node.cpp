#include "recorder_node.h"

#include "qcar/idl/plant_end.h"
#include "qcar/idl/topics.h"

#include <fastdds/dds/core/condition/StatusCondition.hpp>
#include <fastdds/dds/core/condition/WaitSet.hpp>
#include <fastdds/dds/core/status/BaseStatus.hpp>
#include <fastdds/dds/core/status/StatusMask.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <memory>
#include <optional>
#include <thread>
#include <type_traits>

#include <fmt/format.h>

namespace qcar::recorder_app {

namespace dds = eprosima::fastdds::dds;
namespace mc = recorder::mcap;
using eprosima::fastrtps::types::ReturnCode_t;

namespace {

std::string qos_text(const dds::DataReaderQos& q, std::map<std::string, std::string>& m) {
  m["reliability"] = q.reliability().kind == dds::RELIABLE_RELIABILITY_QOS ? "RELIABLE" : "BEST_EFFORT";
  switch (q.durability().kind) {
    case dds::VOLATILE_DURABILITY_QOS: m["durability"] = "VOLATILE"; break;
    case dds::TRANSIENT_LOCAL_DURABILITY_QOS: m["durability"] = "TRANSIENT_LOCAL"; break;
    case dds::TRANSIENT_DURABILITY_QOS: m["durability"] = "TRANSIENT"; break;
    default: m["durability"] = "PERSISTENT"; break;
  }
  m["history"] = q.history().kind == dds::KEEP_LAST_HISTORY_QOS ? fmt::format("KEEP_LAST {}", q.history().depth)
                                                                 : std::string("KEEP_ALL");
  m["ownership"] = q.ownership().kind == dds::EXCLUSIVE_OWNERSHIP_QOS ? "EXCLUSIVE" : "SHARED";
  return m["reliability"];
}

/// One recorded topic.
struct TapBase {
  virtual ~TapBase() = default;
  /// Takes every available sample into the writer; returns how many.
  /// Takes what the reader holds (at most `take_max` samples; 0: all) into the file.
  virtual std::size_t drain(mc::Writer& w, std::size_t take_max) = 0;
  virtual dds::DataReader* reader() = 0;
  TopicCounters c;
  double lag_sum = 0;
  idl::PlantEnd* plant_end = nullptr;  ///< fed the status samples (qcar/status's tap only)
};

template <class T, class PS>
struct Tap : TapBase {
  idl::Reader<T> r;
  PS type;
  std::uint16_t channel = 0;
  T sample;
  eprosima::fastrtps::rtps::SerializedPayload_t payload;
  std::map<std::uint64_t, std::uint64_t> last_seq;  // payload seq per rig key
  std::map<eprosima::fastrtps::rtps::GUID_t, std::int64_t> last_sn;  // RTPS sequence number per writer

  /// The reader takes the consumer profile's QoS (so it matches the same
  /// writers), with the writer profile's durability (a TRANSIENT_LOCAL
  /// writer hands its history to a reader that matches after its first
  /// samples, so discovery order loses nothing) and a history deep enough to
  /// ride out the recorder's own scheduling delays. Against a RELIABLE writer
  /// the history is KEEP_ALL bounded by `depth` samples per instance: when it is full the
  /// reader refuses (does not acknowledge) new samples, and a KEEP_ALL writer
  /// waits for the recorder instead of dropping (back-pressure, no loss).
  /// `depth` is raised to the writer's own history: a recorder that matches
  /// a writer after its first samples is sent that history at once, and Fast
  /// DDS 2.9 loses the part of this replay that a KEEP_ALL reader's limits
  /// refuse (a recorder of 16 samples matched 0.4 s into a lockstep run lost
  /// 1007 of the replay's 1024; of 2048, none) - refusal only back-pressures
  /// live samples.
  /// Against a BEST_EFFORT writer nothing can wait: KEEP_LAST `depth`.
  Tap(idl::Participant& p, dds::Subscriber* sub, dds::Publisher* pub, const std::string& topic,
      const std::string& profile, const std::string& writer_profile, std::int32_t depth, mc::Writer& w,
      std::uint16_t schema)
      : payload(type.m_typeSize) {
    c.topic = topic;
    dds::DataReaderQos q;
    if (sub->get_datareader_qos_from_profile(profile, q) != ReturnCode_t::RETCODE_OK)
      throw idl::DdsError(fmt::format("qcar-recorder: no data_reader profile '{}' for topic {}", profile, topic));
    dds::DataWriterQos wq;
    if (!writer_profile.empty()) {
      if (pub->get_datawriter_qos_from_profile(writer_profile, wq) != ReturnCode_t::RETCODE_OK)
        throw idl::DdsError(
            fmt::format("qcar-recorder: no data_writer profile '{}' for topic {}", writer_profile, topic));
      q.durability().kind = wq.durability().kind;
    }
    const bool reliable_writer =
        writer_profile.empty() ? q.reliability().kind == dds::RELIABLE_RELIABILITY_QOS
                               : wq.reliability().kind == dds::RELIABLE_RELIABILITY_QOS;
    const auto instances = std::max<std::int32_t>(1, q.resource_limits().max_instances);
    if (reliable_writer && !writer_profile.empty()) {
      const std::int32_t replay = wq.history().kind == dds::KEEP_ALL_HISTORY_QOS
                                      ? wq.resource_limits().max_samples_per_instance
                                      : wq.history().depth;
      if (replay > depth) depth = replay;
    }
    if (reliable_writer && q.reliability().kind == dds::RELIABLE_RELIABILITY_QOS) {
      q.history().kind = dds::KEEP_ALL_HISTORY_QOS;
      q.history().depth = 1;
      q.resource_limits().max_samples_per_instance = depth;
      q.resource_limits().max_samples = depth * instances;
    } else {
      q.history().kind = dds::KEEP_LAST_HISTORY_QOS;
      q.history().depth = std::max(q.history().depth, depth);
      q.resource_limits().max_samples_per_instance = q.history().depth;
      q.resource_limits().max_samples = q.history().depth * instances;
    }
    q.resource_limits().allocated_samples = std::min(q.resource_limits().max_samples, 1024);
    q.deadline().period = eprosima::fastrtps::c_TimeInfinite;    // the recorder only listens
    q.lifespan().duration = eprosima::fastrtps::c_TimeInfinite;  // and keeps what it has, however late
    auto* t = p.topic<PS>(topic);
    auto* dr = sub->create_datareader(t, q);
    if (!dr)
      throw idl::DdsError(fmt::format("qcar-recorder: create_datareader failed on topic {} (profile '{}', depth {})",
                                      topic, profile, q.history().depth));
    r = idl::Reader<T>(dr, topic);
    std::map<std::string, std::string> meta;
    qos_text(dr->get_qos(), meta);
    meta["qos_profile"] = profile;
    meta["dds_type"] = type.getName();
    channel = w.add_channel(schema, topic, "cdr", meta);
  }
  dds::DataReader* reader() override { return r.get(); }

  std::size_t drain(mc::Writer& w, std::size_t take_max) override {
    std::size_t n = 0;
    dds::SampleInfo info;
    while ((take_max == 0 || n < take_max) && r.take(sample, &info)) {
      const auto log_ns = static_cast<std::uint64_t>(idl::realtime_ns());
      payload.length = 0;
      payload.pos = 0;
      if (!type.serialize(&sample, &payload))
        throw idl::DdsError(fmt::format("qcar-recorder: serializing a {} sample of {} failed", type.getName(), c.topic));
      const auto pub_ns = static_cast<std::uint64_t>(std::max<std::int64_t>(0, idl::source_ns(info)));
      const auto seq32 = static_cast<std::uint32_t>(info.sample_identity.sequence_number().to64long());
      w.write(mc::MessageView{channel, seq32, log_ns, pub_ns, mc::ByteSpan(payload.data, payload.length)});
      ++c.messages;
      ++n;
      idl::note_run_started();
      if constexpr (std::is_same_v<T, msg::Status>)
        if (plant_end) plant_end->see(sample, info);
      // Losses: a jump in the writer's own RTPS sequence numbers (every
      // write() gets the next one) is a sample this reader never got,
      // whatever the payload means.
      const auto& id = info.sample_identity;
      const std::int64_t sn = id.sequence_number().to64long();
      if (const auto it = last_sn.find(id.writer_guid()); it == last_sn.end())
        c.before_join += static_cast<std::uint64_t>(std::max<std::int64_t>(0, sn - 1));  // its first sample here
      else if (sn > it->second + 1)
        c.seq_gaps += static_cast<std::uint64_t>(sn - it->second - 1);
      last_sn[id.writer_guid()] = sn;
      const double lag = log_ns >= pub_ns ? static_cast<double>(log_ns - pub_ns) * 1e-9 : 0.0;
      c.max_lag_s = std::max(c.max_lag_s, lag);
      lag_sum += lag;
      if constexpr (requires(const T& s) { s.rig(); s.seq(); }) {
        const std::uint64_t key = sample.rig(), seq = sample.seq();
        if (!c.first_period || seq < *c.first_period) c.first_period = seq;
        const auto it = last_seq.find(key);
        if (it != last_seq.end()) {
          // The payload's seq jumping is the writer's doing (a controller that
          // did not answer a period), not a loss: counted apart.
          if (seq > it->second + 1) c.seq_skips += seq - it->second - 1;
          if (seq <= it->second) ++c.seq_backwards;
        }
        last_seq[key] = seq;
      }
    }
    return n;
  }
};

}  // namespace

std::vector<std::string> known_topics() { return idl::topic_names(); }

struct RecorderNode::Impl {
  RecorderOptions o;
  mc::Writer writer;  // first: a path that cannot be written fails before any DDS entity exists
  idl::Participant participant;
  dds::Subscriber* sub = nullptr;  // the recorder's own readers (deeper history than the consumers')
  dds::Publisher* pub = nullptr;   // only to read the writer profiles (durability, reliability)
  std::vector<std::unique_ptr<TapBase>> taps;
  dds::WaitSet waitset;
  idl::PlantEnd plant_end;

  ~Impl() { release(); }
  /// Deletes the readers, the subscriber and the publisher (before the
  /// participant, which refuses to go while they exist).
  void release() {
    for (auto& t : taps) {
      waitset.detach_condition(t->reader()->get_statuscondition());
      sub->delete_datareader(t->reader());
    }
    taps.clear();
    if (sub) participant.get()->delete_subscriber(sub);
    if (pub) participant.get()->delete_publisher(pub);
    sub = nullptr;
    pub = nullptr;
  }

  explicit Impl(RecorderOptions opt)
      : o(std::move(opt)), writer(o.out, o.writer), participant(o.domain, o.transport, o.name),
        sub(participant.get()->create_subscriber(dds::SUBSCRIBER_QOS_DEFAULT)),
        pub(participant.get()->create_publisher(dds::PUBLISHER_QOS_DEFAULT)) {
    plant_end = idl::PlantEnd(std::chrono::milliseconds(std::llround(o.dead_after * 1000)));
    try {
      create_readers();
    } catch (...) {
      release();
      throw;
    }
  }

  void create_readers() {
    if (!sub) throw idl::DdsError("qcar-recorder: create_subscriber failed");
    if (!pub) throw idl::DdsError("qcar-recorder: create_publisher failed");
    for (const auto& t : o.topics) (void)idl::topic_info(t);  // std::invalid_argument naming the known ones
    const std::string idl_text = qcar_idl_text();
    const mc::ByteSpan idl_bytes(reinterpret_cast<const std::uint8_t*>(idl_text.data()), idl_text.size());
    std::map<std::string, std::uint16_t> schemas;
    const auto schema = [&](const std::string& type) {
      auto it = schemas.find(type);
      if (it == schemas.end()) it = schemas.emplace(type, writer.add_schema(type, "omgidl", idl_bytes)).first;
      return it->second;
    };
    const auto wanted = [&](const char* t) {
      return o.topics.empty() || std::find(o.topics.begin(), o.topics.end(), t) != o.topics.end();
    };
    const auto set = idl::profile_set(o.timing);
    const std::int32_t depth = o.history_depth;
    for (const auto& spec : idl::topics()) {
      if (!wanted(spec.name)) continue;
      const std::string profile = idl::topic_profile(spec, set, false, o.transport);
      const std::string wprofile = idl::topic_profile(spec, set, true, o.transport);
      idl::visit_topic_type(spec, [&]<class T, class PS>() {
        taps.push_back(std::make_unique<Tap<T, PS>>(participant, sub, pub, spec.name, profile, wprofile, depth, writer,
                                                    schema(spec.type)));
        if constexpr (std::is_same_v<T, msg::Status>) taps.back()->plant_end = &plant_end;
      });
    }
    for (auto& t : taps) {
      auto& cond = t->reader()->get_statuscondition();
      if (cond.set_enabled_statuses(dds::StatusMask::data_available()) != ReturnCode_t::RETCODE_OK)
        throw idl::DdsError("qcar-recorder: StatusCondition::set_enabled_statuses failed on " + t->c.topic);
      if (waitset.attach_condition(cond) != ReturnCode_t::RETCODE_OK)
        throw idl::DdsError("qcar-recorder: WaitSet::attach_condition failed on " + t->c.topic);
    }
  }
};

RecorderNode::RecorderNode(RecorderOptions o) : impl_(new Impl(std::move(o))) {}
RecorderNode::~RecorderNode() { delete impl_; }

RecorderResult RecorderNode::run() {
  auto& im = *impl_;
  RecorderResult res;
  const auto t0 = std::chrono::steady_clock::now();
  const auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  // The plant's run over: what the other writers sent up to its end is
  // still on its way (a controller's last command, a late status); 0.5 s
  // more takes it, as many heartbeat periods of a reliable writer.
  std::optional<double> end_at;
  while (!idl::g_stop.load()) {
    if (im.o.duration >= 0 && elapsed() >= im.o.duration) break;
    if (end_at && elapsed() >= *end_at) break;
    if (!end_at && im.o.exit_when_plant_ends)
      if (const auto why = im.plant_end.ended()) {
        res.plant_end = *why;
        end_at = elapsed() + 0.5;
      }
    dds::ConditionSeq active;
    const auto rc = im.waitset.wait(active, eprosima::fastrtps::Duration_t(0, 20'000'000));
    if (rc != ReturnCode_t::RETCODE_OK && rc != ReturnCode_t::RETCODE_TIMEOUT)
      throw idl::DdsError(fmt::format("qcar-recorder: WaitSet::wait failed (code {})", rc()));
    // Batch: let a few samples gather before draining (the readers' deep
    // histories hold them), instead of one wake-up per sample.
    if (rc == ReturnCode_t::RETCODE_OK && im.o.batch_us > 0)
      std::this_thread::sleep_for(std::chrono::microseconds(im.o.batch_us));
    for (auto& t : im.taps) t->drain(im.writer, static_cast<std::size_t>(im.o.take_max));
    im.writer.flush_if_due(static_cast<std::uint64_t>(idl::realtime_ns()));
  }
  res.interrupted = idl::g_stop.load();
  for (auto& t : im.taps) t->drain(im.writer, 0);  // what arrived meanwhile
  mc::KeyValues losses;
  for (auto& t : im.taps) {
    dds::SampleLostStatus st;
    if (t->reader()->get_sample_lost_status(st) == ReturnCode_t::RETCODE_OK)
      t->c.dds_lost = static_cast<std::uint64_t>(std::max(0, st.total_count));
    t->c.mean_lag_s = t->c.messages ? t->lag_sum / static_cast<double>(t->c.messages) : 0.0;
    losses[t->c.topic + ".messages"] = std::to_string(t->c.messages);
    losses[t->c.topic + ".seq_gaps"] = std::to_string(t->c.seq_gaps);
    losses[t->c.topic + ".seq_backwards"] = std::to_string(t->c.seq_backwards);
    losses[t->c.topic + ".seq_skips"] = std::to_string(t->c.seq_skips);
    losses[t->c.topic + ".before_join"] = std::to_string(t->c.before_join);
    if (t->c.first_period) losses[t->c.topic + ".first_period"] = std::to_string(*t->c.first_period);
    losses[t->c.topic + ".dds_sample_lost"] = std::to_string(t->c.dds_lost);
    losses[t->c.topic + ".max_lag_s"] = fmt::format("{:.6f}", t->c.max_lag_s);
    losses[t->c.topic + ".mean_lag_s"] = fmt::format("{:.6f}", t->c.mean_lag_s);
    res.topics.push_back(t->c);
    res.messages += t->c.messages;
  }
  res.wall_s = elapsed();
  losses["wall_s"] = fmt::format("{:.3f}", res.wall_s);
  im.writer.add_metadata("qcar.recorder", losses);
  if (!im.o.provenance.empty()) {
    im.writer.add_metadata("qcar.provenance", im.o.provenance);
  }
  im.writer.close();
  res.bytes = im.writer.stats().bytes_written;
  return res;
}

}  // namespace qcar::recorder_app
