// `qcar record info|cat|export|recover`.
#include "qcar/recorder/tools.h"
#include "qcar/recorder/export_steps.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <map>
#include <functional>
#include <set>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "qcar/recorder/cdr.h"
#include "qcar/recorder/mcap.h"

namespace qcar::recorder {

namespace mc = mcap;
using nlohmann::json;

namespace {

std::string last_component(const std::string& name) {
  const auto cut = name.rfind("::");
  return cut == std::string::npos ? name : name.substr(cut + 2);
}

std::string shortest(double v) {
  char buf[64];
  const auto [p, ec] = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, p);
}

double seconds(std::uint64_t ns) { return static_cast<double>(ns) * 1e-9; }

/// Per-channel counts and time span from a streaming read.
struct Counter : mc::Visitor {
  struct PerChannel {
    std::uint64_t count = 0, first = 0, last = 0;
    std::vector<std::uint8_t> first_data, last_data;  ///< first and last message in file order (simulated time)
  };
  std::map<std::uint16_t, PerChannel> per;
  std::uint64_t first = 0, last = 0, n = 0;
  std::vector<mc::Metadata> metadata;
  std::map<std::uint16_t, mc::Schema> schemas;
  std::map<std::uint16_t, mc::Channel> channels;
  void on_schema(const mc::Schema& s) override { schemas.emplace(s.id, s); }
  void on_channel(const mc::Channel& c) override { channels.emplace(c.id, c); }
  void on_metadata(const mc::Metadata& m) override { metadata.push_back(m); }
  void on_message(const mc::MessageView& m) override {
    auto& p = per[m.channel_id];
    if (p.count == 0) p.first_data.assign(m.data.begin(), m.data.end());
    p.last_data.assign(m.data.begin(), m.data.end());
    if (p.count++ == 0) p.first = p.last = m.log_time;
    p.first = std::min(p.first, m.log_time);
    p.last = std::max(p.last, m.log_time);
    if (n++ == 0) first = last = m.log_time;
    first = std::min(first, m.log_time);
    last = std::max(last, m.log_time);
  }
};

std::string hex(mc::ByteSpan b) {
  std::string s;
  s.reserve(b.size() * 2);
  for (const auto x : b) s += fmt::format("{:02x}", x);
  return s;
}

json to_json(const cdr::Value& v) {
  return std::visit([](const auto& x) -> json { return x; }, v);
}

/// Decoder per channel, built from its omgidl schema (or the reason it cannot be).
struct ChannelDecoder {
  std::optional<cdr::TypeSet> types;
  const cdr::StructType* type = nullptr;
  std::string why_not;
};

ChannelDecoder make_decoder(const mc::Channel& c, const std::map<std::uint16_t, mc::Schema>& schemas,
                            const std::string& path) {
  ChannelDecoder d;
  const auto it = schemas.find(c.schema_id);
  if (c.schema_id == 0 || it == schemas.end()) {
    d.why_not = "channel has no schema";
    return d;
  }
  if (c.message_encoding != "cdr") {
    d.why_not = fmt::format("message encoding '{}' is not cdr", c.message_encoding);
    return d;
  }
  if (it->second.encoding != "omgidl") {
    d.why_not = fmt::format("schema encoding '{}' is not omgidl", it->second.encoding);
    return d;
  }
  try {
    d.types = cdr::TypeSet::parse(std::string(it->second.data.begin(), it->second.data.end()),
                                  fmt::format("{} schema '{}'", path, it->second.name));
    d.type = &d.types->find(it->second.name);
  } catch (const cdr::CdrError& e) {
    d.types.reset();
    d.type = nullptr;
    d.why_not = e.what();
  }
  return d;
}

}  // namespace

void record_info(const std::string& path, std::ostream& out, bool as_json) {
  const auto bytes = mc::load_file(path);
  Counter c;
  const auto r = mc::scan(bytes, c, path);
  json j;
  j["file"] = path;
  j["size_bytes"] = bytes.size();
  j["complete"] = !r.truncated;
  if (r.truncated) j["truncation"] = r.truncation;
  j["has_summary"] = r.has_summary;
  j["profile"] = r.header.profile;
  j["library"] = r.header.library;
  j["messages"] = c.n;
  j["chunks"] = r.chunks;
  j["start_time_ns"] = c.first;
  j["end_time_ns"] = c.last;
  j["duration_s"] = c.n ? seconds(c.last - c.first) : 0.0;
  json chans = json::array();
  for (const auto& [id, ch] : c.channels) {
    const auto p = c.per.count(id) ? c.per.at(id) : Counter::PerChannel{};
    json cj;
    cj["id"] = id;
    cj["topic"] = ch.topic;
    cj["type"] = c.schemas.count(ch.schema_id) ? c.schemas.at(ch.schema_id).name : "";
    cj["schema_encoding"] = c.schemas.count(ch.schema_id) ? c.schemas.at(ch.schema_id).encoding : "";
    cj["message_encoding"] = ch.message_encoding;
    cj["messages"] = p.count;
    cj["rate_hz"] = p.count > 1 ? static_cast<double>(p.count - 1) / seconds(p.last - p.first) : 0.0;
    cj["metadata"] = ch.metadata;
    // Simulated time: the field t of the first and last message (qcar's
    // per-period types carry it), decoded with the file's own schema.
    if (p.count) {
      const auto d = make_decoder(ch, c.schemas, path);
      if (d.type) {
        try {
          const auto f0 = cdr::decode(*d.types, *d.type, mc::ByteSpan(p.first_data.data(), p.first_data.size()));
          const auto f1 = cdr::decode(*d.types, *d.type, mc::ByteSpan(p.last_data.data(), p.last_data.size()));
          const auto t_of = [](const cdr::Fields& f) {
            return std::find_if(f.begin(), f.end(), [](const auto& kv) { return kv.first == "t"; });
          };
          const auto t0 = t_of(f0), t1 = t_of(f1);
          if (t0 != f0.end() && t1 != f1.end()) {
            cj["sim_time_first_s"] = cdr::as_double(t0->second);
            cj["sim_time_last_s"] = cdr::as_double(t1->second);
          }
        } catch (const cdr::CdrError&) {
          // undecodable: no simulated time (record cat shows the bytes)
        }
      }
    }
    // Losses as the recorder counted them (its "qcar.recorder" metadata).
    for (const auto& m : c.metadata) {
      if (m.name != "qcar.recorder") continue;
      json lj = json::object();
      for (const char* k : {"seq_gaps", "dds_sample_lost", "seq_backwards", "seq_skips"})
        if (const auto it = m.metadata.find(ch.topic + "." + k); it != m.metadata.end())
          lj[k] = std::stoull(it->second);
      if (!lj.empty()) {
        lj["lost"] = lj.value("seq_gaps", std::uint64_t{0}) + lj.value("dds_sample_lost", std::uint64_t{0});
        cj["losses"] = lj;
      }
    }
    chans.push_back(cj);
  }
  j["channels"] = chans;
  json meta = json::array();
  for (const auto& m : c.metadata) meta.push_back({{"name", m.name}, {"metadata", m.metadata}});
  j["metadata"] = meta;
  if (r.statistics && r.statistics->message_count != c.n)
    throw mc::McapError(path, r.footer ? r.footer->summary_start : 0,
                        fmt::format("Statistics say {} messages, the file holds {}", r.statistics->message_count, c.n));
  if (as_json) {
    out << j.dump(2) << "\n";
    return;
  }
  out << fmt::format("file:      {} ({} bytes)\n", path, bytes.size());
  if (r.truncated)
    out << fmt::format("status:    TRUNCATED - {}\n           (every complete chunk is read; `qcar record recover "
                       "{}` rewrites it with its summary)\n", r.truncation, path);
  else
    out << fmt::format("status:    complete ({})\n", r.has_summary ? "summary, footer" : "footer, no summary");
  out << fmt::format("writer:    library '{}', profile '{}'\n", r.header.library, r.header.profile);
  out << fmt::format("messages:  {} in {} chunks, log time {:.9f} .. {:.9f} s ({:.3f} s)\n", c.n, r.chunks,
                     seconds(c.first), seconds(c.last), c.n ? seconds(c.last - c.first) : 0.0);
  out << "channels:\n";
  for (const auto& cj : chans) {
    out << fmt::format("  [{}] {}  type {} ({} / {})  {} messages  {:.1f} Hz\n", cj["id"].get<int>(),
                       cj["topic"].get<std::string>(), cj["type"].get<std::string>(),
                       cj["schema_encoding"].get<std::string>(), cj["message_encoding"].get<std::string>(),
                       cj["messages"].get<std::uint64_t>(), cj["rate_hz"].get<double>());
    if (cj.contains("sim_time_first_s"))
      out << fmt::format("        simulated time: {:.6f} .. {:.6f} s ({:.6f} s)\n", cj["sim_time_first_s"].get<double>(),
                         cj["sim_time_last_s"].get<double>(),
                         cj["sim_time_last_s"].get<double>() - cj["sim_time_first_s"].get<double>());
    if (cj.contains("losses"))
      out << fmt::format("        lost: {} ({} by seq gaps, {} by DDS sample-lost); {} repeated, {} skipped by the "
                         "writer\n",
                         cj["losses"]["lost"].get<std::uint64_t>(), cj["losses"].value("seq_gaps", std::uint64_t{0}),
                         cj["losses"].value("dds_sample_lost", std::uint64_t{0}),
                         cj["losses"].value("seq_backwards", std::uint64_t{0}),
                         cj["losses"].value("seq_skips", std::uint64_t{0}));
    for (const auto& [k, v] : cj["metadata"].items()) out << fmt::format("        {}: {}\n", k, v.get<std::string>());
  }
  if (!c.metadata.empty()) {
    out << "metadata:\n";
    for (const auto& m : c.metadata) {
      out << fmt::format("  {}\n", m.name);
      for (const auto& [k, v] : m.metadata) out << fmt::format("        {}: {}\n", k, v);
    }
  }
}

void record_cat(const std::string& path, std::ostream& out, const std::vector<std::string>& topics,
                std::optional<std::uint64_t> limit) {
  const auto bytes = mc::load_file(path);
  // First pass: channels and schemas (so unknown topics are refused before any output).
  Counter c;
  const auto r = mc::scan(bytes, c, path);
  std::set<std::uint16_t> wanted;
  for (const auto& t : topics) {
    bool found = false;
    for (const auto& [id, ch] : c.channels)
      if (ch.topic == t) {
        wanted.insert(id);
        found = true;
      }
    if (!found) {
      std::vector<std::string> names;
      for (const auto& [id, ch] : c.channels) names.push_back(ch.topic);
      throw std::runtime_error(fmt::format("record cat: {}: no topic '{}' (topics: {})", path, t,
                                           fmt::join(names, ", ")));
    }
  }
  std::map<std::uint16_t, ChannelDecoder> dec;
  for (const auto& [id, ch] : c.channels) dec.emplace(id, make_decoder(ch, c.schemas, path));

  struct Printer : mc::Visitor {
    std::ostream& out;
    const std::set<std::uint16_t>& wanted;
    std::map<std::uint16_t, ChannelDecoder>& dec;
    const std::map<std::uint16_t, mc::Channel>& channels;
    std::optional<std::uint64_t> limit;
    std::uint64_t n = 0;
    std::string text;
    Printer(std::ostream& o, const std::set<std::uint16_t>& w, std::map<std::uint16_t, ChannelDecoder>& d,
            const std::map<std::uint16_t, mc::Channel>& ch, std::optional<std::uint64_t> l)
        : out(o), wanted(w), dec(d), channels(ch), limit(l) {}
    void on_message(const mc::MessageView& m) override {
      if (!wanted.empty() && !wanted.count(m.channel_id)) return;
      if (limit && n >= *limit) return;
      ++n;
      json j;
      j["topic"] = channels.at(m.channel_id).topic;
      j["sequence"] = m.sequence;
      j["log_time_ns"] = m.log_time;
      j["publish_time_ns"] = m.publish_time;
      const auto& d = dec.at(m.channel_id);
      if (d.type) {
        try {
          json fields = json::object();
          for (const auto& [k, v] : cdr::decode(*d.types, *d.type, m.data)) fields[k] = to_json(v);
          j["data"] = fields;
        } catch (const cdr::CdrError& e) {
          j["decode_error"] = e.what();
          j["hex"] = hex(m.data);
        }
      } else {
        j["decode_error"] = d.why_not;
        j["hex"] = hex(m.data);
      }
      text += j.dump();
      text += '\n';
    }
  } p(out, wanted, dec, c.channels, limit);
  mc::scan(bytes, p, path);
  out << p.text;
}

namespace export_steps {

std::string Recording::type_of(const mc::Channel& ch) const {
  const auto it = file.schemas.find(ch.schema_id);
  return it == file.schemas.end() ? std::string() : last_component(it->second.name);
}

const mc::Channel* Recording::find_by_type(const std::string& t) const {
  const mc::Channel* hit = nullptr;
  for (const auto& [id, ch] : file.channels)
    if (type_of(ch) == t) {
      if (hit)
        throw std::runtime_error(fmt::format("record export: {}: two {} topics ('{}', '{}'): choose one with --topic",
                                             path, t, hit->topic, ch.topic));
      hit = &ch;
    }
  return hit;
}

std::vector<Row> Recording::rows_of(const mc::Channel& ch, std::set<std::uint64_t>* rigs) const {
  auto d = make_decoder(ch, file.schemas, path);
  if (!d.type) throw std::runtime_error(fmt::format("record export: {}: topic '{}': {}", path, ch.topic, d.why_not));
  std::vector<Row> rows;
  for (const auto& m : file.messages) {
    if (m.channel_id != ch.id) continue;
    Row r;
    for (const auto& [k, v] : cdr::decode(*d.types, *d.type, m.data))
      if (!std::holds_alternative<std::string>(v)) r.v[k] = cdr::as_double(v);
    if (rigs && r.v.count("rig")) rigs->insert(static_cast<std::uint64_t>(r.v.at("rig")));
    rows.push_back(std::move(r));
  }
  return rows;
}

Recording load_recording(const std::string& path, std::ostream& log) {
  Recording rec;
  rec.path = path;
  const auto bytes = mc::load_file(path);
  rec.file = mc::read_all(bytes, path);
  if (rec.file.scan.truncated) log << fmt::format("record export: note: {}: {}\n", path, rec.file.scan.truncation);
  for (const auto& [id, ch] : rec.file.channels) rec.names.push_back(fmt::format("{} ({})", ch.topic, rec.type_of(ch)));
  return rec;
}

const mc::Channel& pick_source(const Recording& rec, const ExportOptions& o) {
  const mc::Channel* src = nullptr;
  if (!o.topic.empty()) {
    for (const auto& [id, ch] : rec.file.channels)
      if (ch.topic == o.topic) src = &ch;
    if (!src)
      throw std::runtime_error(fmt::format("record export: {}: no topic '{}' (topics: {})", rec.path, o.topic,
                                           fmt::join(rec.names, ", ")));
  } else {
    src = rec.find_by_type("Measurement");
    if (!src) src = rec.find_by_type("PlantState");
    if (!src)
      throw std::runtime_error(fmt::format("record export: {}: no Measurement or PlantState topic (topics: {})",
                                           rec.path, fmt::join(rec.names, ", ")));
  }
  return *src;
}

bool SourceRows::keeps(const Row& r) const { return !rig || !r.v.count("rig") || r.v.at("rig") == *rig; }

SourceRows source_rows(const Recording& rec, const mc::Channel& src, const ExportOptions& o, std::ostream& log) {
  const std::string& path = rec.path;
  SourceRows s;
  std::set<std::uint64_t> rigs_seen;
  s.rows = rec.rows_of(src, &rigs_seen);
  auto& rows = s.rows;
  if (o.rig) {
    s.rig = static_cast<double>(*o.rig);
    if (!rigs_seen.count(*o.rig))
      throw std::runtime_error(fmt::format("record export: {}: topic '{}' has no rig {} (rigs: {})", path, src.topic,
                                           *o.rig, fmt::join(rigs_seen, ", ")));
  } else if (rigs_seen.size() > 1) {
    throw std::runtime_error(fmt::format("record export: {}: topic '{}' carries rigs {}: choose one with --rig", path,
                                         src.topic, fmt::join(rigs_seen, ", ")));
  }
  std::erase_if(rows, [&](const Row& r) { return !s.keeps(r); });
  // One row per period: a measurement the plant sent again (a lockstep
  // re-send, the same seq) is the same period, not a second row. The first
  // one sent is kept.
  if (!rows.empty() && rows.front().v.count("seq")) {
    std::set<double> seen;
    const std::size_t before = rows.size();
    std::erase_if(rows, [&](const Row& r) { return !seen.insert(r.v.at("seq")).second; });
    if (rows.size() < before)
      log << fmt::format("record export: note: {} repeated sample(s) of '{}' (a seq sent again) left out\n",
                         before - rows.size(), src.topic);
  }
  if (rows.empty()) throw std::runtime_error(fmt::format("record export: {}: topic '{}' has no messages", path, src.topic));
  for (const char* need : {"t", "xr", "xb", "xw"})
    if (!rows.front().v.count(need))
      throw std::runtime_error(fmt::format("record export: {}: type {} of topic '{}' has no field '{}'", path,
                                           rec.type_of(src), src.topic, need));
  return s;
}

std::map<double, Row> rows_by_seq(const Recording& rec, const mc::Channel& ch, const SourceRows& s) {
  std::map<double, Row> m;
  for (auto& r : rec.rows_of(ch))
    if (s.keeps(r) && r.v.count("seq")) m.emplace(r.v.at("seq"), std::move(r));  // the first of a seq
  return m;
}

std::string attach_ua(const Recording& rec, const mc::Channel& src_ch, const ExportOptions& o, SourceRows& s,
                      std::ostream& log) {
  const std::string& path = rec.path;
  const mc::Channel* src = &src_ch;
  auto& rows = s.rows;
  // ua of period k: the command applied over [t_k, t_k+1].
  //  auto     PlantState k names the command it applied (cmd_seq, controller;
  //           controller 0 = the plant's fallback, ua = 0): that command's ua
  //           from the ActuatorCommand topic. Exact with several controllers
  //           and with held (late) commands in real time. Without both topics:
  //           the command answering measurement k (matched by seq), else the
  //           state's own ua field.
  //  state    PlantState field ua matched by seq (as the plant reports it).
  //  command  ActuatorCommand field ua matched by seq (one controller).
  std::string ua_source;
  if (o.ua_from != "auto" && o.ua_from != "state" && o.ua_from != "command" && o.ua_from != "none")
    throw std::runtime_error(fmt::format("record export: --ua-from '{}' must be auto, state, command or none", o.ua_from));
  const mc::Channel* state_ch = rec.find_by_type("PlantState");
  const mc::Channel* cmd_ch = rec.find_by_type("ActuatorCommand");
  const auto need_seq = [&] {
    if (!rows.front().v.count("seq"))
      throw std::runtime_error(fmt::format("record export: {}: topic '{}' has no 'seq' field to match ua by", path,
                                           src->topic));
  };
  // Drops the rows `ua_of` has no value for (noted), sets ua on the others.
  const auto assign_ua = [&](const std::function<std::optional<double>(const Row&)>& ua_of, const std::string& what) {
    const std::size_t before = rows.size();
    std::erase_if(rows, [&](Row& r) {
      const auto ua = ua_of(r);
      if (!ua) return true;
      r.v["ua"] = *ua;
      return false;
    });
    if (rows.size() < before)
      log << fmt::format("record export: note: {} of {} samples of '{}' have no {} and are left out\n",
                         before - rows.size(), before, src->topic, what);
  };
  if (o.ua_from == "auto" && state_ch && cmd_ch && src != cmd_ch) {
    need_seq();
    const auto states = rows_by_seq(rec, *state_ch, s);
    std::map<std::pair<double, double>, double> cmd_ua;  // (seq, controller) -> ua
    for (const auto& r : rec.rows_of(*cmd_ch))
      if (s.keeps(r) && r.v.count("seq") && r.v.count("controller") && r.v.count("ua"))
        cmd_ua.emplace(std::make_pair(r.v.at("seq"), r.v.at("controller")), r.v.at("ua"));
    if (!states.empty() && states.begin()->second.v.count("cmd_seq")) {
      assign_ua(
          [&](const Row& r) -> std::optional<double> {
            const auto st = states.find(r.v.at("seq"));
            if (st == states.end()) return std::nullopt;
            const double ctl = st->second.v.count("controller") ? st->second.v.at("controller") : 0.0;
            if (ctl == 0) return 0.0;  // the plant's fallback: ua = 0
            const auto c = cmd_ua.find({st->second.v.at("cmd_seq"), ctl});
            if (c == cmd_ua.end()) return std::nullopt;
            return c->second;
          },
          "applied command (state or command not recorded)");
      ua_source = fmt::format("{} field ua of the command {} names (cmd_seq, controller) as applied over [t_k, t_k+1]",
                              cmd_ch->topic, state_ch->topic);
    }
  }
  if (ua_source.empty() && o.ua_from != "none") {
    const bool src_has_ua = rows.front().v.count("ua") > 0;
    const mc::Channel* ua_ch = nullptr;
    if (o.ua_from == "state") {
      if (!src_has_ua) ua_ch = state_ch;
      if (!src_has_ua && !ua_ch)
        throw std::runtime_error(fmt::format("record export: {}: --ua-from state: no PlantState topic (topics: {})",
                                             path, fmt::join(rec.names, ", ")));
    } else if (o.ua_from == "command") {
      ua_ch = cmd_ch;
      if (!ua_ch)
        throw std::runtime_error(fmt::format("record export: {}: --ua-from command: no ActuatorCommand topic "
                                             "(topics: {})", path, fmt::join(rec.names, ", ")));
    } else {  // auto without the pair: the command by seq, else the state's field
      ua_ch = cmd_ch && src != cmd_ch ? cmd_ch : (src_has_ua ? nullptr : state_ch);
    }
    if (ua_ch) {
      need_seq();
      const auto m = rows_by_seq(rec, *ua_ch, s);
      assign_ua(
          [&](const Row& r) -> std::optional<double> {
            const auto it = m.find(r.v.at("seq"));
            if (it == m.end() || !it->second.v.count("ua")) return std::nullopt;
            return it->second.v.at("ua");
          },
          fmt::format("matching '{}' sample", ua_ch->topic));
      ua_source = rec.type_of(*ua_ch) == "PlantState"
                      ? fmt::format("{} field ua matched by seq", ua_ch->topic)
                      : fmt::format("{} field ua (the command answering measurement seq) matched by seq", ua_ch->topic);
    } else if (src_has_ua) {
      ua_source = fmt::format("{} field ua", src->topic);
    }
  }
  return ua_source;
}

bool attach_road_slope(const Recording& rec, SourceRows& s) {
  auto& rows = s.rows;
  // vr (the road's exact slope Xr' at t_k) from the road topic, matched by
  // seq: `qcar simulate --inputs` then interpolates xr as the plant did
  // (a cubic Hermite on xr and vr) instead of from finite differences.
  bool with_vr = false;
  if (const mc::Channel* road_ch = rec.find_by_type("RoadSample"); road_ch && rows.front().v.count("seq") &&
                                                                     !rows.front().v.count("vr")) {
    const auto road = rows_by_seq(rec, *road_ch, s);
    with_vr = std::all_of(rows.begin(), rows.end(), [&](const Row& r) {
      const auto it = road.find(r.v.at("seq"));
      return it != road.end() && it->second.v.count("vr");
    });
    if (with_vr)
      for (auto& r : rows) r.v["vr"] = road.at(r.v.at("seq")).v.at("vr");
  }
  return with_vr;
}

MeasuredData measured_table(const Recording& rec, const mc::Channel& src, std::vector<Row> rows,
                            const std::string& ua_source, bool with_vr) {
  const std::string& path = rec.path;
  const auto& f = rec.file;
  std::stable_sort(rows.begin(), rows.end(), [](const Row& a, const Row& b) { return a.v.at("t") < b.v.at("t"); });

  MeasuredData d;
  d.origin = path;
  const bool active = !ua_source.empty();
  d.mode = active ? "active" : "passive";
  d.input_hold = active ? InputHold::Zoh : InputHold::Smooth;
  d.metadata["source"] = fmt::format("qcar record export of {} topic {}", path, src.topic);
  if (active) d.metadata["ua_source"] = ua_source;
  if (f.scan.truncated) d.metadata["notes"] = "recording was truncated (killed recorder); complete chunks only";
  // The run's provenance (parameter set, gains, scenario, qcar version), as
  // `qcar run` gave it to qcar-recorder: `qcar diagnose` takes its baseline
  // parameter set from it.
  for (const auto& md : f.metadata)
    if (md.name == "qcar.provenance")
      for (const auto& [k, v] : md.metadata)
        if (k.find_first_of(":\r\n") == std::string::npos && v.find_first_of("\r\n") == std::string::npos)
          d.metadata[k] = v;
  std::vector<std::string> cols = {"t", "xr", "xb", "xw"};
  if (active) cols.push_back("ua");
  if (with_vr) cols.push_back("vr");
  for (const char* opt : {"fhyd", "p1", "p2", "ab", "xs"})
    if (rows.front().v.count(opt)) cols.push_back(opt);
  d.columns = cols;
  for (const auto& c : cols) {
    auto& v = d.data[c];
    v.reserve(rows.size());
    for (const auto& r : rows) v.push_back(r.v.at(c));
  }
  if (rows.size() >= 2) {
    const double h = d.step();
    if (h > 0) d.metadata["sample_rate_hz"] = shortest(std::round(1.0 / h * 1e6) / 1e6);
  }
  // Validate exactly as a reader will (step, rows, finiteness), before anything is written.
  parse_measured_csv(format_measured_csv(d), fmt::format("{} (export of {})", "<csv>", path), d.mode);
  return d;
}

}  // namespace export_steps

MeasuredData export_measured(const std::string& path, const ExportOptions& o, std::ostream& log) {
  using namespace export_steps;
  const Recording rec = load_recording(path, log);
  const mc::Channel& src = pick_source(rec, o);
  SourceRows s = source_rows(rec, src, o, log);
  const std::string ua_source = attach_ua(rec, src, o, s, log);
  const bool with_vr = attach_road_slope(rec, s);
  return measured_table(rec, src, std::move(s.rows), ua_source, with_vr);
}

void record_export(const std::string& path, const std::string& out_csv, const ExportOptions& options,
                   std::ostream& log) {
  if (out_csv.empty()) throw std::runtime_error("record export: --out is required");
  const auto d = export_measured(path, options, log);
  write_measured_csv(out_csv, d);
  log << fmt::format("record export: {} -> {}: {} rows, columns {}, mode {}\n", path, out_csv, d.rows(),
                     fmt::join(d.columns, ","), *d.mode);
}

void record_recover(const std::string& path, const std::string& out, std::ostream& log) {
  const std::string target = out.empty() ? path : out;
  const auto r = mc::recover(path, target);
  log << fmt::format("record recover: {} -> {}: {} messages from {} chunks; {}\n", path, target, r.messages,
                     r.chunks_in, r.was_truncated ? "input was truncated: " + r.truncation : "input was complete");
}

}  // namespace qcar::recorder
