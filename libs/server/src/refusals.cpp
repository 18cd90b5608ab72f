#include "refusals.hpp"

#include <cstdio>
#include <iostream>
#include <utility>

namespace dancecraft::server {

std::string_view to_string(Refusal r) {
  switch (r) {
    case Refusal::kMalformedRequest:
      return "malformed request";
    case Refusal::kBadHost:
      return "unknown host";
    case Refusal::kBadOrigin:
      return "foreign origin";
    case Refusal::kNotOperator:
      return "not the operator";
    case Refusal::kBadSession:
      return "bad session";
    case Refusal::kAddressBusy:
      return "address over its share";
    case Refusal::kServerFull:
      return "server full";
    case Refusal::kMethod:
      return "method not allowed";
    case Refusal::kUnknownSocket:
      return "unknown socket";
    case Refusal::kBadMessage:
      return "bad message";
    case Refusal::kAudioBusy:
      return "audio source busy";
    case Refusal::kAudioTooFast:
      return "audio too fast";
    case Refusal::kFetchRefused:
      return "avatar fetch refused";
    case Refusal::kInternal:
      return "handler failed";
    case Refusal::kCount:
      break;
  }
  return "?";
}

std::string escape_for_log(std::string_view text, std::size_t max) {
  std::string out;
  out.reserve(std::min(text.size(), max) + 8);
  for (const char ch : text) {
    if (out.size() >= max) {
      out += "...";
      break;
    }
    const auto c = static_cast<unsigned char>(ch);
    if (c >= 0x20 && c < 0x7f && c != '\\') {
      out += static_cast<char>(c);
    } else {
      char hex[8];
      std::snprintf(hex, sizeof hex, "\\x%02x", c);
      out += hex;
    }
  }
  return out;
}

void Refusals::refuse(Refusal reason, std::string_view detail) {
  const auto i = static_cast<std::size_t>(reason);
  if (i >= counts_.size()) return;
  ++counts_[i];
  const auto now = std::chrono::steady_clock::now();
  std::uint64_t suppressed = 0;
  {
    const std::lock_guard lock(log_mutex_);
    if (last_log_[i] != std::chrono::steady_clock::time_point{} &&
        now - last_log_[i] < log_every_) {
      ++since_log_[i];
      ++unlogged_;
      return;
    }
    last_log_[i] = now;
    suppressed = std::exchange(since_log_[i], 0);
  }
  std::string line = "dancecraft serve: refused (" + std::string(to_string(reason)) +
                     "): " + escape_for_log(detail);
  if (suppressed > 0) line += " [and " + std::to_string(suppressed) + " more since the last line]";
  std::cerr << line + "\n";
}

std::uint64_t Refusals::total() const {
  std::uint64_t n = 0;
  for (const auto& c : counts_) n += c.load();
  return n;
}

}  // namespace dancecraft::server
