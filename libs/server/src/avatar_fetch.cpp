#include "dancecraft/server/avatar_fetch.hpp"

#include <arpa/inet.h>
#include <curl/curl.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <cstring>
#include <memory>
#include <mutex>
#include <span>
#include <utility>

#include "dancecraft/motion/gltf.hpp"

namespace dancecraft::server {

namespace {

// IPv4 special-purpose registry (RFC 6890 and its updates) plus multicast and class E: every
// block that is not globally reachable unicast, or that reaches something other than the
// host it names (anycast relays, AS112 sinks).
bool forbidden_v4(std::uint32_t a) {  // host order
  const auto in = [a](std::uint32_t net, int bits) {
    return (a >> (32 - bits)) == (net >> (32 - bits));
  };
  return in(0x00000000, 8) ||   // 0/8 "this network"
         in(0x0A000000, 8) ||   // 10/8 private
         in(0x64400000, 10) ||  // 100.64/10 CGNAT
         in(0x7F000000, 8) ||   // 127/8 loopback
         in(0xA9FE0000, 16) ||  // 169.254/16 link-local, cloud metadata
         in(0xAC100000, 12) ||  // 172.16/12 private
         in(0xC0000000, 24) ||  // 192.0.0/24 IETF protocol assignments
         in(0xC0000200, 24) ||  // 192.0.2/24 TEST-NET-1
         in(0xC01FC400, 24) ||  // 192.31.196/24 AS112
         in(0xC034C100, 24) ||  // 192.52.193/24 AMT
         in(0xC0586300, 24) ||  // 192.88.99/24 6to4 relay anycast
         in(0xC0A80000, 16) ||  // 192.168/16 private
         in(0xC0AF3000, 24) ||  // 192.175.48/24 AS112 direct delegation
         in(0xC6120000, 15) ||  // 198.18/15 benchmarking
         in(0xC6336400, 24) ||  // 198.51.100/24 TEST-NET-2
         in(0xCB007100, 24) ||  // 203.0.113/24 TEST-NET-3
         in(0xE0000000, 4) ||   // 224/4 multicast
         in(0xF0000000, 4);     // 240/4 reserved, 255.255.255.255 broadcast
}

std::uint32_t v4_at(const std::uint8_t* b) {
  return static_cast<std::uint32_t>(b[0]) << 24 | static_cast<std::uint32_t>(b[1]) << 16 |
         static_cast<std::uint32_t>(b[2]) << 8 | b[3];
}

bool zeros(const std::uint8_t* b, int n) {
  return std::all_of(b, b + n, [](std::uint8_t x) { return x == 0; });
}

// IPv6 special-purpose registry. Forms that carry an IPv4 address (mapped, compatible, SIIT,
// NAT64 well-known prefix, 6to4) are judged by that address: on an IPv6-only network behind
// NAT64 every IPv4 site is reached as 64:ff9b::a.b.c.d, and 64:ff9b::7f00:1 is loopback.
bool forbidden_v6(const std::uint8_t* b) {
  const bool mapped = zeros(b, 10) && b[10] == 0xff && b[11] == 0xff;  // ::ffff:0:0/96
  const bool compatible = zeros(b, 12);  // ::/96, deprecated; :: and ::1 land in 0/8
  const bool siit = zeros(b, 8) && b[8] == 0xff && b[9] == 0xff && zeros(b + 10, 2);
  const bool nat64 = b[0] == 0x00 && b[1] == 0x64 && b[2] == 0xff && b[3] == 0x9b &&
                     zeros(b + 4, 8);  // 64:ff9b::/96
  if (mapped || compatible || siit || nat64) return forbidden_v4(v4_at(b + 12));
  if (b[0] == 0x00 && b[1] == 0x64 && b[2] == 0xff && b[3] == 0x9b && b[4] == 0x00 && b[5] == 0x01)
    return true;  // 64:ff9b:1::/48 local-use NAT64: its translator is the operator's
  // Only 2000::/3 is global unicast; this covers 100::/64 discard, 5f00::/16 SRv6, fc00::/7
  // unique local (fd00:ec2::254 metadata too), fe80::/10 link-local, fec0::/10 site-local
  // and ff00::/8 multicast along with everything unassigned.
  if ((b[0] & 0xe0) != 0x20) return true;
  if (b[0] == 0x20 && b[1] == 0x01 && (b[2] & 0xfe) == 0x00)
    return true;  // 2001::/23 IETF protocol assignments, Teredo 2001::/32 among them
  if (b[0] == 0x20 && b[1] == 0x01 && b[2] == 0x0d && b[3] == 0xb8)
    return true;                                                           // 2001:db8::/32 docs
  if (b[0] == 0x20 && b[1] == 0x02) return forbidden_v4(v4_at(b + 2));     // 2002::/16 6to4
  if (b[0] == 0x3f && b[1] == 0xff && (b[2] & 0xf0) == 0x00) return true;  // 3fff::/20 docs
  return false;
}

std::string numeric(const sockaddr* a) {
  char buf[INET6_ADDRSTRLEN] = {};
  if (a->sa_family == AF_INET)
    inet_ntop(AF_INET, &reinterpret_cast<const sockaddr_in*>(a)->sin_addr, buf, sizeof buf);
  if (a->sa_family == AF_INET6)
    inet_ntop(AF_INET6, &reinterpret_cast<const sockaddr_in6*>(a)->sin6_addr, buf, sizeof buf);
  return buf;
}

unsigned short port_of(const sockaddr* a) {
  if (a->sa_family == AF_INET) return ntohs(reinterpret_cast<const sockaddr_in*>(a)->sin_port);
  if (a->sa_family == AF_INET6) return ntohs(reinterpret_cast<const sockaddr_in6*>(a)->sin6_port);
  return 0;
}

// The canonical text of a numeric address ("0:0::1" -> "::1"), or "" when it is not one.
std::string canonical(std::string_view text) {
  const std::string s(text);
  unsigned char raw[sizeof(in6_addr)] = {};
  char buf[INET6_ADDRSTRLEN] = {};
  if (inet_pton(AF_INET, s.c_str(), raw) == 1) return inet_ntop(AF_INET, raw, buf, sizeof buf);
  if (inet_pton(AF_INET6, s.c_str(), raw) == 1) return inet_ntop(AF_INET6, raw, buf, sizeof buf);
  return "";
}

struct Transfer {
  const FetchPolicy* policy;
  std::string body;
  std::string refused;  // why a connection was refused
  bool too_large = false;
};

// Called for every connection curl opens (each address of a name, each redirect), after DNS:
// the check sees the address really connected to, so a name that resolves to an internal
// address, or is rebound to one between two requests, is refused too.
curl_socket_t open_socket(void* clientp, curlsocktype, curl_sockaddr* addr) {
  auto* t = static_cast<Transfer*>(clientp);
  std::string why;
  if (!may_connect(&addr->addr, *t->policy, &why)) {
    t->refused = std::move(why);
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

// The URL as the log shows it: bounded, and with control characters replaced so that a
// visitor's URL cannot forge log lines.
std::string shown_url(const std::string& url) {
  std::string s = url.substr(0, 300);
  for (char& c : s)
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) c = '?';
  if (url.size() > s.size()) s += "...";
  return s;
}

[[noreturn]] void refuse(FetchFailure f, const std::string& url, const std::string& why) {
  throw FetchError(f, url + ": " + why);
}

using UrlHandle = std::unique_ptr<CURLU, decltype(&curl_url_cleanup)>;

std::string url_part(CURLU* u, CURLUPart part) {
  char* s = nullptr;
  if (curl_url_get(u, part, &s, 0) != CURLUE_OK || s == nullptr) return "";
  std::string out(s);
  curl_free(s);
  return out;
}

// The first URL must parse as http(s) with a host. (Redirects are held to http(s) by curl.)
void check_url(const std::string& url, const std::string& shown) {
  UrlHandle u(curl_url(), curl_url_cleanup);
  if (!u) refuse(FetchFailure::kUpstream, shown, "cannot start a transfer");
  if (const CURLUcode rc = curl_url_set(u.get(), CURLUPART_URL, url.c_str(), 0); rc != CURLUE_OK)
    refuse(FetchFailure::kBadUrl, shown,
           std::string("not a URL (") + curl_url_strerror(rc) +
               "); only http and https URLs "
               "are fetched");
  std::string scheme = url_part(u.get(), CURLUPART_SCHEME);
  std::transform(scheme.begin(), scheme.end(), scheme.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (scheme != "http" && scheme != "https")
    refuse(FetchFailure::kBadUrl, shown, "only http and https URLs are fetched");
  if (url_part(u.get(), CURLUPART_HOST).empty())
    refuse(FetchFailure::kBadUrl, shown, "the URL names no host");
}

}  // namespace

std::string_view fetch_failure_message(FetchFailure f) {
  switch (f) {
    case FetchFailure::kBadUrl:
      return "that is not an http or https URL";
    case FetchFailure::kBlockedAddress:
      return "that address may not be fetched from";
    case FetchFailure::kTooLarge:
      return "the avatar is too large";
    case FetchFailure::kNotGlb:
      return "that is not a GLB or VRM avatar with a rig this kiosk can use";
    case FetchFailure::kTimeout:
      return "the avatar's server took too long";
    case FetchFailure::kUpstream:
      return "the avatar could not be fetched";
  }
  return "the avatar could not be fetched";
}

unsigned fetch_failure_status(FetchFailure f) {
  switch (f) {
    case FetchFailure::kBadUrl:
      return 400;
    case FetchFailure::kBlockedAddress:
      return 403;
    case FetchFailure::kTooLarge:
      return 413;
    case FetchFailure::kNotGlb:
      return 422;
    case FetchFailure::kTimeout:
      return 504;
    case FetchFailure::kUpstream:
      return 502;
  }
  return 502;
}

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

bool may_connect(const sockaddr* sa, const FetchPolicy& policy, std::string* why) {
  const auto no = [why](std::string text) {
    if (why) *why = std::move(text);
    return false;
  };
  if (sa->sa_family != AF_INET && sa->sa_family != AF_INET6)
    return no("refused to connect to a non-IP address");
  const std::string ip = numeric(sa);
  const auto& allow = policy.allow_addresses;
  const bool listed = std::any_of(allow.begin(), allow.end(),
                                  [&](const std::string& a) { return canonical(a) == ip; });
  if (!listed && is_forbidden_address(sa))
    return no("refused to connect to " + ip +
              " (loopback, private, link-local, reserved or another special-purpose address; "
              "the allow-list does not name it)");
  const unsigned short port = port_of(sa);
  const auto& ports = policy.ports;
  if (!ports.empty() && !(listed && policy.allowed_addresses_any_port) &&
      std::find(ports.begin(), ports.end(), port) == ports.end()) {
    std::string list;
    for (const unsigned short p : ports) list += (list.empty() ? "" : ", ") + std::to_string(p);
    return no("refused to connect to port " + std::to_string(port) + " of " + ip +
              " (avatars are fetched from ports " + list + " only)");
  }
  return true;
}

void check_avatar(std::string_view b, std::string_view source) {
  check_glb(b, source);
  motion::GltfImportOptions o;
  o.load_animations = false;  // a rig is all the server needs to know it can dance
  const motion::GltfRig rig =
      motion::parse_glb(std::as_bytes(std::span(b.data(), b.size())), source, o);
  if (rig.humanoid.empty() && rig.skeleton.size() < kMinAvatarJoints)
    fail(source, "no character rig to dance: " + std::to_string(rig.skeleton.size()) +
                     " joints (at least " + std::to_string(kMinAvatarJoints) +
                     ", or a VRM humanoid)");
}

void check_glb(std::string_view b, std::string_view source) {
  if (b.size() < 20 || b.substr(0, 4) != "glTF")
    fail(source, "not a glTF binary (GLB/VRM): no 'glTF' magic");
  std::uint32_t version, length;
  std::memcpy(&version, b.data() + 4, 4);
  std::memcpy(&length, b.data() + 8, 4);
  if (version != 2)
    fail(source, "glTF binary version " + std::to_string(version) + " (only 2 is read)");
  if (length != b.size())
    fail(source, "glTF binary declares " + std::to_string(length) + " bytes but holds " +
                     std::to_string(b.size()));
}

std::string fetch_avatar(const std::string& url, const FetchPolicy& policy) {
  global_init();
  const std::string shown = shown_url(url);
  check_url(url, shown);
  std::unique_ptr<CURL, decltype(&curl_easy_cleanup)> h(curl_easy_init(), curl_easy_cleanup);
  if (!h) refuse(FetchFailure::kUpstream, shown, "cannot start a transfer");
  Transfer t{&policy, {}, {}, false};
  char error[CURL_ERROR_SIZE] = {};
  CURL* c = h.get();
  curl_easy_setopt(c, CURLOPT_URL, url.c_str());
  curl_easy_setopt(c, CURLOPT_PROTOCOLS_STR, "http,https");
  curl_easy_setopt(c, CURLOPT_REDIR_PROTOCOLS_STR, "http,https");
  // No proxy, whatever http_proxy, https_proxy or ALL_PROXY say: through a proxy the socket
  // check would see the proxy's address and the proxy would reach any host for us.
  curl_easy_setopt(c, CURLOPT_PROXY, "");
  curl_easy_setopt(c, CURLOPT_NOPROXY, "*");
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
  const std::string curl_says = error[0] ? error : curl_easy_strerror(rc);
  // A refused address with a transfer that still succeeded means curl went on to another
  // address of the name that was allowed.
  if (rc != CURLE_OK && !t.refused.empty()) refuse(FetchFailure::kBlockedAddress, shown, t.refused);
  if (t.too_large || rc == CURLE_FILESIZE_EXCEEDED)
    refuse(FetchFailure::kTooLarge, shown,
           "larger than the " + std::to_string(policy.max_bytes) + " bytes an avatar may be");
  if (rc == CURLE_OPERATION_TIMEDOUT) refuse(FetchFailure::kTimeout, shown, curl_says);
  if (rc == CURLE_URL_MALFORMAT) refuse(FetchFailure::kBadUrl, shown, curl_says);
  if (rc != CURLE_OK) refuse(FetchFailure::kUpstream, shown, curl_says);
  try {
    check_avatar(t.body, shown);
  } catch (const Error& e) {
    throw FetchError(FetchFailure::kNotGlb, e.what());
  }
  return std::move(t.body);
}

std::string fetch_client_key(std::string_view text) {
  const std::string s(text);
  unsigned char raw[sizeof(in6_addr)] = {};
  char buf[INET6_ADDRSTRLEN] = {};
  if (inet_pton(AF_INET, s.c_str(), raw) == 1) return inet_ntop(AF_INET, raw, buf, sizeof buf);
  if (inet_pton(AF_INET6, s.c_str(), raw) != 1) return s;
  if (zeros(raw, 10) && raw[10] == 0xff && raw[11] == 0xff)
    return inet_ntop(AF_INET, raw + 12, buf, sizeof buf);
  std::fill(raw + 8, raw + 16, 0);
  return std::string(inet_ntop(AF_INET6, raw, buf, sizeof buf)) + "/64";
}

FetchSlots::Ticket::Ticket(Ticket&& o) noexcept
    : slots_(std::exchange(o.slots_, nullptr)), key_(std::move(o.key_)) {}

FetchSlots::Ticket& FetchSlots::Ticket::operator=(Ticket&& o) noexcept {
  if (this != &o) {
    release();
    slots_ = std::exchange(o.slots_, nullptr);
    key_ = std::move(o.key_);
  }
  return *this;
}

FetchSlots::Ticket::~Ticket() { release(); }

void FetchSlots::Ticket::release() {
  if (slots_ != nullptr) std::exchange(slots_, nullptr)->release(key_);
}

FetchSlots::Ticket FetchSlots::try_acquire(const std::string& key) {
  const std::lock_guard lock(mutex_);
  if (in_use_ >= total_) return {};
  auto it = held_.find(key);
  if (it != held_.end() && it->second >= per_client_) return {};
  if (per_client_ == 0) return {};
  if (it == held_.end()) it = held_.emplace(key, 0).first;
  ++it->second;
  ++in_use_;
  return Ticket(this, key);
}

void FetchSlots::release(const std::string& key) {
  const std::lock_guard lock(mutex_);
  const auto it = held_.find(key);
  if (it == held_.end()) return;
  --in_use_;
  if (--it->second == 0) held_.erase(it);
}

std::size_t FetchSlots::in_use(const std::string& key) const {
  const std::lock_guard lock(mutex_);
  const auto it = held_.find(key);
  return it == held_.end() ? 0 : it->second;
}

std::size_t FetchSlots::in_use() const {
  const std::lock_guard lock(mutex_);
  return in_use_;
}

}  // namespace dancecraft::server
