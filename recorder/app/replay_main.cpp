// qcar-replay: publishes an MCAP recording's qcar topics back onto DDS.
// Common options and exit codes: the node skeleton (qcar/idl/node.h):
// 0 ok, 1 failure, 2 bad input (corrupt, truncated-beyond-use or non-MCAP
// file, unknown topic or type: the message names the file and offset),
// 130 stopped by a signal.
#include <cstdio>

#include <fmt/format.h>

#include "qcar/idl/node.h"
#include "qcar/recorder/mcap.h"
#include "replay_node.h"

int main(int argc, char** argv) {
  namespace qi = qcar::idl;
  qcar::recorder_app::ReplayOptions o;
  qi::NodeOptions defaults;
  defaults.name = o.name;
  qi::Node node("qcar-replay", "qcar-replay - publish a recording's qcar topics with their original timing",
                qi::kDds | qi::kName | qi::kQuiet, defaults);
  auto& app = node.app();
  app.add_option("FILE", o.file, "MCAP recording")->required();
  app.add_option("--topics", o.topics, "Topics to replay, comma-separated (default: every recorded qcar topic)")
      ->delimiter(',');
  app.add_option("--speed", o.speed, "Time scale of the replay: 2 = twice as fast as recorded")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_flag("--as-fast-as-possible", o.as_fast_as_possible, "Ignore the recorded timing");
  app.add_flag("--loop", o.loop, "Start again at the end (until SIGINT/SIGTERM)");
  app.add_option("--start", o.start, "Skip the first S seconds")->check(CLI::NonNegativeNumber)->capture_default_str();
  app.add_option("--wait-readers", o.wait_readers, "Wait (up to 20 s) for N readers on every topic before publishing")
      ->capture_default_str();
  const auto& c = node.options();
  return node.run(
      argc, argv,
      [&] {
        o.transport = c.transport_mode();
        o.timing = c.timing_mode();
        o.domain = c.domain;
        o.name = c.name;
      },
      [&] {
        qcar::recorder_app::ReplayResult r;
        try {
          r = qcar::recorder_app::replay(o);
        } catch (const qcar::recorder::mcap::McapError& e) {
          throw qi::BadInput(e.what());
        }
        node.note(fmt::format("{}: {} messages ({} loops, {:.3f} s recorded) in {:.3f} s",
                              r.interrupted ? "stopped" : "finished", r.messages, r.loops, r.recorded_s, r.wall_s));
        return 0;
      });
}
