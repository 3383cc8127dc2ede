#pragma once
// qcar-controller's DDS adapter: a control law (qcar::controller) as a DDS
// participant. Reads qcar/measurement, answers each measurement with one
// qcar/command echoing its seq and t, publishes qcar/status.
//
// The law is the same object `qcar simulate` calls; the node only converts
// the message to the loop's sample type (controller::Measurement, which is
// plant::Sensors) and back. It does not know whether the plant runs in lockstep
// or in real time; the timing mode given (--timing) only has to match the plant's.
// Several controllers may run at once: the command topic is SHARED, every
// answer carries the controller's strength (--strength), and the plant
// applies the strongest answer to each period that arrived in time.
#include <cstdint>
#include <memory>
#include <string>

#include "qcar/config/params.h"
#include "qcar/controller/law.h"
#include "qcar/idl/dds.h"

namespace qcar::controller_app {

struct ControllerOptions {
  config::Params params;
  std::string law = "pa";
  std::uint32_t strength = 10;
  std::uint64_t id = 0;  ///< 0: the process id
  std::uint64_t rig = 0;
  int domain = 0;
  idl::Timing timing = idl::Timing::Lockstep;
  idl::Transport transport = idl::Transport::Shm;
  std::string name;      ///< default "controller-<id>"
  /// End when the plant's run is over: its status says FINISHED or FAILED,
  /// or its participant is gone (qcar/idl/plant_end.h). false: --stay.
  bool exit_when_plant_finishes = true;
  double dead_after = 0.5;  ///< [s] a plant dropped on its lease may take to come back
  bool quiet = false;
};

struct ControllerCounters {
  std::uint64_t answered = 0;
  std::uint64_t rejected_samples = 0;
  std::uint64_t repeats = 0;  ///< measurements seen again (plant re-sent): the same command re-sent
};

class ControllerNode {
 public:
  explicit ControllerNode(ControllerOptions options);
  ~ControllerNode();
  /// Runs until a stop request or (if asked) the plant's run is over.
  ControllerCounters run();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace qcar::controller_app
