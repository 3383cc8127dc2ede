// Open-loop re-simulation from measured inputs (see replay.h).
#include "qcar/diagnose/replay.h"

#include <fmt/format.h>

#include "qcar/plant/input.h"

namespace qcar::diagnose {

std::string to_string(Channel c) {
  switch (c) {
    case Channel::Xb: return "xb";
    case Channel::Xw: return "xw";
    case Channel::Fhyd: return "fhyd";
    case Channel::P1: return "p1";
    case Channel::P2: return "p2";
    case Channel::Xs: return "xs";
    case Channel::Ab: return "ab";
  }
  return "?";
}

std::string unit_of(Channel c) {
  switch (c) {
    case Channel::Xb:
    case Channel::Xw:
    case Channel::Xs: return "m";
    case Channel::Fhyd: return "N";
    case Channel::P1:
    case Channel::P2: return "Pa";
    case Channel::Ab: return "m/s^2";
  }
  return "";
}

std::vector<Channel> compared_channels(const recorder::MeasuredData& m, plant::Mode mode) {
  std::vector<Channel> out = {Channel::Xb, Channel::Xw};
  if (mode == plant::Mode::Active)
    for (Channel c : {Channel::Fhyd, Channel::P1, Channel::P2, Channel::Xs})
      if (m.has(to_string(c))) out.push_back(c);
  if (m.has("ab")) out.push_back(Channel::Ab);
  return out;
}

const std::vector<double>& measured_channel(const recorder::MeasuredData& m, Channel c) {
  return m.col(to_string(c));
}

std::vector<double> hermite_slopes(const std::vector<double>& t, const std::vector<double>& y) {
  return plant::centred_slopes(t, y);  // the interpolant qcar simulate --inputs uses too
}

ReplayInput make_replay_input(const recorder::MeasuredData& m, plant::Mode mode) {
  ReplayInput in;
  in.mode = mode;
  in.t = m.col("t");
  in.xr = m.col("xr");
  // The road's own velocity when the data carry it (qcar record export writes
  // it), as qcar simulate --inputs interpolates; centred differences otherwise.
  in.dxr_given = m.has("vr");
  in.dxr = in.dxr_given ? m.col("vr") : plant::centred_slopes(in.t, in.xr);
  if (mode == plant::Mode::Active) {
    if (!m.has("ua"))
      throw recorder::FormatError(fmt::format("{}: mode active needs a 'ua' column", m.origin));
    in.ua = m.col("ua");
    in.hold_ua = m.input_hold == recorder::InputHold::Zoh;
    in.dua = in.hold_ua ? std::vector<double>(in.t.size(), 0.0) : plant::centred_slopes(in.t, in.ua);
  } else {
    in.ua.assign(in.t.size(), 0.0);
    in.dua.assign(in.t.size(), 0.0);
  }
  return in;
}

Trace replay(const config::Params& params, const ReplayInput& in, std::optional<std::size_t> rows,
             bool keep_state, long max_steps) {
  const std::size_t n = std::min(rows.value_or(in.t.size()), in.t.size());
  if (n < 2) throw std::invalid_argument("diagnose::replay(): fewer than 2 rows to simulate");
  plant::Rig rig(params, in.mode);
  rig.reset(in.t[0], in.xr[0]);
  Trace tr;
  tr.rows = n;
  const bool active = in.mode == plant::Mode::Active;
  for (Channel c : kAllChannels) {
    const bool needed = active || c == Channel::Xb || c == Channel::Xw || c == Channel::Ab;
    if (needed) tr.channel[static_cast<std::size_t>(c)].reserve(n);
  }
  if (keep_state) {
    for (auto* v : {&tr.vb, &tr.vw, &tr.xs, &tr.ffric, &tr.fsusp}) v->reserve(n);
    tr.stuck.reserve(n);
  }
  auto record = [&] {
    const plant::Sensors s = rig.sensors();
    tr.channel[0].push_back(s.xb);
    tr.channel[1].push_back(s.xw);
    if (active) {
      tr.channel[2].push_back(s.fhyd);
      tr.channel[3].push_back(s.p1);
      tr.channel[4].push_back(s.p2);
      tr.channel[5].push_back(s.xs);
    }
    tr.channel[6].push_back(s.ab);
    if (keep_state) {
      const plant::State& x = rig.state();
      tr.vb.push_back(x.vb);
      tr.vw.push_back(x.vw);
      tr.xs.push_back(x.xs);
      tr.ffric.push_back(x.ffric);
      tr.fsusp.push_back(x.fsusp);
      tr.stuck.push_back(x.stuck ? 1 : 0);
    }
  };
  record();
  for (std::size_t i = 0; i + 1 < n; ++i) {
    const plant::Hermite r{in.t[i], in.t[i + 1], in.xr[i], in.xr[i + 1], in.dxr[i], in.dxr[i + 1]};
    const plant::Hermite u = in.hold_ua ? plant::Hermite::hold(in.t[i], in.t[i + 1], in.ua[i])
                                        : plant::Hermite{in.t[i], in.t[i + 1], in.ua[i], in.ua[i + 1],
                                                         in.dua[i], in.dua[i + 1]};
    rig.advance(r, u);
    record();
    if (max_steps > 0 && (i & 63) == 0 && rig.stats().steps > max_steps)
      throw BudgetExceeded(fmt::format("diagnose::replay(): more than {} integrator steps by t = {:.4g} s", max_steps,
                                       in.t[i + 1]));
  }
  tr.stats = rig.stats();
  return tr;
}

}  // namespace qcar::diagnose
