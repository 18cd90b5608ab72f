#include "faults.hpp"

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <memory>
#include <optional>
#include <thread>

#include "common_loopback.hpp"

namespace dancecraft::bench {

namespace {

double ms_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

double pct(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())))];
}

// A viewer that, like the page, goes to the next port in `fallback` when its socket closes,
// asking for ?since= its last sequence; it times its frames and counts sequence gaps.
struct Watcher : std::enable_shared_from_this<Watcher> {
  explicit Watcher(asio::io_context& io) : ioc(io) {}
  asio::io_context& ioc;
  std::unique_ptr<websocket::stream<beast::tcp_stream>> ws;
  beast::flat_buffer buf;
  std::vector<unsigned short> fallback;
  std::optional<std::uint32_t> last_seq;
  double last_time = 0;                              // stream time of the newest frame
  std::uint64_t frames = 0, gaps = 0, restarts = 0;  // gaps: frames missed, by sequence
  bool open = false, failed = false;
  int connections = 0;
  Clock::time_point opened_at{}, first_at{}, second_at{}, last_at{}, closed_at{};
  double longest_silence_ms = 0;                   // between two frames, across a reconnect too
  std::optional<Clock::time_point> resumed_after;  // first frame after a mark (see mark())
  Clock::time_point mark_at{};
  bool marked = false;

  void connect(unsigned short port) {
    ws = std::make_unique<websocket::stream<beast::tcp_stream>>(ioc);
    const std::string target = last_seq ? "/ws?since=" + std::to_string(*last_seq) : "/ws";
    beast::get_lowest_layer(*ws).async_connect(
        tcp::endpoint(asio::ip::make_address("127.0.0.1"), port),
        [self = shared_from_this(), target](beast::error_code ec) {
          if (ec) return void(self->failed = true);
          beast::get_lowest_layer(*self->ws).expires_never();
          self->ws->async_handshake("127.0.0.1", target, [self](beast::error_code e) {
            if (e) return void(self->failed = true);
            self->open = true;
            ++self->connections;
            self->opened_at = Clock::now();
            self->read();
          });
        });
  }
  void mark() {
    marked = true;
    mark_at = Clock::now();
    resumed_after.reset();
  }
  void read() {
    ws->async_read(buf, [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec) {
        self->open = false;
        self->closed_at = Clock::now();
        if (!self->fallback.empty()) {
          const unsigned short next = self->fallback.front();
          self->fallback.erase(self->fallback.begin());
          self->connect(next);
        }
        return;
      }
      if (self->ws->got_binary() && self->buf.size() == server::kPoseFrameBytes) {
        const auto now = Clock::now();
        std::uint32_t seq;
        double time;
        std::memcpy(&seq, static_cast<const char*>(self->buf.cdata().data()) + 8, 4);
        std::memcpy(&time, static_cast<const char*>(self->buf.cdata().data()) + 12, 8);
        // A stream that starts over (a new conductor) is followed, as the page's FrameBuffer does.
        if (self->last_seq && time < self->last_time - 1.0) {
          self->last_seq.reset();
          ++self->restarts;
        }
        self->last_time = time;
        if (!self->last_seq ||
            seq > *self->last_seq) {  // a replay overlapping what it has is skipped
          if (self->last_seq) self->gaps += seq - *self->last_seq - 1;  // frames missed
          if (self->frames > 0)
            self->longest_silence_ms =
                std::max(self->longest_silence_ms, ms_between(self->last_at, now));
          if (self->frames == 0) self->first_at = now;
          if (self->frames == 1) self->second_at = now;
          if (self->marked && !self->resumed_after) self->resumed_after = now;
          self->last_seq = seq;
          self->last_at = now;
          ++self->frames;
        }
      }
      self->buf.consume(self->buf.size());
      self->read();
    });
  }
  void close() {
    fallback.clear();
    if (!ws) return;
    beast::error_code ec;
    beast::get_lowest_layer(*ws).socket().close(ec);
  }
};
using WatcherPtr = std::shared_ptr<Watcher>;

void run_until(asio::io_context& ioc, double seconds, const std::function<bool()>& done = {}) {
  const auto end = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                      std::chrono::duration<double>(seconds));
  while (Clock::now() < end) {
    ioc.run_for(std::chrono::milliseconds(20));
    if (done && done()) return;
  }
}

// Late joiners, one every 25-60 ms so they land at every phase of the frame clock.
nlohmann::json late_joiners(unsigned short port, int count, const std::string& setup) {
  asio::io_context ioc;
  std::vector<WatcherPtr> all;
  std::uint64_t rng = 12345;
  for (int i = 0; i < count; ++i) {
    auto w = std::make_shared<Watcher>(ioc);
    w->connect(port);
    all.push_back(w);
    rng = rng * 6364136223846793005ull + 1442695040888963407ull;
    run_until(ioc,
              0.025 + 0.035 * static_cast<double>(rng >> 40) / static_cast<double>(1ull << 24));
  }
  run_until(ioc, 0.5);
  std::vector<double> first, second;
  int got = 0;
  for (const auto& w : all) {
    if (w->frames >= 2) {
      ++got;
      first.push_back(ms_between(w->opened_at, w->first_at));
      second.push_back(ms_between(w->opened_at, w->second_at));
    }
    w->close();
  }
  run_until(ioc, 0.1);
  return {{"setup", setup},
          {"joiners", count},
          {"got_frames", got},
          {"first_p50_ms", pct(first, 0.5)},
          {"first_p99_ms", pct(first, 0.99)},
          {"first_max_ms", first.empty() ? 0.0 : *std::max_element(first.begin(), first.end())},
          {"second_p50_ms", pct(second, 0.5)},
          {"second_p99_ms", pct(second, 0.99)}};
}

}  // namespace

void run_faults(const FaultSetup& s, bool print, nlohmann::json& json, FaultChecks& checks) {
  const auto fail = [&](const std::string& why) {
    checks.ok = false;
    checks.failures.push_back(why);
  };
  const double frame_ms = 1000.0 / 30.0;

  // 1. Late joiners.
  nlohmann::json joins = nlohmann::json::array();
  joins.push_back(late_joiners(s.forgetful, s.joiners, "edge keeping no frames (baseline)"));
  joins.push_back(late_joiners(s.keeping, s.joiners, "edge keeping the last 3 s"));
  if (print) {
    std::printf(
        "\nlate joiners: handshake to first / second frame\n%-36s %7s %6s %10s %10s %10s %11s "
        "%11s\n",
        "setup", "joiners", "got", "1st p50", "1st p99", "1st max", "2nd p50", "2nd p99");
    for (const auto& r : joins)
      std::printf("%-36s %7d %6d %10.2f %10.2f %10.2f %11.2f %11.2f\n",
                  r["setup"].get<std::string>().c_str(), r["joiners"].get<int>(),
                  r["got_frames"].get<int>(), r["first_p50_ms"].get<double>(),
                  r["first_p99_ms"].get<double>(), r["first_max_ms"].get<double>(),
                  r["second_p50_ms"].get<double>(), r["second_p99_ms"].get<double>());
  }
  json["late_joiners"] = joins;
  if (joins[1]["got_frames"] != s.joiners) fail("late joiners: not every joiner got frames");
  if (joins[1]["first_p99_ms"].get<double>() > frame_ms)
    fail("late joiners: p99 to the first frame over one frame interval");

  // 2. An edge killed under its viewers; each goes to the keeping edge with ?since=.
  {
    asio::io_context ioc;
    std::vector<WatcherPtr> all;
    for (int i = 0; i < s.failover_viewers; ++i) {
      auto w = std::make_shared<Watcher>(ioc);
      w->fallback = {s.keeping};
      w->connect(s.doomed);
      all.push_back(w);
    }
    run_until(ioc, 3.0);
    const int before = static_cast<int>(
        std::count_if(all.begin(), all.end(), [](const auto& w) { return w->frames > 0; }));
    for (auto& w : all) w->longest_silence_ms = 0;
    s.kill_doomed();
    const auto killed = Clock::now();
    run_until(ioc, 3.0);
    std::vector<double> silence;
    std::uint64_t gaps = 0;
    int moved = 0;
    for (const auto& w : all) {
      silence.push_back(w->longest_silence_ms);
      gaps += w->gaps;
      moved += (w->connections == 2 && w->last_at > killed) ? 1 : 0;
      w->close();
    }
    run_until(ioc, 0.1);
    const nlohmann::json r = {
        {"viewers", s.failover_viewers},
        {"dancing_before", before},
        {"moved", moved},
        {"silence_p50_ms", pct(silence, 0.5)},
        {"silence_p99_ms", pct(silence, 0.99)},
        {"silence_max_ms",
         silence.empty() ? 0.0 : *std::max_element(silence.begin(), silence.end())},
        {"frames_missed", gaps}};
    json["edge_killed"] = r;
    if (print)
      std::printf(
          "\nan edge killed under its viewers (each reconnects to another edge with ?since=)\n"
          "%7s %8s %6s %13s %13s %13s %13s\n%7d %8d %6d %13.1f %13.1f %13.1f %13llu\n",
          "viewers", "dancing", "moved", "silence p50", "silence p99", "silence max",
          "frames missed", s.failover_viewers, before, moved, r["silence_p50_ms"].get<double>(),
          r["silence_p99_ms"].get<double>(), r["silence_max_ms"].get<double>(),
          static_cast<unsigned long long>(gaps));
    if (before != s.failover_viewers || moved != s.failover_viewers)
      fail("edge killed: not every viewer moved to another edge");
    if (r["silence_max_ms"].get<double>() > 1000.0)
      fail("edge killed: a viewer saw more than 1 s without frames");
    if (gaps > 0) fail("edge killed: frames missed across the move");
  }

  // 3. NATS killed and restarted: the conductor's own viewers do not notice; the edge's keep
  // their sockets and dance again once it is back.
  {
    asio::io_context ioc;
    std::vector<WatcherPtr> edge_viewers, direct;
    for (int i = 0; i < s.nats_viewers; ++i) {
      auto e = std::make_shared<Watcher>(ioc);
      e->connect(s.keeping);
      edge_viewers.push_back(e);
    }
    for (int i = 0; i < 10; ++i) {
      auto d = std::make_shared<Watcher>(ioc);
      d->connect(s.conductor);
      direct.push_back(d);
    }
    run_until(ioc, 2.0);
    for (auto& d : direct) d->longest_silence_ms = 0;
    s.kill_nats();
    run_until(ioc, s.nats_outage_s);
    for (auto& e : edge_viewers) e->mark();
    s.restart_nats();
    const auto back = Clock::now();
    run_until(ioc, 10.0, [&] {
      return std::all_of(edge_viewers.begin(), edge_viewers.end(),
                         [](const auto& e) { return e->resumed_after.has_value(); });
    });
    run_until(ioc, 0.5);
    std::vector<double> resume;
    int still_connected = 0, resumed = 0;
    for (const auto& e : edge_viewers) {
      still_connected += (e->open && e->connections == 1) ? 1 : 0;
      if (e->resumed_after) {
        ++resumed;
        resume.push_back(ms_between(back, *e->resumed_after));
      }
      e->close();
    }
    double direct_silence = 0;
    std::uint64_t direct_gaps = 0;
    for (const auto& d : direct) {
      direct_silence = std::max(direct_silence, d->longest_silence_ms);
      direct_gaps += d->gaps;
      d->close();
    }
    run_until(ioc, 0.1);
    const nlohmann::json r = {
        {"outage_s", s.nats_outage_s},
        {"edge_viewers", s.nats_viewers},
        {"kept_their_socket", still_connected},
        {"resumed", resumed},
        {"resume_p50_ms", pct(resume, 0.5)},
        {"resume_max_ms", resume.empty() ? 0.0 : *std::max_element(resume.begin(), resume.end())},
        {"conductor_viewers_longest_silence_ms", direct_silence},
        {"conductor_viewers_gaps", direct_gaps}};
    json["nats_lost"] = r;
    if (print)
      std::printf(
          "\nNATS killed for %.1f s and restarted\n%12s %10s %8s %15s %15s %27s %13s\n%12d %10d "
          "%8d %15.0f %15.0f %27.1f %13llu\n",
          s.nats_outage_s, "edge viewers", "kept sock", "resumed", "resume p50 ms", "resume max ms",
          "conductor viewers: max gap", "their gaps", s.nats_viewers, still_connected, resumed,
          r["resume_p50_ms"].get<double>(), r["resume_max_ms"].get<double>(), direct_silence,
          static_cast<unsigned long long>(direct_gaps));
    if (still_connected != s.nats_viewers) fail("NATS lost: edge viewers lost their sockets");
    if (resumed != s.nats_viewers) fail("NATS lost: not every edge viewer got frames again");
    if (r["resume_max_ms"].get<double>() > 5000.0)
      fail("NATS lost: frames took over 5 s to return after NATS did");
    if (direct_silence > 200.0 || direct_gaps > 0)
      fail("NATS lost: the conductor's own viewers noticed");
  }

  // 4. The conductor killed; a new one started (it loads its library and models first).
  {
    asio::io_context ioc;
    std::vector<WatcherPtr> edge_viewers;
    for (int i = 0; i < s.nats_viewers; ++i) {
      auto e = std::make_shared<Watcher>(ioc);
      e->connect(s.keeping);
      edge_viewers.push_back(e);
    }
    run_until(ioc, 2.0);
    s.kill_conductor();
    run_until(ioc, 1.0);
    for (auto& e : edge_viewers) e->mark();
    // Timed from the new conductor's start (it loads its library and models first) and from
    // the line it prints once it listens (it may already publish just before).
    std::atomic<bool> listening{false};
    const Clock::time_point launched = Clock::now();
    Clock::time_point started{};
    std::thread restart([&] {
      s.restart_conductor();
      started = Clock::now();
      listening = true;
    });
    run_until(ioc, 60.0, [&] {
      return listening && std::all_of(edge_viewers.begin(), edge_viewers.end(),
                                      [](const auto& e) { return e->resumed_after.has_value(); });
    });
    restart.join();
    std::vector<double> resume, from_launch;
    int still_connected = 0, resumed = 0, followed = 0;
    for (const auto& e : edge_viewers) {
      still_connected += (e->open && e->connections == 1) ? 1 : 0;
      followed += e->restarts == 1 ? 1 : 0;
      if (e->resumed_after) {
        ++resumed;
        resume.push_back(ms_between(started, *e->resumed_after));
        from_launch.push_back(ms_between(launched, *e->resumed_after));
      }
      e->close();
    }
    run_until(ioc, 0.1);
    const nlohmann::json r = {
        {"edge_viewers", s.nats_viewers},
        {"kept_their_socket", still_connected},
        {"resumed", resumed},
        {"followed_the_restart", followed},
        {"resume_after_launch_max_ms",
         from_launch.empty() ? 0.0 : *std::max_element(from_launch.begin(), from_launch.end())},
        {"resume_after_its_log_line_p50_ms", pct(resume, 0.5)},
        {"resume_after_its_log_line_max_ms",
         resume.empty() ? 0.0 : *std::max_element(resume.begin(), resume.end())}};
    json["conductor_killed"] = r;
    if (print)
      std::printf(
          "\nthe conductor killed, a new one started\n%12s %10s %8s %9s %22s %26s\n%12d %10d %8d "
          "%9d %22.0f %26.0f\n",
          "edge viewers", "kept sock", "resumed", "followed", "after launch max ms",
          "after its log line max ms", s.nats_viewers, still_connected, resumed, followed,
          r["resume_after_launch_max_ms"].get<double>(),
          r["resume_after_its_log_line_max_ms"].get<double>());
    if (still_connected != s.nats_viewers)
      fail("conductor killed: edge viewers lost their sockets");
    if (resumed != s.nats_viewers || followed != s.nats_viewers)
      fail("conductor killed: not every edge viewer followed the new conductor");
  }
}

}  // namespace dancecraft::bench
