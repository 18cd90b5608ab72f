#pragma once
// Loopback helpers shared by the load and gathering benches: a `dancecraft serve` child
// process (its port read from the line it prints), its memory and CPU from /proc, a viewer
// WebSocket that records when each pose frame arrives and counts sequence gaps, and a
// synchronous GET.
#include <sys/wait.h>
#include <unistd.h>

#include <utility>  // before Boost 1.74's asio (it uses std::exchange unincluded)

#include <boost/asio.hpp>
#include <boost/beast.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <cstring>
#include <fstream>
#include <iterator>
#include <memory>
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

struct Child {
  pid_t pid = -1;
  unsigned short port = 0;
};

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
    if (slash != std::string::npos) c.port = static_cast<unsigned short>(std::stoi(text.substr(colon + 1, slash - colon - 1)));
  }
  // Keep draining its stderr so it never blocks on a full pipe.
  std::thread([fd = fds[0]] {
    char b[512];
    while (read(fd, b, sizeof b) > 0) {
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

struct Viewer : std::enable_shared_from_this<Viewer> {
  explicit Viewer(asio::io_context& ioc) : ws(ioc) {}
  websocket::stream<beast::tcp_stream> ws;
  beast::flat_buffer buf;
  std::vector<double> arrivals;  // seconds since the measurement began
  std::uint32_t last_seq = 0;
  bool have_seq = false, open = false, failed = false;
  std::uint64_t gaps = 0, frames = 0;
  const Clock::time_point* t0 = nullptr;
  const bool* measuring = nullptr;
  bool keep_sequences = false;  // also record each frame's sequence number
  std::vector<std::uint32_t> sequences;
  std::string target = "/ws";

  void start(const tcp::endpoint& ep) {
    beast::get_lowest_layer(ws).async_connect(ep, [self = shared_from_this()](beast::error_code ec) {
      if (ec) return void(self->failed = true);
      beast::get_lowest_layer(self->ws).expires_never();
      self->ws.async_handshake("127.0.0.1", self->target, [self](beast::error_code e) {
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
        if (self->have_seq && seq != self->last_seq + 1) ++self->gaps;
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
  static bool buf_ok(const beast::flat_buffer& b) { return b.size() == dancecraft::server::kPoseFrameBytes; }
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
