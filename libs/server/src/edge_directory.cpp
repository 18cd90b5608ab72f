#include "dancecraft/server/edge_directory.hpp"

#include <algorithm>
#include <nlohmann/json.hpp>

#include "dancecraft/core/error.hpp"
#include "json_input.hpp"

namespace dancecraft::server {

namespace {
constexpr std::size_t kMaxUrl = 200;
constexpr double kMaxViewers = 1e7;

}  // namespace

bool EdgeDirectory::valid_url(std::string_view u) {
  if (u.size() > kMaxUrl) return false;
  if (u.rfind("http://", 0) != 0 && u.rfind("https://", 0) != 0) return false;
  const std::size_t host = u.find("://") + 3;
  if (host >= u.size()) return false;
  return std::all_of(u.begin(), u.end(),
                     [](char c) { return c > 0x20 && c < 0x7f && c != '"' && c != '\\'; });
}

std::string EdgeDirectory::announcement(std::string_view url, std::size_t viewers, bool leaving) {
  nlohmann::json j{{"url", url}, {"viewers", viewers}};
  if (leaving) j["leaving"] = true;
  return j.dump();
}

bool EdgeDirectory::heard(std::span<const std::byte> message, Clock::time_point now) {
  // Anyone who may publish on the subject can send anything: read it strictly.
  static const Schema schema = Schema("edge announcement")
                                   .text("url", kMaxUrl)
                                   .number("viewers", 0, kMaxViewers)
                                   .boolean("leaving");
  const std::string_view text(reinterpret_cast<const char*>(message.data()), message.size());
  nlohmann::json j;
  bool ok = false;
  try {
    j = parse_object(text, schema.source(), 1024, 2);
    schema.validate(j);
    ok = valid_url(j["url"].get<std::string>());
  } catch (const Error&) {
    ok = false;
  }
  std::lock_guard lock(mutex_);
  if (!ok) {
    ++malformed_;
    return false;
  }
  forget_expired(now);
  const std::string url = j["url"].get<std::string>();
  if (j.contains("leaving") && j["leaving"].is_boolean() && j["leaving"].get<bool>()) {
    edges_.erase(url);
    return true;
  }
  const auto it = edges_.find(url);
  if (it == edges_.end() && edges_.size() >= kMaxEdges) {
    ++malformed_;  // full of live edges: a newcomer waits until one expires
    return false;
  }
  edges_[url] = Entry{static_cast<std::size_t>(j["viewers"].get<double>()), now};
  return true;
}

void EdgeDirectory::forget_expired(Clock::time_point now) {
  const auto limit = std::chrono::duration<double>(expiry_s_);
  std::erase_if(edges_, [&](const auto& e) { return now - e.second.seen > limit; });
}

std::vector<EdgeInfo> EdgeDirectory::live(Clock::time_point now) const {
  std::vector<EdgeInfo> out;
  {
    std::lock_guard lock(mutex_);
    const auto limit = std::chrono::duration<double>(expiry_s_);
    for (const auto& [url, e] : edges_)
      if (now - e.seen <= limit)
        out.push_back({url, e.viewers, std::chrono::duration<double>(now - e.seen).count()});
  }
  std::stable_sort(out.begin(), out.end(),
                   [](const EdgeInfo& a, const EdgeInfo& b) { return a.viewers < b.viewers; });
  return out;
}

std::string EdgeDirectory::json(Clock::time_point now) const {
  nlohmann::json list = nlohmann::json::array();
  for (const EdgeInfo& e : live(now))
    list.push_back({{"url", e.url}, {"viewers", e.viewers}, {"age_s", e.age_s}});
  return nlohmann::json{{"edges", list}}.dump();
}

std::uint64_t EdgeDirectory::malformed() const {
  std::lock_guard lock(mutex_);
  return malformed_;
}

}  // namespace dancecraft::server
