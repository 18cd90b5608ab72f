// Per-address budgets: caps per kind, tickets that give back what they hold, sessions per
// minute, and the book used from several threads at once.
#include "address_book.hpp"

#include <gtest/gtest.h>

#include <thread>
#include <vector>

namespace dancecraft::server {
namespace {

TEST(AddressBook, CapsEachKindPerAddress) {
  AddressBook book(AddressCaps{3, 2, 1, 2});
  EXPECT_TRUE(book.take("10.0.0.1", Hold::kFetch));
  EXPECT_FALSE(book.take("10.0.0.1", Hold::kFetch));
  EXPECT_TRUE(book.take("10.0.0.2", Hold::kFetch));  // another address has its own share
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(book.take("10.0.0.1", Hold::kConnection));
  EXPECT_FALSE(book.take("10.0.0.1", Hold::kConnection));
  book.release("10.0.0.1", Hold::kConnection);
  EXPECT_TRUE(book.take("10.0.0.1", Hold::kConnection));
  EXPECT_EQ(book.held("10.0.0.1", Hold::kConnection), 3u);
}

TEST(AddressBook, TicketsGiveBackAndForgetEmptyAddresses) {
  AddressBook book(AddressCaps{1, 1, 1, 1});
  {
    ASSERT_TRUE(book.take("a", Hold::kPending));
    AddressTicket t(&book, "a", Hold::kPending);
    AddressTicket moved = std::move(t);
    EXPECT_FALSE(t);
    EXPECT_TRUE(moved);
    EXPECT_EQ(book.held("a", Hold::kPending), 1u);
  }
  EXPECT_EQ(book.held("a", Hold::kPending), 0u);
  EXPECT_EQ(book.addresses(), 0u);  // nothing kept for an address that holds nothing
}

TEST(AddressBook, SessionsPerMinute) {
  AddressBook book(AddressCaps{1, 1, 1, 2});
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_TRUE(book.may_make_session("a", t0));
  EXPECT_TRUE(book.may_make_session("a", t0 + std::chrono::seconds(1)));
  EXPECT_FALSE(book.may_make_session("a", t0 + std::chrono::seconds(2)));
  EXPECT_TRUE(book.may_make_session("b", t0 + std::chrono::seconds(2)));
  EXPECT_TRUE(book.may_make_session("a", t0 + std::chrono::seconds(62)));
}

// Tickets are taken on the network thread and given back on fetch threads.
TEST(AddressBook, SafeFromManyThreads) {
  AddressBook book(AddressCaps{1000000, 1000000, 1000000, 1000000});
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&book, t] {
      for (int i = 0; i < 20000; ++i) {
        const std::string a = "10.0.0." + std::to_string((i + t) % 7);
        ASSERT_TRUE(book.take(a, Hold::kConnection));
        book.release(a, Hold::kConnection);
      }
    });
  for (auto& t : threads) t.join();
  EXPECT_EQ(book.addresses(), 0u);
}

}  // namespace
}  // namespace dancecraft::server
