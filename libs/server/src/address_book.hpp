#pragma once
// What each client address holds: open connections, requests still being read (a slowloris
// holds those), avatar fetches in flight, and sessions it made in the last minute. Each has a
// cap, so one address (one attacker) cannot take what every other visitor needs; the caps are
// generous because a whole venue may share one address behind its NAT. Thread-safe: tickets
// are taken on the network thread and may be given back on a fetch thread. Private to the
// server.
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <mutex>
#include <string>
#include <unordered_map>
#include <utility>

namespace dancecraft::server {

struct AddressCaps {
  std::size_t connections = 1024;        // open sockets, upgraded ones included
  std::size_t pending = 512;             // connections whose request is still being read
  std::size_t fetches = 2;               // avatar fetches in flight
  std::size_t sessions_per_minute = 20;  // sessions made (operators are not counted)
};

enum class Hold : std::uint8_t { kConnection, kPending, kFetch, kCount };

class AddressBook {
 public:
  explicit AddressBook(AddressCaps caps = {}) : caps_(caps) {}
  void set_caps(AddressCaps caps) {
    const std::lock_guard lock(mutex_);
    caps_ = caps;
  }
  // One more `what` for `address` if under its cap (then give it back with release()).
  bool take(const std::string& address, Hold what);
  void release(const std::string& address, Hold what);
  // Whether `address` may make one more session now (and counts it if so).
  bool may_make_session(const std::string& address, std::chrono::steady_clock::time_point now);
  std::size_t held(const std::string& address, Hold what) const;
  std::size_t addresses() const;
  const AddressCaps& caps() const { return caps_; }

 private:
  struct Entry {
    std::size_t held[static_cast<std::size_t>(Hold::kCount)] = {};
    std::deque<std::chrono::steady_clock::time_point> made;  // sessions in the last minute
    bool empty() const;
  };
  std::size_t cap(Hold what) const;
  AddressCaps caps_;
  mutable std::mutex mutex_;
  std::unordered_map<std::string, Entry> entries_;
};

// A held thing, given back when the ticket goes (move-only).
class AddressTicket {
 public:
  AddressTicket() = default;
  AddressTicket(AddressBook* book, std::string address, Hold what)
      : book_(book), address_(std::move(address)), what_(what) {}
  AddressTicket(AddressTicket&& o) noexcept
      : book_(std::exchange(o.book_, nullptr)), address_(std::move(o.address_)), what_(o.what_) {}
  AddressTicket& operator=(AddressTicket&& o) noexcept {
    if (this != &o) {
      reset();
      book_ = std::exchange(o.book_, nullptr);
      address_ = std::move(o.address_);
      what_ = o.what_;
    }
    return *this;
  }
  AddressTicket(const AddressTicket&) = delete;
  AddressTicket& operator=(const AddressTicket&) = delete;
  ~AddressTicket() { reset(); }
  void reset() {
    if (book_) book_->release(address_, what_);
    book_ = nullptr;
  }
  explicit operator bool() const { return book_ != nullptr; }

 private:
  AddressBook* book_ = nullptr;
  std::string address_;
  Hold what_ = Hold::kConnection;
};

}  // namespace dancecraft::server
