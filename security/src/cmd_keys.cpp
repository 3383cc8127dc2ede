// qcar keys init DIR | add DIR NAME --role ROLE | info DIR
#include <cstdio>
#include <memory>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "qcar/security/cli.h"
#include "qcar/security/keystore.h"

namespace qcar::security {

namespace {

struct KeysOptions {
  std::string dir, name, role;
  double days = 0;
  bool force = false, json = false;
};

template <class F>
void guarded(F&& f) {
  try {
    f();
  } catch (const SecurityError& e) {
    throw CLI::ValidationError("qcar keys", e.what());
  }
}

}  // namespace

void add_keys_command(CLI::App& app) {
  auto o = std::make_shared<KeysOptions>();
  auto* keys = app.add_subcommand("keys", "DDS Security keystore: CAs, identities, signed governance and permissions");
  keys->require_subcommand(1);

  auto* init = keys->add_subcommand("init", "Create a keystore: identity CA, permissions CA (ECDSA P-256), signed governance");
  init->add_option("DIR", o->dir, "Keystore directory")->required();
  init->add_option("--days", o->days, "CA validity [days] (default 3650)")->check(CLI::PositiveNumber);
  init->add_flag("--force", o->force, "Replace an existing keystore (every identity must then be added again)");
  init->callback([o] {
    guarded([&] {
      InitOptions io;
      io.force = o->force;
      if (o->days > 0) io.validity.to_s = static_cast<long long>(o->days * 86400);
      init_keystore(o->dir, io);
      std::printf("qcar keys: keystore %s: identity CA, permissions CA, governance.p7s\n", o->dir.c_str());
    });
  });

  auto* add = keys->add_subcommand("add", "Add a process identity: key, certificate, signed permissions of its role");
  add->add_option("DIR", o->dir, "Keystore directory")->required();
  add->add_option("NAME", o->name, "Identity name (the certificate's CN; `qcar run` uses road, plant, "
                                   "controller-1.., recorder)")
      ->required();
  add->add_option("--role", o->role, "plant | controller | road | recorder | replay | latency (a bridge: plant)")
      ->required()
      ->check(CLI::IsMember({"plant", "controller", "road", "recorder", "replay", "latency"}));
  add->add_option("--days", o->days, "Certificate validity [days] (default 365, never past the CA's)")
      ->check(CLI::PositiveNumber);
  add->add_flag("--force", o->force, "Replace an identity of that name");
  add->callback([o] {
    guarded([&] {
      AddOptions ao;
      ao.force = o->force;
      if (o->days > 0) ao.validity.to_s = static_cast<long long>(o->days * 86400);
      add_identity(o->dir, o->name, role_from_string(o->role), ao);
      std::printf("qcar keys: identity %s (role %s) in %s\n", o->name.c_str(), o->role.c_str(), o->dir.c_str());
    });
  });

  auto* info = keys->add_subcommand("info", "List the keystore's identities, roles and expiry");
  info->add_option("DIR", o->dir, "Keystore directory")->required();
  info->add_flag("--json", o->json, "JSON on stdout");
  info->callback([o] {
    guarded([&] {
      const KeystoreInfo k = keystore_info(o->dir);
      if (o->json) {
        nlohmann::json j;
        j["dir"] = k.dir;
        j["identity_ca"] = k.identity_ca_subject;
        j["permissions_ca"] = k.permissions_ca_subject;
        j["ca_not_after"] = k.ca_not_after;
        j["identities"] = nlohmann::json::array();
        for (const auto& i : k.identities)
          j["identities"].push_back({{"name", i.name}, {"role", i.role}, {"subject", i.subject}, {"issuer", i.issuer},
                                     {"not_before", i.not_before}, {"not_after", i.not_after}, {"expired", i.expired}});
        std::printf("%s\n", j.dump(2).c_str());
        return;
      }
      std::printf("keystore %s\n  identity CA    %s (until %s UTC)\n  permissions CA %s\n", k.dir.c_str(),
                  k.identity_ca_subject.c_str(), k.ca_not_after.c_str(), k.permissions_ca_subject.c_str());
      std::printf("  %-16s %-11s %-20s %s\n", "identity", "role", "expires (UTC)", "");
      for (const auto& i : k.identities)
        std::printf("  %-16s %-11s %-20s %s\n", i.name.c_str(), i.role.c_str(), i.not_after.c_str(),
                    i.expired ? "EXPIRED" : "");
    });
  });
}

}  // namespace qcar::security
