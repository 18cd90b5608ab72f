// Refusals: counted by reason, logged at most once per reason per period, client text escaped.
#include "refusals.hpp"

#include <gtest/gtest.h>

#include <thread>
#include <vector>

namespace dancecraft::server {
namespace {

TEST(Refusals, EscapesControlBytesAndCutsLongText) {
  EXPECT_EQ(escape_for_log("GET /\x1b[2J\r\n"), "GET /\\x1b[2J\\x0d\\x0a");
  EXPECT_EQ(escape_for_log("caf\xc3\xa9"), "caf\\xc3\\xa9");
  EXPECT_EQ(escape_for_log("a\\b"), "a\\x5cb");  // a backslash cannot fake an escape
  EXPECT_EQ(escape_for_log(std::string(500, 'a'), 10), "aaaaaaaaaa...");
}

TEST(Refusals, CountsEveryOneAndLogsOncePerReasonPerPeriod) {
  Refusals r(std::chrono::hours(1));
  testing::internal::CaptureStderr();
  for (int i = 0; i < 1000; ++i) r.refuse(Refusal::kBadOrigin, "http://evil.example");
  r.refuse(Refusal::kBadHost, "rebind.example");
  const std::string log = testing::internal::GetCapturedStderr();
  EXPECT_EQ(r.count(Refusal::kBadOrigin), 1000u);
  EXPECT_EQ(r.count(Refusal::kBadHost), 1u);
  EXPECT_EQ(r.total(), 1001u);
  EXPECT_EQ(r.unlogged(), 999u);
  EXPECT_EQ(std::count(log.begin(), log.end(), '\n'), 2);  // one line per reason
}

TEST(Refusals, SafeFromManyThreads) {
  Refusals r(std::chrono::hours(1));
  testing::internal::CaptureStderr();
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&r] {
      for (int i = 0; i < 10000; ++i) r.refuse(Refusal::kBadMessage, "x");
    });
  for (auto& t : threads) t.join();
  testing::internal::GetCapturedStderr();
  EXPECT_EQ(r.count(Refusal::kBadMessage), 40000u);
  EXPECT_EQ(r.unlogged(), 39999u);
}

}  // namespace
}  // namespace dancecraft::server
