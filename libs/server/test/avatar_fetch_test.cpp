// The avatar fetch's rules, against small HTTP servers on loopback written here: the address
// classes, ports, proxies, the reasons and generic messages of every refusal, the importer's
// caps on what is fetched, and the per-client fetch slots.
#include "dancecraft/server/avatar_fetch.hpp"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include <utility>  // before Boost 1.74's asio (it uses std::exchange unincluded)

#include <algorithm>
#include <atomic>
#include <boost/asio.hpp>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <map>
#include <optional>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "dancecraft/core/error.hpp"

namespace dancecraft::server {
namespace {

namespace asio = boost::asio;
using tcp = asio::ip::tcp;
const std::filesystem::path kAvatars = std::filesystem::path(DANCECRAFT_TEST_DATA) / "avatars";

std::string read_bytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Compared with EXPECT_TRUE(a == cesium()): EXPECT_EQ would print all 665 kB on a failure.
const std::string& cesium() {
  static const std::string bytes = read_bytes(kAvatars / "khronos-cesiumman.glb");
  return bytes;
}

// An HTTP/1.1 response that closes its connection. Without a length the body runs to the
// close, as a server streaming an unknown size sends it.
std::string response(int status, const std::string& body, const std::string& headers = "",
                     bool with_length = true) {
  return "HTTP/1.1 " + std::to_string(status) + " X\r\nConnection: close\r\n" + headers +
         (with_length ? "Content-Length: " + std::to_string(body.size()) + "\r\n" : "") + "\r\n" +
         body;
}
std::string redirect_to(const std::string& location) {
  return response(302, "", "Location: " + location + "\r\n");
}

// A server on 127.0.0.1 that answers each request with what `answer` returns for its target
// (std::nullopt: it holds the connection open, answering nothing, until the server ends).
class TestHttp {
 public:
  using Answer = std::function<std::optional<std::string>(const std::string& target)>;
  explicit TestHttp(Answer answer)
      : thread_([this, answer = std::move(answer)] { serve(answer); }) {}
  ~TestHttp() {
    stopping_ = true;
    asio::io_context c;
    tcp::socket s(c);
    boost::system::error_code ec;
    s.connect(acceptor_.local_endpoint(), ec);  // wakes a blocking accept
    thread_.join();
  }
  unsigned short port() const { return acceptor_.local_endpoint().port(); }
  std::string url(const std::string& path = "/me.glb") const {
    return "http://127.0.0.1:" + std::to_string(port()) + path;
  }
  int requests() const { return requests_; }

 private:
  void serve(const Answer& answer) {
    while (!stopping_) {
      boost::system::error_code ec;
      tcp::socket s(ioc_);
      acceptor_.accept(s, ec);
      if (ec || stopping_) return;
      std::string request;
      char chunk[4096];
      while (request.find("\r\n\r\n") == std::string::npos) {
        const std::size_t n = s.read_some(asio::buffer(chunk), ec);
        if (ec) break;
        request.append(chunk, n);
      }
      if (ec) continue;
      ++requests_;
      const std::size_t a = request.find(' '), b = request.find(' ', a + 1);
      const std::optional<std::string> reply = answer(request.substr(a + 1, b - a - 1));
      if (!reply) {
        while (!stopping_) std::this_thread::sleep_for(std::chrono::milliseconds(10));
        return;
      }
      asio::write(s, asio::buffer(*reply), ec);
      s.shutdown(tcp::socket::shutdown_both, ec);
    }
  }

  asio::io_context ioc_;
  tcp::acceptor acceptor_{ioc_, tcp::endpoint(asio::ip::make_address("127.0.0.1"), 0)};
  std::atomic<bool> stopping_{false};
  std::atomic<int> requests_{0};
  std::thread thread_;  // last: it starts once the acceptor is listening
};

FetchPolicy loopback_allowed() {
  FetchPolicy p;
  p.allow_addresses = {"127.0.0.1"};
  return p;
}

// The FetchError a fetch throws; fails the test when it succeeds or throws something else.
FetchError fetch_error(const std::string& url, const FetchPolicy& policy = {}) {
  try {
    (void)fetch_avatar(url, policy);
  } catch (const FetchError& e) {
    return e;
  } catch (const std::exception& e) {
    ADD_FAILURE() << url << ": not a FetchError: " << e.what();
    return FetchError(FetchFailure::kUpstream, "");
  }
  ADD_FAILURE() << url << ": fetched";
  return FetchError(FetchFailure::kUpstream, "");
}

// The reason, the generic message (which must not leak the detail) and the detail.
void expect_failure(const FetchError& e, FetchFailure failure, const std::string& detail) {
  EXPECT_EQ(e.failure(), failure) << e.what();
  EXPECT_EQ(e.client_message(), fetch_failure_message(failure));
  EXPECT_EQ(e.http_status(), fetch_failure_status(failure));
  EXPECT_NE(std::string(e.what()).find(detail), std::string::npos) << e.what();
  EXPECT_EQ(std::string(e.client_message()).find(detail), std::string::npos) << detail;
  EXPECT_EQ(std::string(e.client_message()).find("127.0.0"), std::string::npos);
}

sockaddr_storage address(const std::string& ip, unsigned short port) {
  sockaddr_storage s{};
  auto* v4 = reinterpret_cast<sockaddr_in*>(&s);
  auto* v6 = reinterpret_cast<sockaddr_in6*>(&s);
  if (inet_pton(AF_INET, ip.c_str(), &v4->sin_addr) == 1) {
    v4->sin_family = AF_INET;
    v4->sin_port = htons(port);
  } else if (inet_pton(AF_INET6, ip.c_str(), &v6->sin6_addr) == 1) {
    v6->sin6_family = AF_INET6;
    v6->sin6_port = htons(port);
  } else {
    ADD_FAILURE() << ip;
  }
  return s;
}

const sockaddr* as_sockaddr(const sockaddr_storage& s) {
  return reinterpret_cast<const sockaddr*>(&s);
}

// One address inside (and, where it matters, at each edge of) every block of the IANA IPv4 and
// IPv6 special-purpose registries, and the embedded-IPv4 forms judged by their IPv4 address.
TEST(AvatarFetchAddresses, EverySpecialPurposeBlockIsRefused) {
  for (const char* a : {"0.0.0.0",         "0.255.255.255",   "10.0.0.1",       "10.255.255.255",
                        "100.64.0.0",      "100.127.255.255", "127.0.0.1",      "127.255.255.254",
                        "169.254.169.254", "172.16.0.1",      "172.31.255.255", "192.0.0.9",
                        "192.0.0.170",     "192.0.2.1",       "192.31.196.1",   "192.52.193.1",
                        "192.88.99.1",     "192.168.0.1",     "192.175.48.1",   "198.18.0.1",
                        "198.19.255.255",  "198.51.100.7",    "203.0.113.9",    "224.0.0.1",
                        "239.255.255.250", "240.0.0.1",       "255.255.255.255"})
    EXPECT_TRUE(is_forbidden_address(a)) << a;
  for (const char* a : {"::",
                        "::1",
                        "::ffff:127.0.0.1",
                        "::ffff:10.1.2.3",
                        "::ffff:169.254.169.254",
                        "::127.0.0.1",
                        "::ffff:0:7f00:1",  // IPv4-compatible, SIIT
                        "64:ff9b::7f00:1",
                        "64:ff9b::a9fe:a9fe",
                        "64:ff9b:1::808:808",
                        "100::1",
                        "100::ffff:1",
                        "2001::1",
                        "2001:0:4136:e378:8000:63bf:3fff:fdd2",  // Teredo
                        "2001:1::1",
                        "2001:2::1",
                        "2001:10::1",
                        "2001:1ff:ffff::1",
                        "2001:db8::1",
                        "2001:db8:ffff::1",
                        "2002:7f00:1::1",
                        "2002:a00:1::1",
                        "2002:c0a8:101::1",
                        "3fff::1",
                        "3fff:fff::1",
                        "5f00::1",
                        "fc00::1",
                        "fd00:ec2::254",
                        "fe80::1",
                        "febf::1",
                        "fec0::1",
                        "feff::1",
                        "ff02::1",
                        "ff0e::1",
                        "4000::1",
                        "1::1"})
    EXPECT_TRUE(is_forbidden_address(a)) << a;
  for (const char* a :
       {"8.8.8.8",          "1.1.1.1",           "93.184.216.34",   "11.0.0.1",
        "100.63.255.255",   "100.128.0.1",       "172.15.255.255",  "172.32.0.1",
        "192.0.1.1",        "192.0.3.1",         "192.88.98.1",     "192.169.0.1",
        "198.17.255.255",   "198.20.0.1",        "223.255.255.255", "::ffff:8.8.8.8",
        "64:ff9b::808:808", "2002:808:808::1",   "2001:200::1",     "2001:4860:4860::8888",
        "2606:4700::1111",  "2a00:1450:4001::1", "3ffe::1",         "3fff:1000::1"})
    EXPECT_FALSE(is_forbidden_address(a)) << a;
  EXPECT_FALSE(is_forbidden_address("not an address"));
}

TEST(AvatarFetchAddresses, PortsAreHeldToThePolicy) {
  const FetchPolicy strict;  // ports 80 and 443, no allow-list
  std::string why;
  EXPECT_TRUE(may_connect(as_sockaddr(address("93.184.216.34", 443)), strict, &why)) << why;
  EXPECT_TRUE(may_connect(as_sockaddr(address("2606:4700::1111", 80)), strict, &why)) << why;
  EXPECT_FALSE(may_connect(as_sockaddr(address("93.184.216.34", 8080)), strict, &why));
  EXPECT_NE(why.find("port 8080 of 93.184.216.34"), std::string::npos) << why;
  EXPECT_NE(why.find("80, 443"), std::string::npos) << why;
  EXPECT_FALSE(may_connect(as_sockaddr(address("2606:4700::1111", 22)), strict, &why));
  EXPECT_FALSE(may_connect(as_sockaddr(address("10.0.0.1", 443)), strict, &why));
  EXPECT_NE(why.find("refused to connect to 10.0.0.1"), std::string::npos) << why;

  FetchPolicy any_port;
  any_port.ports.clear();
  EXPECT_TRUE(may_connect(as_sockaddr(address("93.184.216.34", 8080)), any_port));
  EXPECT_FALSE(may_connect(as_sockaddr(address("127.0.0.1", 8080)), any_port));

  // An allow-listed address (named in any spelling) is reachable on any port unless the
  // policy says otherwise; the allow-list does not open other addresses.
  FetchPolicy listed;
  listed.allow_addresses = {"0:0::1", "10.0.0.7"};
  EXPECT_TRUE(may_connect(as_sockaddr(address("::1", 8080)), listed));
  EXPECT_TRUE(may_connect(as_sockaddr(address("10.0.0.7", 9000)), listed));
  EXPECT_FALSE(may_connect(as_sockaddr(address("10.0.0.8", 443)), listed));
  EXPECT_FALSE(may_connect(as_sockaddr(address("93.184.216.34", 9000)), listed));
  listed.allowed_addresses_any_port = false;
  EXPECT_FALSE(may_connect(as_sockaddr(address("10.0.0.7", 9000)), listed, &why));
  EXPECT_NE(why.find("port 9000"), std::string::npos) << why;
  EXPECT_TRUE(may_connect(as_sockaddr(address("10.0.0.7", 443)), listed));
}

TEST(AvatarFetchErrors, EveryRefusalHasAReasonAGenericMessageAndADetailedOne) {
  expect_failure(fetch_error("file:///etc/passwd"), FetchFailure::kBadUrl, "only http");
  expect_failure(fetch_error("ftp://example.com/a.glb"), FetchFailure::kBadUrl, "only http");
  expect_failure(fetch_error("no scheme at all"), FetchFailure::kBadUrl, "no scheme at all");
  expect_failure(fetch_error("http://"), FetchFailure::kBadUrl, "http://");
  expect_failure(fetch_error("http://169.254.169.254/latest/meta-data/"),
                 FetchFailure::kBlockedAddress, "refused to connect to 169.254.169.254");
  expect_failure(fetch_error("http://[::1]:9/a.glb"), FetchFailure::kBlockedAddress,
                 "refused to connect to ::1");
  expect_failure(fetch_error("http://[64:ff9b::7f00:1]/a.glb"), FetchFailure::kBlockedAddress,
                 "refused to connect to 64:ff9b::7f00:1");
  // A visitor's URL cannot forge log lines.
  const std::string forged = fetch_error("http://\n2026 ERROR fake/\r").what();
  EXPECT_EQ(forged.find('\n'), std::string::npos) << forged;
  EXPECT_EQ(forged.find('\r'), std::string::npos) << forged;

  const std::string text = "<html>not an avatar</html>";
  TestHttp server([&](const std::string& target) -> std::optional<std::string> {
    if (target == "/cesium.glb") return response(200, cesium());
    if (target == "/streamed.glb") return response(200, cesium(), "", false);
    if (target == "/page") return response(200, text);
    if (target == "/hang") return std::nullopt;
    return response(404, "no");
  });
  const FetchPolicy allow = loopback_allowed();
  EXPECT_TRUE(fetch_avatar(server.url("/cesium.glb"), allow) == cesium());
  EXPECT_TRUE(fetch_avatar(server.url("/streamed.glb"), allow) == cesium());
  FetchPolicy small = allow;
  small.max_bytes = 100'000;
  expect_failure(fetch_error(server.url("/cesium.glb"), small), FetchFailure::kTooLarge,
                 "larger than the 100000 bytes");
  expect_failure(fetch_error(server.url("/streamed.glb"), small), FetchFailure::kTooLarge,
                 "larger than the 100000 bytes");
  expect_failure(fetch_error(server.url("/page"), allow), FetchFailure::kNotGlb,
                 "not a glTF binary");
  expect_failure(fetch_error(server.url("/missing.glb"), allow), FetchFailure::kUpstream, "404");
  FetchPolicy impatient = allow;
  impatient.total_timeout_ms = 300;
  const auto t0 = std::chrono::steady_clock::now();
  expect_failure(fetch_error(server.url("/hang"), impatient), FetchFailure::kTimeout, "/hang");
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(5));
}

TEST(AvatarFetchErrors, EveryReasonHasItsOwnMessageAndStatus) {
  const std::vector<FetchFailure> all = {FetchFailure::kBadUrl,   FetchFailure::kBlockedAddress,
                                         FetchFailure::kTooLarge, FetchFailure::kNotGlb,
                                         FetchFailure::kTimeout,  FetchFailure::kUpstream};
  const std::vector<unsigned> statuses = {400, 403, 413, 422, 504, 502};
  std::vector<std::string> messages;
  for (std::size_t i = 0; i < all.size(); ++i) {
    EXPECT_EQ(fetch_failure_status(all[i]), statuses[i]);
    messages.emplace_back(fetch_failure_message(all[i]));
    EXPECT_FALSE(messages.back().empty());
  }
  std::sort(messages.begin(), messages.end());
  EXPECT_EQ(std::unique(messages.begin(), messages.end()), messages.end());
}

// With a proxy in the environment (as a kiosk network's DHCP/WPAD setup or a shell profile
// may leave one), curl would send the request to the proxy, and the address check would see
// only the proxy's address. The fetch goes direct; the proxy never hears of it.
TEST(AvatarFetchRules, ProxiesInTheEnvironmentAreIgnored) {
  TestHttp proxy([](const std::string&) -> std::optional<std::string> {
    return response(200, "from the proxy");
  });
  TestHttp server(
      [](const std::string&) -> std::optional<std::string> { return response(200, cesium()); });
  const std::vector<std::string> names = {"http_proxy", "https_proxy", "ALL_PROXY",
                                          "all_proxy",  "no_proxy",    "NO_PROXY"};
  std::map<std::string, std::optional<std::string>> saved;
  for (const auto& n : names) {
    const char* v = std::getenv(n.c_str());
    saved[n] = v ? std::optional<std::string>(v) : std::nullopt;
    if (n.find("no_proxy") != std::string::npos || n.find("NO_PROXY") != std::string::npos)
      ::unsetenv(n.c_str());
    else
      ::setenv(n.c_str(), ("http://127.0.0.1:" + std::to_string(proxy.port())).c_str(), 1);
  }
  std::string fetched;
  std::string error;
  try {
    fetched = fetch_avatar(server.url(), loopback_allowed());
  } catch (const std::exception& e) {
    error = e.what();
  }
  for (const auto& [n, v] : saved) {
    if (v)
      ::setenv(n.c_str(), v->c_str(), 1);
    else
      ::unsetenv(n.c_str());
  }
  EXPECT_EQ(error, "");
  EXPECT_TRUE(fetched == cesium()) << fetched.substr(0, 40);
  EXPECT_EQ(proxy.requests(), 0);
  EXPECT_EQ(server.requests(), 1);
}

// Ports are checked on every connection, redirects included.
TEST(AvatarFetchRules, PortsOutsideThePolicyAreRefusedAlsoAfterARedirect) {
  TestHttp avatar(
      [](const std::string&) -> std::optional<std::string> { return response(200, cesium()); });
  FetchPolicy strict = loopback_allowed();
  strict.allowed_addresses_any_port = false;  // 127.0.0.1 is allowed, but only on 80 and 443
  expect_failure(fetch_error(avatar.url(), strict), FetchFailure::kBlockedAddress,
                 "refused to connect to port " + std::to_string(avatar.port()) + " of 127.0.0.1");
  EXPECT_EQ(avatar.requests(), 0);
  strict.ports = {avatar.port()};
  EXPECT_TRUE(fetch_avatar(avatar.url(), strict) == cesium());

  TestHttp hop(
      [&](const std::string&) -> std::optional<std::string> { return redirect_to(avatar.url()); });
  strict.ports = {hop.port()};  // the first hop's port, not the avatar's
  expect_failure(fetch_error(hop.url(), strict), FetchFailure::kBlockedAddress,
                 "port " + std::to_string(avatar.port()));
  strict.ports = {hop.port(), avatar.port()};
  EXPECT_TRUE(fetch_avatar(hop.url(), strict) == cesium());
}

TEST(AvatarFetchRules, RedirectsToForbiddenPlacesAreRefused) {
  const std::string target_ipv6_metadata = "http://[fd00:ec2::254]/latest/meta-data/";
  for (const auto& [to, failure, detail] :
       std::vector<std::tuple<std::string, FetchFailure, std::string>>{
           {"http://169.254.169.254/latest/meta-data/", FetchFailure::kBlockedAddress,
            "refused to connect to 169.254.169.254"},
           {target_ipv6_metadata, FetchFailure::kBlockedAddress, "fd00:ec2::254"},
           {"http://127.0.0.2/x.glb", FetchFailure::kBlockedAddress, "127.0.0.2"},
           {"file:///etc/passwd", FetchFailure::kUpstream, "file"},
       }) {
    TestHttp hop(
        [to = to](const std::string&) -> std::optional<std::string> { return redirect_to(to); });
    expect_failure(fetch_error(hop.url(), loopback_allowed()), failure, detail);
  }
  // A loop of redirects ends at max_redirects.
  std::string self;
  TestHttp loop(
      [&](const std::string&) -> std::optional<std::string> { return redirect_to(self); });
  self = loop.url();
  expect_failure(fetch_error(loop.url(), loopback_allowed()), FetchFailure::kUpstream, "redirects");
  EXPECT_EQ(loop.requests(), 4);  // the first request and max_redirects = 3 more
}

// A GLB over the importer's caps is refused as not an avatar, naming the cap in the detail.
TEST(AvatarFetchRules, FetchedGlbsAreHeldToTheImportersCaps) {
  std::string json = R"({"asset":{"version":"2.0"},"nodes":[)";
  for (int i = 0; i <= 65536; ++i) json += i ? ",{}" : "{}";
  json += "]}";
  while (json.size() % 4) json += ' ';
  const auto u32 = [](std::uint32_t v) {
    return std::string(reinterpret_cast<const char*>(&v), 4);
  };
  const std::string glb = "glTF" + u32(2) + u32(static_cast<std::uint32_t>(20 + json.size())) +
                          u32(static_cast<std::uint32_t>(json.size())) + "JSON" + json;
  TestHttp server(
      [&](const std::string&) -> std::optional<std::string> { return response(200, glb); });
  expect_failure(fetch_error(server.url("/many.glb"), loopback_allowed()), FetchFailure::kNotGlb,
                 "GltfLimits::max_nodes");
  try {
    check_avatar(glb, "many-nodes.glb");
    ADD_FAILURE() << "accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("many-nodes.glb"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("more than 65536 nodes"), std::string::npos) << e.what();
  }
}

TEST(FetchSlots, ClientKeysGroupAnIpv6NetworkAndUnmapIpv4) {
  EXPECT_EQ(fetch_client_key("203.0.113.5"), "203.0.113.5");
  EXPECT_EQ(fetch_client_key("::ffff:203.0.113.5"), "203.0.113.5");
  EXPECT_EQ(fetch_client_key("2001:db8:1:2:3:4:5:6"), "2001:db8:1:2::/64");
  EXPECT_EQ(fetch_client_key("2001:db8:1:2:ffff::1"), fetch_client_key("2001:db8:1:2::9"));
  EXPECT_NE(fetch_client_key("2001:db8:1:2::1"), fetch_client_key("2001:db8:1:3::1"));
  EXPECT_EQ(fetch_client_key("kiosk"), "kiosk");
}

TEST(FetchSlots, PerClientAndTotalCapsAndRelease) {
  FetchSlots slots(2, 3);
  auto a1 = slots.try_acquire("a");
  auto a2 = slots.try_acquire("a");
  EXPECT_TRUE(a1 && a2);
  EXPECT_FALSE(slots.try_acquire("a"));  // a's two are held
  auto b1 = slots.try_acquire("b");
  EXPECT_TRUE(b1);
  EXPECT_FALSE(slots.try_acquire("c"));  // all three are held
  EXPECT_EQ(slots.in_use(), 3u);
  EXPECT_EQ(slots.in_use("a"), 2u);
  {
    FetchSlots::Ticket moved = std::move(a1);  // a moved ticket is released once, by its owner
    EXPECT_FALSE(a1);
    EXPECT_EQ(slots.in_use("a"), 2u);
  }
  EXPECT_EQ(slots.in_use("a"), 1u);
  auto c1 = slots.try_acquire("c");
  EXPECT_TRUE(c1);
  FetchSlots::Ticket reused;
  reused = std::move(c1);
  reused = slots.try_acquire("nobody gets one: all three are held");
  EXPECT_FALSE(reused);
  EXPECT_EQ(slots.in_use("c"), 0u);  // assigning over a held ticket released it
  a2 = FetchSlots::Ticket();
  b1 = FetchSlots::Ticket();
  EXPECT_EQ(slots.in_use(), 0u);
  EXPECT_TRUE(slots.try_acquire("a"));
  FetchSlots none(0, 5);
  EXPECT_FALSE(none.try_acquire("a"));
}

// Many threads taking and returning slots: no client ever holds more than its cap, nor all
// clients together more than the total, and every slot comes back.
TEST(FetchSlots, CapsHoldUnderContention) {
  constexpr std::size_t kPerClient = 2, kTotal = 5;
  FetchSlots slots(kPerClient, kTotal);
  const std::vector<std::string> clients = {"a", "b", "c", "d"};
  std::vector<std::atomic<int>> held(clients.size());
  std::atomic<int> total{0}, worst_client{0}, worst_total{0}, granted{0}, refused{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < 8; ++t)
    threads.emplace_back([&, t] {
      for (int i = 0; i < 3000; ++i) {
        const std::size_t c = static_cast<std::size_t>(t + i) % clients.size();
        FetchSlots::Ticket ticket = slots.try_acquire(clients[c]);
        if (!ticket) {
          ++refused;
          continue;
        }
        ++granted;
        const int mine = ++held[c], all = ++total;
        int w = worst_client;
        while (mine > w && !worst_client.compare_exchange_weak(w, mine)) {
        }
        w = worst_total;
        while (all > w && !worst_total.compare_exchange_weak(w, all)) {
        }
        if (i % 16 == 0) std::this_thread::yield();
        --held[c];
        --total;
      }
    });
  for (auto& t : threads) t.join();
  EXPECT_LE(worst_client, static_cast<int>(kPerClient));
  EXPECT_LE(worst_total, static_cast<int>(kTotal));
  EXPECT_GT(granted, 0);
  EXPECT_EQ(granted + refused, 8 * 3000);
  EXPECT_EQ(slots.in_use(), 0u);
  for (const auto& c : clients) EXPECT_EQ(slots.in_use(c), 0u) << c;
}

}  // namespace
}  // namespace dancecraft::server
