#include "dancecraft/server/nats_link.hpp"

#include <nats/nats.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <fstream>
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
  const std::string_view name =
      s.substr(kPrefix.size(), s.size() - kPrefix.size() - kSuffix.size());
  if (name.size() > 40) return "";
  for (char c : name)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_')) return "";
  return std::string(name);
}

std::string redact_nats_url(std::string_view urls) {
  std::string out;
  std::size_t from = 0;
  while (true) {
    const std::size_t comma = urls.find(',', from);
    const std::string_view url =
        urls.substr(from, comma == std::string_view::npos ? urls.npos : comma - from);
    const std::size_t scheme = url.find("://");
    const std::size_t begin = scheme == std::string_view::npos ? 0 : scheme + 3;
    const std::size_t end = std::min(url.find_first_of("/?#", begin), url.size());
    // The last '@' of the authority: a password may hold '@' itself.
    const std::size_t at = url.substr(begin, end - begin).rfind('@');
    if (at == std::string_view::npos) {
      out += url;
    } else {
      const std::string_view userinfo = url.substr(begin, at);
      const std::size_t colon = userinfo.find(':');
      out += url.substr(0, begin);
      out += colon == std::string_view::npos ? std::string("***")
                                             : std::string(userinfo.substr(0, colon)) + ":***";
      out += url.substr(begin + at);
    }
    if (comma == std::string_view::npos) break;
    out += ',';
    from = comma + 1;
  }
  return out;
}

std::string_view to_string(NatsState state) {
  switch (state) {
    case NatsState::connecting:
      return "connecting";
    case NatsState::connected:
      return "connected";
    case NatsState::reconnecting:
      return "reconnecting";
    case NatsState::refused:
      return "refused";
  }
  return "?";
}

namespace {

// Whether any of the comma-separated URLs carries user information (user:password@, token@).
bool url_has_credentials(std::string_view urls) { return redact_nats_url(urls) != urls; }

// The lines of a small text file, trimmed; throws naming the file (never its content).
std::vector<std::string> read_lines(const std::string& file, std::string_view what) {
  std::ifstream in(file);
  if (!in) fail(file, "cannot read the " + std::string(what));
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) {
    const auto first = line.find_first_not_of(" \t\r");
    const auto last = line.find_last_not_of(" \t\r");
    if (first != std::string::npos) lines.push_back(line.substr(first, last - first + 1));
  }
  return lines;
}

// An NKey file's user seed ("SU" and 56 more) or public key ("U" and 55 more), or "".
std::string nkey_line(const std::vector<std::string>& lines, std::string_view prefix,
                      std::size_t size) {
  for (const std::string& l : lines)
    if (l.size() == size && l.compare(0, prefix.size(), prefix) == 0) return l;
  return "";
}

// Counted events are logged on the 1st, 10th, 100th ... occurrence: a stranger flooding
// refused publishes, or a handler far behind, must not flood the log as well.
bool worth_logging(std::uint64_t n) {
  while (n >= 10 && n % 10 == 0) n /= 10;
  return n == 1;
}

}  // namespace

// What libnats' connection callbacks touch. They run on libnats' own thread, and may run
// after natsConnection_Destroy has returned: the closed callback comes last, even then. So
// this outlives the link, and whichever ends last, the link or the closed callback, frees it.
struct Events {
  std::string shown_url;  // redacted: the only form of the URL that is ever printed
  std::string nkey_file;
  std::atomic<NatsState> state{NatsState::connecting};
  std::atomic<bool> closing{false};  // the link is closing its connection: nothing to report
  std::atomic<std::uint64_t> disconnects{0}, reconnects{0}, refused{0}, slow_consumer_reports{0};
  std::mutex end_mutex;
  bool link_gone = false, closed = false;

  void log(std::string_view what) const {
    std::cerr << "dancecraft: NATS " << shown_url << ": " << what << "\n";
  }

  static void on_connected(natsConnection*, void* closure) {
    auto* self = static_cast<Events*>(closure);
    self->state = NatsState::connected;
    self->log("connected");
  }
  static void on_disconnected(natsConnection*, void* closure) {
    auto* self = static_cast<Events*>(closure);
    if (self->closing) return;
    NatsState was = NatsState::connected;
    if (self->state.compare_exchange_strong(was, NatsState::reconnecting)) {
      ++self->disconnects;
      self->log("connection lost; reconnecting with backoff");
    }
  }
  static void on_reconnected(natsConnection*, void* closure) {
    auto* self = static_cast<Events*>(closure);
    self->state = NatsState::connected;
    ++self->reconnects;
    self->log("reconnected");
  }
  // libnats closes a connection for good only when asked to (the link's destructor) or when it
  // gave up on every server: one that refused this link's credentials (an authorization
  // violation) or its TLS is struck from the list rather than tried again.
  static void on_closed(natsConnection*, void* closure) {
    auto* self = static_cast<Events*>(closure);
    if (!self->closing) {
      self->state = NatsState::refused;
      self->log(
          "refused (by the server's authorization, or TLS on either side); not retrying. Check the "
          "credentials "
          "(--nats-user and DANCECRAFT_NATS_PASSWORD, DANCECRAFT_NATS_TOKEN, --nats-nkey, "
          "--nats-creds) and the "
          "TLS options (--nats-tls, --nats-ca, --nats-cert, --nats-key)");
    }
    bool last;
    {
      std::lock_guard lock(self->end_mutex);
      self->closed = true;
      last = self->link_gone;
    }
    if (last) delete self;
  }
  // The link is gone, its connection closed and destroyed.
  static void release(Events* self) {
    bool last;
    {
      std::lock_guard lock(self->end_mutex);
      self->link_gone = true;
      last = self->closed;
    }
    if (last) delete self;
  }
  // Asynchronous errors: the server's permission refusals, and full delivery queues.
  static void on_error(natsConnection* nc, natsSubscription*, natsStatus err, void* closure) {
    auto* self = static_cast<Events*>(closure);
    if (err == NATS_NOT_PERMITTED) {
      const std::uint64_t n = ++self->refused;
      if (!worth_logging(n)) return;
      const char* text = nullptr;
      natsConnection_GetLastError(nc, &text);  // "Permissions Violation for Publish to "SUBJECT""
      self->log(std::string(text && *text ? text : "permissions violation") +
                " (refused by the server, " + std::to_string(n) + " so far); going on");
    } else if (err == NATS_SLOW_CONSUMER) {
      if (worth_logging(++self->slow_consumer_reports))
        self->log(
            "a subscriber fell behind: its delivery queue is full and messages are dropped "
            "(counted)");
    } else {
      self->log(std::string("asynchronous error: ") + natsStatus_GetText(err));
    }
  }
  static natsStatus sign_nonce(char** error_text, unsigned char** signature, int* signature_length,
                               const char* nonce, void* closure) {
    auto* self = static_cast<Events*>(closure);
    // Read for each connection, so the seed is in memory only while it signs.
    std::string seed;
    try {
      seed = nkey_line(read_lines(self->nkey_file, "NKey seed file"), "SU", 58);
    } catch (const Error&) {
    }
    if (seed.empty()) {
      *error_text = strdup(("no NKey seed in " + self->nkey_file).c_str());
      return NATS_ERR;
    }
    const natsStatus s = nats_Sign(seed.c_str(), nonce, signature, signature_length);
    std::fill(seed.begin(), seed.end(), '\0');
    return s;
  }
};

struct Subscription {
  NatsLink::Handler handler;
  natsSubscription* sub = nullptr;
  std::atomic<std::uint64_t>* received = nullptr;
  // Set by libnats once the subscription is closed and its handler has returned for the last
  // time: only then may this (the handler's closure) go.
  std::mutex m;
  std::condition_variable cv;
  bool complete = false;

  static void on_complete(void* closure) {
    auto* self = static_cast<Subscription*>(closure);
    std::lock_guard lock(self->m);
    self->complete = true;
    self->cv.notify_all();
  }
};

struct NatsLink::Impl {
  Events* events = new Events;
  std::string nkey_public;
  natsOptions* options = nullptr;
  natsConnection* conn = nullptr;
  std::atomic<std::uint64_t> published{0}, dropped{0}, received{0};
  mutable std::mutex subs_mutex;
  std::vector<std::unique_ptr<Subscription>> subs;

  static void on_message(natsConnection*, natsSubscription*, natsMsg* msg, void* closure) {
    auto* s = static_cast<Subscription*>(closure);
    ++*s->received;
    const char* subject = natsMsg_GetSubject(msg);
    const auto* data = reinterpret_cast<const std::byte*>(natsMsg_GetData(msg));
    const auto n = static_cast<std::size_t>(std::max(0, natsMsg_GetDataLength(msg)));
    try {
      s->handler(subject ? subject : "", std::span<const std::byte>(data, n));
    } catch (const std::exception& e) {
      std::cerr << "dancecraft: NATS message on " << (subject ? subject : "?")
                << " dropped: " << e.what() << "\n";
    }
    natsMsg_Destroy(msg);
  }

  // Credentials and TLS onto `options`; throws naming the option or the file, never a secret.
  void secure(const NatsOptions& o) {
    std::vector<std::string> sources;
    if (url_has_credentials(o.url)) sources.push_back("the URL's user information");
    if (!o.user.empty()) sources.push_back("a user (--nats-user)");
    if (!o.token.empty()) sources.push_back("a token (--nats-token or DANCECRAFT_NATS_TOKEN)");
    if (!o.nkey_file.empty()) sources.push_back("an NKey (--nats-nkey)");
    if (!o.creds_file.empty()) sources.push_back("a creds file (--nats-creds)");
    if (sources.size() > 1) {
      std::string list;
      for (const std::string& x : sources) list += (list.empty() ? "" : ", ") + x;
      fail(events->shown_url,
           "NATS credentials from more than one source (" + list + "): give one");
    }
    if (!o.password.empty() && o.user.empty())
      fail(events->shown_url, "a NATS password needs a user name (--nats-user)");
    const auto check = [&](natsStatus s, std::string_view source, std::string_view what) {
      if (s == NATS_OK) return;
      const char* detail = nats_GetLastError(nullptr);
      fail(source, std::string(what) + ": " + natsStatus_GetText(s) +
                       (detail && *detail ? std::string(" (") + detail + ")" : std::string()));
    };
    if (!o.user.empty())
      check(natsOptions_SetUserInfo(options, o.user.c_str(), o.password.c_str()), events->shown_url,
            "NATS user");
    if (!o.token.empty())
      check(natsOptions_SetToken(options, o.token.c_str()), events->shown_url, "NATS token");
    if (!o.nkey_file.empty()) {
      const std::vector<std::string> lines = read_lines(o.nkey_file, "NKey seed file");
      if (nkey_line(lines, "SU", 58).empty())
        fail(o.nkey_file, "no NKey user seed (a line of 58 characters starting SU) in the file");
      nkey_public = nkey_line(lines, "U", 56);
      if (nkey_public.empty())
        fail(o.nkey_file,
             "no NKey public key (a line of 56 characters starting U) beside the seed; `nk -gen "
             "user -pubout` "
             "prints both");
      events->nkey_file = o.nkey_file;
      check(natsOptions_SetNKey(options, nkey_public.c_str(), &Events::sign_nonce, events),
            o.nkey_file, "NKey");
    }
    if (!o.creds_file.empty()) {
      read_lines(o.creds_file, "NATS creds file");  // readable now, not only at the first connect
      check(natsOptions_SetUserCredentialsFromFiles(options, o.creds_file.c_str(), nullptr),
            o.creds_file, "NATS creds file");
    }
    const bool tls_scheme = o.url.find("tls://") != std::string::npos;
    if (o.cert_file.empty() != o.key_file.empty())
      fail(o.cert_file.empty() ? o.key_file : o.cert_file,
           "a TLS client certificate needs its key and the key its certificate (--nats-cert and "
           "--nats-key)");
    if (o.tls || tls_scheme || !o.ca_file.empty() || !o.cert_file.empty()) {
      check(natsOptions_SetSecure(options, true), events->shown_url, "TLS");
      if (!o.ca_file.empty())
        check(natsOptions_LoadCATrustedCertificates(options, o.ca_file.c_str()), o.ca_file,
              "not a readable PEM file of CA certificates");
      if (!o.cert_file.empty())
        check(natsOptions_LoadCertificatesChain(options, o.cert_file.c_str(), o.key_file.c_str()),
              o.cert_file,
              "the TLS client certificate and its key (" + o.key_file + ") cannot be loaded");
    }
  }
};

NatsLink::NatsLink(const NatsOptions& o) : url_(o.url), impl_(std::make_unique<Impl>()) {
  Events* events = impl_->events;
  events->shown_url = redact_nats_url(o.url);
  const std::string& shown = events->shown_url;
  const auto check = [&](natsStatus s, const char* what) {
    if (s != NATS_OK) fail(shown, std::string(what) + ": " + natsStatus_GetText(s));
  };
  try {
    check(natsOptions_Create(&impl_->options), "options");
    check(natsOptions_SetURL(impl_->options, o.url.c_str()), "URL");
    impl_->secure(o);
    // Reconnect for ever with backoff (250 ms, jittered), and never buffer frames meanwhile.
    check(natsOptions_SetAllowReconnect(impl_->options, true), "reconnect");
    check(natsOptions_SetMaxReconnect(impl_->options, -1), "reconnect");
    check(natsOptions_SetReconnectWait(impl_->options, 250), "reconnect wait");
    check(natsOptions_SetReconnectJitter(impl_->options, 100, 1000), "reconnect jitter");
    check(natsOptions_SetTimeout(impl_->options, 2000), "timeout");
    check(natsOptions_SetDisconnectedCB(impl_->options, &Events::on_disconnected, events),
          "callback");
    check(natsOptions_SetReconnectedCB(impl_->options, &Events::on_reconnected, events),
          "callback");
    check(natsOptions_SetClosedCB(impl_->options, &Events::on_closed, events), "callback");
    check(natsOptions_SetErrorHandler(impl_->options, &Events::on_error, events), "callback");
    check(natsOptions_SetRetryOnFailedConnect(impl_->options, true, &Events::on_connected, events),
          "retry");
  } catch (...) {
    natsOptions_Destroy(impl_->options);
    delete events;  // no connection: no callback will come
    throw;
  }
  const natsStatus s = natsConnection_Connect(&impl_->conn, impl_->options);
  if (s == NATS_OK) {
    events->state = NatsState::connected;
    events->log("connected");
  } else if (s == NATS_NOT_YET_CONNECTED) {
    // Not when refused already: the closed callback can run before Connect returns.
    if (events->state == NatsState::connecting)
      events->log("not reachable yet; retrying with backoff");
  } else {
    natsOptions_Destroy(impl_->options);
    // `events` stays: libnats may still call back about the connection it tried.
    fail(shown, std::string("cannot use NATS: ") + natsStatus_GetText(s));
  }
}

namespace {
NatsOptions with_url(const std::string& url) {
  NatsOptions o;
  o.url = url;
  return o;
}
}  // namespace

NatsLink::NatsLink(const std::string& url) : NatsLink(with_url(url)) {}

NatsLink::~NatsLink() {
  impl_->events->closing = true;
  {
    std::lock_guard lock(impl_->subs_mutex);
    for (auto& s : impl_->subs) {
      if (!s->sub) continue;
      natsSubscription_Unsubscribe(s->sub);
      std::unique_lock sl(s->m);
      // Bounded: a handler that never returns must not hang the process as well.
      s->cv.wait_for(sl, std::chrono::seconds(5), [&] { return s->complete; });
    }
    for (auto& s : impl_->subs)
      if (s->sub) natsSubscription_Destroy(s->sub);
  }
  if (impl_->conn) {
    natsConnection_Close(impl_->conn);
    natsConnection_Destroy(impl_->conn);
  }
  natsOptions_Destroy(impl_->options);
  Events::release(impl_->events);
}

void NatsLink::publish(const std::string& subject, std::span<const std::byte> data) {
  if (impl_->events->state != NatsState::connected ||
      natsConnection_Status(impl_->conn) != NATS_CONN_STATUS_CONNECTED) {
    ++impl_->dropped;
    return;
  }
  const natsStatus s = natsConnection_Publish(impl_->conn, subject.c_str(), data.data(),
                                              static_cast<int>(data.size()));
  if (s == NATS_OK)
    ++impl_->published;
  else
    ++impl_->dropped;
}

void NatsLink::subscribe(const std::string& subject, Handler on_message, int pending_messages,
                         int pending_bytes) {
  auto s = std::make_unique<Subscription>();
  s->handler = std::move(on_message);
  s->received = &impl_->received;
  natsStatus st =
      natsConnection_Subscribe(&s->sub, impl_->conn, subject.c_str(), &Impl::on_message, s.get());
  // A connection the server refused is closed for good, and said so: nothing to subscribe on.
  if (st == NATS_CONNECTION_CLOSED && impl_->events->state == NatsState::refused) return;
  if (st == NATS_OK)
    st = natsSubscription_SetPendingLimits(s->sub, pending_messages, pending_bytes);
  if (st == NATS_OK) {
    st = natsSubscription_SetOnCompleteCB(s->sub, &Subscription::on_complete, s.get());
    if (st ==
        NATS_INVALID_SUBSCRIPTION) {  // closed already, with its connection: no handler to wait for
      s->complete = true;
      st = NATS_OK;
    }
  }
  if (st != NATS_OK) {
    if (s->sub) natsSubscription_Destroy(s->sub);
    fail(impl_->events->shown_url,
         "cannot subscribe to " + subject + ": " + natsStatus_GetText(st));
  }
  std::lock_guard lock(impl_->subs_mutex);
  impl_->subs.push_back(std::move(s));
}

NatsCounters NatsLink::counters() const {
  const Events& e = *impl_->events;
  NatsCounters c;
  c.state = e.state;
  c.connected = c.state == NatsState::connected;
  c.published = impl_->published;
  c.dropped = impl_->dropped;
  c.received = impl_->received;
  c.disconnects = e.disconnects;
  c.reconnects = e.reconnects;
  c.refused = e.refused;
  std::lock_guard lock(impl_->subs_mutex);
  for (const auto& s : impl_->subs) {
    int64_t n = 0;
    if (s->sub && natsSubscription_GetDropped(s->sub, &n) == NATS_OK && n > 0)
      c.queue_dropped += static_cast<std::uint64_t>(n);
  }
  return c;
}

}  // namespace dancecraft::server
