// The keystore: CAs, identities, signed governance and permissions (OpenSSL 3).
#include "qcar/security/keystore.h"

#include "qcar/idl/topics.h"

#include <sys/stat.h>

#include <algorithm>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/pkcs7.h>
#include <openssl/rand.h>
#include <openssl/x509.h>
#include <openssl/x509v3.h>

namespace qcar::security {

namespace fs = std::filesystem;

namespace {

struct Free {
  void operator()(BIO* p) const { BIO_free_all(p); }
  void operator()(EVP_PKEY* p) const { EVP_PKEY_free(p); }
  void operator()(X509* p) const { X509_free(p); }
  void operator()(X509_STORE* p) const { X509_STORE_free(p); }
  void operator()(X509_STORE_CTX* p) const { X509_STORE_CTX_free(p); }
  void operator()(PKCS7* p) const { PKCS7_free(p); }
};
template <class T>
using Ptr = std::unique_ptr<T, Free>;

/// OpenSSL's error queue as one line (and cleared).
std::string ssl_errors() {
  std::string out;
  for (unsigned long e; (e = ERR_get_error()) != 0;) {
    char buf[256];
    ERR_error_string_n(e, buf, sizeof buf);
    out += (out.empty() ? "" : "; ") + std::string(buf);
  }
  return out.empty() ? "no OpenSSL detail" : out;
}

[[noreturn]] void fail(const std::string& what) {
  throw SecurityError(what);
}
[[noreturn]] void fail_ssl(const std::string& what) { fail(what + " (" + ssl_errors() + ")"); }

std::string read_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) fail(path + ": cannot be read (" + std::string(fs::exists(path) ? "no permission" : "no such file") + ")");
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

void write_file(const std::string& path, const std::string& text, bool secret = false) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) fail(tmp + ": cannot be written");
    if (secret) ::chmod(tmp.c_str(), 0600);
    f << text;
    if (!f.flush()) fail(tmp + ": write failed");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) fail(path + ": cannot be written (" + ec.message() + ")");
}

std::string bio_string(BIO* b) {
  char* data = nullptr;
  const long n = BIO_get_mem_data(b, &data);
  return std::string(data, static_cast<std::size_t>(n));
}

Ptr<EVP_PKEY> new_p256_key() {
  Ptr<EVP_PKEY> k(EVP_EC_gen("P-256"));
  if (!k) fail_ssl("ECDSA P-256 key generation failed");
  return k;
}

std::string key_pem(EVP_PKEY* k) {
  Ptr<BIO> b(BIO_new(BIO_s_mem()));
  if (!PEM_write_bio_PrivateKey(b.get(), k, nullptr, nullptr, 0, nullptr, nullptr)) fail_ssl("writing a key");
  return bio_string(b.get());
}

std::string cert_pem(X509* c) {
  Ptr<BIO> b(BIO_new(BIO_s_mem()));
  if (!PEM_write_bio_X509(b.get(), c)) fail_ssl("writing a certificate");
  return bio_string(b.get());
}

Ptr<X509> load_cert(const std::string& path) {
  const std::string pem = read_file(path);
  Ptr<BIO> b(BIO_new_mem_buf(pem.data(), static_cast<int>(pem.size())));
  Ptr<X509> c(PEM_read_bio_X509(b.get(), nullptr, nullptr, nullptr));
  if (!c) fail_ssl(path + ": not a PEM certificate");
  return c;
}

Ptr<EVP_PKEY> load_key(const std::string& path) {
  const std::string pem = read_file(path);
  Ptr<BIO> b(BIO_new_mem_buf(pem.data(), static_cast<int>(pem.size())));
  Ptr<EVP_PKEY> k(PEM_read_bio_PrivateKey(b.get(), nullptr, nullptr, nullptr));
  if (!k) fail_ssl(path + ": not an unencrypted PEM private key");
  return k;
}

void add_ext(X509* cert, X509* issuer, int nid, const char* value) {
  X509V3_CTX ctx;
  X509V3_set_ctx_nodb(&ctx);
  X509V3_set_ctx(&ctx, issuer, cert, nullptr, nullptr, 0);
  X509_EXTENSION* ext = X509V3_EXT_conf_nid(nullptr, &ctx, nid, value);
  if (!ext) fail_ssl(std::string("certificate extension ") + OBJ_nid2sn(nid) + "=" + value);
  X509_add_ext(cert, ext, -1);
  X509_EXTENSION_free(ext);
}

/// A certificate for `key` with subject CN=cn, signed by issuer_key (self-signed when issuer is null).
Ptr<X509> make_cert(const std::string& cn, EVP_PKEY* key, X509* issuer, EVP_PKEY* issuer_key, const Validity& v,
                    bool ca) {
  Ptr<X509> c(X509_new());
  X509_set_version(c.get(), 2);  // v3
  unsigned char serial[16];
  if (RAND_bytes(serial, sizeof serial) != 1) fail_ssl("random serial number");
  serial[0] &= 0x7f;  // positive
  BIGNUM* bn = BN_bin2bn(serial, sizeof serial, nullptr);
  BN_to_ASN1_INTEGER(bn, X509_get_serialNumber(c.get()));
  BN_free(bn);
  X509_gmtime_adj(X509_getm_notBefore(c.get()), v.from_s);
  X509_gmtime_adj(X509_getm_notAfter(c.get()), v.to_s);
  X509_NAME* name = X509_get_subject_name(c.get());
  X509_NAME_add_entry_by_txt(name, "CN", MBSTRING_UTF8, reinterpret_cast<const unsigned char*>(cn.c_str()), -1, -1,
                             0);
  X509_set_issuer_name(c.get(), issuer ? X509_get_subject_name(issuer) : name);
  X509_set_pubkey(c.get(), key);
  X509* iss = issuer ? issuer : c.get();
  if (ca) {
    add_ext(c.get(), iss, NID_basic_constraints, "critical,CA:TRUE");
    add_ext(c.get(), iss, NID_key_usage, "critical,keyCertSign,cRLSign,digitalSignature");
  } else {
    add_ext(c.get(), iss, NID_basic_constraints, "critical,CA:FALSE");
    add_ext(c.get(), iss, NID_key_usage, "critical,digitalSignature,keyAgreement");
  }
  add_ext(c.get(), iss, NID_subject_key_identifier, "hash");
  if (issuer) add_ext(c.get(), iss, NID_authority_key_identifier, "keyid:always");
  if (!X509_sign(c.get(), issuer_key, EVP_sha256())) fail_ssl("signing the certificate of " + cn);
  return c;
}

std::string asn1_iso(const ASN1_TIME* t) {
  std::tm tm{};
  if (!ASN1_TIME_to_tm(t, &tm)) return "?";
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  return buf;
}

std::string iso_from_now(long long s) {
  const std::time_t t = std::time(nullptr) + static_cast<std::time_t>(s);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  return buf;
}

std::string name_line(X509_NAME* n) {
  Ptr<BIO> b(BIO_new(BIO_s_mem()));
  X509_NAME_print_ex(b.get(), n, 0, XN_FLAG_RFC2253);
  return bio_string(b.get());
}

/// Seconds from now to a certificate's notAfter.
long long seconds_left(X509* c) {
  int days = 0, secs = 0;
  if (!ASN1_TIME_diff(&days, &secs, nullptr, X509_get0_notAfter(c))) return 0;
  return days * 86400LL + secs;
}

bool valid_name(const std::string& n) {
  if (n.empty() || n.size() > 64) return false;
  return std::all_of(n.begin(), n.end(), [](char ch) {
    return (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') || ch == '-' || ch == '_' ||
           ch == '.';
  }) && n[0] != '.';
}

std::string xml_topics(const std::vector<std::string>& topics) {
  std::string s;
  for (const auto& t : topics) s += "            <topic>" + t + "</topic>\n";
  return s;
}

const char* kDomains =
    "      <domains>\n"
    "        <id_range><min>0</min><max>232</max></id_range>\n"
    "      </domains>\n";

/// The permissions document's content between <not_before>/<not_after>.
std::string between(const std::string& text, const std::string& open, const std::string& close) {
  const auto a = text.find(open);
  if (a == std::string::npos) return {};
  const auto b = text.find(close, a + open.size());
  if (b == std::string::npos) return {};
  return text.substr(a + open.size(), b - a - open.size());
}

/// A grant's time read both as UTC and as local time: Fast DDS 2.9 reads the
/// permissions' <validity> times as the local time of the computer (mktime).
struct GrantTime {
  std::time_t utc = -1, local = -1;
};
GrantTime parse_iso(const std::string& s) {
  std::tm tm{};
  if (!strptime(s.c_str(), "%Y-%m-%dT%H:%M:%S", &tm)) return {};
  std::tm local = tm;
  local.tm_isdst = -1;
  return {timegm(&tm), std::mktime(&local)};
}

/// Verifies an S/MIME document against a CA; returns the signed content
/// (without the text-mode header).
std::string verify_smime(const std::string& path, X509* ca, const std::string& ca_path) {
  const std::string doc = read_file(path);
  Ptr<BIO> in(BIO_new_mem_buf(doc.data(), static_cast<int>(doc.size())));
  BIO* content_raw = nullptr;
  Ptr<PKCS7> p7(SMIME_read_PKCS7(in.get(), &content_raw));
  Ptr<BIO> content(content_raw);
  if (!p7) fail_ssl(path + ": not an S/MIME signed document");
  Ptr<X509_STORE> store(X509_STORE_new());
  X509_STORE_add_cert(store.get(), ca);
  Ptr<BIO> out(BIO_new(BIO_s_mem()));
  if (PKCS7_verify(p7.get(), nullptr, store.get(), content.get(), out.get(), PKCS7_TEXT) != 1)
    fail_ssl(path + ": signature does not verify against " + ca_path +
             " (signed by another CA, or changed after signing)");
  return bio_string(out.get());
}

}  // namespace

Role role_from_string(const std::string& s) {
  if (s == "plant") return Role::Plant;
  if (s == "controller") return Role::Controller;
  if (s == "road") return Role::Road;
  if (s == "recorder") return Role::Recorder;
  if (s == "replay") return Role::Replay;
  if (s == "latency") return Role::Latency;
  fail("unknown role '" + s + "' (expected plant, controller, road, recorder, replay or latency)");
}

std::string to_string(Role r) {
  switch (r) {
    case Role::Plant: return "plant";
    case Role::Controller: return "controller";
    case Role::Road: return "road";
    case Role::Recorder: return "recorder";
    case Role::Replay: return "replay";
    case Role::Latency: return "latency";
  }
  return "?";
}

RoleRules role_rules(Role r) {
  // From the topic registry: each topic names the roles that publish and
  // subscribe it (qcar/idl/topics.h).
  const std::string role = to_string(r);
  RoleRules rules;
  for (const auto& t : idl::topics()) {
    if (idl::role_in(t.publishers, role)) rules.publish.emplace_back(t.name);
    if (idl::role_in(t.subscribers, role)) rules.subscribe.emplace_back(t.name);
  }
  // qcar latency's bare ping-pong beside the loop.
  if (r == Role::Latency)
    for (const char* t : {idl::topic::ping, idl::topic::pong}) {
      rules.publish.emplace_back(t);
      rules.subscribe.emplace_back(t);
    }
  return rules;
}

std::string governance_xml() {
  // DDS Security 1.1 §9.4.1.2. One rule for every qcar topic (qcar/* also
  // matches qcar/bench/*): discovery, liveliness and every RTPS message
  // encrypted; read and write access control; encrypted payloads.
  // allow_unauthenticated_participants stays false (Fast DDS 2.9 honours
  // only false, see docs/security.md).
  return std::string(
             "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
             "<dds xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\"\n"
             "     xsi:noNamespaceSchemaLocation=\"http://www.omg.org/spec/DDS-SECURITY/20170901/"
             "omg_shared_ca_governance.xsd\">\n"
             "  <domain_access_rules>\n"
             "    <domain_rule>\n") +
         kDomains +
         "      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>\n"
         "      <enable_join_access_control>true</enable_join_access_control>\n"
         "      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>\n"
         "      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>\n"
         "      <rtps_protection_kind>ENCRYPT</rtps_protection_kind>\n"
         "      <topic_access_rules>\n"
         "        <topic_rule>\n"
         "          <topic_expression>qcar/*</topic_expression>\n"
         "          <enable_discovery_protection>true</enable_discovery_protection>\n"
         "          <enable_liveliness_protection>true</enable_liveliness_protection>\n"
         "          <enable_read_access_control>true</enable_read_access_control>\n"
         "          <enable_write_access_control>true</enable_write_access_control>\n"
         "          <metadata_protection_kind>NONE</metadata_protection_kind>\n"
         "          <data_protection_kind>ENCRYPT</data_protection_kind>\n"
         "        </topic_rule>\n"
         "      </topic_access_rules>\n"
         "    </domain_rule>\n"
         "  </domain_access_rules>\n"
         "</dds>\n";
}

std::string permissions_xml(const std::string& grant_name, const std::string& subject, Role role,
                            const std::string& not_before_iso, const std::string& not_after_iso) {
  const RoleRules rr = role_rules(role);
  std::string rule = "    <allow_rule>\n" + std::string(kDomains);
  if (!rr.publish.empty()) rule += "      <publish>\n        <topics>\n" + xml_topics(rr.publish) + "        </topics>\n      </publish>\n";
  if (!rr.subscribe.empty())
    rule += "      <subscribe>\n        <topics>\n" + xml_topics(rr.subscribe) + "        </topics>\n      </subscribe>\n";
  rule += "    </allow_rule>\n";
  return "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
         "<dds xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\"\n"
         "     xsi:noNamespaceSchemaLocation=\"http://www.omg.org/spec/DDS-SECURITY/20170901/"
         "omg_shared_ca_permissions.xsd\">\n"
         "  <permissions>\n"
         "  <grant name=\"" + grant_name + "\">\n"
         "    <subject_name>" + subject + "</subject_name>\n"
         "    <validity>\n"
         "      <not_before>" + not_before_iso + "</not_before>\n"
         "      <not_after>" + not_after_iso + "</not_after>\n"
         "    </validity>\n" +
         rule +
         "    <default>DENY</default>\n"
         "  </grant>\n"
         "  </permissions>\n"
         "</dds>\n";
}

std::string smime_sign(const std::string& content, const std::string& cert_pem_file, const std::string& key_pem_file) {
  const auto cert = load_cert(cert_pem_file);
  const auto key = load_key(key_pem_file);
  // As `openssl smime -sign -text`: detached (multipart/signed), text mode,
  // streamed into the S/MIME writer which computes the signature.
  const int flags = PKCS7_TEXT | PKCS7_DETACHED | PKCS7_STREAM;
  Ptr<BIO> in(BIO_new_mem_buf(content.data(), static_cast<int>(content.size())));
  Ptr<PKCS7> p7(PKCS7_sign(cert.get(), key.get(), nullptr, in.get(), flags));
  if (!p7) fail_ssl("PKCS7_sign with " + cert_pem_file);
  Ptr<BIO> out(BIO_new(BIO_s_mem()));
  if (!SMIME_write_PKCS7(out.get(), p7.get(), in.get(), flags)) fail_ssl("SMIME_write_PKCS7");
  return bio_string(out.get());
}

void init_keystore(const std::string& dir, const InitOptions& o) {
  const fs::path d(dir);
  if (fs::exists(d / "ca" / "identity_ca.pem") && !o.force)
    fail(dir + ": is a keystore already (ca/identity_ca.pem exists; --force replaces it and invalidates every identity)");
  std::error_code ec;
  fs::create_directories(d / "ca", ec);
  if (ec) fail((d / "ca").string() + ": cannot be created (" + ec.message() + ")");
  fs::create_directories(d / "identities", ec);
  Validity v = o.validity;
  if (v.to_s == 0) v.to_s = v.from_s + 10LL * 365 * 86400 + 3600;
  for (const char* which : {"identity", "permissions"}) {
    auto key = new_p256_key();
    auto cert = make_cert(std::string("qcar ") + which + " CA", key.get(), nullptr, key.get(), v, true);
    write_file((d / "ca" / (std::string(which) + "_ca.key")).string(), key_pem(key.get()), true);
    write_file((d / "ca" / (std::string(which) + "_ca.pem")).string(), cert_pem(cert.get()));
  }
  const std::string gov = governance_xml();
  write_file((d / "governance.xml").string(), gov);
  write_file((d / "governance.p7s").string(), smime_sign(gov, (d / "ca" / "permissions_ca.pem").string(),
                                                         (d / "ca" / "permissions_ca.key").string()));
}

void add_identity(const std::string& dir, const std::string& name, Role role, const AddOptions& o) {
  const fs::path d(dir);
  if (!valid_name(name)) fail("identity name '" + name + "': use letters, digits, '-', '_' and '.' (at most 64)");
  const std::string ica = (d / "ca" / "identity_ca.pem").string(), ica_key = (d / "ca" / "identity_ca.key").string();
  const std::string pca = (d / "ca" / "permissions_ca.pem").string(),
                    pca_key = (d / "ca" / "permissions_ca.key").string();
  if (!fs::exists(ica)) fail(dir + ": not a keystore (no ca/identity_ca.pem; run `qcar keys init " + dir + "` first)");
  if (!fs::exists(ica_key) || !fs::exists(pca_key))
    fail(dir + ": has no CA private keys (ca/*.key): identities are added on the computer that holds them");
  const fs::path id = d / "identities" / name;
  if (fs::exists(id) && !o.force) fail(id.string() + ": identity exists already (--force replaces it)");
  std::error_code ec;
  fs::create_directories(id, ec);
  if (ec) fail(id.string() + ": cannot be created (" + ec.message() + ")");

  const auto ca = load_cert(ica);
  const auto ca_key = load_key(ica_key);
  Validity v = o.validity;
  if (v.to_s == 0) v.to_s = std::min(v.from_s + 365LL * 86400 + 3600, seconds_left(ca.get()));
  auto key = new_p256_key();
  auto cert = make_cert(name, key.get(), ca.get(), ca_key.get(), v, false);
  write_file((id / "key.pem").string(), key_pem(key.get()), true);
  write_file((id / "cert.pem").string(), cert_pem(cert.get()));
  write_file((id / "role").string(), to_string(role) + "\n");
  // The grant starts 26 h before the certificate: Fast DDS 2.9 reads these
  // times as local time, and 26 h covers every offset from UTC-12 to UTC+14.
  // (Its end is the certificate's: east of UTC the grant ends that many hours early.)
  const std::string perm =
      permissions_xml("qcar_" + name, "CN=" + name, role, iso_from_now(v.from_s - 26 * 3600), iso_from_now(v.to_s));
  write_file((id / "permissions.xml").string(), perm);
  write_file((id / "permissions.p7s").string(), smime_sign(perm, pca, pca_key));
}

KeystoreInfo keystore_info(const std::string& dir) {
  const fs::path d(dir);
  KeystoreInfo k;
  k.dir = dir;
  const std::string ica = (d / "ca" / "identity_ca.pem").string();
  if (!fs::exists(ica)) fail(dir + ": not a keystore (no ca/identity_ca.pem)");
  const auto ca = load_cert(ica);
  k.identity_ca_subject = name_line(X509_get_subject_name(ca.get()));
  k.ca_not_after = asn1_iso(X509_get0_notAfter(ca.get()));
  k.permissions_ca_subject =
      name_line(X509_get_subject_name(load_cert((d / "ca" / "permissions_ca.pem").string()).get()));
  std::vector<fs::path> ids;
  if (fs::is_directory(d / "identities"))
    for (const auto& e : fs::directory_iterator(d / "identities"))
      if (e.is_directory()) ids.push_back(e.path());
  std::sort(ids.begin(), ids.end());
  for (const auto& p : ids) {
    IdentityInfo i;
    i.name = p.filename().string();
    if (fs::exists(p / "role")) {
      i.role = read_file((p / "role").string());
      while (!i.role.empty() && (i.role.back() == '\n' || i.role.back() == '\r')) i.role.pop_back();
    }
    const auto c = load_cert((p / "cert.pem").string());
    i.subject = name_line(X509_get_subject_name(c.get()));
    i.issuer = name_line(X509_get_issuer_name(c.get()));
    i.not_before = asn1_iso(X509_get0_notBefore(c.get()));
    i.not_after = asn1_iso(X509_get0_notAfter(c.get()));
    i.expired = X509_cmp_current_time(X509_get0_notAfter(c.get())) < 0;
    k.identities.push_back(i);
  }
  return k;
}

IdentityFiles identity_files(const std::string& dir, const std::string& name) {
  const fs::path d = fs::absolute(dir);
  const fs::path id = d / "identities" / name;
  return {(d / "ca" / "identity_ca.pem").string(), (id / "cert.pem").string(),          (id / "key.pem").string(),
          (d / "ca" / "permissions_ca.pem").string(), (d / "governance.p7s").string(), (id / "permissions.p7s").string()};
}

std::vector<std::pair<std::string, std::string>> participant_properties(const IdentityFiles& f) {
  const std::string file = "file://";  // Fast DDS takes file:// + the path (absolute: file:///...)
  return {
      {"dds.sec.auth.plugin", "builtin.PKI-DH"},
      {"dds.sec.auth.builtin.PKI-DH.identity_ca", file + f.identity_ca},
      {"dds.sec.auth.builtin.PKI-DH.identity_certificate", file + f.cert},
      {"dds.sec.auth.builtin.PKI-DH.private_key", file + f.key},
      {"dds.sec.access.plugin", "builtin.Access-Permissions"},
      {"dds.sec.access.builtin.Access-Permissions.permissions_ca", file + f.permissions_ca},
      {"dds.sec.access.builtin.Access-Permissions.governance", file + f.governance},
      {"dds.sec.access.builtin.Access-Permissions.permissions", file + f.permissions},
      {"dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC"},
  };
}

std::string verify_identity(const IdentityFiles& f) {
  const fs::path id_dir = fs::path(f.cert).parent_path();
  if (!fs::is_directory(id_dir))
    fail(id_dir.string() + ": no such identity in the keystore (qcar keys add DIR " + id_dir.filename().string() +
         " --role ROLE)");
  // 1. The certificate: signed by the identity CA, within its validity.
  const auto ca = load_cert(f.identity_ca);
  const auto cert = load_cert(f.cert);
  {
    Ptr<X509_STORE> store(X509_STORE_new());
    X509_STORE_add_cert(store.get(), ca.get());
    Ptr<X509_STORE_CTX> ctx(X509_STORE_CTX_new());
    X509_STORE_CTX_init(ctx.get(), store.get(), cert.get(), nullptr);
    if (X509_verify_cert(ctx.get()) != 1) {
      const int err = X509_STORE_CTX_get_error(ctx.get());
      fail(f.cert + ": certificate refused by " + f.identity_ca + ": " + X509_verify_cert_error_string(err) +
           (err == X509_V_ERR_CERT_HAS_EXPIRED ? " (expired " + asn1_iso(X509_get0_notAfter(cert.get())) + " UTC)"
                                               : ""));
    }
  }
  // 2. The key belongs to the certificate.
  const auto key = load_key(f.key);
  if (X509_check_private_key(cert.get(), key.get()) != 1)
    fail(f.key + ": private key does not match the certificate " + f.cert);
  // 3. Governance and permissions: signed by the permissions CA, unchanged.
  const auto pca = load_cert(f.permissions_ca);
  verify_smime(f.governance, pca.get(), f.permissions_ca);
  const std::string perm = verify_smime(f.permissions, pca.get(), f.permissions_ca);
  // 4. The grant is for this certificate's subject and valid now.
  const std::string subject = name_line(X509_get_subject_name(cert.get()));
  const std::string grant_subject = between(perm, "<subject_name>", "</subject_name>");
  if (grant_subject != subject)
    fail(f.permissions + ": grant is for '" + grant_subject + "', the certificate " + f.cert + " is '" + subject + "'");
  const std::time_t now = std::time(nullptr);
  const std::string nb = between(perm, "<not_before>", "</not_before>"), na = between(perm, "<not_after>", "</not_after>");
  const GrantTime tb = parse_iso(nb), ta = parse_iso(na);
  if (tb.utc == static_cast<std::time_t>(-1) || ta.utc == static_cast<std::time_t>(-1))
    fail(f.permissions + ": grant validity '" + nb + "' .. '" + na + "' is not ISO 8601");
  // Valid only when valid read either way (as Fast DDS 2.9 reads it: local time).
  if (now < std::max(tb.utc, tb.local))
    fail(f.permissions + ": grant not valid before " + nb + " (Fast DDS reads it as this computer's local time)");
  if (now > std::min(ta.utc, ta.local))
    fail(f.permissions + ": grant expired " + na + " (Fast DDS reads it as this computer's local time)");
  const fs::path role_file = id_dir / "role";
  std::string role;
  if (fs::exists(role_file)) {
    role = read_file(role_file.string());
    while (!role.empty() && (role.back() == '\n' || role.back() == '\r')) role.pop_back();
  }
  return role;
}

}  // namespace qcar::security
