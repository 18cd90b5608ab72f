#pragma once
// Who may do what (issue 25). Viewers need nothing: they watch a session and pick their own
// avatar in the page. The operator is the source of the music and the session's settings
// (audio input, export of the dance, the session list, making sessions); its right is a
// secret the server makes at start, shown as a URL and a QR code, and passed as a bearer
// token, as ?token= once (the server answers with an HttpOnly cookie and sends the page on
// without it) or as that cookie. The kiosk's own page, a loopback peer asking for a loopback
// host, is the operator without typing (AccessOptions::local_operator).
//
// Browsers are kept honest twice: a request whose Host is not a name this server serves is
// refused (a DNS-rebinding page resolves its own name to this machine; an IP literal cannot
// be rebound), and a WebSocket upgrade from a page of another origin is refused (any page open
// in the kiosk's browser could otherwise push audio to it). Private to the server.
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace dancecraft::server {

struct AccessOptions {
  std::string operator_token;  // "": a new random one at start
  bool local_operator = true;  // see above; off behind a reverse proxy on this machine
  std::vector<std::string>
      hosts;  // names served besides localhost, IP literals and this machine's names
  std::vector<std::string> origins;  // origins allowed to open sockets besides the server's own
};

inline constexpr std::string_view kOperatorCookie = "dancecraft_operator";

// 32 hex digits from the system's CSPRNG.
std::string make_operator_token();
// In constant time, so the comparison's duration tells nothing about the token.
bool same_secret(std::string_view given, std::string_view token);
// "Bearer XYZ" -> "XYZ"; "" otherwise.
std::string_view bearer_token(std::string_view authorization);
// The value of cookie `name` in a Cookie header ("" if absent).
std::string_view cookie_value(std::string_view cookie_header, std::string_view name);

// A Host header or URL authority split into a lowercase host (IPv6 without brackets) and a
// port (0 when absent); nullopt when it does not parse.
struct Authority {
  std::string host;
  unsigned port = 0;
};
std::optional<Authority> parse_authority(std::string_view authority);
// "scheme://authority" of an Origin header or URL; nullopt when it is not http(s)/ws(s).
struct Origin {
  std::string scheme;
  Authority authority;
};
std::optional<Origin> parse_origin(std::string_view origin);
bool is_ip_literal(std::string_view host);
bool is_loopback_host(std::string_view host);  // localhost, *.localhost, 127/8, ::1

class Access {
 public:
  // `bound`: the listening address; `port`: the listening port; `tls`: whether https is served.
  Access(AccessOptions options, std::string bound, unsigned port);
  const std::string& token() const { return options_.operator_token; }
  bool local_operator() const { return options_.local_operator; }
  // Whether `host_header` names this server: an IP literal, a loopback name, this machine's
  // host name (with or without .local) or a configured name.
  bool host_allowed(std::string_view host_header) const;
  // Whether a WebSocket upgrade with this Origin may go on: no Origin (not a browser), the
  // page's own origin (same authority as the Host it asked for), a configured origin, or one
  // of `also` (e.g. the gathering's other edges, for viewers failing over).
  bool origin_allowed(std::string_view origin, std::string_view host_header,
                      const std::vector<std::string>& also = {}) const;
  // The operator's right from the request's credentials (any one is enough).
  bool is_operator(std::string_view authorization, std::string_view cookie,
                   std::string_view query_token, bool loopback_peer,
                   std::string_view host_header) const;

 private:
  AccessOptions options_;
  std::vector<std::string> names_;  // lowercase host names served
};

}  // namespace dancecraft::server
