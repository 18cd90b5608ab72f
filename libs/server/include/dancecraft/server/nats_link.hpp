#pragma once
// A gathering past one machine (issue 8): pose frames through NATS core pub/sub (libnats).
// The conductor publishes every frame of every session on `gathering_subject(session)`; edges
// subscribe to all of them and fan the frames out to their own viewers (Server::deliver).
//
// The link connects in the background and never blocks its caller on the network: while NATS
// is absent or lost it retries with backoff (a log line names the URL on each change of
// state), frames published meanwhile are dropped and counted (live frames are worth nothing
// late), and a kiosk's own sessions are unaffected.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <string_view>

namespace dancecraft::server {

// "dancecraft.gathering.<session>.frames"; the session name is Server's (letters, digits,
// '-', '_'), so it is always one subject token.
std::string gathering_subject(std::string_view session);
// The session named by such a subject, or "" when the subject is not of that form.
std::string session_of_subject(std::string_view subject);
inline constexpr std::string_view kAllGatherings = "dancecraft.gathering.*.frames";

struct NatsCounters {
  bool connected = false;
  std::uint64_t published = 0, dropped = 0, received = 0, disconnects = 0, reconnects = 0;
};

class NatsLink {
 public:
  // Starts connecting to `url` ("nats://127.0.0.1:4222"); returns at once. Throws Error naming
  // the URL only for a URL libnats cannot parse.
  explicit NatsLink(const std::string& url);
  ~NatsLink();
  NatsLink(const NatsLink&) = delete;
  NatsLink& operator=(const NatsLink&) = delete;

  // Never blocks on the network; dropped (counted) while not connected.
  void publish(const std::string& subject, std::span<const std::byte> data);
  // `on_message(subject, data)` runs on libnats' delivery thread for every message on
  // `subject` (wildcards allowed), from now on and again after each reconnect. Messages
  // beyond `pending_limit` queued for a slow handler are dropped by libnats.
  using Handler = std::function<void(std::string_view subject, std::span<const std::byte> data)>;
  void subscribe(const std::string& subject, Handler on_message, int pending_limit = 512);
  NatsCounters counters() const;
  const std::string& url() const { return url_; }

  struct Impl;

 private:
  std::string url_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dancecraft::server
