#pragma once
// Which edges of a gathering are alive (issue 8), so a viewer whose edge dies can move to
// another. Each edge announces itself on `kEdgeSubject` every second (`announcement()`: its
// public URL and how many viewers it holds); every edge and the conductor keep what they hear
// here, and serve it as GET /api/edges. An edge not heard from for `expiry_s` is gone.
//
// Anyone who may publish on the NATS server can announce an edge, and the pages that fail over
// will go there: restrict publishing on kEdgeSubject with NATS permissions where that matters.
// Announcements come from the network: a malformed one (not JSON, no http(s) URL, a URL over
// 200 characters or with control characters, a negative or absurd viewer count) is dropped
// and counted, and the directory holds at most `kMaxEdges`, so a flood of made-up edges cannot
// grow it without bound.
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <map>
#include <mutex>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace dancecraft::server {

inline constexpr std::string_view kEdgeSubject = "dancecraft.edges";

struct EdgeInfo {
  std::string url;  // as browsers reach it: "http://host:port"
  std::size_t viewers = 0;
  double age_s = 0;  // since it was last heard
};

class EdgeDirectory {
 public:
  using Clock = std::chrono::steady_clock;
  static constexpr std::size_t kMaxEdges = 256;

  explicit EdgeDirectory(double expiry_s = 3.0) : expiry_s_(expiry_s) {}

  // The message an edge publishes about itself; `leaving`: its last, as it shuts down, so
  // the others forget it at once instead of after expiry_s.
  static std::string announcement(std::string_view url, std::size_t viewers, bool leaving = false);
  // Whether `url` is one a directory accepts: http(s), a host, printable, at most 200 bytes.
  static bool valid_url(std::string_view url);
  // One message heard on kEdgeSubject; false (and counted) when it is malformed.
  bool heard(std::span<const std::byte> message, Clock::time_point now = Clock::now());
  // The edges heard within expiry_s, fewest viewers first (ties by URL): the order in which
  // a viewer that lost its edge should try them.
  std::vector<EdgeInfo> live(Clock::time_point now = Clock::now()) const;
  // {"edges": [{"url", "viewers", "age_s"}...]} of live().
  std::string json(Clock::time_point now = Clock::now()) const;
  std::uint64_t malformed() const;

 private:
  struct Entry {
    std::size_t viewers = 0;
    Clock::time_point seen;
  };
  void forget_expired(Clock::time_point now);  // with mutex_ held

  double expiry_s_;
  mutable std::mutex mutex_;
  std::map<std::string, Entry> edges_;
  std::uint64_t malformed_ = 0;
};

}  // namespace dancecraft::server
