// The topic registry and the node skeleton: every registered topic has its
// writer and reader profile in the shipped profile file for every timing set
// and transport, and a late-joining real-time road reader gets the window
// Published before it matched; the skeleton's options,
// --json [FILE] and exit codes (0, 1, 2, 130).
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "qcar/idl/node.h"
#include "qcar/idl/topics.h"

namespace qi = qcar::idl;
namespace msg = qcar::msg;

namespace {

int run_node(std::vector<std::string> args, const std::function<void()>& prepare, const std::function<int()>& body,
             qi::NodeOptions* seen = nullptr, qi::JsonOutput* json = nullptr) {
  qi::Node node("qcar-test", "qcar-test - the skeleton under test", qi::kDds | qi::kRig | qi::kName | qi::kQuiet);
  qi::JsonOutput j;
  qi::add_json_option(node.app(), j);
  node.options().profiles = QCAR_PROFILES_FILE;
  args.insert(args.begin(), "qcar-test");
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  const int code = node.run(static_cast<int>(argv.size()), argv.data(), prepare, body);
  if (seen) *seen = node.options();
  if (json) *json = j;
  return code;
}

}  // namespace

TEST(TopicRegistry, NamesTypesAndLookups) {
  ASSERT_EQ(qi::topics().size(), 6u);
  EXPECT_EQ(qi::topic_names().front(), "qcar/road");
  EXPECT_STREQ(qi::topic_info("qcar/command").type, "qcar::msg::ActuatorCommand");
  EXPECT_EQ(qi::find_topic_by_type("qcar::msg::Status")->id, qi::TopicId::Status);
  EXPECT_EQ(qi::find_topic("qcar/nope"), nullptr);
  try {
    qi::topic_info("qcar/nope");
    FAIL() << "an unknown topic was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("qcar/nope"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("qcar/progress"), std::string::npos) << e.what();
  }
  const auto& road = qi::topic_info("qcar/road");
  EXPECT_EQ(qi::topic_profile(road, qi::Timing::Realtime, true, qi::Transport::DataSharing), "realtime.road.w.ds");
  EXPECT_EQ(qi::topic_profile(qi::topic_info("qcar/status"), qi::Timing::Lockstep, false, qi::Transport::Shm),
            "qcar.status.r");
  // visit_topic_type hands the generated type whose name the registry gives.
  for (const auto& t : qi::topics())
    qi::visit_topic_type(t, [&]<class T, class PS>() {
      PS ps;
      EXPECT_EQ(std::string(ps.getName()), t.type);
    });
}

TEST(TopicRegistry, EveryProfileExistsInTheShippedFile) {
  qi::load_profiles(QCAR_PROFILES_FILE);
  qi::Participant p(qi::private_domain(31), qi::Transport::Shm, "registry-test");
  for (const auto timing : {qi::Timing::Lockstep, qi::Timing::Realtime, qi::Timing::RealtimeReliable})
    for (const auto tr : {qi::Transport::Shm, qi::Transport::Udp, qi::Transport::DataSharing})
      for (const auto& t : qi::topics()) {
        EXPECT_NO_THROW(p.writer_qos(qi::topic_profile(t, timing, true, tr))) << t.name;
        qi::visit_topic_type(t, [&]<class T, class PS>() {
          EXPECT_NO_THROW((p.reader<T, PS>(t.name, qi::topic_profile(t, timing, false, tr)))) << t.name;
        });
      }
}

// The road writes its window as soon as one reader (the
// recorder) matches; the plant's road reader, matching later, must still
// get sample 0 onwards in both real-time sets.
TEST(TopicRegistry, RealtimeRoadReachesAReaderThatMatchesLate) {
  qi::load_profiles(QCAR_PROFILES_FILE);
  for (const auto timing : {qi::Timing::Realtime, qi::Timing::RealtimeReliable}) {
    const int domain = qi::private_domain(37);
    const auto& t = qi::topic_info(qi::topic::road);
    qi::Participant wp(domain, qi::Transport::Shm, "road-writer");
    auto w = wp.writer<msg::RoadSample, msg::RoadSamplePubSubType>(t.name, qi::topic_profile(t, timing, true, qi::Transport::Shm));
    for (std::uint64_t k = 0; k <= 60; ++k) {
      msg::RoadSample s;
      s.seq(k);
      s.t(k * 1e-3);
      w.write(s);
    }
    qi::Participant rp(domain, qi::Transport::Shm, "late-plant");
    auto r = rp.reader<msg::RoadSample, msg::RoadSamplePubSubType>(t.name, qi::topic_profile(t, timing, false, qi::Transport::Shm));
    std::vector<std::uint64_t> got;
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (got.size() < 61 && std::chrono::steady_clock::now() < end) {
      r.wait(std::chrono::milliseconds(20));
      msg::RoadSample s;
      while (r.take(s)) got.push_back(s.seq());
    }
    ASSERT_EQ(got.size(), 61u) << qi::profile_set(timing);
    for (std::uint64_t k = 0; k <= 60; ++k) EXPECT_EQ(got[k], k);
  }
}

TEST(NodeSkeleton, ExitCodes) {
  EXPECT_EQ(run_node({"--help"}, {}, [] { return 0; }), 0);
  EXPECT_EQ(run_node({"--no-such-option"}, {}, [] { return 0; }), 2);
  EXPECT_EQ(run_node({"--timing", "fast"}, {}, [] { return 0; }), 2);
  EXPECT_EQ(run_node({"--profiles", "/nonexistent/qcar_profiles.xml"}, {}, [] { return 0; }), 2);
  EXPECT_EQ(run_node({}, [] { throw std::runtime_error("a bad config"); }, [] { return 0; }), 2);
  EXPECT_EQ(run_node({}, {}, []() -> int { throw std::runtime_error("the disk is full"); }), 1);
  EXPECT_EQ(run_node({}, {}, []() -> int { throw std::invalid_argument("no such topic"); }), 2);
  EXPECT_EQ(run_node({}, {}, []() -> int { throw qi::BadInput("corrupt file"); }), 2);
  EXPECT_EQ(run_node({}, {}, [] { return 0; }), 0);
  EXPECT_EQ(run_node({}, {}, [] {
              qi::g_stop = true;  // what SIGTERM does
              return 0;
            }),
            130);
  qi::g_stop = false;
}

TEST(NodeSkeleton, CommonOptionsAndJson) {
  qi::NodeOptions o;
  qi::JsonOutput j;
  ASSERT_EQ(run_node({"--domain", "7", "--timing", "realtime_reliable", "--transport", "udp", "--rig", "3", "--name",
                      "n1", "--json", "--quiet"},
                     {}, [] { return 0; }, &o, &j),
            0);
  EXPECT_EQ(o.domain, 7);
  EXPECT_EQ(o.timing_mode(), qi::Timing::RealtimeReliable);
  EXPECT_EQ(o.transport_mode(), qi::Transport::Udp);
  EXPECT_EQ(o.rig, 3u);
  EXPECT_EQ(o.name, "n1");
  EXPECT_TRUE(o.quiet) << "--json took --quiet as its FILE";
  EXPECT_TRUE(j.on);
  EXPECT_EQ(j.file, "");
  ASSERT_EQ(run_node({"--json", "out.json"}, {}, [] { return 0; }, &o, &j), 0);
  EXPECT_TRUE(j.on);
  EXPECT_EQ(j.file, "out.json");
  EXPECT_FALSE(o.quiet);
  ASSERT_EQ(run_node({}, {}, [] { return 0; }, &o, &j), 0);
  EXPECT_FALSE(j.on);

  const auto path = std::filesystem::temp_directory_path() / ("qcar-node-test-" + std::to_string(getpid()) + ".json");
  qi::JsonOutput to_file{true, path.string()};
  to_file.write("{\"a\": 1}");
  std::ifstream f(path);
  std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  EXPECT_EQ(text, "{\"a\": 1}\n");
  std::filesystem::remove(path);
  EXPECT_THROW((qi::JsonOutput{true, "/nonexistent-dir/x.json"}.write("{}")), std::runtime_error);
}

TEST(NodeSkeleton, HelpStatesDefaultsAndChoices) {
  qi::Node node("qcar-test", "qcar-test", qi::kDds | qi::kPreset | qi::kRate);
  const std::string help = node.app().help();
  for (const char* s : {"lockstep", "realtime_reliable", "shm", "datasharing", "paper-design", "Exit codes", "130"})
    EXPECT_NE(help.find(s), std::string::npos) << s << " not in:\n" << help;
}
