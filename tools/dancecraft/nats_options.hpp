#pragma once
// `serve --nats URL` and the options that secure it on an open network (issue 25):
// credentials and TLS for the NATS link of a conductor or an edge (server::NatsOptions).
#include <CLI/CLI.hpp>
#include <string>

#include "dancecraft/server/nats_link.hpp"

namespace dancecraft::cli {

// Registers --nats (into `url`) and the --nats-* options (into `security`) on `cmd`. Secrets
// are best given through the environment, where `ps` does not show them:
// DANCECRAFT_NATS_PASSWORD (the password of --nats-user) and DANCECRAFT_NATS_TOKEN.
void add_nats_options(CLI::App& cmd, std::string& url, server::NatsOptions& security);

// What a NatsLink is built from: `security` with its URL, and the environment's secrets where
// the options leave them out: DANCECRAFT_NATS_PASSWORD with --nats-user and no
// --nats-password; DANCECRAFT_NATS_TOKEN with no --nats-token and no other credentials.
server::NatsOptions nats_options(const std::string& url, server::NatsOptions security);

}  // namespace dancecraft::cli
