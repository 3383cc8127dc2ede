#include "qcar/live/dds_source.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>
#include <thread>

#include <fastdds/dds/core/status/BaseStatus.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fmt/format.h>

#include "qcar/idl/topics.h"

namespace qcar::live {

namespace dds = eprosima::fastdds::dds;

int default_priority(const std::string& topic) {
  if (topic == idl::topic::status) return 2;
  if (topic == idl::topic::progress) return 1;
  return 0;
}

std::vector<Channel> make_channels(const std::vector<std::string>& topics, const std::map<std::string, int>& priority) {
  for (const auto& [t, p] : priority) (void)idl::topic_info(t);
  std::vector<Channel> out;
  std::uint32_t id = 1;
  for (const auto& name : topics) {
    const auto& ti = idl::topic_info(name);  // std::invalid_argument naming the known ones
    Channel c;
    c.id = id++;
    c.topic = ti.name;
    c.schema_name = ti.type;
    c.schema = qcar_idl_text();
    const auto it = priority.find(name);
    c.priority = it != priority.end() ? it->second : default_priority(name);
    out.push_back(std::move(c));
  }
  return out;
}

namespace {

struct TapBase {
  virtual ~TapBase() = default;
  virtual void drain(Server& srv) = 0;
  virtual dds::DataReader* reader() = 0;
  std::uint32_t channel = 0;
  std::int64_t min_gap_ns = 0;  // decimation: 1e9 / rate
  std::int64_t last_fwd_ns = 0;
  std::uint64_t last_reported_lost = 0, last_reported_unmatched = 0;
  SourceTopicStats st;
};

template <class T, class PS>
struct Tap : TapBase {
  idl::Reader<T> r;
  PS type;
  T sample;
  eprosima::fastrtps::rtps::SerializedPayload_t payload;
  std::map<eprosima::fastrtps::rtps::GUID_t, std::int64_t> last_sn;
  std::uint64_t gaps = 0;

  /// The reader's QoS is the profile's, whatever the run's timing set: a
  /// VOLATILE best-effort reader matches every qcar writer, TRANSIENT_LOCAL
  /// or not. (A TRANSIENT_LOCAL request would not match a real-time writer,
  /// and bought nothing against a lockstep one: Fast DDS 2.9 replays no
  /// history to a best-effort reader - measured: a qcar-live started 1.5 s
  /// into a lockstep run got none of the 1655 measurements written before.)
  Tap(idl::Participant& p, dds::Subscriber* sub, const std::string& topic, const std::string& profile)
      : payload(type.m_typeSize) {
    st.topic = topic;
    dds::DataReaderQos q;
    if (sub->get_datareader_qos_from_profile(profile, q) != eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK)
      throw idl::DdsError(fmt::format("qcar-live: no data_reader profile '{}' (topic {})", profile, topic));
    auto* dr = sub->create_datareader(p.topic<PS>(topic), q);
    if (!dr)
      throw idl::DdsError(fmt::format("qcar-live: create_datareader failed on topic {} (profile '{}')", topic, profile));
    r = idl::Reader<T>(dr, topic);
  }
  dds::DataReader* reader() override { return r.get(); }

  void drain(Server& srv) override {
    dds::SampleInfo info;
    while (r.take(sample, &info)) {
      ++st.received;
      const auto& id = info.sample_identity;
      const std::int64_t sn = id.sequence_number().to64long();
      if (const auto it = last_sn.find(id.writer_guid()); it == last_sn.end())
        st.unmatched += static_cast<std::uint64_t>(std::max<std::int64_t>(0, sn - 1));
      else if (sn > it->second + 1)
        gaps += static_cast<std::uint64_t>(sn - it->second - 1);
      last_sn[id.writer_guid()] = sn;
      const std::int64_t src = std::max<std::int64_t>(0, idl::source_ns(info));
      if (min_gap_ns > 0 && last_fwd_ns > 0 && src - last_fwd_ns < min_gap_ns) {
        ++st.decimated;
        continue;
      }
      last_fwd_ns = src;
      if (!srv.wanted(channel)) continue;  // nobody subscribed: no copy
      payload.length = 0;
      payload.pos = 0;
      if (!type.serialize(&sample, &payload))
        throw idl::DdsError(fmt::format("qcar-live: serializing a {} sample of {} failed", type.getName(), st.topic));
      auto bytes = std::make_shared<Bytes>(payload.data, payload.data + payload.length);
      srv.publish(channel, static_cast<std::uint64_t>(src), std::move(bytes));
      ++st.forwarded;
    }
    dds::SampleLostStatus ls;
    std::uint64_t dds_lost = 0;
    if (r.get()->get_sample_lost_status(ls) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK)
      dds_lost = static_cast<std::uint64_t>(std::max(0, ls.total_count));
    // Fast DDS counts a sequence-number gap it saw as sample-lost too: the larger of the two, not their sum.
    st.lost = std::max(gaps, dds_lost);
  }
};

}  // namespace

struct DdsSource::Impl {
  SourceOptions o;
  Server& srv;
  idl::Participant participant;
  dds::Subscriber* sub = nullptr;  // qcar-live's own readers
  std::vector<std::unique_ptr<TapBase>> taps;
  mutable std::mutex mu;  // taps' stats

  ~Impl() { release(); }
  /// The readers and the subscriber go before the participant (which refuses to go while they exist).
  void release() {
    for (auto& t : taps) sub->delete_datareader(t->reader());
    taps.clear();
    if (sub) participant.get()->delete_subscriber(sub);
    sub = nullptr;
  }

  Impl(SourceOptions opt, Server& s)
      : o(std::move(opt)), srv(s), participant(o.domain, o.transport, o.name),
        sub(participant.get()->create_subscriber(dds::SUBSCRIBER_QOS_DEFAULT)) {
    if (!sub) throw idl::DdsError("qcar-live: create_subscriber failed");
    try {
      create_readers();
    } catch (...) {
      release();
      throw;
    }
  }

  void create_readers() {
    for (const auto& [t, hz] : o.rate_hz) {
      (void)idl::topic_info(t);
      if (!(hz > 0)) throw std::invalid_argument(fmt::format("--rate {}={}: the rate must be > 0 Hz", t, hz));
    }
    for (const auto& c : srv.channels()) {
      const auto& ti = idl::topic_info(c.topic);
      idl::visit_topic_type(ti, [&]<class T, class PS>() {
        taps.push_back(std::make_unique<Tap<T, PS>>(participant, sub, c.topic, o.profile));
      });
      auto& tap = *taps.back();
      tap.channel = c.id;
      if (const auto it = o.rate_hz.find(c.topic); it != o.rate_hz.end())
        tap.min_gap_ns = static_cast<std::int64_t>(1e9 / it->second);
    }
  }
};

DdsSource::DdsSource(SourceOptions o, Server& server) : impl_(std::make_unique<Impl>(std::move(o), server)) {}
DdsSource::~DdsSource() = default;

void DdsSource::run(const std::function<bool()>& keep_going) {
  auto& im = *impl_;
  const auto period = std::chrono::milliseconds(std::max(1, im.o.poll_ms));
  auto next = std::chrono::steady_clock::now();
  while (!idl::g_stop.load() && keep_going()) {
    next += period;
    std::this_thread::sleep_until(next);
    if (std::chrono::steady_clock::now() > next + period) next = std::chrono::steady_clock::now();
    std::lock_guard<std::mutex> l(im.mu);
    for (auto& t : im.taps) {
      t->drain(im.srv);
      if (t->st.lost != t->last_reported_lost || t->st.unmatched != t->last_reported_unmatched) {
        t->last_reported_lost = t->st.lost;
        t->last_reported_unmatched = t->st.unmatched;
        im.srv.set_upstream_lost(t->channel, t->st.lost, t->st.unmatched);
      }
    }
  }
}

std::vector<SourceTopicStats> DdsSource::stats() const {
  std::lock_guard<std::mutex> l(impl_->mu);
  std::vector<SourceTopicStats> v;
  for (const auto& t : impl_->taps) v.push_back(t->st);
  return v;
}

}  // namespace qcar::live
