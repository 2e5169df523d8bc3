// File: tls_flags.h
//
// The command-line flags of TLS towards the server (client::ClientTls) and
// of the bearer token, shared by the motionprior CLI and
// motionprior-encode-file, which it runs, so both spell them alike; and the
// TLS flags back as arguments to pass on (the token travels in the
// environment instead: arguments are visible to every user in `ps`).
#ifndef MOTIONPRIOR_CLIENT_CLI_TLS_FLAGS_H_
#define MOTIONPRIOR_CLIENT_CLI_TLS_FLAGS_H_

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

#include "client/motionprior_client.h"

namespace motionprior::client {

inline void AddTlsFlags(CLI::App& app, ClientTls* tls) {
  app.add_flag("--tls", tls->enabled, "connect with TLS (the server runs with --tls-cert)");
  app.add_option("--ca", tls->ca_file, "with --tls: the CA that signed the server's certificate (PEM; default: the "
                                       "system's roots)");
  app.add_option("--cert", tls->cert_file, "with --tls: this client's certificate (PEM), for mutual TLS");
  app.add_option("--key", tls->key_file, "with --tls: this client's private key (PEM), for mutual TLS");
  app.add_option("--tls-server-name", tls->server_name,
                 "with --tls: the name the server's certificate must carry, when not the target's host");
}

inline constexpr char kTokenVariable[] = "MOTIONPRIOR_TOKEN";

inline void AddTokenFlag(CLI::App& app, std::string* token) {
  app.add_option("--token", *token,
                 "bearer token for a server started with --token-file (default $MOTIONPRIOR_TOKEN, which keeps it "
                 "out of the process list)")
      ->envname(kTokenVariable);
}

inline std::vector<std::string> TlsArguments(const ClientTls& tls) {
  std::vector<std::string> args;
  if (!tls.enabled) return args;
  args.push_back("--tls");
  for (const auto& [flag, value] : {std::pair<const char*, const std::string*>{"--ca", &tls.ca_file},
                                    {"--cert", &tls.cert_file},
                                    {"--key", &tls.key_file},
                                    {"--tls-server-name", &tls.server_name}}) {
    if (!value->empty()) args.insert(args.end(), {flag, *value});
  }
  return args;
}

}  // namespace motionprior::client

#endif  // MOTIONPRIOR_CLIENT_CLI_TLS_FLAGS_H_
