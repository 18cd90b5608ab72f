#include "dancecraft/server/avatar_fetch.hpp"

#include <arpa/inet.h>
#include <curl/curl.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
#include <memory>
#include <mutex>

#include "dancecraft/core/error.hpp"
#include "dancecraft/motion/gltf.hpp"

namespace dancecraft::server {

namespace {

bool forbidden_v4(std::uint32_t a) {  // host order
  const auto in = [a](std::uint32_t net, int bits) { return (a >> (32 - bits)) == (net >> (32 - bits)); };
  return in(0x00000000, 8) ||   // "this network"
         in(0x0A000000, 8) ||   // 10/8
         in(0x64400000, 10) ||  // 100.64/10 CGNAT
         in(0x7F000000, 8) ||   // loopback
         in(0xA9FE0000, 16) ||  // link-local, cloud metadata
         in(0xAC100000, 12) ||  // 172.16/12
         in(0xC0000000, 24) ||  // 192.0.0/24 IETF
         in(0xC0A80000, 16) ||  // 192.168/16
         in(0xC6120000, 15) ||  // 198.18/15 benchmarking
         in(0xE0000000, 4) ||   // multicast
         in(0xF0000000, 4);     // reserved, broadcast
}

bool forbidden_v6(const std::uint8_t* b) {
  static constexpr std::array<std::uint8_t, 16> kZero{};
  static constexpr std::array<std::uint8_t, 16> kLoop{0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1};
  if (std::memcmp(b, kZero.data(), 16) == 0 || std::memcmp(b, kLoop.data(), 16) == 0) return true;
  // IPv4-mapped (::ffff:a.b.c.d) and IPv4-compatible: judge the IPv4 address.
  const bool mapped = std::all_of(b, b + 10, [](std::uint8_t x) { return x == 0; }) && b[10] == 0xff && b[11] == 0xff;
  const bool compat = std::all_of(b, b + 12, [](std::uint8_t x) { return x == 0; });
  if (mapped || compat) return forbidden_v4(static_cast<std::uint32_t>(b[12]) << 24 | b[13] << 16 | b[14] << 8 | b[15]);
  if ((b[0] & 0xfe) == 0xfc) return true;                 // fc00::/7 unique local (fd00:ec2::254 too)
  if (b[0] == 0xfe && (b[1] & 0xc0) == 0x80) return true;  // fe80::/10 link-local
  if (b[0] == 0xff) return true;                           // multicast
  if (b[0] == 0x20 && b[1] == 0x01 && b[2] == 0x0d && b[3] == 0xb8) return true;  // documentation
  if (b[0] == 0x00 && b[1] == 0x64 && b[2] == 0xff && b[3] == 0x9b) return true;  // NAT64 to v4
  return false;
}

std::string numeric(const sockaddr* a) {
  char buf[INET6_ADDRSTRLEN] = {};
  if (a->sa_family == AF_INET) inet_ntop(AF_INET, &reinterpret_cast<const sockaddr_in*>(a)->sin_addr, buf, sizeof buf);
  if (a->sa_family == AF_INET6) inet_ntop(AF_INET6, &reinterpret_cast<const sockaddr_in6*>(a)->sin6_addr, buf, sizeof buf);
  return buf;
}

struct Transfer {
  const FetchPolicy* policy;
  std::string body;
  std::string refused;  // why a connection was refused
  bool too_large = false;
};

curl_socket_t open_socket(void* clientp, curlsocktype, curl_sockaddr* addr) {
  auto* t = static_cast<Transfer*>(clientp);
  const sockaddr* sa = &addr->addr;
  const std::string ip = numeric(sa);
  const auto& allow = t->policy->allow_addresses;
  if ((sa->sa_family != AF_INET && sa->sa_family != AF_INET6) ||
      (is_forbidden_address(sa) && std::find(allow.begin(), allow.end(), ip) == allow.end())) {
    t->refused = "refused to connect to " + (ip.empty() ? std::string("a non-IP address") : ip) +
                 " (loopback, private, link-local or reserved; the allow-list does not name it)";
    return CURL_SOCKET_BAD;
  }
  return socket(addr->family, addr->socktype, addr->protocol);
}

std::size_t on_data(char* data, std::size_t size, std::size_t n, void* userp) {
  auto* t = static_cast<Transfer*>(userp);
  const std::size_t bytes = size * n;
  if (t->body.size() + bytes > t->policy->max_bytes) {
    t->too_large = true;
    return 0;  // aborts the transfer
  }
  t->body.append(data, bytes);
  return bytes;
}

void global_init() {
  static std::once_flag once;
  std::call_once(once, [] { curl_global_init(CURL_GLOBAL_DEFAULT); });
}

}  // namespace

bool is_forbidden_address(const sockaddr* a) {
  if (a->sa_family == AF_INET)
    return forbidden_v4(ntohl(reinterpret_cast<const sockaddr_in*>(a)->sin_addr.s_addr));
  if (a->sa_family == AF_INET6)
    return forbidden_v6(reinterpret_cast<const sockaddr_in6*>(a)->sin6_addr.s6_addr);
  return true;
}

bool is_forbidden_address(std::string_view text) {
  const std::string s(text);
  sockaddr_in v4{};
  sockaddr_in6 v6{};
  if (inet_pton(AF_INET, s.c_str(), &v4.sin_addr) == 1) {
    v4.sin_family = AF_INET;
    return is_forbidden_address(reinterpret_cast<const sockaddr*>(&v4));
  }
  if (inet_pton(AF_INET6, s.c_str(), &v6.sin6_addr) == 1) {
    v6.sin6_family = AF_INET6;
    return is_forbidden_address(reinterpret_cast<const sockaddr*>(&v6));
  }
  return false;
}

void check_avatar(std::string_view b, std::string_view source) {
  check_glb(b, source);
  motion::GltfImportOptions o;
  o.load_animations = false;  // a rig is all the server needs to know it can dance
  const motion::GltfRig rig = motion::parse_glb(std::as_bytes(std::span(b.data(), b.size())), source, o);
  if (rig.humanoid.empty() && rig.skeleton.size() < kMinAvatarJoints)
    fail(source, "no character rig to dance: " + std::to_string(rig.skeleton.size()) + " joints (at least " +
                     std::to_string(kMinAvatarJoints) + ", or a VRM humanoid)");
}

void check_glb(std::string_view b, std::string_view source) {
  if (b.size() < 20 || b.substr(0, 4) != "glTF") fail(source, "not a glTF binary (GLB/VRM): no 'glTF' magic");
  std::uint32_t version, length;
  std::memcpy(&version, b.data() + 4, 4);
  std::memcpy(&length, b.data() + 8, 4);
  if (version != 2) fail(source, "glTF binary version " + std::to_string(version) + " (only 2 is read)");
  if (length != b.size())
    fail(source, "glTF binary declares " + std::to_string(length) + " bytes but holds " + std::to_string(b.size()));
}

std::string fetch_avatar(const std::string& url, const FetchPolicy& policy) {
  global_init();
  const std::string shown = url.substr(0, 300);
  if (url.rfind("http://", 0) != 0 && url.rfind("https://", 0) != 0) fail(shown, "only http and https URLs are fetched");
  std::unique_ptr<CURL, decltype(&curl_easy_cleanup)> h(curl_easy_init(), curl_easy_cleanup);
  if (!h) fail(shown, "cannot start a transfer");
  Transfer t{&policy, {}, {}, false};
  char error[CURL_ERROR_SIZE] = {};
  CURL* c = h.get();
  curl_easy_setopt(c, CURLOPT_URL, url.c_str());
  curl_easy_setopt(c, CURLOPT_PROTOCOLS_STR, "http,https");
  curl_easy_setopt(c, CURLOPT_REDIR_PROTOCOLS_STR, "http,https");
  curl_easy_setopt(c, CURLOPT_FOLLOWLOCATION, 1L);
  curl_easy_setopt(c, CURLOPT_MAXREDIRS, policy.max_redirects);
  curl_easy_setopt(c, CURLOPT_OPENSOCKETFUNCTION, open_socket);
  curl_easy_setopt(c, CURLOPT_OPENSOCKETDATA, &t);
  curl_easy_setopt(c, CURLOPT_WRITEFUNCTION, on_data);
  curl_easy_setopt(c, CURLOPT_WRITEDATA, &t);
  curl_easy_setopt(c, CURLOPT_MAXFILESIZE_LARGE, static_cast<curl_off_t>(policy.max_bytes));
  curl_easy_setopt(c, CURLOPT_CONNECTTIMEOUT_MS, policy.connect_timeout_ms);
  curl_easy_setopt(c, CURLOPT_TIMEOUT_MS, policy.total_timeout_ms);
  curl_easy_setopt(c, CURLOPT_NOSIGNAL, 1L);
  curl_easy_setopt(c, CURLOPT_FAILONERROR, 1L);
  curl_easy_setopt(c, CURLOPT_USERAGENT, "dancecraft-avatar-fetch");
  curl_easy_setopt(c, CURLOPT_ERRORBUFFER, error);
  const CURLcode rc = curl_easy_perform(c);
  if (!t.refused.empty()) fail(shown, t.refused);
  if (t.too_large || rc == CURLE_FILESIZE_EXCEEDED)
    fail(shown, "larger than the " + std::to_string(policy.max_bytes >> 20) + " MiB an avatar may be");
  if (rc != CURLE_OK) fail(shown, std::string(error[0] ? error : curl_easy_strerror(rc)));
  check_avatar(t.body, shown);
  return std::move(t.body);
}

}  // namespace dancecraft::server
