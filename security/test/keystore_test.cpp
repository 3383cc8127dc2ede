// The keystore, checked with the openssl command line as the independent
// verifier (what `openssl verify` and `openssl smime -verify -text` accept,
// Fast DDS's builtin plugins accept), and the pre-flight refusals.
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <algorithm>
#include <string>

#include <gtest/gtest.h>

#include "qcar/security/keystore.h"

namespace fs = std::filesystem;
using namespace qcar::security;

namespace {

std::string run(const std::string& cmd, int* rc = nullptr) {
  std::string out;
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  char buf[4096];
  for (std::size_t n; (n = fread(buf, 1, sizeof buf, p)) > 0;) out.append(buf, n);
  const int st = pclose(p);
  if (rc) *rc = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return out;
}

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

void spit(const fs::path& p, const std::string& s) {
  std::ofstream f(p, std::ios::binary | std::ios::trunc);
  f << s;
}

class Keystore : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = fs::temp_directory_path() / ("qcar-keystore-test-" + std::to_string(getpid()));
    fs::remove_all(root_);
    init_keystore((root_ / "a").string());
    init_keystore((root_ / "b").string());  // a foreign keystore: its own CAs
    add_identity((root_ / "a").string(), "plant", Role::Plant);
    add_identity((root_ / "a").string(), "recorder", Role::Recorder);
    add_identity((root_ / "b").string(), "plant", Role::Plant);
  }
  static void TearDownTestSuite() { fs::remove_all(root_); }
  /// A copy of keystore a to spoil.
  fs::path copy_a(const std::string& name) {
    const fs::path d = root_ / name;
    fs::remove_all(d);
    fs::copy(root_ / "a", d, fs::copy_options::recursive);
    return d;
  }
  static fs::path root_;
};
fs::path Keystore::root_;

TEST_F(Keystore, OpensslVerifiesTheCertificateAgainstTheIdentityCaOnly) {
  const fs::path a = root_ / "a", b = root_ / "b";
  int rc = -1;
  const auto out = run("openssl verify -CAfile " + (a / "ca/identity_ca.pem").string() + " " +
                           (a / "identities/plant/cert.pem").string(),
                       &rc);
  EXPECT_EQ(rc, 0) << out;
  run("openssl verify -CAfile " + (b / "ca/identity_ca.pem").string() + " " + (a / "identities/plant/cert.pem").string(),
      &rc);
  EXPECT_NE(rc, 0);
  const auto text = run("openssl x509 -noout -text -in " + (a / "identities/plant/cert.pem").string());
  EXPECT_NE(text.find("prime256v1"), std::string::npos) << text;  // ECDSA P-256
  EXPECT_NE(text.find("Subject: CN = plant"), std::string::npos) << text;
  EXPECT_NE(text.find("Issuer: CN = qcar identity CA"), std::string::npos) << text;
  EXPECT_NE(text.find("Not After"), std::string::npos);
}

TEST_F(Keystore, OpensslSmimeVerifiesGovernanceAndPermissionsInTextMode) {
  const fs::path a = root_ / "a";
  for (const auto& [signed_file, plain] :
       {std::pair{a / "governance.p7s", a / "governance.xml"},
        std::pair{a / "identities/plant/permissions.p7s", a / "identities/plant/permissions.xml"}}) {
    const fs::path out = root_ / "verified.xml";
    int rc = -1;
    const auto log = run("openssl smime -verify -text -in " + signed_file.string() + " -CAfile " +
                             (a / "ca/permissions_ca.pem").string() + " -out " + out.string(),
                         &rc);
    EXPECT_EQ(rc, 0) << signed_file << ": " << log;
    // Text mode turns LF into CRLF on signing; the verified content is the document.
    std::string got = slurp(out), want = slurp(plain);
    got.erase(std::remove(got.begin(), got.end(), '\r'), got.end());
    EXPECT_EQ(got, want) << signed_file;
    // Signed by the permissions CA, not the identity CA.
    run("openssl smime -verify -text -in " + signed_file.string() + " -CAfile " + (a / "ca/identity_ca.pem").string() +
            " -out /dev/null",
        &rc);
    EXPECT_NE(rc, 0) << signed_file;
  }
}

TEST_F(Keystore, GovernanceProtectsEverythingAndAllowsNoUnauthenticatedParticipant) {
  const std::string g = slurp(root_ / "a/governance.xml");
  EXPECT_NE(g.find("<allow_unauthenticated_participants>false<"), std::string::npos);
  EXPECT_NE(g.find("<enable_join_access_control>true<"), std::string::npos);
  for (const char* k : {"discovery_protection_kind", "liveliness_protection_kind", "rtps_protection_kind",
                        "data_protection_kind"})
    EXPECT_NE(g.find(std::string("<") + k + ">ENCRYPT<"), std::string::npos) << k;
  EXPECT_NE(g.find("<enable_read_access_control>true<"), std::string::npos);
  EXPECT_NE(g.find("<enable_write_access_control>true<"), std::string::npos);
}

TEST_F(Keystore, PermissionsFollowTheRoleWithDefaultDeny) {
  const std::string rec = slurp(root_ / "a/identities/recorder/permissions.xml");
  EXPECT_NE(rec.find("<default>DENY</default>"), std::string::npos);
  EXPECT_NE(rec.find("<subject_name>CN=recorder</subject_name>"), std::string::npos);
  const auto pub = rec.substr(rec.find("<publish>"), rec.find("</publish>") - rec.find("<publish>"));
  EXPECT_EQ(pub.find("qcar/command"), std::string::npos) << pub;  // a recorder never commands
  EXPECT_NE(pub.find("qcar/status"), std::string::npos) << pub;
  const auto sub = rec.substr(rec.find("<subscribe>"));
  for (const char* t : {"qcar/road", "qcar/measurement", "qcar/command", "qcar/state", "qcar/status", "qcar/progress"})
    EXPECT_NE(sub.find(t), std::string::npos) << t;
  const auto plant = role_rules(Role::Plant);
  EXPECT_EQ(plant.publish, (std::vector<std::string>{"qcar/measurement", "qcar/state", "qcar/status", "qcar/progress"}));
  // qcar/status too: the plant names a dead controller by its process name.
  EXPECT_EQ(plant.subscribe, (std::vector<std::string>{"qcar/road", "qcar/command", "qcar/status"}));
  const auto ctl = role_rules(Role::Controller);
  EXPECT_EQ(ctl.publish, (std::vector<std::string>{"qcar/command", "qcar/status"}));
}

TEST_F(Keystore, PreflightAcceptsAFreshIdentityAndNamesItsRole) {
  EXPECT_EQ(verify_identity(identity_files((root_ / "a").string(), "plant")), "plant");
  EXPECT_EQ(participant_properties(identity_files((root_ / "a").string(), "plant")).size(), 9u);
}

void expect_refused(const IdentityFiles& f, const std::string& file, const std::string& reason) {
  try {
    verify_identity(f);
    ADD_FAILURE() << "accepted; expected a refusal naming " << file;
  } catch (const SecurityError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find(file), std::string::npos) << m;
    EXPECT_NE(m.find(reason), std::string::npos) << m;
  }
}

TEST_F(Keystore, PreflightRefusesAForeignCaCertificate) {
  const fs::path d = copy_a("foreign-cert");
  fs::copy_file(root_ / "b/identities/plant/cert.pem", d / "identities/plant/cert.pem",
                fs::copy_options::overwrite_existing);
  fs::copy_file(root_ / "b/identities/plant/key.pem", d / "identities/plant/key.pem",
                fs::copy_options::overwrite_existing);
  const auto f = identity_files(d.string(), "plant");
  expect_refused(f, f.cert, "certificate refused by");
}

TEST_F(Keystore, PreflightRefusesPermissionsSignedByAForeignCa) {
  const fs::path d = copy_a("foreign-perm");
  spit(d / "identities/plant/permissions.p7s",
       smime_sign(slurp(d / "identities/plant/permissions.xml"), (root_ / "b/ca/permissions_ca.pem").string(),
                  (root_ / "b/ca/permissions_ca.key").string()));
  const auto f = identity_files(d.string(), "plant");
  expect_refused(f, f.permissions, "signature does not verify");
}

TEST_F(Keystore, PreflightRefusesTamperedPermissions) {
  const fs::path d = copy_a("tampered-perm");
  std::string p7s = slurp(d / "identities/plant/permissions.p7s");
  // The recorder's ambition: subscribe becomes publish for qcar/command... one byte is enough.
  const auto pos = p7s.find("<default>DENY</default>");
  ASSERT_NE(pos, std::string::npos);
  p7s.replace(pos, 23, "<default>ALLOW</default>");
  spit(d / "identities/plant/permissions.p7s", p7s);
  const auto f = identity_files(d.string(), "plant");
  expect_refused(f, f.permissions, "signature does not verify");
}

TEST_F(Keystore, PreflightRefusesAnExpiredCertificate) {
  const fs::path d = copy_a("expired");
  AddOptions o;
  o.force = true;
  o.validity = {-10 * 86400, -86400};  // valid for nine days, ended yesterday
  add_identity(d.string(), "plant", Role::Plant, o);
  const auto f = identity_files(d.string(), "plant");
  expect_refused(f, f.cert, "expired");
  int rc = -1;
  run("openssl verify -CAfile " + f.identity_ca + " " + f.cert, &rc);
  EXPECT_NE(rc, 0);  // openssl agrees
}

TEST_F(Keystore, PreflightRefusesAMissingIdentityAndAForeignKey) {
  expect_refused(identity_files((root_ / "a").string(), "nobody"), "identities/nobody", "no such identity");
  const fs::path d = copy_a("foreign-key");
  fs::copy_file(root_ / "b/identities/plant/key.pem", d / "identities/plant/key.pem",
                fs::copy_options::overwrite_existing);
  const auto f = identity_files(d.string(), "plant");
  expect_refused(f, f.key, "does not match");
}

TEST_F(Keystore, InitRefusesAnExistingKeystoreAndAddNeedsOne) {
  EXPECT_THROW(init_keystore((root_ / "a").string()), SecurityError);
  EXPECT_THROW(add_identity((root_ / "none").string(), "plant", Role::Plant), SecurityError);
  EXPECT_THROW(add_identity((root_ / "a").string(), "../evil", Role::Plant), SecurityError);
  EXPECT_THROW(role_from_string("admin"), SecurityError);
  const auto info = keystore_info((root_ / "a").string());
  ASSERT_EQ(info.identities.size(), 2u);
  EXPECT_EQ(info.identities[0].name, "plant");
  EXPECT_EQ(info.identities[0].role, "plant");
  EXPECT_FALSE(info.identities[0].expired);
}

}  // namespace
