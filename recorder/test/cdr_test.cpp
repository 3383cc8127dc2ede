// The IDL parser and CDR decoder against payloads serialized by Fast CDR
// (the serializer Fast DDS uses on the wire) and against qcar's own IDL.
#include "qcar/recorder/cdr.h"

#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <functional>
#include <sstream>

namespace cdr = qcar::recorder::cdr;

namespace {

std::vector<std::uint8_t> encode(const std::function<void(eprosima::fastcdr::Cdr&)>& body,
                                 eprosima::fastcdr::Cdr::Endianness e = eprosima::fastcdr::Cdr::LITTLE_ENDIANNESS) {
  std::vector<char> buf(4096);
  eprosima::fastcdr::FastBuffer fb(buf.data(), buf.size());
  eprosima::fastcdr::Cdr c(fb, e, eprosima::fastcdr::Cdr::DDS_CDR);
  c.serialize_encapsulation();
  body(c);
  return {buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(c.getSerializedDataLength())};
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

const cdr::Value& field(const cdr::Fields& f, const std::string& name) {
  for (const auto& [k, v] : f)
    if (k == name) return v;
  throw std::runtime_error("no field " + name);
}

}  // namespace

TEST(Cdr, ParsesQcarIdlAndDecodesEveryTopicType) {
  const auto ts = cdr::TypeSet::parse(read_text(QCAR_IDL_FILE), "qcar.idl");
  const auto& meas = ts.find("qcar::msg::Measurement");
  EXPECT_EQ(&ts.find("Measurement"), &meas);
  ASSERT_EQ(meas.members.size(), 13u);
  EXPECT_EQ(meas.members[0].name, "rig");
  EXPECT_EQ(meas.members[0].kind, cdr::Kind::UInt64);
  EXPECT_EQ(meas.members[4].name, "xb");  // "double xr, xb, xw;" declares three members
  EXPECT_EQ(ts.enums().at("qcar::msg::ProcessState").enumerators.size(), 6u);

  // Measurement as Fast CDR serializes it.
  const auto p = encode([](eprosima::fastcdr::Cdr& c) {
    c << std::uint64_t{3} << std::uint64_t{42};
    for (int k = 0; k < 11; ++k) c << 0.125 * k - 0.3;
  });
  const auto f = cdr::decode(ts, meas, p);
  ASSERT_EQ(f.size(), 13u);
  EXPECT_EQ(std::get<std::uint64_t>(field(f, "rig")), 3u);
  EXPECT_EQ(std::get<std::uint64_t>(field(f, "seq")), 42u);
  EXPECT_EQ(std::get<double>(field(f, "t")), -0.3);
  EXPECT_EQ(std::get<double>(field(f, "xs")), 0.125 * 10 - 0.3);

  // Status: strings, an enum, a boolean, then 8-byte fields that need alignment padding.
  const auto& st = ts.find("Status");
  for (const auto endian : {eprosima::fastcdr::Cdr::LITTLE_ENDIANNESS, eprosima::fastcdr::Cdr::BIG_ENDIANNESS}) {
    const auto s = encode(
        [](eprosima::fastcdr::Cdr& c) {
          c << std::string("plant") << std::string("plant") << std::uint32_t{3} << std::uint64_t{1000}
            << std::uint64_t{1} << std::uint64_t{2} << std::uint64_t{0} << true << std::uint64_t{77}
            << std::int64_t{-5};
        },
        endian);
    const auto g = cdr::decode(ts, st, s);
    EXPECT_EQ(std::get<std::string>(field(g, "name")), "plant");
    EXPECT_EQ(std::get<std::string>(field(g, "state")), "FALLBACK");
    EXPECT_EQ(std::get<std::uint64_t>(field(g, "seq")), 1000u);
    EXPECT_EQ(std::get<bool>(field(g, "fallback")), true);
    EXPECT_EQ(std::get<std::uint64_t>(field(g, "active_controller")), 77u);
    EXPECT_EQ(std::get<std::int64_t>(field(g, "strength")), -5);
  }
}

TEST(Cdr, NestedStructsSmallTypesAndScopes) {
  const std::string idl = R"(
    /* block comment */
    #include "nothing.idl"
    module a { module b {
      enum Mode { OFF, ON };
      struct Inner { @key short k; float f; };
      struct Outer { octet o; Inner in; b::Mode m; ::a::b::Inner again; long l; };
    }; };
  )";
  const auto ts = cdr::TypeSet::parse(idl);
  const auto p = encode([](eprosima::fastcdr::Cdr& c) {
    c << std::uint8_t{9} << std::int16_t{-2} << 1.5f << std::uint32_t{1} << std::int16_t{7} << -0.25f
      << std::int32_t{-100000};
  });
  const auto f = cdr::decode(ts, ts.find("Outer"), p);
  ASSERT_EQ(f.size(), 7u);
  EXPECT_EQ(f[1].first, "in.k");
  EXPECT_EQ(std::get<std::int64_t>(f[1].second), -2);
  EXPECT_EQ(std::get<double>(f[2].second), 1.5);
  EXPECT_EQ(std::get<std::string>(f[3].second), "ON");
  EXPECT_EQ(f[5].first, "again.f");
  EXPECT_EQ(std::get<double>(f[5].second), -0.25);
  EXPECT_EQ(std::get<std::int64_t>(f[6].second), -100000);
}

TEST(Cdr, SequencesAndArrays) {
  const auto ts = cdr::TypeSet::parse(R"(
    module m {
      struct P { short a; double b; };
      struct S { sequence<octet, 16> raw; double v[2][2]; sequence<P> ps; sequence<string> names; long tail; };
    };)");
  const auto p = encode([](eprosima::fastcdr::Cdr& c) {
    c << std::uint32_t{3} << std::uint8_t{0xde} << std::uint8_t{0xad} << std::uint8_t{0x01};
    for (int k = 0; k < 4; ++k) c << 0.5 * k;
    c << std::uint32_t{2} << std::int16_t{-1} << 2.5 << std::int16_t{4} << -8.0;
    c << std::uint32_t{2} << std::string("ab") << std::string("");
    c << std::int32_t{99};
  });
  const auto f = cdr::decode(ts, ts.find("S"), p);
  EXPECT_EQ(std::get<std::string>(field(f, "raw")), "dead01");
  EXPECT_EQ(std::get<double>(field(f, "v[3]")), 1.5);
  EXPECT_EQ(std::get<std::int64_t>(field(f, "ps[0].a")), -1);
  EXPECT_EQ(std::get<double>(field(f, "ps[1].b")), -8.0);
  EXPECT_EQ(std::get<std::string>(field(f, "names[0]")), "ab");
  EXPECT_EQ(std::get<std::string>(field(f, "names[1]")), "");
  EXPECT_EQ(std::get<std::int64_t>(field(f, "tail")), 99);
  // A sequence length beyond the payload is an error, not a huge loop.
  auto bad = p;
  bad[4] = 0xff;
  bad[5] = 0xff;
  bad[6] = 0xff;
  EXPECT_THROW(cdr::decode(ts, ts.find("S"), bad), cdr::CdrError);
}

TEST(Cdr, RefusesUnsupportedIdlWithLine) {
  const auto refused = [](const std::string& idl, const std::string& fragment) {
    try {
      cdr::TypeSet::parse(idl, "x.idl");
      ADD_FAILURE() << idl;
    } catch (const cdr::CdrError& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  refused("struct S {\n wstring v;\n};", "line 2");
  refused("struct S {\n double v[n];\n};", "array bound");
  refused("typedef double D;", "'typedef' is not supported");
  refused("struct S { Unknown u; };", "unknown type 'Unknown'");
  refused("struct S { double x; ", "end of the IDL");
  refused("union U switch (long) { case 1: double a; };", "'union' is not supported");
}

TEST(Cdr, ShortOrForeignPayloadsAreErrorsNotCrashes) {
  const auto ts = cdr::TypeSet::parse(read_text(QCAR_IDL_FILE));
  const auto& meas = ts.find("Measurement");
  auto p = encode([](eprosima::fastcdr::Cdr& c) {
    for (int k = 0; k < 13; ++k) c << std::uint64_t{1};
  });
  for (std::size_t n = 0; n < p.size(); ++n) {
    const std::vector<std::uint8_t> cut(p.begin(), p.begin() + static_cast<std::ptrdiff_t>(n));
    EXPECT_THROW(cdr::decode(ts, meas, cut), cdr::CdrError) << n;
  }
  EXPECT_NO_THROW(cdr::decode(ts, meas, p));
  p[1] = 0x03;  // PL_CDR_LE: parameter lists are not supported
  try {
    cdr::decode(ts, meas, p);
    ADD_FAILURE();
  } catch (const cdr::CdrError& e) {
    EXPECT_NE(std::string(e.what()).find("encapsulation 0x0003"), std::string::npos) << e.what();
  }
  // A string whose length runs past the payload.
  const auto& st = ts.find("Status");
  auto s = encode([](eprosima::fastcdr::Cdr& c) { c << std::string("plant"); });
  s[4] = 200;
  EXPECT_THROW(cdr::decode(ts, st, s), cdr::CdrError);
}
