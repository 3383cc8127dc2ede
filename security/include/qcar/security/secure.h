#pragma once
// Secured participants for qcar's executables: `--secure DIR --identity NAME`.
//
// A main adds the two options (add_secure_options) and, after parsing, calls
// enable_security(): with a keystore given it checks the identity before any
// participant exists (verify_identity: the file and the reason on failure),
// then every qcar::idl::Participant the process creates carries the nine
// dds.sec.* properties naming this identity's files, and a listener that logs
// each remote participant whose authentication failed (on stderr, with its
// GUID) and counts them.
#include <atomic>

#include "qcar/security/keystore.h"
#include <cstdint>
#include <vector>
#include <string>

namespace CLI {
class App;
}

namespace qcar::security {

struct SecureOptions {
  std::string keystore;  ///< --secure DIR ("" = unsecured)
  std::string identity;  ///< --identity NAME ("" = the default identity, the process's role)
};

/// Adds --secure DIR and --identity NAME to `app`.
void add_secure_options(CLI::App& app, SecureOptions& o);

/// No-op without a keystore. Otherwise verifies the identity (NAME, or
/// `default_identity`) and installs its participant properties; prints
/// "<program>: secured: identity NAME (role R) from DIR" on stderr. Throws
/// SecurityError naming the file and the reason.
void enable_security(const SecureOptions& o, const std::string& default_identity, const std::string& program);

/// Remote participants refused so far (failed authentication), and those
/// authenticated, as seen by this process's participants.
std::uint64_t refused_participants();
std::uint64_t authorized_participants();

/// For a launcher (`qcar run`): appends `--secure keystore --identity NAME`
/// to a child's arguments, NAME being the child's role name in the run (road,
/// plant, controller-1, controller-2, .., recorder), after the same
/// pre-flight check the child will make (SecurityError naming the file and
/// the reason; for a missing identity, the `qcar keys add` line that creates
/// it). No-op when keystore is "".
void secure_child(const std::string& keystore, const std::string& name, std::vector<std::string>& args);

}  // namespace qcar::security
