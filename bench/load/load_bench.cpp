// Viewer load on one gathering, loopback only: starts `dancecraft serve` as its own process
// (dancing to a looped song, so the analyzer and the synthesizer run as in production),
// connects N viewer WebSockets from this process on one thread, and measures for each viewer
// the intervals between the pose frames it receives, sequence gaps, and the server's memory
// before and after the viewers joined. Side by side: the same with 1 viewer (the baseline).
// Usage: bench_load [--cli build/tools/dancecraft/dancecraft] [--song FILE] [--viewers 1000]
//                   [--seconds 20] [--library build/library.dclib] [--json]
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <utility>  // before Boost 1.74's asio (it uses std::exchange unincluded)

#include <algorithm>
#include <boost/asio.hpp>
#include <boost/beast.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "dancecraft/core/data_path.hpp"
#include "dancecraft/server/pose_frame.hpp"

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;
using Clock = std::chrono::steady_clock;

namespace {

struct Child {
  pid_t pid = -1;
  unsigned short port = 0;
};

// Starts the server and reads its port from the line it prints.
Child start_server(const std::string& cli, const std::string& song, const std::string& library) {
  int fds[2];
  if (pipe(fds) != 0) throw std::runtime_error("pipe");
  const pid_t pid = fork();
  if (pid == 0) {
    dup2(fds[1], STDERR_FILENO);
    close(fds[0]);
    execl(cli.c_str(), cli.c_str(), "serve", "--port", "0", "--audio", song.c_str(), "--library", library.c_str(),
          "--seconds", "600", static_cast<char*>(nullptr));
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

long rss_kib(pid_t pid) {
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

  void start(const tcp::endpoint& ep) {
    beast::get_lowest_layer(ws).async_connect(ep, [self = shared_from_this()](beast::error_code ec) {
      if (ec) return void(self->failed = true);
      beast::get_lowest_layer(self->ws).expires_never();
      self->ws.async_handshake("127.0.0.1", "/ws", [self](beast::error_code e) {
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
      }
      self->buf.consume(self->buf.size());
      self->read();
    });
  }
  static bool buf_ok(const beast::flat_buffer& b) { return b.size() == dancecraft::server::kPoseFrameBytes; }
};

struct Result {
  int viewers = 0, connected = 0;
  double seconds = 0, p50_ms = 0, p99_ms = 0, max_ms = 0, frames_per_viewer_per_s = 0;
  std::uint64_t gaps = 0;
  long rss_before_kib = 0, rss_after_kib = 0;
};

Result run(const std::string& cli, const std::string& song, const std::string& library, int viewers, double seconds) {
  const Child server = start_server(cli, song, library);
  std::this_thread::sleep_for(std::chrono::seconds(2));  // the library loaded, the clock ticking
  Result r;
  r.viewers = viewers;
  r.rss_before_kib = rss_kib(server.pid);
  asio::io_context ioc;
  const tcp::endpoint ep(asio::ip::make_address("127.0.0.1"), server.port);
  Clock::time_point t0 = Clock::now();
  bool measuring = false;
  std::vector<std::shared_ptr<Viewer>> all;
  for (int i = 0; i < viewers; ++i) {
    auto v = std::make_shared<Viewer>(ioc);
    v->t0 = &t0;
    v->measuring = &measuring;
    v->start(ep);
    all.push_back(v);
  }
  // Connect everyone (bounded), then measure for `seconds`.
  const auto connect_deadline = Clock::now() + std::chrono::seconds(30);
  while (Clock::now() < connect_deadline) {
    ioc.run_for(std::chrono::milliseconds(100));
    const auto n = std::count_if(all.begin(), all.end(), [](const auto& v) { return v->open || v->failed; });
    if (n == viewers) break;
  }
  ioc.run_for(std::chrono::seconds(1));  // settle
  t0 = Clock::now();
  measuring = true;
  ioc.run_for(std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds)));
  measuring = false;
  r.rss_after_kib = rss_kib(server.pid);
  r.seconds = seconds;
  std::vector<double> intervals;
  std::uint64_t frames = 0;
  for (const auto& v : all) {
    r.connected += v->open ? 1 : 0;
    r.gaps += v->gaps;
    frames += v->frames;
    for (std::size_t i = 1; i < v->arrivals.size(); ++i) intervals.push_back(1000.0 * (v->arrivals[i] - v->arrivals[i - 1]));
  }
  std::sort(intervals.begin(), intervals.end());
  if (!intervals.empty()) {
    r.p50_ms = intervals[intervals.size() / 2];
    r.p99_ms = intervals[std::min(intervals.size() - 1, intervals.size() * 99 / 100)];
    r.max_ms = intervals.back();
  }
  r.frames_per_viewer_per_s = r.connected > 0 ? static_cast<double>(frames) / r.connected / seconds : 0;
  for (const auto& v : all) {
    beast::error_code ec;
    beast::get_lowest_layer(v->ws).socket().close(ec);
  }
  kill(server.pid, SIGTERM);
  waitpid(server.pid, nullptr, 0);
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  std::string cli = "build/tools/dancecraft/dancecraft", library = "build/library.dclib";
  std::string song = (dancecraft::core::default_data_dir() / "audio-examples" /
                      "latin_tango_macleod_tango_de_manzana_first120s.ogg").string();
  int viewers = 1000;
  double seconds = 20;
  bool json = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string { return i + 1 < argc ? argv[++i] : ""; };
    if (a == "--cli") cli = next();
    else if (a == "--song") song = next();
    else if (a == "--library") library = next();
    else if (a == "--viewers") viewers = std::clamp(std::atoi(next().c_str()), 1, 10000);
    else if (a == "--seconds") seconds = std::clamp(std::atof(next().c_str()), 1.0, 300.0);
    else if (a == "--json") json = true;
    else {
      std::cerr << "usage: bench_load [--cli FILE] [--song FILE] [--library FILE] [--viewers N] [--seconds S] [--json]\n";
      return 2;
    }
  }
  // Each viewer is a socket here and one in the server.
  rlimit lim{};
  getrlimit(RLIMIT_NOFILE, &lim);
  lim.rlim_cur = std::min<rlim_t>(lim.rlim_max, static_cast<rlim_t>(2 * viewers + 256));
  setrlimit(RLIMIT_NOFILE, &lim);
  std::signal(SIGPIPE, SIG_IGN);
  try {
    std::vector<Result> results;
    for (int n : {1, viewers}) results.push_back(run(cli, song, library, n, seconds));
    nlohmann::json out = nlohmann::json::array();
    if (!json)
      std::printf("%8s %9s %10s %10s %10s %12s %6s %14s\n", "viewers", "connected", "p50 ms", "p99 ms", "max ms",
                  "fps/viewer", "gaps", "server RSS MiB");
    for (const Result& r : results) {
      const double per_viewer_kib =
          r.viewers > 1 ? static_cast<double>(r.rss_after_kib - r.rss_before_kib) / r.viewers : 0.0;
      out.push_back({{"viewers", r.viewers}, {"connected", r.connected}, {"seconds", r.seconds},
                     {"p50_interval_ms", r.p50_ms}, {"p99_interval_ms", r.p99_ms}, {"max_interval_ms", r.max_ms},
                     {"frames_per_viewer_per_s", r.frames_per_viewer_per_s}, {"sequence_gaps", r.gaps},
                     {"server_rss_before_kib", r.rss_before_kib}, {"server_rss_after_kib", r.rss_after_kib},
                     {"server_kib_per_viewer", per_viewer_kib}});
      if (!json)
        std::printf("%8d %9d %10.1f %10.1f %10.1f %12.2f %6llu %6.0f -> %.0f\n", r.viewers, r.connected, r.p50_ms,
                    r.p99_ms, r.max_ms, r.frames_per_viewer_per_s, static_cast<unsigned long long>(r.gaps),
                    r.rss_before_kib / 1024.0, r.rss_after_kib / 1024.0);
    }
    if (json) std::cout << out.dump(2) << "\n";
    else if (results.size() > 1)
      std::printf("server memory per viewer: %.1f KiB\n",
                  static_cast<double>(results[1].rss_after_kib - results[1].rss_before_kib) / results[1].viewers);
  } catch (const std::exception& e) {
    std::cerr << "bench_load: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
