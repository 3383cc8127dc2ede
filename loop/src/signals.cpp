// A closed-loop run's signals in the measured-data format (see signals.h).
#include "qcar/loop/signals.h"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include <fmt/format.h>

namespace qcar::loop {

namespace {
constexpr std::size_t kBufferBytes = 64 * 1024;  ///< written out at this size (or every flush_every)
constexpr std::size_t kRowMaxBytes = 16 * 32;    ///< 16 columns of at most 32 characters (shortest round-trip doubles)
}  // namespace

recorder::MeasuredData to_measured(const std::vector<LoopSample>& samples, plant::Mode mode, double control_rate,
                                   const std::string& controller, const std::string& source, bool road_velocity) {
  recorder::MeasuredData d;
  const bool active = mode == plant::Mode::Active;
  d.metadata["format"] = "qcar-measured/1";
  d.metadata["mode"] = plant::to_string(mode);
  d.metadata["sample_rate_hz"] = fmt::format("{:g}", control_rate);
  d.metadata["source"] = source;
  d.metadata["input_hold"] = active ? "zoh" : "smooth";
  d.metadata["controller"] = controller;
  d.mode = plant::to_string(mode);
  d.input_hold = active ? recorder::InputHold::Zoh : recorder::InputHold::Smooth;
  d.columns = {"t", "xr", "xb", "xw", "ab"};
  if (road_velocity) d.columns.insert(d.columns.begin() + 2, "vr");
  if (active) d.columns.insert(d.columns.end(), {"ua", "fhyd", "p1", "p2", "xs"});
  for (const auto& c : d.columns) d.data[c].reserve(samples.size());
  for (const auto& s : samples) {
    const auto& z = s.sensors;
    d.data["t"].push_back(z.t);
    d.data["xr"].push_back(z.xr);
    if (road_velocity) d.data["vr"].push_back(s.vr);
    d.data["xb"].push_back(z.xb);
    d.data["xw"].push_back(z.xw);
    d.data["ab"].push_back(z.ab);
    if (active) {
      d.data["ua"].push_back(s.ua);
      d.data["fhyd"].push_back(z.fhyd);
      d.data["p1"].push_back(z.p1);
      d.data["p2"].push_back(z.p2);
      d.data["xs"].push_back(z.xs);
    }
  }
  return d;
}

SignalsStream::SignalsStream(const std::string& path, plant::Mode mode, double control_rate,
                             const std::string& controller, const std::string& source, bool road_velocity,
                             std::chrono::milliseconds flush_every)
    : path_(path), partial_(path + ".partial"), active_(mode == plant::Mode::Active), vr_(road_velocity),
      every_(flush_every) {
  // The header exactly as the format writes it: the same metadata and columns, no rows.
  auto d = to_measured({}, mode, control_rate, controller, source, road_velocity);
  for (const char* c : {"vb", "vw", "cmd_seq", "controller", "on_time", "fallback"}) {
    d.columns.push_back(c);
    d.data[c];
  }
  const std::string header = recorder::format_measured_csv(d);
  f_ = std::fopen(partial_.c_str(), "w");
  if (!f_) throw std::runtime_error(fmt::format("SignalsStream: cannot create {}: {}", partial_, std::strerror(errno)));
  // The rows go through a buffer reserved once and written out before it
  // would grow: appending a period never allocates.
  buf_.reserve(std::max<std::size_t>(header.size(), kBufferBytes) + kRowMaxBytes);
  buf_ = header;
  flush();
}

SignalsStream::~SignalsStream() {
  if (f_) {
    flush();
    std::fclose(f_);
  }
}

void SignalsStream::append(const PeriodRecord& r) {
  const auto& z = r.sensors;
  const auto& d = r.decision;
  double v[16];
  std::size_t n = 0;
  v[n++] = z.t;
  v[n++] = z.xr;
  if (vr_) v[n++] = r.vr;
  v[n++] = z.xb;
  v[n++] = z.xw;
  v[n++] = z.ab;
  if (active_) {
    v[n++] = d.ua;
    v[n++] = z.fhyd;
    v[n++] = z.p1;
    v[n++] = z.p2;
    v[n++] = z.xs;
  }
  v[n++] = z.vb;
  v[n++] = z.vw;
  v[n++] = static_cast<double>(d.cmd_seq);
  v[n++] = static_cast<double>(d.controller);
  v[n++] = d.on_time ? 1 : 0;
  v[n++] = d.fallback ? 1 : 0;
  char num[64];
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(v[i]))
      throw std::runtime_error(fmt::format("SignalsStream: {}: period {}: non-finite value in column {}", partial_, r.k, i + 1));
    if (i) buf_ += ',';
    const auto [p, ec] = std::to_chars(num, num + sizeof num, v[i]);  // shortest round-trip, as the format writes
    buf_.append(num, p);
  }
  buf_ += '\n';
  ++rows_;
  if (buf_.size() >= kBufferBytes || std::chrono::steady_clock::now() - last_flush_ >= every_) flush();
}

void SignalsStream::flush() {
  // Whole rows only: the buffer holds complete lines.
  if (!buf_.empty() && std::fwrite(buf_.data(), 1, buf_.size(), f_) != buf_.size())
    throw std::runtime_error(fmt::format("SignalsStream: cannot write {}: {}", partial_, std::strerror(errno)));
  buf_.clear();
  if (std::fflush(f_) != 0)
    throw std::runtime_error(fmt::format("SignalsStream: cannot write {}: {}", partial_, std::strerror(errno)));
  last_flush_ = std::chrono::steady_clock::now();
}

void SignalsStream::finish() {
  if (!f_) return;
  flush();
  std::fclose(f_);
  f_ = nullptr;
  if (std::rename(partial_.c_str(), path_.c_str()) != 0)
    throw std::runtime_error(fmt::format("SignalsStream: cannot rename {} to {}: {}", partial_, path_, std::strerror(errno)));
}

}  // namespace qcar::loop
