#include "dancecraft/server/nats_link.hpp"

#include <nats/nats.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <iostream>
#include <mutex>
#include <vector>

#include "dancecraft/core/error.hpp"

namespace dancecraft::server {

namespace {
constexpr std::string_view kPrefix = "dancecraft.gathering.";
constexpr std::string_view kSuffix = ".frames";
}  // namespace

std::string gathering_subject(std::string_view session) {
  return std::string(kPrefix) + std::string(session) + std::string(kSuffix);
}

std::string session_of_subject(std::string_view s) {
  if (s.size() <= kPrefix.size() + kSuffix.size() || s.substr(0, kPrefix.size()) != kPrefix ||
      s.substr(s.size() - kSuffix.size()) != kSuffix)
    return "";
  const std::string_view name = s.substr(kPrefix.size(), s.size() - kPrefix.size() - kSuffix.size());
  if (name.size() > 40) return "";
  for (char c : name)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_')) return "";
  return std::string(name);
}

struct Subscription {
  NatsLink::Handler handler;
  natsSubscription* sub = nullptr;
  std::atomic<std::uint64_t>* received = nullptr;
};

struct NatsLink::Impl {
  std::string url;
  natsOptions* options = nullptr;
  natsConnection* conn = nullptr;
  std::atomic<bool> connected{false};
  std::atomic<std::uint64_t> published{0}, dropped{0}, received{0}, disconnects{0}, reconnects{0};
  std::mutex subs_mutex;
  std::vector<std::unique_ptr<Subscription>> subs;

  static void on_connected(natsConnection*, void* closure) {
    auto* self = static_cast<Impl*>(closure);
    self->connected = true;
    std::cerr << "dancecraft: NATS " << self->url << ": connected\n";
  }
  static void on_disconnected(natsConnection*, void* closure) {
    auto* self = static_cast<Impl*>(closure);
    if (self->connected.exchange(false)) {
      ++self->disconnects;
      std::cerr << "dancecraft: NATS " << self->url << ": connection lost; reconnecting with backoff\n";
    }
  }
  static void on_reconnected(natsConnection*, void* closure) {
    auto* self = static_cast<Impl*>(closure);
    self->connected = true;
    ++self->reconnects;
    std::cerr << "dancecraft: NATS " << self->url << ": reconnected\n";
  }
  static void on_message(natsConnection*, natsSubscription*, natsMsg* msg, void* closure) {
    auto* s = static_cast<Subscription*>(closure);
    ++*s->received;
    const char* subject = natsMsg_GetSubject(msg);
    const auto* data = reinterpret_cast<const std::byte*>(natsMsg_GetData(msg));
    const auto n = static_cast<std::size_t>(std::max(0, natsMsg_GetDataLength(msg)));
    try {
      s->handler(subject ? subject : "", std::span<const std::byte>(data, n));
    } catch (const std::exception& e) {
      std::cerr << "dancecraft: NATS message on " << (subject ? subject : "?") << " dropped: " << e.what() << "\n";
    }
    natsMsg_Destroy(msg);
  }
};

NatsLink::NatsLink(const std::string& url) : url_(url), impl_(std::make_unique<Impl>()) {
  impl_->url = url;
  const auto check = [&](natsStatus s, const char* what) {
    if (s != NATS_OK) fail(url, std::string(what) + ": " + natsStatus_GetText(s));
  };
  check(natsOptions_Create(&impl_->options), "options");
  check(natsOptions_SetURL(impl_->options, url.c_str()), "URL");
  // Reconnect for ever with backoff (250 ms, jittered), and never buffer frames meanwhile.
  check(natsOptions_SetAllowReconnect(impl_->options, true), "reconnect");
  check(natsOptions_SetMaxReconnect(impl_->options, -1), "reconnect");
  check(natsOptions_SetReconnectWait(impl_->options, 250), "reconnect wait");
  check(natsOptions_SetReconnectJitter(impl_->options, 100, 1000), "reconnect jitter");
  check(natsOptions_SetTimeout(impl_->options, 2000), "timeout");
  check(natsOptions_SetDisconnectedCB(impl_->options, &Impl::on_disconnected, impl_.get()), "callback");
  check(natsOptions_SetReconnectedCB(impl_->options, &Impl::on_reconnected, impl_.get()), "callback");
  check(natsOptions_SetRetryOnFailedConnect(impl_->options, true, &Impl::on_connected, impl_.get()), "retry");
  const natsStatus s = natsConnection_Connect(&impl_->conn, impl_->options);
  if (s == NATS_OK) {
    impl_->connected = true;
    std::cerr << "dancecraft: NATS " << url << ": connected\n";
  } else if (s == NATS_NOT_YET_CONNECTED) {
    std::cerr << "dancecraft: NATS " << url << ": not reachable yet; retrying with backoff\n";
  } else {
    natsOptions_Destroy(impl_->options);
    fail(url, std::string("cannot use NATS: ") + natsStatus_GetText(s));
  }
}

NatsLink::~NatsLink() {
  {
    std::lock_guard lock(impl_->subs_mutex);
    for (auto& s : impl_->subs)
      if (s->sub) {
        natsSubscription_Unsubscribe(s->sub);
        natsSubscription_Destroy(s->sub);
      }
  }
  if (impl_->conn) {
    natsConnection_Close(impl_->conn);
    natsConnection_Destroy(impl_->conn);
  }
  natsOptions_Destroy(impl_->options);
  // The subscriptions' closures (impl_->subs) outlive every callback: Destroy above waits.
}

void NatsLink::publish(const std::string& subject, std::span<const std::byte> data) {
  if (!impl_->connected || natsConnection_Status(impl_->conn) != NATS_CONN_STATUS_CONNECTED) {
    ++impl_->dropped;
    return;
  }
  const natsStatus s = natsConnection_Publish(impl_->conn, subject.c_str(), data.data(), static_cast<int>(data.size()));
  if (s == NATS_OK) ++impl_->published;
  else ++impl_->dropped;
}

void NatsLink::subscribe(const std::string& subject, Handler on_message, int pending_limit) {
  auto s = std::make_unique<Subscription>();
  s->handler = std::move(on_message);
  s->received = &impl_->received;
  natsStatus st = natsConnection_Subscribe(&s->sub, impl_->conn, subject.c_str(), &Impl::on_message, s.get());
  if (st == NATS_OK) st = natsSubscription_SetPendingLimits(s->sub, pending_limit, pending_limit * 4096);
  if (st != NATS_OK) fail(url_, "cannot subscribe to " + subject + ": " + natsStatus_GetText(st));
  std::lock_guard lock(impl_->subs_mutex);
  impl_->subs.push_back(std::move(s));
}

NatsCounters NatsLink::counters() const {
  NatsCounters c;
  c.connected = impl_->connected;
  c.published = impl_->published;
  c.dropped = impl_->dropped;
  c.received = impl_->received;
  c.disconnects = impl_->disconnects;
  c.reconnects = impl_->reconnects;
  return c;
}

}  // namespace dancecraft::server
