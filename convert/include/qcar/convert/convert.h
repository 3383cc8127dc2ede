#pragma once
// The one conversion layer between qcar's three representations of a
// period: the loop's sample and decision (qcar::loop, the physics side), the
// IDL types on the DDS topics (qcar::msg) and the rig link's frames
// (qcar::bridge). Each conversion is written here once, from one field list,
// and tested once (convert/test): the rig node, the controller node, the
// rig link's backend and the rig emulator all use these and nothing else.
//
//   sample  <-> msg::Measurement      (rig node out, controller node in)
//   sample  <-> bridge::MeasurementFrame  (emulator out, UdpRig in)
//   decision + road sample k+1 -> bridge::CommandFrame -> answer + road sample
//   period record -> msg::PlantState   (ground truth where the rig has one)
//   link counters -> JSON              (bridge and emulator summaries)
//
// The period index is `seq` everywhere: the sample's, the measurement's, the
// frame's and the command's seq are the same k.
#include <cstdint>
#include <optional>

#include <nlohmann/json.hpp>

#include "qcar/bridge/rig_link.h"
#include "qcar/idl/dds.h"
#include "qcar/loop/loop.h"

namespace qcar::convert {

/// The sample's fields besides seq, in the order of the IDL's Measurement
/// and the rig link's measurement payload: X(name) for each.
#define QCAR_SAMPLE_FIELDS(X) X(t) X(xr) X(xb) X(xw) X(vb) X(vw) X(fhyd) X(p1) X(p2) X(ab) X(xs)

msg::Measurement to_measurement(std::uint64_t rig, const loop::Sample& s);
loop::Sample from_measurement(const msg::Measurement& m);

/// Measurement frame k of a rig's sensors (flags: bridge::kFlag*).
bridge::MeasurementFrame to_frame(const loop::Sample& s, std::uint64_t rig, std::uint32_t flags,
                                  std::int64_t rig_time_ns);
loop::Sample from_frame(const bridge::MeasurementFrame& f);

/// Command frame k: decision k and road sample k+1 (the rig's base follows
/// qcar's road), answering the measurement stamped rig_time_ns.
bridge::CommandFrame to_command_frame(std::uint64_t k, std::uint64_t rig, std::int64_t rig_time_ns,
                                      const loop::Decision& d, const road::RoadSample& r1);
/// On the rig's side of the link, the PC is its one controller (the PC's own
/// arbitration already chose among qcar's controllers).
inline constexpr std::uint64_t kLinkController = 1;

/// The answer a command frame carries (strength: the link has one controller).
loop::Answer answer_of(const bridge::CommandFrame& c, std::int64_t strength = 1);
/// Road sample k+1 of command frame k, where it is valid and is the one for
/// t_{k+1} = t_k + h (within h/2): a PC that lost periods may not have it.
std::optional<road::RoadSample> road_of(const bridge::CommandFrame& c, double t_k, double h);

/// Period k on qcar/state: the ground truth where the record has one, else
/// what the transducers said and the command applied.
msg::PlantState to_state(std::uint64_t rig, const loop::PeriodRecord& r);

nlohmann::json to_json(const bridge::LinkCounters& n);

}  // namespace qcar::convert
