#pragma once
// Loopback helpers shared by the load, gathering and attack benches: a `dancecraft serve`
// child process (its port read from the line it prints, the rest of its stderr kept), its
// memory and CPU from /proc, a viewer WebSocket that records when each pose frame arrives and
// counts sequence gaps, a synchronous GET, and the percentiles of frame intervals.
#include <sys/wait.h>
#include <unistd.h>

#include <utility>  // before Boost 1.74's asio (it uses std::exchange unincluded)

#include <algorithm>
#include <boost/asio.hpp>
#include <boost/beast.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <cstring>
#include <fstream>
#include <iterator>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "dancecraft/server/pose_frame.hpp"

namespace dancecraft::bench {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;
using Clock = std::chrono::steady_clock;

// What a child printed on stderr, kept (up to a bound) by the thread that drains it.
struct ChildLog {
  static constexpr std::size_t kKeep = 256 * 1024;
  mutable std::mutex mutex;
  std::string text;
  std::string snapshot() const {
    const std::lock_guard lock(mutex);
    return text;
  }
};

struct Child {
  pid_t pid = -1;
  unsigned short port = 0;
  std::shared_ptr<ChildLog> log = std::make_shared<ChildLog>();
};

// The rest of the first line of the child's stderr that holds `prefix` (e.g. "operator token: "),
// waiting up to `wait` for it; "" if it never printed one.
inline std::string child_line_value(const Child& c, const std::string& prefix,
                                    std::chrono::milliseconds wait = std::chrono::milliseconds(0)) {
  const auto deadline = Clock::now() + wait;
  for (;;) {
    const std::string text = c.log->snapshot();
    const auto at = text.find(prefix);
    if (at != std::string::npos) {
      const auto end = text.find('\n', at);
      if (end != std::string::npos) {
        std::string v = text.substr(at + prefix.size(), end - at - prefix.size());
        while (!v.empty() && (v.back() == '\r' || v.back() == ' ')) v.pop_back();
        return v;
      }
    }
    if (Clock::now() >= deadline) return "";
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

// Starts `program args...` and reads the port from the first "http://host:PORT/" it prints
// on stderr (`dancecraft serve` prints one when it listens).
inline Child start_child(const std::string& program, const std::vector<std::string>& args) {
  int fds[2];
  if (pipe(fds) != 0) throw std::runtime_error("pipe");
  const pid_t pid = fork();
  if (pid == 0) {
    dup2(fds[1], STDERR_FILENO);
    close(fds[0]);
    std::vector<char*> argv{const_cast<char*>(program.c_str())};
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(program.c_str(), argv.data());
    _exit(127);
  }
  close(fds[1]);
  Child c{pid, 0};
  std::string text;
  char buf[512];
  while (c.port == 0) {
    const ssize_t n = read(fds[0], buf, sizeof buf);
    if (n <= 0) throw std::runtime_error("the server exited before it listened: " + text);
    text.append(buf, static_cast<std::size_t>(n));
    const auto at = text.find("http://");
    const auto colon = at == std::string::npos ? at : text.find(':', at + 7);
    const auto slash = colon == std::string::npos ? colon : text.find('/', colon);
    if (slash != std::string::npos)
      c.port = static_cast<unsigned short>(std::stoi(text.substr(colon + 1, slash - colon - 1)));
  }
  c.log->text = text;
  // Keep draining its stderr so it never blocks on a full pipe (and keep what it says).
  std::thread([fd = fds[0], log = c.log] {
    char b[512];
    ssize_t n;
    while ((n = read(fd, b, sizeof b)) > 0) {
      const std::lock_guard lock(log->mutex);
      if (log->text.size() < ChildLog::kKeep) log->text.append(b, static_cast<std::size_t>(n));
    }
    close(fd);
  }).detach();
  return c;
}

inline long rss_kib(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  return -1;
}

// The kernel's memory in TCP buffers, machine-wide (/proc/net/sockstat's "TCP: ... mem N", in
// pages): what a socket the server writes to and nobody reads costs outside the server's RSS.
inline long tcp_kernel_kib() {
  std::ifstream in("/proc/net/sockstat");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("TCP:", 0) != 0) continue;
    const auto at = line.find(" mem ");
    if (at == std::string::npos) return -1;
    return std::stol(line.substr(at + 5)) * (sysconf(_SC_PAGESIZE) / 1024);
  }
  return -1;
}

struct Viewer : std::enable_shared_from_this<Viewer> {
  explicit Viewer(asio::io_context& ioc) : ws(ioc) {}
  websocket::stream<beast::tcp_stream> ws;
  beast::flat_buffer buf;
  std::vector<double> arrivals;  // seconds since the measurement began
  std::uint32_t last_seq = 0;
  bool have_seq = false, open = false, failed = false;
  std::uint64_t gaps = 0, frames = 0;
  std::uint64_t lost = 0;  // sequence numbers skipped between frames received (the gaps' sizes)
  const Clock::time_point* t0 = nullptr;
  const bool* measuring = nullptr;
  bool keep_sequences = false;  // also record each frame's sequence number
  std::vector<std::uint32_t> sequences;
  std::string target = "/ws";
  std::string host = "127.0.0.1";  // the Host header of the handshake

  void start(const tcp::endpoint& ep) {
    beast::get_lowest_layer(ws).async_connect(
        ep, [self = shared_from_this()](beast::error_code ec) {
          if (ec) return void(self->failed = true);
          beast::get_lowest_layer(self->ws).expires_never();
          self->ws.async_handshake(self->host, self->target, [self](beast::error_code e) {
            if (e) return void(self->failed = true);
            self->open = true;
            self->read();
          });
        });
  }
  void read() {
    ws.async_read(buf, [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec) {
        self->open = false;
        return;
      }
      if (self->ws.got_binary() && buf_ok(self->buf) && *self->measuring) {
        const auto d = self->buf.cdata();
        std::uint32_t seq;
        std::memcpy(&seq, static_cast<const char*>(d.data()) + 8, 4);
        if (self->have_seq && seq != self->last_seq + 1) {
          ++self->gaps;
          // A step back (a restarted stream) loses nothing countable; forward, the skipped ones.
          if (seq > self->last_seq) self->lost += seq - self->last_seq - 1;
        }
        self->last_seq = seq;
        self->have_seq = true;
        ++self->frames;
        self->arrivals.push_back(std::chrono::duration<double>(Clock::now() - *self->t0).count());
        if (self->keep_sequences) self->sequences.push_back(seq);
      }
      self->buf.consume(self->buf.size());
      self->read();
    });
  }
  static bool buf_ok(const beast::flat_buffer& b) {
    return b.size() == dancecraft::server::kPoseFrameBytes;
  }
};

// GET on loopback, synchronously.
inline nlohmann::json get_json(unsigned short port, const std::string& target) {
  namespace http = beast::http;
  asio::io_context ioc;
  beast::tcp_stream s(ioc);
  s.connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), port));
  http::request<http::string_body> req{http::verb::get, target, 11};
  req.set(http::field::host, "localhost");
  http::write(s, req);
  beast::flat_buffer buf;
  http::response<http::string_body> res;
  http::read(s, buf, res);
  return nlohmann::json::parse(res.body(), nullptr, false);
}

// GET on loopback within `timeout` (connect, write, read): the status and body, or status 0
// when the server did not answer in time or at all.
struct Answer {
  int status = 0;
  std::string body;
};
inline Answer get_within(unsigned short port, const std::string& target,
                         std::chrono::milliseconds timeout, const std::string& bearer = "") {
  namespace http = beast::http;
  asio::io_context ioc;
  beast::tcp_stream s(ioc);
  Answer out;
  http::request<http::string_body> req{http::verb::get, target, 11};
  req.set(http::field::host, "127.0.0.1:" + std::to_string(port));
  if (!bearer.empty()) req.set(http::field::authorization, "Bearer " + bearer);
  beast::flat_buffer buf;
  http::response<http::string_body> res;
  s.expires_after(timeout);
  s.async_connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), port),
                  [&](beast::error_code ec) {
                    if (ec) return;
                    http::async_write(s, req, [&](beast::error_code e, std::size_t) {
                      if (e) return;
                      http::async_read(s, buf, res, [&](beast::error_code e2, std::size_t) {
                        if (e2) return;
                        out.status = static_cast<int>(res.result_int());
                        out.body = res.body();
                      });
                    });
                  });
  ioc.run();
  return out;
}

// `dancecraft serve` on any free port, dancing to `song` looped ("" : listening to browsers),
// with `extra` arguments after the usual ones.
inline Child start_serve(const std::string& cli, const std::string& song,
                         const std::string& library, const std::vector<std::string>& extra = {}) {
  std::vector<std::string> args{
      "serve",     "--port", "0",         "--audio", song.empty() ? "browser" : song,
      "--library", library,  "--seconds", "600"};
  args.insert(args.end(), extra.begin(), extra.end());
  return start_child(cli, args);
}

// p50 / p99 / max of a set of intervals (sorted in place); zeros when empty.
struct Spread {
  double p50 = 0, p99 = 0, max = 0;
};
inline Spread spread(std::vector<double>& v) {
  Spread s;
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  s.p50 = v[v.size() / 2];
  s.p99 = v[std::min(v.size() - 1, v.size() * 99 / 100)];
  s.max = v.back();
  return s;
}

// Utime + stime of a process, in seconds.
inline double cpu_s(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto close = text.rfind(')');
  if (close == std::string::npos) return 0;
  std::istringstream rest(text.substr(close + 2));
  std::string field;
  double utime = 0, stime = 0;
  for (int i = 3; i <= 15 && rest >> field; ++i) {
    if (i == 14) utime = std::stod(field);
    if (i == 15) stime = std::stod(field);
  }
  return (utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
}

inline void stop_child(const Child& c) {
  if (c.pid <= 0) return;
  kill(c.pid, SIGTERM);
  waitpid(c.pid, nullptr, 0);
}

}  // namespace dancecraft::bench
