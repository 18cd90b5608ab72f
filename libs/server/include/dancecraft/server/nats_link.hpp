#pragma once
// A gathering past one machine (issue 8): pose frames through NATS core pub/sub (libnats).
// The conductor publishes every frame of every session on `gathering_subject(session)`; edges
// subscribe to all of them and fan the frames out to their own viewers (Server::deliver).
//
// The link connects in the background and never blocks its caller on the network: while NATS
// is absent or lost it retries with backoff (a log line names the URL on each change of
// state), frames published meanwhile are dropped and counted (live frames are worth nothing
// late), and a kiosk's own sessions are unaffected. On an open network the link authenticates
// and may use TLS (NatsOptions); a refusal by the server's permissions is counted, not fatal.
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

// How a link proves who it is to the NATS server, and how it guards the wire (issue 25: a
// kiosk on an open network). Credentials come from at most one source: user and password, a
// token, an NKey, or a creds file; user and password (or a token) written in the URL
// (nats://USER:PASSWORD@HOST:4222, nats://TOKEN@HOST:4222) count as that source. No secret is
// ever printed: every log line and error names the URL through redact_nats_url.
struct NatsOptions {
  // One server or several, comma-separated ("nats://a:4222,nats://b:4222"); tls:// asks for TLS.
  std::string url;
  std::string user, password;
  std::string token;
  // An NKey: a file holding the user's seed ("SU...") and its public key ("U..."), one a line,
  // as `nk -gen user -pubout` prints them (libnats cannot derive the public key itself).
  std::string nkey_file;
  // A user JWT and its NKey seed in one file, as `nsc` writes them (operator mode).
  std::string creds_file;
  // TLS: required when `tls` is set, the URL says tls://, or any of the files below is given.
  // The server's certificate is checked against `ca_file` (default: the system's trust store)
  // and against the URL's host name or IP address. `cert_file` and `key_file` (both or
  // neither) are this client's own certificate, for a server that verifies its clients.
  bool tls = false;
  std::string ca_file, cert_file, key_file;
};

// `url` with every password or token replaced by "***" ("nats://edge:***@host:4222",
// "nats://***@host:4222"); the user name stays, being no secret. Several comma-separated URLs
// are redacted each. What it cannot parse it redacts whole, from the scheme on.
std::string redact_nats_url(std::string_view url);

// Where a link stands; `refused` is final (libnats gives up on a server that refused this
// link's credentials or TLS, since trying the same again would be refused again).
enum class NatsState { connecting, connected, reconnecting, refused };
std::string_view to_string(NatsState state);

struct NatsCounters {
  bool connected = false;
  NatsState state = NatsState::connecting;
  std::uint64_t published = 0, dropped = 0, received = 0, disconnects = 0, reconnects = 0;
  // The server's "Permissions Violation" errors: a publish (or a subscription) this link's user
  // has no right to. The server drops the message and the connection goes on; so does the link.
  // A publish is refused after it was sent, so it is counted in `published` as well.
  std::uint64_t refused = 0;
  // Messages libnats dropped because a subscription's delivery queue was full (a handler that
  // fell behind: see subscribe), over every subscription of the link.
  std::uint64_t queue_dropped = 0;
};

class NatsLink {
 public:
  // Starts connecting; returns at once. Throws Error naming the URL (redacted) or the option
  // for a URL libnats cannot parse, more than one source of credentials, or a credentials or
  // certificate file that cannot be read.
  explicit NatsLink(const NatsOptions& options);
  explicit NatsLink(const std::string& url);  // no credentials, no TLS but what the URL says
  ~NatsLink();
  NatsLink(const NatsLink&) = delete;
  NatsLink& operator=(const NatsLink&) = delete;

  // Never blocks on the network; dropped (counted) while not connected.
  void publish(const std::string& subject, std::span<const std::byte> data);
  // `on_message(subject, data)` runs on libnats' delivery thread for every message on
  // `subject` (wildcards allowed), from now on and again after each reconnect. The delivery
  // queue between the socket and the handler is bounded: at most `pending_messages` messages
  // and `pending_bytes` bytes wait for a handler that fell behind; libnats drops what arrives
  // beyond that (counted in `queue_dropped`), so a slow edge never grows without bound. The
  // defaults hold about 17 s of one gathering's 30 fps frames (512 x 416 bytes, 208 kB).
  using Handler = std::function<void(std::string_view subject, std::span<const std::byte> data)>;
  void subscribe(const std::string& subject, Handler on_message, int pending_messages = 512,
                 int pending_bytes = 1 << 20);
  NatsCounters counters() const;
  // The URL as given (it may hold credentials: print redact_nats_url(url()) instead).
  const std::string& url() const { return url_; }

  struct Impl;

 private:
  std::string url_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dancecraft::server
