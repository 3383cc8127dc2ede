// make_road: the road source named by a RoadSpec.
#include <cmath>
#include <memory>
#include <stdexcept>

#include <fmt/format.h>

#include "iso_road.h"
#include "step_road.h"

namespace qcar::road {

std::unique_ptr<RoadSource> make_road(const RoadSpec& spec, const config::Params& params, double rate) {
  if (!(rate > 0) || !std::isfinite(rate))
    throw std::invalid_argument(fmt::format("make_road: sample rate {} Hz must be > 0", rate));
  switch (spec.kind) {
    case RoadSpec::Kind::Step:
      return std::make_unique<StepRoadSource>(params.step_road, rate);
    case RoadSpec::Kind::Iso:
      if (!params.iso_road.reference_psd.count(spec.iso_class))
        throw std::invalid_argument(fmt::format(
            "make_road: road class '{}' has no reference_psd in [road.iso8608]", spec.iso_class));
      return std::make_unique<IsoRoadSource>(iso_tones(spec, params.iso_road), rate,
                                             params.iso_road.duration);
  }
  throw std::invalid_argument("make_road: unknown road kind");
}

}  // namespace qcar::road
