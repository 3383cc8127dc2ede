#include "qcar/app/cli_util.h"

namespace qcar::app {


nlohmann::json to_json(const sim::ResponseMetrics& m) {
  return {{"body_acceleration", {{"max", m.ab_max}, {"min", m.ab_min}, {"rms", m.ab_rms}}},
          {"suspension_displacement", {{"max", m.susp_max}, {"min", m.susp_min}, {"rms", m.susp_rms}}},
          {"tyre_deflection", {{"max", m.tyre_max}, {"min", m.tyre_min}, {"rms", m.tyre_rms}}},
          {"ua", {{"max", m.ua_max}, {"min", m.ua_min}}},
          {"fhyd", {{"max", m.fhyd_max}, {"min", m.fhyd_min}}},
          {"duration", m.duration}};
}

}  // namespace qcar::app
