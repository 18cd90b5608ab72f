// The directory of live edges: announcements round-trip, the order a viewer should try edges
// in, expiry, and hostile announcements dropped and counted without growing the directory.
#include "dancecraft/server/edge_directory.hpp"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

namespace dancecraft::server {
namespace {

using namespace std::chrono_literals;

std::span<const std::byte> bytes(const std::string& s) {
  return std::as_bytes(std::span(s.data(), s.size()));
}

TEST(EdgeDirectory, ListsLiveEdgesFewestViewersFirstAndForgetsSilentOnes) {
  EdgeDirectory d(3.0);
  const auto t0 = EdgeDirectory::Clock::now();
  ASSERT_TRUE(d.heard(bytes(EdgeDirectory::announcement("http://10.0.0.2:8080", 900)), t0));
  ASSERT_TRUE(d.heard(bytes(EdgeDirectory::announcement("http://10.0.0.1:8080", 12)), t0));
  ASSERT_TRUE(
      d.heard(bytes(EdgeDirectory::announcement("https://edge-3.example:443", 12)), t0 + 1s));
  auto live = d.live(t0 + 1s);
  ASSERT_EQ(live.size(), 3u);
  EXPECT_EQ(live[0].url, "http://10.0.0.1:8080");  // 12 viewers; ties by URL
  EXPECT_EQ(live[1].url, "https://edge-3.example:443");
  EXPECT_EQ(live[2].url, "http://10.0.0.2:8080");
  EXPECT_NEAR(live[0].age_s, 1.0, 1e-6);
  // A new announcement updates the count instead of adding a second entry.
  ASSERT_TRUE(d.heard(bytes(EdgeDirectory::announcement("http://10.0.0.2:8080", 3)), t0 + 2s));
  live = d.live(t0 + 2s);
  ASSERT_EQ(live.size(), 3u);
  EXPECT_EQ(live[0].url, "http://10.0.0.2:8080");
  // The two not heard since t0 expire after 3 s; the JSON lists the one left.
  live = d.live(t0 + 3500ms);
  ASSERT_EQ(live.size(), 2u);
  const nlohmann::json j = nlohmann::json::parse(d.json(t0 + 4500ms));
  ASSERT_EQ(j["edges"].size(), 1u);
  EXPECT_EQ(j["edges"][0]["url"], "http://10.0.0.2:8080");
  EXPECT_EQ(j["edges"][0]["viewers"], 3);
  EXPECT_EQ(d.malformed(), 0u);
}

TEST(EdgeDirectory, ForgetsAnEdgeThatSaysItIsLeaving) {
  EdgeDirectory d;
  ASSERT_TRUE(d.heard(bytes(EdgeDirectory::announcement("http://a:1", 3))));
  ASSERT_TRUE(d.heard(bytes(EdgeDirectory::announcement("http://b:1", 3))));
  ASSERT_TRUE(d.heard(bytes(EdgeDirectory::announcement("http://a:1", 3, true))));
  ASSERT_EQ(d.live().size(), 1u);
  EXPECT_EQ(d.live()[0].url, "http://b:1");
  // "leaving" of the wrong type, or a key twice, is not a crash: the message is refused whole.
  EXPECT_FALSE(d.heard(bytes(R"({"url": "http://b:1", "viewers": 1, "leaving": "yes"})")));
  EXPECT_FALSE(d.heard(bytes(R"({"url": "http://b:1", "viewers": 1, "viewers": 9})")));
  EXPECT_EQ(d.malformed(), 2u);
  EXPECT_EQ(d.live().size(), 1u);
  EXPECT_TRUE(EdgeDirectory::valid_url("https://edge-1.example:8443"));
  EXPECT_FALSE(EdgeDirectory::valid_url("edge-1.example:8443"));
}

TEST(EdgeDirectory, DropsAndCountsMalformedAnnouncements) {
  EdgeDirectory d;
  const std::string too_long = "http://" + std::string(300, 'a');
  const std::vector<std::string> bad = {
      "",
      "not json",
      "[]",
      R"({"url": "http://a:1"})",
      R"({"viewers": 3})",
      R"({"url": 7, "viewers": 3})",
      R"({"url": "ftp://a:1", "viewers": 3})",
      R"x({"url": "javascript:alert(1)", "viewers": 3})x",
      R"({"url": "http://", "viewers": 3})",
      R"({"url": "http://a b", "viewers": 3})",
      R"({"url": "http://a:1", "viewers": -1})",
      R"({"url": "http://a:1", "viewers": 1e300})",
      R"({"url": "http://a:1", "viewers": "many"})",
      "{\"url\": \"" + too_long + "\", \"viewers\": 1}",
      std::string("{\"url\": \"http://a\x01:1\", \"viewers\": 1}"),
      std::string(5000, '{')};
  for (const std::string& m : bad) EXPECT_FALSE(d.heard(bytes(m))) << m;
  EXPECT_EQ(d.malformed(), bad.size());
  EXPECT_TRUE(d.live().empty());
}

TEST(EdgeDirectory, HoldsAtMostItsLimitOfEdges) {
  EdgeDirectory d;
  const auto t0 = EdgeDirectory::Clock::now();
  for (std::size_t i = 0; i < EdgeDirectory::kMaxEdges + 50; ++i)
    d.heard(bytes(EdgeDirectory::announcement("http://edge-" + std::to_string(i) + ":80", 1)), t0);
  EXPECT_EQ(d.live(t0).size(), EdgeDirectory::kMaxEdges);
  EXPECT_EQ(d.malformed(), 50u);
  // Known edges still refresh while it is full, and room comes back as edges expire.
  EXPECT_TRUE(d.heard(bytes(EdgeDirectory::announcement("http://edge-0:80", 5)), t0 + 2s));
  EXPECT_TRUE(d.heard(bytes(EdgeDirectory::announcement("http://newcomer:80", 1)), t0 + 4s));
  const auto live = d.live(t0 + 4s);
  ASSERT_EQ(live.size(), 2u);
  EXPECT_EQ(live[0].url, "http://newcomer:80");
  EXPECT_EQ(live[1].url, "http://edge-0:80");
}

}  // namespace
}  // namespace dancecraft::server
