#pragma once
// Fetching a visitor's avatar from a URL (libcurl), as an SSRF-safe client on an open network:
// - http(s) only, no proxy (environment proxies are ignored: through a proxy the address
//   checked would be the proxy's, not the avatar host's);
// - every address actually connected to, for the first request and for every redirect, must
//   be globally reachable unicast: no address of the IANA IPv4 and IPv6 special-purpose
//   registries (loopback, private, CGNAT, link-local with cloud metadata at 169.254.169.254,
//   documentation, benchmarking, 6to4 relays, AS112, multicast, reserved; 6to4, NAT64 and
//   IPv4-mapped IPv6 addresses are judged by the IPv4 address inside them, Teredo and the
//   rest of 2001::/23 are refused) unless the policy's allow-list names it;
// - only ports 80 and 443 unless the policy allows more;
// - bounded in size and time, and the body must be a glTF 2.0 binary (GLB or VRM) that
//   imports within the importer's caps (motion::GltfLimits), with a rig to dance.
// Every refusal is a FetchError: a reason from a short list, with a generic message meant for
// the visitor, and what() naming the URL and the detail, meant for the log.
#include <cstddef>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "dancecraft/core/error.hpp"

struct sockaddr;

namespace dancecraft::server {

struct FetchPolicy {
  std::size_t max_bytes = 64u << 20;
  long connect_timeout_ms = 5000;
  long total_timeout_ms = 30000;
  long max_redirects = 3;
  // Numeric addresses ("127.0.0.1", "::1", "10.0.0.7") allowed although forbidden by class.
  std::vector<std::string> allow_addresses;
  // Ports a fetch may connect to; empty: any port.
  std::vector<unsigned short> ports{80, 443};
  // An address on allow_addresses is the operator's own host, where a service may listen on
  // any port (a dev server on 8080, a test server on an ephemeral one); false holds it to
  // `ports` as well.
  bool allowed_addresses_any_port = true;
};

// Why a fetch was refused. The visitor is told only the generic message of the reason; the
// detail (which address, which curl error) goes to the log.
enum class FetchFailure : std::uint8_t {
  kBadUrl,          // not an http(s) URL with a host
  kBlockedAddress,  // an address or port the policy forbids (first hop or a redirect)
  kTooLarge,        // more than FetchPolicy::max_bytes
  kNotGlb,          // not a GLB/VRM that imports with a rig, or over the importer's caps
  kTimeout,         // connect or total time exceeded
  kUpstream,        // DNS, connection, HTTP status, TLS, bad redirect: the far side failed
};

// The generic one-line message for the visitor ("the avatar is too large").
std::string_view fetch_failure_message(FetchFailure failure);
// The HTTP status to answer with: 400, 403, 413, 422, 504 and 502 in the order above.
unsigned fetch_failure_status(FetchFailure failure);

class FetchError : public Error {
 public:
  // `detail` is what() ("URL: reason"), for the log.
  FetchError(FetchFailure failure, const std::string& detail) : Error(detail), failure_(failure) {}
  FetchFailure failure() const { return failure_; }
  std::string_view client_message() const { return fetch_failure_message(failure_); }
  unsigned http_status() const { return fetch_failure_status(failure_); }

 private:
  FetchFailure failure_;
};

// Whether an address is of a class a fetch must not reach (see above).
bool is_forbidden_address(const sockaddr* address);
// The same for a numeric address string; false for anything that does not parse.
bool is_forbidden_address(std::string_view numeric);
// Whether `policy` lets a fetch connect to `address` (an AF_INET or AF_INET6 sockaddr with its
// port); when not, `why` (if given) says so, naming the address and port.
bool may_connect(const sockaddr* address, const FetchPolicy& policy, std::string* why = nullptr);

// The avatar's bytes. Throws FetchError.
std::string fetch_avatar(const std::string& url, const FetchPolicy& policy = {});

// Checks a GLB header (magic "glTF", version 2, declared length = size); throws Error naming
// `source` otherwise.
void check_glb(std::string_view bytes, std::string_view source);
// check_glb, then the whole file through the importer (tinygltf: JSON, buffers, accessors,
// skins and nodes consistent, every count and the decoded bytes within motion::GltfLimits),
// and a rig to dance: a skin of at least kMinAvatarJoints joints or a VRM humanoid. Meshes
// and images are not decoded (the browser does that). Throws Error naming `source` and what
// is wrong.
inline constexpr int kMinAvatarJoints = 15;
void check_avatar(std::string_view bytes, std::string_view source);

// The key fetch slots are counted under for a client address: an IPv4 address as it is
// (also when it arrives IPv4-mapped), an IPv6 address by its /64, which one host or home
// network usually holds whole. Anything that does not parse is its own key.
std::string fetch_client_key(std::string_view numeric_address);

// Concurrent fetches per client and in all, so that one visitor cannot hold every fetch
// thread (each may block for FetchPolicy::total_timeout_ms). Thread-safe.
class FetchSlots {
 public:
  // A held slot, released when the ticket is destroyed; empty (false) when none was free.
  class Ticket {
   public:
    Ticket() = default;
    Ticket(Ticket&& other) noexcept;
    Ticket& operator=(Ticket&& other) noexcept;
    Ticket(const Ticket&) = delete;
    Ticket& operator=(const Ticket&) = delete;
    ~Ticket();
    explicit operator bool() const { return slots_ != nullptr; }

   private:
    friend class FetchSlots;
    Ticket(FetchSlots* slots, std::string key) : slots_(slots), key_(std::move(key)) {}
    void release();
    FetchSlots* slots_ = nullptr;
    std::string key_;
  };

  FetchSlots(std::size_t per_client, std::size_t total) : per_client_(per_client), total_(total) {}
  FetchSlots(const FetchSlots&) = delete;
  FetchSlots& operator=(const FetchSlots&) = delete;

  // A slot for the client with this key (fetch_client_key), or an empty ticket when that
  // client already holds per_client slots or all `total` are taken. Tickets must not outlive
  // the FetchSlots.
  Ticket try_acquire(const std::string& client_key);
  std::size_t in_use(const std::string& client_key) const;
  std::size_t in_use() const;

 private:
  void release(const std::string& key);
  const std::size_t per_client_, total_;
  mutable std::mutex mutex_;
  std::map<std::string, std::size_t> held_;  // only keys with a slot held, so it stays small
  std::size_t in_use_ = 0;
};

}  // namespace dancecraft::server
