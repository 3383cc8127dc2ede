#pragma once
// qcar::security - the keystore of a rig's DDS Security.
//
// A keystore is a directory:
//
//   DIR/ca/identity_ca.pem        identity CA certificate (ECDSA P-256, self-signed)
//   DIR/ca/identity_ca.key        its private key (0600; keep it on the owner's computer only)
//   DIR/ca/permissions_ca.pem     permissions CA certificate
//   DIR/ca/permissions_ca.key     its private key (0600)
//   DIR/governance.xml            the governance document (what qcar_governance_xml() writes)
//   DIR/governance.p7s            the same, S/MIME-signed by the permissions CA
//   DIR/identities/NAME/cert.pem  NAME's certificate (subject CN=NAME), signed by the identity CA
//   DIR/identities/NAME/key.pem   NAME's private key (0600)
//   DIR/identities/NAME/role      plant | controller | road | recorder | replay | latency
//   DIR/identities/NAME/permissions.xml / permissions.p7s   NAME's grant (default DENY), signed
//
// Signed documents are S/MIME in text mode, exactly as `openssl smime -sign
// -text` writes them (PKCS7_sign with PKCS7_TEXT | PKCS7_DETACHED,
// SMIME_write_PKCS7): what Fast DDS's builtin Access-Permissions plugin
// verifies against the permissions CA.
//
// Everything here throws SecurityError with a message that names the file and
// the reason.
#include <chrono>
#include <map>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace qcar::security {

class SecurityError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class Role { Plant, Controller, Road, Recorder, Replay, Latency };
Role role_from_string(const std::string& s);  ///< throws SecurityError listing the roles
std::string to_string(Role r);

/// What a role may publish and subscribe. A hardware bridge takes the plant's role.
struct RoleRules {
  std::vector<std::string> publish, subscribe;
};
RoleRules role_rules(Role r);

/// A validity window relative to now, in seconds (negative: in the past).
struct Validity {
  long long from_s = -3600;  ///< one hour back: clocks of the rig's computers differ a little
  long long to_s = 0;        ///< 0: from_s + the command's default (CA 10 years, identity 1 year)
};

struct InitOptions {
  Validity validity{};  ///< to_s 0: 10 years
  bool force = false;   ///< overwrite an existing keystore
};
/// Creates DIR (identity CA, permissions CA, signed governance). Refuses an
/// existing keystore unless force.
void init_keystore(const std::string& dir, const InitOptions& o = {});

struct AddOptions {
  Validity validity{};  ///< to_s 0: 1 year (not past the CAs' end)
  bool force = false;   ///< replace an existing identity of that name
};
/// Creates DIR/identities/NAME: key, certificate signed by the identity CA,
/// permissions for `role` signed by the permissions CA.
void add_identity(const std::string& dir, const std::string& name, Role role, const AddOptions& o = {});

/// Signs `content` as `openssl smime -sign -text` (detached, text mode) with
/// the certificate and key in PEM files; returns the S/MIME document.
std::string smime_sign(const std::string& content, const std::string& cert_pem_file, const std::string& key_pem_file);

struct IdentityInfo {
  std::string name, role, subject, issuer;
  std::string not_before, not_after;  ///< ISO 8601 UTC
  bool expired = false;
};
struct KeystoreInfo {
  std::string dir;
  std::string identity_ca_subject, permissions_ca_subject, ca_not_after;
  std::vector<IdentityInfo> identities;
};
KeystoreInfo keystore_info(const std::string& dir);

/// The files one process uses, and the nine dds.sec.* participant properties.
struct IdentityFiles {
  std::string identity_ca, cert, key, permissions_ca, governance, permissions;
};
IdentityFiles identity_files(const std::string& dir, const std::string& name);
std::vector<std::pair<std::string, std::string>> participant_properties(const IdentityFiles& f);

/// Pre-flight check of one process's identity, the way Fast DDS will check it
/// but with a message naming the file and the reason: every file exists and
/// parses; the certificate is signed by the identity CA and within its
/// validity; the key matches the certificate; governance and permissions are
/// signed by the permissions CA and unchanged since; the grant's subject is
/// the certificate's and its validity includes now. Throws SecurityError.
/// Returns the identity's role (from its role file; "" if absent).
std::string verify_identity(const IdentityFiles& f);

/// governance.xml's text (domains 0-232).
std::string governance_xml();
/// permissions.xml's text for subject `subject` ("CN=NAME").
std::string permissions_xml(const std::string& grant_name, const std::string& subject, Role role,
                            const std::string& not_before_iso, const std::string& not_after_iso);

}  // namespace qcar::security
