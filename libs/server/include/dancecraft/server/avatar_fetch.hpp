#pragma once
// Fetching a visitor's avatar from a URL (libcurl), as an SSRF-safe client: http(s) only; the
// address actually connected to, for the first request and for every redirect, must not be
// loopback, private, link-local (cloud metadata at 169.254.169.254 included), CGNAT, multicast
// or reserved unless the allow-list names it; bounded in size and time; and the body must be
// a glTF 2.0 binary (GLB or VRM) that imports, with a rig to dance (check_avatar). Every refusal is an Error that
// names the URL and the reason.
#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

struct sockaddr;

namespace dancecraft::server {

struct FetchPolicy {
  std::size_t max_bytes = 64u << 20;
  long connect_timeout_ms = 5000;
  long total_timeout_ms = 30000;
  long max_redirects = 3;
  // Numeric addresses ("127.0.0.1", "::1", "10.0.0.7") allowed although forbidden by class.
  std::vector<std::string> allow_addresses;
};

// Whether an address is of a class a fetch must not reach (see above).
bool is_forbidden_address(const sockaddr* address);
// The same for a numeric address string; false for anything that does not parse.
bool is_forbidden_address(std::string_view numeric);

// The avatar's bytes. Throws Error("URL: reason").
std::string fetch_avatar(const std::string& url, const FetchPolicy& policy = {});

// Checks a GLB header (magic "glTF", version 2, declared length = size); throws Error naming
// `source` otherwise.
void check_glb(std::string_view bytes, std::string_view source);
// check_glb, then the whole file through the importer (tinygltf: JSON, buffers, accessors,
// skins and nodes consistent), and a rig to dance: a skin of at least kMinAvatarJoints joints
// or a VRM humanoid. Meshes and images are not decoded (the browser does that). Throws Error
// naming `source` and what is wrong.
inline constexpr int kMinAvatarJoints = 15;
void check_avatar(std::string_view bytes, std::string_view source);

}  // namespace dancecraft::server
