#include "serve_access.hpp"

#include <arpa/inet.h>
#include <ifaddrs.h>
#include <net/if.h>
#include <netinet/in.h>
#include <qrencode.h>

#include <cstdlib>
#include <memory>

namespace dancecraft::cli {

void add_access_options(CLI::App& cmd, AccessCli& o) {
  cmd.add_option("--operator-token", o.operator_token,
                 "The operator's secret (16+ characters; default: $DANCECRAFT_OPERATOR_TOKEN, else "
                 "a new random one printed at start)");
  cmd.add_flag("--no-local-operator", o.no_local_operator,
               "The kiosk's own loopback page is not the operator without the token (use behind a "
               "reverse proxy on this machine)");
  cmd.add_option("--allow-host", o.hosts,
                 "A host name this server is reached by (besides IP addresses, localhost and this "
                 "machine's name)");
  cmd.add_option("--allow-origin", o.origins,
                 "An origin (https://site) whose pages may open this server's sockets");
  cmd.add_option("--tls-cert", o.tls_cert,
                 "PEM certificate chain: the port also speaks https and wss")
      ->check(CLI::ExistingFile);
  cmd.add_option("--tls-key", o.tls_key, "PEM private key of --tls-cert")->check(CLI::ExistingFile);
}

void apply_access_options(const AccessCli& o, server::ServerOptions& so) {
  so.operator_token = o.operator_token;
  if (so.operator_token.empty())
    if (const char* env = std::getenv("DANCECRAFT_OPERATOR_TOKEN")) so.operator_token = env;
  so.local_operator = !o.no_local_operator;
  so.allowed_hosts = o.hosts;
  so.allowed_origins = o.origins;
  so.tls_cert = o.tls_cert;
  so.tls_key = o.tls_key;
}

namespace {

// The first non-loopback IPv4 address of an interface that is up: what a phone on the same
// network types (or scans).
std::string lan_address() {
  ifaddrs* list = nullptr;
  if (getifaddrs(&list) != 0) return "";
  std::string out;
  for (ifaddrs* i = list; i != nullptr && out.empty(); i = i->ifa_next) {
    if (i->ifa_addr == nullptr || i->ifa_addr->sa_family != AF_INET ||
        (i->ifa_flags & IFF_UP) == 0 || (i->ifa_flags & IFF_LOOPBACK) != 0)
      continue;
    char text[INET_ADDRSTRLEN] = {};
    const auto* a = reinterpret_cast<const sockaddr_in*>(i->ifa_addr);
    if (inet_ntop(AF_INET, &a->sin_addr, text, sizeof text)) out = text;
  }
  freeifaddrs(list);
  return out;
}

}  // namespace

std::string operator_link(const server::Server& srv, const std::string& address) {
  std::string host = address;
  if (address == "0.0.0.0" || address == "::") {
    const std::string lan = lan_address();
    host = lan.empty() ? "localhost" : lan;
  }
  if (host.find(':') != std::string::npos) host = "[" + host + "]";
  return std::string(srv.tls() ? "https" : "http") + "://" + host + ":" +
         std::to_string(srv.port()) + "/?token=" + srv.operator_token();
}

std::string terminal_qr(const std::string& text) {
  const std::unique_ptr<QRcode, void (*)(QRcode*)> qr(
      QRcode_encodeString(text.c_str(), 0, QR_ECLEVEL_L, QR_MODE_8, 1), QRcode_free);
  if (!qr) return "";
  const int w = qr->width, quiet = 2;
  // Dark modules print as spaces on a light block background would need colours; instead the
  // light modules are the blocks, which reads on the usual dark terminal.
  const auto dark = [&](int x, int y) {
    if (x < 0 || y < 0 || x >= w || y >= w) return false;
    return (qr->data[y * w + x] & 1) != 0;
  };
  std::string out;
  for (int y = -quiet; y < w + quiet; y += 2) {
    for (int x = -quiet; x < w + quiet; ++x) {
      const bool top = !dark(x, y), bottom = !dark(x, y + 1);
      out += top && bottom ? "\u2588" : top ? "\u2580" : bottom ? "\u2584" : " ";
    }
    out += "\n";
  }
  return out;
}

}  // namespace dancecraft::cli
