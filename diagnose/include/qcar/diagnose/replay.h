#pragma once
// Re-simulation of the model from a measured file's inputs (open loop).
//
// The same input interpolation as qcar::sim::simulate_inputs (convention 8):
// xr (and ua, active) are cubic Hermite through the samples with
// centred-difference slopes (one-sided at the ends); ua is held when the
// file says input_hold = zoh. The rig starts at rest at the first sample.
// Unlike simulate_inputs this driver can stop after `rows` samples (a
// training segment is fitted without simulating the held-out part) and it
// keeps the ground-truth state the diagnosis uses to locate operating
// regions (body velocity, spool position, friction force).

#include <array>
#include <cstddef>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "qcar/config/params.h"
#include "qcar/plant/rig.h"
#include "qcar/recorder/measured_csv.h"

namespace qcar::diagnose {

/// Measured channels a diagnosis compares, in the measured-data format's names.
enum class Channel { Xb, Xw, Fhyd, P1, P2, Xs, Ab };
inline constexpr std::array<Channel, 7> kAllChannels = {Channel::Xb, Channel::Xw, Channel::Fhyd, Channel::P1,
                                                        Channel::P2, Channel::Xs, Channel::Ab};
std::string to_string(Channel c);
/// The channel's unit, for reports.
std::string unit_of(Channel c);
/// Channels of `measured` compared in `mode` (xb, xw; ab if present; in
/// active mode fhyd, p1, p2, xs when present).
std::vector<Channel> compared_channels(const recorder::MeasuredData& measured, plant::Mode mode);

/// The inputs, ready to interpolate.
struct ReplayInput {
  plant::Mode mode = plant::Mode::Passive;
  bool hold_ua = false;
  bool dxr_given = false;  ///< dxr is the data's own road velocity (a vr column), not centred differences
  std::vector<double> t, xr, dxr, ua, dua;
};
/// Throws recorder::FormatError if `measured` lacks what `mode` needs.
ReplayInput make_replay_input(const recorder::MeasuredData& measured, plant::Mode mode);

/// Centred-difference slopes, one-sided at the ends.
std::vector<double> hermite_slopes(const std::vector<double>& t, const std::vector<double>& y);

/// A simulated record: the sensor channels and the ground truth.
struct Trace {
  std::size_t rows = 0;
  std::array<std::vector<double>, 7> channel;  ///< indexed by Channel
  std::vector<double> vb, vw, xs, ffric, fsusp;
  std::vector<char> stuck;
  plant::IntegratorStats stats;  ///< of the integration
  const std::vector<double>& at(Channel c) const { return channel[static_cast<std::size_t>(c)]; }
};

/// Thrown when a simulation exceeds its budget of integrator steps.
class BudgetExceeded : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Simulates the first `rows` samples (all when nullopt). Throws
/// std::runtime_error if the integrator fails, BudgetExceeded when more than
/// `max_steps` integrator steps (0 = no limit) were needed: a deterministic
/// bound on the cost of a fit's trial parameters (e.g. friction chattering
/// through stick/slip events).
Trace replay(const config::Params& params, const ReplayInput& in, std::optional<std::size_t> rows = {},
             bool keep_state = false, long max_steps = 0);

/// The measured samples of a channel.
const std::vector<double>& measured_channel(const recorder::MeasuredData& m, Channel c);

}  // namespace qcar::diagnose
