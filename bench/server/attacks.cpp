#include "attacks.hpp"

#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>

#include <utility>  // before Boost 1.74's asio (it uses std::exchange unincluded)

#include <array>
#include <boost/asio.hpp>
#include <boost/beast.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <functional>
#include <iostream>
#include <memory>
#include <random>
#include <vector>

namespace dancecraft::bench {

namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;
using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

// The attacker comes from an address of its own (127.0.0.2, any 127/8 address reaches the
// server on loopback), as a stranger on the network does: the server's per-address budgets
// can then tell it from the viewers, as they tell two machines apart.
void bind_attacker(tcp::socket& s) {
  beast::error_code ec;
  if (!s.is_open()) s.open(tcp::v4(), ec);
  s.bind(tcp::endpoint(asio::ip::make_address("127.0.0.2"), 0), ec);
}

constexpr std::array<std::pair<Attack, std::string_view>, 9> kNames{{
    {Attack::kNone, "calm"},
    {Attack::kSlowloris, "slowloris"},
    {Attack::kNoRead, "noread"},
    {Attack::kAudioStranger, "audio-stranger"},
    {Attack::kAudioOperator, "audio-operator"},
    {Attack::kSessionSpam, "sessions"},
    {Attack::kBigGet, "bigget"},
    {Attack::kBigGetHammer, "bigget-hammer"},
    {Attack::kBigGetHoard, "bigget-hoard"},
}};

// The strengths (before --scale).
constexpr int kLorisConnections = 2000;
constexpr auto kLorisDrip = std::chrono::seconds(3);
constexpr int kMuteViewers = 500;
constexpr int kMuteReceiveBuffer =
    4096;  // bytes: the kernel's window fills in seconds, not minutes
constexpr double kAudioRate = 48000;
constexpr double kAudioSpeed = 20;  // times real time
constexpr double kSessionNamesPerSecond = 100;
constexpr double kHoardersPerSecond = 20;
constexpr int kSlowReaders = 50;
constexpr int kHammers = 8;

struct Ctx {
  asio::io_context ioc{1};
  tcp::endpoint ep;
  std::string host;  // Host header: what a browser on this page would send
  AttackOptions o;
  Tally tally;
  bool stopping = false;
  std::vector<std::function<void()>> at_end;  // each live connection's last word (held, closed)
};

int scaled(int n, double scale) { return std::max(1, static_cast<int>(std::lround(n * scale))); }

void count_status(Ctx& c, int status) {
  ++c.tally.http_status[status];
  if ((status >= 200 && status < 300) || status == 101) ++c.tally.accepted;
}

// The status of an HTTP response beginning in `text` ("HTTP/1.1 404 ..."), 0 if not one.
int status_of(std::string_view text) {
  if (text.size() < 12 || text.substr(0, 5) != "HTTP/") return 0;
  const auto sp = text.find(' ');
  if (sp == std::string_view::npos || sp + 4 > text.size()) return 0;
  int v = 0;
  for (std::size_t i = sp + 1; i < sp + 4; ++i) {
    if (text[i] < '0' || text[i] > '9') return 0;
    v = v * 10 + (text[i] - '0');
  }
  return v;
}

// The kernel's view of a socket we never read: still established, or closed by the server
// (CLOSE_WAIT: its FIN arrived; CLOSE: reset).
bool still_established(int fd) {
  tcp_info info{};
  socklen_t len = sizeof info;
  if (getsockopt(fd, IPPROTO_TCP, TCP_INFO, &info, &len) != 0) return false;
  return info.tcpi_state == TCP_ESTABLISHED;
}

// The status line the server wrote into a socket we never read, peeked (0: nothing yet).
int peek_status(int fd) {
  char b[16] = {};
  const ssize_t n = recv(fd, b, sizeof b, MSG_PEEK | MSG_DONTWAIT);
  return n > 0 ? status_of(std::string_view(b, static_cast<std::size_t>(n))) : 0;
}

// --- slowloris ---------------------------------------------------------------------------

struct Loris : std::enable_shared_from_this<Loris> {
  Loris(Ctx& ctx, int index) : c(ctx), s(ctx.ioc), drip(ctx.ioc), id(index) {}
  Ctx& c;
  tcp::socket s;
  asio::steady_timer drip;
  int id;
  std::array<char, 512> in{};
  std::string head, got;
  bool open = false, answered = false;
  static inline const char kByte = 'a';

  void start() {
    if (c.stopping) return;
    ++c.tally.attempts;
    got.clear();
    open = answered = false;
    s = tcp::socket(c.ioc);
    bind_attacker(s);
    s.async_connect(c.ep, [self = shared_from_this()](beast::error_code ec) {
      if (ec) {
        ++self->c.tally.connect_failed;
        return self->again();
      }
      self->open = true;
      // Half a request: the request line and a header that never ends.
      self->head = "GET /?loris=" + std::to_string(self->id) +
                   " HTTP/1.1\r\nHost: " + self->c.host +
                   "\r\nUser-Agent: Mozilla/5.0\r\nX-Loris: ";
      asio::async_write(self->s, asio::buffer(self->head),
                        [self](beast::error_code e, std::size_t n) {
                          self->c.tally.bytes_sent += n;
                          if (e) return;  // the read below sees the end
                          // Spread the drips over the period, so 2,000 of them are not one burst.
                          self->drip.expires_after(milliseconds(self->id * 37 % 3000));
                          self->drip.async_wait([self](beast::error_code t) { self->drip_one(t); });
                        });
      self->read();
    });
  }
  void drip_one(beast::error_code ec) {
    if (ec || !open || c.stopping) return;
    asio::async_write(s, asio::buffer(&kByte, 1),
                      [self = shared_from_this()](beast::error_code e, std::size_t n) {
                        self->c.tally.bytes_sent += n;
                        if (e) return;
                        self->drip.expires_after(kLorisDrip);
                        self->drip.async_wait([self](beast::error_code t) { self->drip_one(t); });
                      });
  }
  void read() {
    s.async_read_some(asio::buffer(in),
                      [self = shared_from_this()](beast::error_code ec, std::size_t n) {
                        self->c.tally.bytes_read += n;
                        if (!self->answered && n > 0) {
                          self->got.append(self->in.data(), n);
                          if (const int st = status_of(self->got); st != 0) {
                            self->answered = true;
                            count_status(self->c, st);
                          }
                        }
                        if (!ec) return self->read();
                        if (!self->answered && !self->c.stopping) ++self->c.tally.closed;
                        self->open = false;
                        self->drip.cancel();
                        self->again();
                      });
  }
  // A slowloris keeps its count: a connection the server ends is made again.
  void again() {
    if (c.stopping) return;
    drip.expires_after(std::chrono::seconds(1));
    drip.async_wait([self = shared_from_this()](beast::error_code ec) {
      if (!ec) self->start();
    });
  }
};

// --- viewers that never read ------------------------------------------------------------

struct Mute : std::enable_shared_from_this<Mute> {
  explicit Mute(Ctx& ctx) : c(ctx), ws(ctx.ioc) {}
  Ctx& c;
  websocket::stream<beast::tcp_stream> ws;
  websocket::response_type res;
  bool upgraded = false;

  void start() {
    ++c.tally.attempts;
    auto& sock = beast::get_lowest_layer(ws).socket();
    beast::error_code ec;
    sock.open(tcp::v4(), ec);
    sock.set_option(asio::socket_base::receive_buffer_size(kMuteReceiveBuffer), ec);
    bind_attacker(beast::get_lowest_layer(ws).socket());
    beast::get_lowest_layer(ws).async_connect(
        c.ep, [self = shared_from_this()](beast::error_code e) {
          if (e) return void(++self->c.tally.connect_failed);
          self->ws.async_handshake(self->res, self->c.host, "/ws", [self](beast::error_code h) {
            const int st = static_cast<int>(self->res.result_int());
            if (st != 0)
              count_status(self->c, h ? st : 101);
            else if (h)
              ++self->c.tally.closed;
            self->upgraded = !h;
            // Nothing is read from here on: the server's frames pile up in its send buffer.
          });
        });
  }
  void last_word() {
    if (!upgraded) return;
    if (still_established(beast::get_lowest_layer(ws).socket().native_handle()))
      ++c.tally.held;
    else
      ++c.tally.closed;
  }
};

// --- audio at 20x real time ------------------------------------------------------------

// Four seconds of something like music at 120 BPM: a decaying 60 Hz kick on the beat and
// noise on the off-beats, so the analyzer works as hard as on a song.
std::vector<float> fake_song() {
  std::vector<float> out(static_cast<std::size_t>(4 * kAudioRate));
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> noise(-1, 1);
  const double beat = kAudioRate / 2;  // 120 BPM
  for (std::size_t i = 0; i < out.size(); ++i) {
    const double t = std::fmod(static_cast<double>(i), beat) / kAudioRate;
    const double off = std::fmod(static_cast<double>(i) + beat / 2, beat) / kAudioRate;
    out[i] = static_cast<float>(0.6 * std::exp(-t * 20) * std::sin(2 * M_PI * 60 * t) +
                                0.2 * std::exp(-off * 60) * noise(rng));
  }
  return out;
}

struct Flood : std::enable_shared_from_this<Flood> {
  Flood(Ctx& ctx, bool as_operator) : c(ctx), tick(ctx.ioc), op(as_operator), song(fake_song()) {}
  Ctx& c;
  std::optional<websocket::stream<beast::tcp_stream>> ws_slot;  // a fresh one per try
  websocket::stream<beast::tcp_stream>& ws() { return *ws_slot; }
  asio::steady_timer tick;
  bool op;
  std::vector<float> song, block;
  std::size_t cursor = 0;
  std::uint64_t sent = 0;
  websocket::response_type res;
  beast::flat_buffer in;
  std::string header;
  Clock::time_point started;
  bool open = false, writing = false;

  void start() {
    if (c.stopping) return;
    ++c.tally.attempts;
    ws_slot.emplace(c.ioc);
    res = {};
    in.clear();
    if (op)
      ws().set_option(
          websocket::stream_base::decorator([t = c.o.token](websocket::request_type& r) {
            if (!t.empty()) r.set(http::field::authorization, "Bearer " + t);
          }));
    const std::string target =
        op && !c.o.token.empty() ? "/ws/audio?token=" + c.o.token : "/ws/audio";
    bind_attacker(beast::get_lowest_layer(ws()).socket());
    beast::get_lowest_layer(ws()).async_connect(
        c.ep, [self = shared_from_this(), target](beast::error_code e) {
          if (e) {
            ++self->c.tally.connect_failed;
            return self->again();
          }
          self->ws().async_handshake(self->res, self->c.host, target, [self](beast::error_code h) {
            const int st = static_cast<int>(self->res.result_int());
            if (st != 0)
              count_status(self->c, h ? st : 101);
            else if (h)
              ++self->c.tally.closed;
            if (h) return self->again();
            self->header =
                nlohmann::json{{"rate", kAudioRate}, {"channels", 1}, {"format", "f32"}}.dump();
            self->ws().text(true);
            self->ws().async_write(asio::buffer(self->header),
                                   [self](beast::error_code w, std::size_t n) {
                                     self->c.tally.bytes_sent += n;
                                     if (w) return;  // the read sees the end
                                     self->open = true;
                                     self->ws().binary(true);
                                     self->started = Clock::now();
                                     self->sent = 0;
                                     self->pace();
                                   });
            self->read();
          });
        });
  }
  // Every 20 ms, what is due at 20x real time (a late tick sends what it owes, up to 0.75 MiB
  // a message, under the server's 1 MiB limit); a write the server has not taken yet is not
  // doubled, so what is sent is what the server's socket accepted.
  void pace() {
    tick.expires_after(milliseconds(20));
    tick.async_wait([self = shared_from_this()](beast::error_code ec) {
      if (ec || !self->open || self->c.stopping) return;
      if (!self->writing) {
        const double due_s = std::chrono::duration<double>(Clock::now() - self->started).count();
        const auto due = static_cast<std::uint64_t>(due_s * kAudioRate * kAudioSpeed);
        const auto n = static_cast<std::size_t>(
            std::min<std::uint64_t>(due - std::min(due, self->sent), 196608));
        if (n > 0) {
          self->block.resize(n);
          for (std::size_t i = 0; i < n; ++i) {
            self->block[i] = self->song[self->cursor];
            self->cursor = (self->cursor + 1) % self->song.size();
          }
          self->writing = true;
          self->ws().async_write(asio::buffer(self->block.data(), n * sizeof(float)),
                                 [self, n](beast::error_code w, std::size_t bytes) {
                                   self->writing = false;
                                   self->c.tally.bytes_sent += bytes;
                                   if (w) return;
                                   self->sent += n;
                                   self->c.tally.samples_sent += n;
                                 });
        }
      }
      self->pace();
    });
  }
  void read() {
    ws().async_read(in, [self = shared_from_this()](beast::error_code ec, std::size_t n) {
      self->c.tally.bytes_read += n;
      self->in.consume(self->in.size());
      if (!ec) return self->read();
      if (ec == websocket::error::closed)
        ++self->c.tally.ws_close[static_cast<int>(self->ws().reason().code)];
      else if (!self->c.stopping)
        ++self->c.tally.closed;
      self->open = false;
      self->tick.cancel();
      beast::error_code ignored;
      beast::get_lowest_layer(self->ws()).socket().close(ignored);
      self->again();
    });
  }
  // A flood that is cut off comes back (5 tries a second).
  void again() {
    if (c.stopping) return;
    tick.expires_after(milliseconds(200));
    tick.async_wait([self = shared_from_this()](beast::error_code ec) {
      if (!ec) self->start();
    });
  }
};

// --- session names ---------------------------------------------------------------------

struct SpamStatus : std::enable_shared_from_this<SpamStatus> {
  SpamStatus(Ctx& ctx, std::string t) : c(ctx), s(ctx.ioc), target(std::move(t)) {}
  Ctx& c;
  beast::tcp_stream s;
  std::string target;
  http::request<http::empty_body> req;
  http::response<http::string_body> res;
  beast::flat_buffer buf;
  void start() {
    ++c.tally.attempts;
    s.expires_after(std::chrono::seconds(5));
    bind_attacker(s.socket());
    s.async_connect(c.ep, [self = shared_from_this()](beast::error_code e) {
      if (e) return void(++self->c.tally.connect_failed);
      self->req = {http::verb::get, self->target, 11};
      self->req.set(http::field::host, self->c.host);
      http::async_write(self->s, self->req, [self](beast::error_code w, std::size_t n) {
        self->c.tally.bytes_sent += n;
        if (w) return void(++self->c.tally.closed);
        http::async_read(self->s, self->buf, self->res, [self](beast::error_code r, std::size_t m) {
          self->c.tally.bytes_read += m;
          if (r) return void(++self->c.tally.closed);
          count_status(self->c, static_cast<int>(self->res.result_int()));
        });
      });
    });
  }
};

struct SpamViewer : std::enable_shared_from_this<SpamViewer> {
  SpamViewer(Ctx& ctx, std::string t) : c(ctx), ws(ctx.ioc), target(std::move(t)) {}
  Ctx& c;
  websocket::stream<beast::tcp_stream> ws;
  std::string target;
  websocket::response_type res;
  beast::flat_buffer in;
  void start() {
    ++c.tally.attempts;
    beast::get_lowest_layer(ws).expires_after(std::chrono::seconds(5));
    bind_attacker(beast::get_lowest_layer(ws).socket());
    beast::get_lowest_layer(ws).async_connect(c.ep, [self =
                                                         shared_from_this()](beast::error_code e) {
      if (e) return void(++self->c.tally.connect_failed);
      self->ws.async_handshake(self->res, self->c.host, self->target, [self](beast::error_code h) {
        const int st = static_cast<int>(self->res.result_int());
        if (st != 0)
          count_status(self->c, h ? st : 101);
        else if (h)
          ++self->c.tally.closed;
        if (h) return;
        // The hello, and gone: the session it made stays until the server sweeps it.
        self->ws.async_read(self->in, [self](beast::error_code, std::size_t n) {
          self->c.tally.bytes_read += n;
          beast::error_code ignored;
          beast::get_lowest_layer(self->ws).socket().close(ignored);
        });
      });
    });
  }
};

// --- big GET / HEAD --------------------------------------------------------------------

std::string request_text(Ctx& c, std::string_view method, const std::string& target) {
  return std::string(method) + " " + target + " HTTP/1.1\r\nHost: " + c.host +
         "\r\nUser-Agent: Mozilla/5.0\r\n\r\n";
}

// Asks for a big answer and never reads it.
struct Hoarder : std::enable_shared_from_this<Hoarder> {
  Hoarder(Ctx& ctx, std::string t) : c(ctx), s(ctx.ioc), target(std::move(t)) {}
  Ctx& c;
  tcp::socket s;
  std::string target, text;
  bool connected = false;
  void start() {
    ++c.tally.attempts;
    beast::error_code ec;
    s.open(tcp::v4(), ec);
    s.set_option(asio::socket_base::receive_buffer_size(kMuteReceiveBuffer), ec);
    bind_attacker(s);
    s.async_connect(c.ep, [self = shared_from_this()](beast::error_code e) {
      if (e) return void(++self->c.tally.connect_failed);
      self->connected = true;
      self->text = request_text(self->c, "GET", self->target);
      asio::async_write(
          self->s, asio::buffer(self->text),
          [self](beast::error_code, std::size_t n) { self->c.tally.bytes_sent += n; });
    });
  }
  void last_word() {
    if (!connected) return;
    if (const int st = peek_status(s.native_handle()); st != 0) count_status(c, st);
    if (still_established(s.native_handle()))
      ++c.tally.held;
    else
      ++c.tally.closed;
  }
};

// Asks for a big answer and reads 1 KiB of it every 200 ms; asks again once the server ends it.
struct SlowReader : std::enable_shared_from_this<SlowReader> {
  SlowReader(Ctx& ctx, std::string t) : c(ctx), s(ctx.ioc), pause(ctx.ioc), target(std::move(t)) {}
  Ctx& c;
  tcp::socket s;
  asio::steady_timer pause;
  std::string target, text, got;
  std::array<char, 1024> in{};
  bool open = false, answered = false;
  void start() {
    if (c.stopping) return;
    ++c.tally.attempts;
    open = answered = false;
    got.clear();
    s = tcp::socket(c.ioc);
    beast::error_code ec;
    s.open(tcp::v4(), ec);
    s.set_option(asio::socket_base::receive_buffer_size(kMuteReceiveBuffer), ec);
    bind_attacker(s);
    s.async_connect(c.ep, [self = shared_from_this()](beast::error_code e) {
      if (e) {
        ++self->c.tally.connect_failed;
        return self->again();
      }
      self->open = true;
      self->text = request_text(self->c, "GET", self->target);
      asio::async_write(
          self->s, asio::buffer(self->text),
          [self](beast::error_code, std::size_t n) { self->c.tally.bytes_sent += n; });
      self->read();
    });
  }
  void read() {
    s.async_read_some(asio::buffer(in),
                      [self = shared_from_this()](beast::error_code ec, std::size_t n) {
                        self->c.tally.bytes_read += n;
                        if (!self->answered && n > 0) {
                          self->got.append(self->in.data(), n);
                          if (const int st = status_of(self->got); st != 0) {
                            self->answered = true;
                            count_status(self->c, st);
                          }
                        }
                        if (ec) {
                          if (!self->answered && !self->c.stopping) ++self->c.tally.closed;
                          self->open = false;
                          return self->again();
                        }
                        self->pause.expires_after(milliseconds(200));
                        self->pause.async_wait([self](beast::error_code t) {
                          if (!t && !self->c.stopping) self->read();
                        });
                      });
  }
  void again() {
    if (c.stopping) return;
    pause.expires_after(std::chrono::seconds(1));
    pause.async_wait([self = shared_from_this()](beast::error_code ec) {
      if (!ec) self->start();
    });
  }
  void last_word() {
    if (open && !answered) ++c.tally.held;
  }
};

// Keep-alive, and asks again as soon as it is answered: HEAD and GET of the avatar and of
// the export in turn (a HEAD costs the server the whole body too, made and thrown away).
struct Hammer : std::enable_shared_from_this<Hammer> {
  Hammer(Ctx& ctx, std::vector<std::pair<http::verb, std::string>> r, std::size_t first)
      : c(ctx), s(ctx.ioc), pause(ctx.ioc), requests(std::move(r)), next(first) {}
  Ctx& c;
  beast::tcp_stream s;
  asio::steady_timer pause;
  std::vector<std::pair<http::verb, std::string>> requests;
  std::size_t next;
  http::request<http::empty_body> req;
  std::optional<http::response_parser<http::string_body>> parser;
  beast::flat_buffer buf;
  bool connected = false;
  void start() {
    if (c.stopping) return;
    s.close();
    buf.clear();
    s.expires_after(std::chrono::seconds(35));
    bind_attacker(s.socket());
    s.async_connect(c.ep, [self = shared_from_this()](beast::error_code e) {
      if (e) {
        ++self->c.tally.attempts;
        ++self->c.tally.connect_failed;
        return self->again();
      }
      self->ask();
    });
  }
  void ask() {
    if (c.stopping) return;
    ++c.tally.attempts;
    const auto& [verb, target] = requests[next++ % requests.size()];
    req = {verb, target, 11};
    req.set(http::field::host, c.host);
    req.keep_alive(true);
    parser.emplace();
    parser->body_limit(64 * 1024 * 1024);
    if (verb == http::verb::head) parser->skip(true);
    s.expires_after(std::chrono::seconds(35));
    http::async_write(s, req, [self = shared_from_this()](beast::error_code w, std::size_t n) {
      self->c.tally.bytes_sent += n;
      if (w) {
        ++self->c.tally.closed;
        return self->again();
      }
      http::async_read(self->s, self->buf, *self->parser,
                       [self](beast::error_code r, std::size_t m) {
                         self->c.tally.bytes_read += m;
                         if (r) {
                           if (!self->c.stopping) ++self->c.tally.closed;
                           return self->again();
                         }
                         const auto& res = self->parser->get();
                         count_status(self->c, static_cast<int>(res.result_int()));
                         if (!res.keep_alive()) return self->again();
                         self->ask();
                       });
    });
  }
  void again() {
    if (c.stopping) return;
    pause.expires_after(milliseconds(100));
    pause.async_wait([self = shared_from_this()](beast::error_code ec) {
      if (!ec) self->start();
    });
  }
};

// --- the attacks ---------------------------------------------------------------------------

// Opens `count` connections in batches of 100 every 50 ms (the backlog is not the test),
// each from `make(i)`; `done()` once all started.
void ramp(Ctx& c, int count, std::function<void(int)> make, std::function<void()> done) {
  auto timer = std::make_shared<asio::steady_timer>(c.ioc);
  auto next = std::make_shared<int>(0);
  auto step = std::make_shared<std::function<void()>>();
  *step = [&c, count, make, done, timer, next, step] {
    for (int k = 0; k < 100 && *next < count; ++k) make((*next)++);
    // (The step holds itself through `step`: a few bytes left behind once the ramp ends, in a
    // process that lives for one attack.)
    if (*next >= count) return done();
    timer->expires_after(milliseconds(50));
    timer->async_wait([step](beast::error_code ec) {
      if (!ec) (*step)();
    });
  };
  (*step)();
}

void say_ready() {
  std::fputs("ready\n", stdout);
  std::fflush(stdout);
}

// Runs `fn` every `period` until the attack stops.
void every(Ctx& c, std::chrono::microseconds period, std::function<void()> fn) {
  auto timer = std::make_shared<asio::steady_timer>(c.ioc);
  auto next = std::make_shared<Clock::time_point>(Clock::now());
  auto step = std::make_shared<std::function<void()>>();
  *step = [&c, period, fn, timer, next, step] {
    if (c.stopping) return;
    // A late tick catches up (at most a second's worth), so the rate is the rate asked for.
    const auto now = Clock::now();
    if (now - *next > std::chrono::seconds(1)) *next = now;
    while (*next <= now) {
      fn();
      *next += period;
    }
    timer->expires_at(*next);
    timer->async_wait([step](beast::error_code ec) {
      if (!ec) (*step)();
    });
  };
  (*step)();
}

void launch(Ctx& c) {
  const double k = c.o.scale;
  switch (c.o.attack) {
    case Attack::kNone:
      say_ready();
      return;
    case Attack::kSlowloris: {
      auto all = std::make_shared<std::vector<std::shared_ptr<Loris>>>();
      c.at_end.push_back([&c, all] {
        for (const auto& l : *all)
          if (l->open && !l->answered) ++c.tally.held;
      });
      ramp(
          c, scaled(kLorisConnections, k),
          [&c, all](int i) {
            all->push_back(std::make_shared<Loris>(c, i));
            all->back()->start();
          },
          say_ready);
      return;
    }
    case Attack::kNoRead: {
      auto all = std::make_shared<std::vector<std::shared_ptr<Mute>>>();
      c.at_end.push_back([all] {
        for (const auto& m : *all) m->last_word();
      });
      ramp(
          c, scaled(kMuteViewers, k),
          [&c, all](int) {
            all->push_back(std::make_shared<Mute>(c));
            all->back()->start();
          },
          say_ready);
      return;
    }
    case Attack::kAudioStranger:
    case Attack::kAudioOperator: {
      auto f = std::make_shared<Flood>(c, c.o.attack == Attack::kAudioOperator);
      f->start();
      c.at_end.push_back([f] {});  // keeps it alive to the end
      say_ready();
      return;
    }
    case Attack::kSessionSpam: {
      // Names no one has used: this run's tag and a counter.
      auto n = std::make_shared<std::uint64_t>(0);
      const std::string tag = "spam" + std::to_string(getpid() % 100000) + "x";
      const auto period =
          std::chrono::microseconds(static_cast<long>(1e6 / (kSessionNamesPerSecond * k)));
      every(c, period, [&c, n, tag] {
        const std::string name = tag + std::to_string((*n)++);
        std::make_shared<SpamStatus>(c, "/api/status?session=" + name)->start();
        std::make_shared<SpamViewer>(c, "/ws?session=" + name)->start();
      });
      say_ready();
      return;
    }
    case Attack::kBigGet:
    case Attack::kBigGetHammer:
    case Attack::kBigGetHoard: {
      const bool hammers = c.o.attack != Attack::kBigGetHoard;
      const bool hoarders = c.o.attack != Attack::kBigGetHammer;
      const std::vector<std::string> targets{"/avatars/" + c.o.avatar, "/api/export.bvh"};
      auto hoard = std::make_shared<std::vector<std::shared_ptr<Hoarder>>>();
      auto slow = std::make_shared<std::vector<std::shared_ptr<SlowReader>>>();
      c.at_end.push_back([hoard, slow] {
        for (const auto& h : *hoard) h->last_word();
        for (const auto& s : *slow) s->last_word();
      });
      for (int i = 0; hoarders && i < scaled(kSlowReaders, k); ++i) {
        slow->push_back(std::make_shared<SlowReader>(c, targets[static_cast<std::size_t>(i) % 2]));
        slow->back()->start();
      }
      const std::vector<std::pair<http::verb, std::string>> asks{{http::verb::head, targets[0]},
                                                                 {http::verb::head, targets[1]},
                                                                 {http::verb::get, targets[1]},
                                                                 {http::verb::get, targets[0]}};
      for (int i = 0; hammers && i < scaled(kHammers, k); ++i)
        std::make_shared<Hammer>(c, asks, static_cast<std::size_t>(i))->start();
      auto n = std::make_shared<std::size_t>(0);
      const auto period =
          std::chrono::microseconds(static_cast<long>(1e6 / (kHoardersPerSecond * k)));
      if (hoarders)
        every(c, period, [&c, hoard, n, targets] {
          hoard->push_back(std::make_shared<Hoarder>(c, targets[(*n)++ % 2]));
          hoard->back()->start();
        });
      say_ready();
      return;
    }
  }
}

}  // namespace

std::string_view attack_name(Attack a) {
  for (const auto& [k, n] : kNames)
    if (k == a) return n;
  return "?";
}

std::optional<Attack> parse_attack(std::string_view name) {
  for (const auto& [k, n] : kNames)
    if (n == name) return k;
  return std::nullopt;
}

std::uint64_t Tally::refused() const {
  std::uint64_t n = closed + connect_failed;
  for (const auto& [code, count] : http_status)
    if (code >= 400) n += count;
  for (const auto& [code, count] : ws_close) n += count;
  return n;
}

nlohmann::json Tally::json() const {
  nlohmann::json statuses = nlohmann::json::object(), closes = nlohmann::json::object();
  for (const auto& [code, count] : http_status) statuses[std::to_string(code)] = count;
  for (const auto& [code, count] : ws_close) closes[std::to_string(code)] = count;
  return {{"attempts", attempts},
          {"accepted", accepted},
          {"refused", refused()},
          {"held", held},
          {"http_status", statuses},
          {"ws_close", closes},
          {"closed", closed},
          {"connect_failed", connect_failed},
          {"bytes_sent", bytes_sent},
          {"bytes_read", bytes_read},
          {"samples_sent", samples_sent}};
}

Tally Tally::from_json(const nlohmann::json& j) {
  Tally t;
  if (!j.is_object()) return t;
  t.attempts = j.value("attempts", 0ull);
  t.accepted = j.value("accepted", 0ull);
  t.held = j.value("held", 0ull);
  t.closed = j.value("closed", 0ull);
  t.connect_failed = j.value("connect_failed", 0ull);
  t.bytes_sent = j.value("bytes_sent", 0ull);
  t.bytes_read = j.value("bytes_read", 0ull);
  t.samples_sent = j.value("samples_sent", 0ull);
  if (j.contains("http_status"))
    for (const auto& [code, count] : j.at("http_status").items())
      t.http_status[std::stoi(code)] = count.get<std::uint64_t>();
  if (j.contains("ws_close"))
    for (const auto& [code, count] : j.at("ws_close").items())
      t.ws_close[std::stoi(code)] = count.get<std::uint64_t>();
  return t;
}

int run_attacker(const AttackOptions& o) {
  Ctx c;
  c.o = o;
  c.ep = tcp::endpoint(asio::ip::make_address("127.0.0.1"), o.port);
  c.host = o.host + ":" + std::to_string(o.port);
  asio::signal_set stop(c.ioc, SIGTERM, SIGINT);
  stop.async_wait([&c](beast::error_code, int) {
    c.stopping = true;
    for (const auto& f : c.at_end) f();
    std::fputs((c.tally.json().dump() + "\n").c_str(), stdout);
    std::fflush(stdout);
    c.ioc.stop();
  });
  // Never outlive a bench that died without a word.
  asio::steady_timer lifetime(c.ioc, std::chrono::minutes(10));
  lifetime.async_wait([&c](beast::error_code ec) {
    if (!ec) c.ioc.stop();
  });
  launch(c);
  c.ioc.run();
  return 0;
}

}  // namespace dancecraft::bench
