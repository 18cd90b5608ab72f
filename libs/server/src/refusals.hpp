#pragma once
// Why the server turned one input away. Every refusal is counted by its reason and logged at
// most once per reason every few seconds (a flood must not become a flood of log lines), with
// the client's text escaped and cut short, so a hostile client can neither fill the disk nor
// write control characters into the operator's terminal. Private to the server.
#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>
#include <string_view>

namespace dancecraft::server {

enum class Refusal : std::uint8_t {
  kMalformedRequest,  // HTTP that does not parse, or is over a size limit
  kBadHost,           // a Host header this server does not serve (DNS rebinding)
  kBadOrigin,         // a WebSocket upgrade from another site's page
  kNotOperator,       // an operator's endpoint without the operator's token
  kBadSession,        // a session name that is invalid, unknown, or one too many
  kAddressBusy,       // this address holds its share of connections, sessions or fetches
  kServerFull,        // the server holds all the connections it may
  kMethod,            // a method other than GET/HEAD
  kUnknownSocket,     // a WebSocket upgrade to a path that is not a socket
  kBadMessage,        // a WebSocket message that breaks its protocol (JSON, PCM layout)
  kAudioBusy,         // a second audio source for a session that has one
  kAudioTooFast,      // audio beyond real time (dropped, counted in samples)
  kFetchRefused,      // an avatar fetch that failed
  kInternal,          // a handler threw: the connection goes, the server stays
  kCount
};

std::string_view to_string(Refusal r);

// `text` as printable ASCII of at most `max` characters: control and non-ASCII bytes become
// \xNN, so a client's string cannot move the cursor of the terminal that shows the log.
std::string escape_for_log(std::string_view text, std::size_t max = 160);

class Refusals {
 public:
  explicit Refusals(std::chrono::milliseconds log_every = std::chrono::seconds(5))
      : log_every_(log_every) {}
  // Counts one refusal and logs it (to stderr) unless this reason was logged recently;
  // `detail` is the client's or the handler's text (escaped here).
  void refuse(Refusal reason, std::string_view detail);
  std::uint64_t count(Refusal reason) const {
    return counts_[static_cast<std::size_t>(reason)].load();
  }
  std::uint64_t total() const;
  // Lines suppressed since the last one written, over all reasons (for the tests).
  std::uint64_t unlogged() const { return unlogged_.load(); }

 private:
  std::chrono::milliseconds log_every_;
  std::array<std::atomic<std::uint64_t>, static_cast<std::size_t>(Refusal::kCount)> counts_{};
  std::mutex log_mutex_;
  std::array<std::chrono::steady_clock::time_point, static_cast<std::size_t>(Refusal::kCount)>
      last_log_{};
  std::array<std::uint64_t, static_cast<std::size_t>(Refusal::kCount)> since_log_{};
  std::atomic<std::uint64_t> unlogged_{0};
};

}  // namespace dancecraft::server
