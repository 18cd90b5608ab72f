#pragma once
// `serve`'s options for an open network (issue 25): the operator's token, the names and
// origins served, TLS, and how the operator's link is shown at start (a URL and a QR code a
// phone can scan to become the operator: "play music from your phone").
#include <CLI/CLI.hpp>
#include <string>
#include <vector>

#include "dancecraft/server/server.hpp"

namespace dancecraft::cli {

struct AccessCli {
  std::string operator_token;  // --operator-token or $DANCECRAFT_OPERATOR_TOKEN; "": random
  bool no_local_operator = false;
  std::vector<std::string> hosts, origins;
  std::string tls_cert, tls_key;
};

void add_access_options(CLI::App& cmd, AccessCli& o);
// Copies the options into the server's (reading the token from the environment if unset).
void apply_access_options(const AccessCli& o, server::ServerOptions& so);
// The operator's link for a phone on this network: http(s)://<this machine's LAN
// address>:port/?token=...
std::string operator_link(const server::Server& srv, const std::string& address);
// The link as a QR code of Unicode half blocks (two modules a character), for a terminal.
std::string terminal_qr(const std::string& text);

}  // namespace dancecraft::cli
