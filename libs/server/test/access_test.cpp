// Who may do what: Host and Origin checks, the operator's token in its three forms, and the
// kiosk's own loopback page.
#include "access.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <set>

#include "dancecraft/core/error.hpp"

namespace dancecraft::server {
namespace {

AccessOptions with_token(std::string token, bool local = true) {
  AccessOptions o;
  o.operator_token = std::move(token);
  o.local_operator = local;
  return o;
}

TEST(Access, MakesLongDistinctTokens) {
  std::set<std::string> seen;
  for (int i = 0; i < 100; ++i) {
    const std::string t = make_operator_token();
    EXPECT_EQ(t.size(), 32u);
    EXPECT_EQ(t.find_first_not_of("0123456789abcdef"), std::string::npos);
    seen.insert(t);
  }
  EXPECT_EQ(seen.size(), 100u);
  EXPECT_EQ(Access(AccessOptions{}, "127.0.0.1", 8080).token().size(), 32u);
  EXPECT_THROW(Access(with_token("short"), "127.0.0.1", 8080), Error);
}

TEST(Access, ParsesAuthoritiesAndOrigins) {
  EXPECT_EQ(parse_authority("LocalHost:8080")->host, "localhost");
  EXPECT_EQ(parse_authority("LocalHost:8080")->port, 8080u);
  EXPECT_EQ(parse_authority("[::1]:80")->host, "::1");
  EXPECT_EQ(parse_authority("example.org.")->host, "example.org");
  EXPECT_FALSE(parse_authority(""));
  EXPECT_FALSE(parse_authority("a b"));
  EXPECT_FALSE(parse_authority("host:"));
  EXPECT_FALSE(parse_authority("host:99999"));
  EXPECT_FALSE(parse_authority("host:12ab"));
  EXPECT_FALSE(parse_authority("[::1"));
  EXPECT_FALSE(parse_authority("user@host"));
  EXPECT_EQ(parse_origin("https://example.org")->authority.port, 443u);
  EXPECT_EQ(parse_origin("http://example.org")->authority.port, 80u);
  EXPECT_FALSE(parse_origin("null"));
  EXPECT_FALSE(parse_origin("file:///etc"));
  EXPECT_FALSE(parse_origin("http://example.org/path"));
  EXPECT_TRUE(is_ip_literal("192.168.1.20"));
  EXPECT_TRUE(is_ip_literal("fe80::1"));
  EXPECT_FALSE(is_ip_literal("192.168.1"));
  EXPECT_FALSE(is_ip_literal("300.1.1.1"));
  EXPECT_FALSE(is_ip_literal("evil.example"));
  EXPECT_TRUE(is_loopback_host("127.0.0.2"));
  EXPECT_TRUE(is_loopback_host("app.localhost"));
  EXPECT_FALSE(is_loopback_host("localhost.evil.example"));
}

TEST(Access, ServesIpLiteralsLoopbackItsOwnNamesAndConfiguredOnes) {
  AccessOptions o;
  o.hosts = {"dance.example.org"};
  const Access a(o, "0.0.0.0", 8080);
  EXPECT_TRUE(a.host_allowed("192.168.1.20:8080"));  // a phone on the kiosk's network
  EXPECT_TRUE(a.host_allowed("[fe80::1]:8080"));
  EXPECT_TRUE(a.host_allowed("localhost:8080"));
  EXPECT_TRUE(a.host_allowed("Dance.Example.Org"));
  char name[256] = {};
  ASSERT_EQ(gethostname(name, sizeof name - 1), 0);
  EXPECT_TRUE(a.host_allowed(std::string(name) + ":8080"));
  // A DNS-rebinding page asks for its own name.
  EXPECT_FALSE(a.host_allowed("rebind.attacker.example:8080"));
  EXPECT_FALSE(a.host_allowed(""));
  EXPECT_FALSE(a.host_allowed("bad host"));
}

TEST(Access, WebSocketsOnlyFromTheServersOwnPagesOrConfiguredOrigins) {
  AccessOptions o;
  o.origins = {"https://dance.example.org"};
  const Access a(o, "0.0.0.0", 8080);
  EXPECT_TRUE(a.origin_allowed("", "localhost:8080"));  // not a browser
  EXPECT_TRUE(a.origin_allowed("http://localhost:8080", "localhost:8080"));
  EXPECT_TRUE(a.origin_allowed("http://192.168.1.20:8080", "192.168.1.20:8080"));
  EXPECT_TRUE(a.origin_allowed("https://dance.example.org", "localhost:8080"));
  EXPECT_FALSE(
      a.origin_allowed("http://dance.example.org", "localhost:8080"));  // not the https one
  EXPECT_FALSE(a.origin_allowed("http://evil.example", "localhost:8080"));
  EXPECT_FALSE(
      a.origin_allowed("http://localhost:9999", "localhost:8080"));  // another local service's page
  EXPECT_FALSE(a.origin_allowed("null", "localhost:8080"));
  EXPECT_FALSE(a.origin_allowed("garbage", "localhost:8080"));
  EXPECT_TRUE(a.origin_allowed("http://edge2.example:8081", "localhost:8080",
                               {"http://edge2.example:8081"}));
}

TEST(Access, TheOperatorHasTheTokenOrIsTheKiosksOwnPage) {
  const std::string token(32, 'a');
  const Access a(with_token(token), "0.0.0.0", 8080);
  EXPECT_TRUE(a.is_operator("Bearer " + token, "", "", false, "192.168.1.20:8080"));
  EXPECT_TRUE(a.is_operator("bearer  " + token + " ", "", "", false, "192.168.1.20:8080"));
  EXPECT_TRUE(a.is_operator("", "theme=dark; dancecraft_operator=" + token, "", false,
                            "192.168.1.20:8080"));
  EXPECT_TRUE(a.is_operator("", "", token, false, "192.168.1.20:8080"));
  EXPECT_FALSE(a.is_operator("Bearer " + std::string(32, 'b'), "", "", false, "192.168.1.20:8080"));
  EXPECT_FALSE(a.is_operator("Bearer " + token.substr(1), "", "", false, "x"));
  EXPECT_FALSE(a.is_operator("Basic " + token, "", "", false, "x"));
  EXPECT_FALSE(a.is_operator("", "dancecraft_operator=", "", false, "x"));
  EXPECT_FALSE(
      a.is_operator("", "", "", false, "localhost:8080"));  // a stranger asking for localhost
  // The kiosk's own page: a loopback peer asking for a loopback host.
  EXPECT_TRUE(a.is_operator("", "", "", true, "localhost:8080"));
  EXPECT_TRUE(a.is_operator("", "", "", true, "127.0.0.1:8080"));
  EXPECT_FALSE(
      a.is_operator("", "", "", true, "192.168.1.20:8080"));  // a proxy passing a phone's Host
  const Access proxied(with_token(token, false), "127.0.0.1", 8080);
  EXPECT_FALSE(proxied.is_operator("", "", "", true, "localhost:8080"));
}

}  // namespace
}  // namespace dancecraft::server
