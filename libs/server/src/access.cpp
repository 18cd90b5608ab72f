#include "access.hpp"

#include <openssl/crypto.h>
#include <openssl/rand.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>

#include "dancecraft/core/error.hpp"

namespace dancecraft::server {

namespace {

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

bool valid_host_char(char c) {
  return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '.' || c == '_';
}

bool is_ipv4(std::string_view h) {
  int parts = 0;
  std::size_t start = 0;
  while (start <= h.size()) {
    const std::size_t end = std::min(h.find('.', start), h.size());
    const std::string_view p = h.substr(start, end - start);
    if (p.empty() || p.size() > 3 ||
        !std::all_of(p.begin(), p.end(), [](char c) { return c >= '0' && c <= '9'; }))
      return false;
    if (std::stoi(std::string(p)) > 255) return false;
    ++parts;
    start = end + 1;
  }
  return parts == 4;
}

bool is_ipv6(std::string_view h) {
  if (h.size() < 2 || h.size() > 45 || h.find(':') == std::string_view::npos) return false;
  return std::all_of(h.begin(), h.end(), [](char c) {
    return std::isxdigit(static_cast<unsigned char>(c)) || c == ':' || c == '.';
  });
}

}  // namespace

std::string make_operator_token() {
  std::array<unsigned char, 16> bytes{};
  if (RAND_bytes(bytes.data(), static_cast<int>(bytes.size())) != 1)
    fail("operator token", "the system's random source failed");
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out;
  for (const unsigned char b : bytes) {
    out += kHex[b >> 4];
    out += kHex[b & 15];
  }
  return out;
}

bool same_secret(std::string_view given, std::string_view token) {
  if (token.empty() || given.size() != token.size()) return false;
  return CRYPTO_memcmp(given.data(), token.data(), token.size()) == 0;
}

std::string_view bearer_token(std::string_view a) {
  constexpr std::string_view kScheme = "Bearer ";
  if (a.size() <= kScheme.size()) return {};
  for (std::size_t i = 0; i < kScheme.size(); ++i)
    if (std::tolower(static_cast<unsigned char>(a[i])) !=
        std::tolower(static_cast<unsigned char>(kScheme[i])))
      return {};
  a.remove_prefix(kScheme.size());
  while (!a.empty() && a.front() == ' ') a.remove_prefix(1);
  while (!a.empty() && a.back() == ' ') a.remove_suffix(1);
  return a;
}

std::string_view cookie_value(std::string_view header, std::string_view name) {
  while (!header.empty()) {
    const std::size_t semi = header.find(';');
    std::string_view pair = header.substr(0, semi);
    header = semi == std::string_view::npos ? std::string_view{} : header.substr(semi + 1);
    while (!pair.empty() && pair.front() == ' ') pair.remove_prefix(1);
    const std::size_t eq = pair.find('=');
    if (eq != std::string_view::npos && pair.substr(0, eq) == name) return pair.substr(eq + 1);
  }
  return {};
}

std::optional<Authority> parse_authority(std::string_view a) {
  if (a.empty() || a.size() > 255) return std::nullopt;
  Authority out;
  std::string_view host = a, port;
  if (a.front() == '[') {
    const std::size_t close = a.find(']');
    if (close == std::string_view::npos) return std::nullopt;
    host = a.substr(1, close - 1);
    const std::string_view rest = a.substr(close + 1);
    if (!rest.empty()) {
      if (rest.front() != ':') return std::nullopt;
      port = rest.substr(1);
    }
    if (!is_ipv6(host)) return std::nullopt;
  } else {
    const std::size_t colon = a.rfind(':');
    if (colon != std::string_view::npos) {
      host = a.substr(0, colon);
      port = a.substr(colon + 1);
    }
    if (host.empty() || !std::all_of(host.begin(), host.end(), valid_host_char))
      return std::nullopt;
  }
  if (a.back() == ':') return std::nullopt;
  if (!port.empty()) {
    unsigned p = 0;
    const auto [end, ec] = std::from_chars(port.data(), port.data() + port.size(), p);
    if (ec != std::errc() || end != port.data() + port.size() || p == 0 || p > 65535)
      return std::nullopt;
    out.port = p;
  }
  out.host = lower(host);
  while (!out.host.empty() && out.host.back() == '.')
    out.host.pop_back();  // "localhost." is localhost
  if (out.host.empty()) return std::nullopt;
  return out;
}

std::optional<Origin> parse_origin(std::string_view o) {
  const std::size_t sep = o.find("://");
  if (sep == std::string_view::npos) return std::nullopt;
  Origin out;
  out.scheme = lower(o.substr(0, sep));
  if (out.scheme != "http" && out.scheme != "https" && out.scheme != "ws" && out.scheme != "wss")
    return std::nullopt;
  std::string_view rest = o.substr(sep + 3);
  if (const std::size_t slash = rest.find('/'); slash != std::string_view::npos) {
    if (rest.substr(slash) != "/") return std::nullopt;  // an origin has no path
    rest = rest.substr(0, slash);
  }
  const auto a = parse_authority(rest);
  if (!a) return std::nullopt;
  out.authority = *a;
  if (out.authority.port == 0)
    out.authority.port = (out.scheme == "https" || out.scheme == "wss") ? 443 : 80;
  return out;
}

bool is_ip_literal(std::string_view h) { return is_ipv4(h) || is_ipv6(h); }

bool is_loopback_host(std::string_view h) {
  const std::string s = lower(h);
  if (s == "localhost" || (s.size() > 10 && s.ends_with(".localhost"))) return true;
  if (s == "::1" || s == "0:0:0:0:0:0:0:1") return true;
  return is_ipv4(s) && s.rfind("127.", 0) == 0;
}

Access::Access(AccessOptions options, std::string bound, unsigned /*port*/)
    : options_(std::move(options)) {
  if (options_.operator_token.empty()) options_.operator_token = make_operator_token();
  if (options_.operator_token.size() < 16) fail("operator token", "at least 16 characters");
  char name[256] = {};
  if (gethostname(name, sizeof name - 1) == 0 && name[0] != '\0') {
    names_.push_back(lower(name));
    names_.push_back(lower(name) + ".local");
  }
  names_.push_back(lower(bound));
  for (const std::string& h : options_.hosts)
    if (const auto a = parse_authority(h)) names_.push_back(a->host);
}

bool Access::host_allowed(std::string_view host_header) const {
  const auto a = parse_authority(host_header);
  if (!a) return false;
  if (is_ip_literal(a->host) || is_loopback_host(a->host)) return true;
  return std::find(names_.begin(), names_.end(), a->host) != names_.end();
}

bool Access::origin_allowed(std::string_view origin, std::string_view host_header,
                            const std::vector<std::string>& also) const {
  if (origin.empty()) return true;  // not a browser: the socket's other checks still apply
  const auto o = parse_origin(origin);
  if (!o) return false;  // "null" (a sandboxed page, a file://) included
  const auto same = [&](std::string_view allowed) {
    const auto a = parse_origin(allowed);
    return a && a->authority.host == o->authority.host && a->authority.port == o->authority.port &&
           ((a->scheme == "https" || a->scheme == "wss") ==
            (o->scheme == "https" || o->scheme == "wss"));
  };
  if (const auto h = parse_authority(host_header)) {
    // The page's own origin: same host and port as the Host it asked for (the port of an
    // origin without one is the scheme's default, as for the Host).
    const unsigned host_port = h->port != 0 ? h->port : o->authority.port;
    if (h->host == o->authority.host && host_port == o->authority.port) return true;
  }
  return std::any_of(options_.origins.begin(), options_.origins.end(), same) ||
         std::any_of(also.begin(), also.end(), same);
}

bool Access::is_operator(std::string_view authorization, std::string_view cookie,
                         std::string_view query_token, bool loopback_peer,
                         std::string_view host_header) const {
  if (same_secret(bearer_token(authorization), options_.operator_token)) return true;
  if (same_secret(cookie_value(cookie, kOperatorCookie), options_.operator_token)) return true;
  if (same_secret(query_token, options_.operator_token)) return true;
  if (options_.local_operator && loopback_peer) {
    const auto a = parse_authority(host_header);
    return a && is_loopback_host(a->host);
  }
  return false;
}

}  // namespace dancecraft::server
