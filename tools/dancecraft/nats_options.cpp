#include "nats_options.hpp"

#include <cstdlib>

namespace dancecraft::cli {

void add_nats_options(CLI::App& cmd, std::string& url, server::NatsOptions& s) {
  auto* nats = cmd.add_option(
      "--nats", url,
      "NATS server URL (nats://host:4222, tls://host:4222; user:password@ or token@ allowed): "
      "publish every session's frames there, or with --edge read them");
  cmd.add_option("--nats-user", s.user,
                 "NATS user name; its password from DANCECRAFT_NATS_PASSWORD (or --nats-password)")
      ->needs(nats);
  cmd.add_option(
         "--nats-password", s.password,
         "NATS password of --nats-user; better DANCECRAFT_NATS_PASSWORD, which `ps` does not show")
      ->needs(nats);
  cmd.add_option("--nats-token", s.token,
                 "NATS token; better DANCECRAFT_NATS_TOKEN (read when no other credentials are "
                 "given), which `ps` "
                 "does not show")
      ->needs(nats);
  cmd.add_option("--nats-nkey", s.nkey_file,
                 "NATS NKey file: the user seed (SU...) and its public key (U...), as `nk -gen "
                 "user -pubout` prints "
                 "them")
      ->check(CLI::ExistingFile)
      ->needs(nats);
  cmd.add_option("--nats-creds", s.creds_file,
                 "NATS credentials file (user JWT and NKey seed, as nsc writes it)")
      ->check(CLI::ExistingFile)
      ->needs(nats);
  cmd.add_flag("--nats-tls", s.tls,
               "Require TLS to NATS (also implied by tls:// and by --nats-ca/--nats-cert)")
      ->needs(nats);
  cmd.add_option("--nats-ca", s.ca_file,
                 "PEM file of the CAs that NATS' certificate must chain to (default: the system's)")
      ->check(CLI::ExistingFile)
      ->needs(nats);
  cmd.add_option("--nats-cert", s.cert_file,
                 "PEM client certificate, for a NATS server that verifies its clients")
      ->check(CLI::ExistingFile)
      ->needs(nats);
  cmd.add_option("--nats-key", s.key_file, "PEM private key of --nats-cert")
      ->check(CLI::ExistingFile)
      ->needs(nats);
}

server::NatsOptions nats_options(const std::string& url, server::NatsOptions s) {
  s.url = url;
  // The environment's secrets only where they belong, so that one set for every run does not
  // clash with credentials given another way (the URL's, an NKey, a creds file).
  if (!s.user.empty() && s.password.empty())
    if (const char* p = std::getenv("DANCECRAFT_NATS_PASSWORD")) s.password = p;
  const bool other_credentials = !s.user.empty() || !s.nkey_file.empty() || !s.creds_file.empty() ||
                                 server::redact_nats_url(url) != url;
  if (s.token.empty() && !other_credentials)
    if (const char* t = std::getenv("DANCECRAFT_NATS_TOKEN")) s.token = t;
  return s;
}

}  // namespace dancecraft::cli
