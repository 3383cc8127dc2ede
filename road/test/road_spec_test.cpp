// RoadSpec parsing: good and bad texts.
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "qcar/road/road.h"

using qcar::road::RoadSpec;

TEST(RoadSpec, ParsesStep) {
  const auto s = RoadSpec::parse("step");
  EXPECT_EQ(s.kind, RoadSpec::Kind::Step);
  EXPECT_EQ(s.to_string(), "step");
}

TEST(RoadSpec, ParsesIsoWithAndWithoutSeed) {
  const auto a = RoadSpec::parse("iso:D:100:7");
  EXPECT_EQ(a.kind, RoadSpec::Kind::Iso);
  EXPECT_EQ(a.iso_class, 'D');
  EXPECT_DOUBLE_EQ(a.speed_kmh, 100.0);
  EXPECT_EQ(a.seed, 7u);
  EXPECT_EQ(a.to_string(), "iso:D:100:7");

  const auto b = RoadSpec::parse("iso:a:52.5");
  EXPECT_EQ(b.iso_class, 'A');
  EXPECT_DOUBLE_EQ(b.speed_kmh, 52.5);
  EXPECT_EQ(b.seed, 1u);  // default seed
  EXPECT_EQ(RoadSpec::parse(b.to_string()).speed_kmh, 52.5);

  const auto c = RoadSpec::parse("iso:E:150:18446744073709551615");
  EXPECT_EQ(c.seed, 18446744073709551615ull);
}

TEST(RoadSpec, RejectsBadTextNamingIt) {
  for (const std::string bad :
       {"", "steps", "Step", "iso", "iso:D", "iso:F:100", "iso:DD:100", "iso::100", "iso:D:",
        "iso:D:fast", "iso:D:-5", "iso:D:0", "iso:D:100:", "iso:D:100:-1", "iso:D:100:1.5",
        "iso:D:100:7:9", "iso:D:inf", "iso:D:100x", "random:D:100"}) {
    try {
      RoadSpec::parse(bad);
      ADD_FAILURE() << "accepted \"" << bad << "\"";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("\"" + bad + "\""), std::string::npos) << e.what();
    }
  }
}
