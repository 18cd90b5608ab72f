#include "address_book.hpp"

#include <algorithm>

namespace dancecraft::server {

bool AddressBook::Entry::empty() const {
  return std::all_of(std::begin(held), std::end(held), [](std::size_t n) { return n == 0; }) &&
         made.empty();
}

std::size_t AddressBook::cap(Hold what) const {
  switch (what) {
    case Hold::kConnection:
      return caps_.connections;
    case Hold::kPending:
      return caps_.pending;
    case Hold::kFetch:
      return caps_.fetches;
    case Hold::kCount:
      break;
  }
  return 0;
}

bool AddressBook::take(const std::string& address, Hold what) {
  const std::lock_guard lock(mutex_);
  Entry& e = entries_[address];
  std::size_t& n = e.held[static_cast<std::size_t>(what)];
  if (n >= cap(what)) {
    if (e.empty()) entries_.erase(address);
    return false;
  }
  ++n;
  return true;
}

void AddressBook::release(const std::string& address, Hold what) {
  const std::lock_guard lock(mutex_);
  const auto it = entries_.find(address);
  if (it == entries_.end()) return;
  std::size_t& n = it->second.held[static_cast<std::size_t>(what)];
  if (n > 0) --n;
  if (it->second.empty()) entries_.erase(it);
}

bool AddressBook::may_make_session(const std::string& address,
                                   std::chrono::steady_clock::time_point now) {
  const std::lock_guard lock(mutex_);
  Entry& e = entries_[address];
  while (!e.made.empty() && now - e.made.front() > std::chrono::minutes(1)) e.made.pop_front();
  if (e.made.size() >= caps_.sessions_per_minute) return false;
  e.made.push_back(now);
  return true;
}

std::size_t AddressBook::held(const std::string& address, Hold what) const {
  const std::lock_guard lock(mutex_);
  const auto it = entries_.find(address);
  return it == entries_.end() ? 0 : it->second.held[static_cast<std::size_t>(what)];
}

std::size_t AddressBook::addresses() const {
  const std::lock_guard lock(mutex_);
  return entries_.size();
}

}  // namespace dancecraft::server
