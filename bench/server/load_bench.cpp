// Viewer load on one gathering, loopback only: starts `dancecraft serve` as its own process
// (dancing to a looped song, so the analyzer and the synthesizer run as in production),
// connects N viewer WebSockets from this process on one thread, and measures for each viewer
// the intervals between the pose frames it receives, sequence gaps, and the server's memory
// before and after the viewers joined. Side by side: the same with 1 viewer (the baseline).
// With --sessions N: kiosk load instead. N sessions each get a song streamed in real time
// over their own audio socket (mono f32, 20 ms blocks) and one viewer; the table gives the
// frame intervals, whether every session's analyzer kept up (no audio dropped, music heard,
// dancing), the server's CPU, and how many of the dancers' transitions the worker planned too
// late (late_switches in /api/status); side by side with 1 session.
// Usage: bench_load [--cli build/tools/dancecraft/dancecraft] [--song FILE] [--viewers 1000]
//                   [--sessions N] [--seconds 20] [--library build/library.dclib] [--json]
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
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "common/harness.hpp"
#include "common_loopback.hpp"
#include "dancecraft/audio/audio_buffer.hpp"
#include "dancecraft/audio/decode.hpp"
#include "dancecraft/core/data_path.hpp"
#include "dancecraft/server/pose_frame.hpp"

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;
using Clock = std::chrono::steady_clock;

using namespace dancecraft::bench;

namespace {

// A kiosk's browser: streams the song in real time (a 20 ms block per 20 ms of a steady
// timer, so a late tick sends what is due) over /ws/audio?session=NAME.
struct AudioSender : std::enable_shared_from_this<AudioSender> {
  AudioSender(asio::io_context& ioc, const std::vector<float>& pcm, double pcm_rate,
              std::size_t offset)
      : ws(ioc), timer(ioc), song(pcm), rate(pcm_rate), cursor(offset % pcm.size()) {}
  websocket::stream<beast::tcp_stream> ws;
  asio::steady_timer timer;
  const std::vector<float>& song;
  double rate;
  std::size_t cursor;
  std::string target, header;
  std::vector<float> block;
  Clock::time_point started;
  std::uint64_t sent = 0;  // samples
  bool open = false, failed = false, writing = false;

  void start(const tcp::endpoint& ep) {
    beast::get_lowest_layer(ws).async_connect(ep, [self =
                                                       shared_from_this()](beast::error_code ec) {
      if (ec) return void(self->failed = true);
      beast::get_lowest_layer(self->ws).expires_never();
      self->ws.async_handshake("127.0.0.1", self->target, [self](beast::error_code e) {
        if (e) return void(self->failed = true);
        self->header =
            nlohmann::json{{"rate", self->rate}, {"channels", 1}, {"format", "f32"}}.dump();
        self->ws.text(true);
        self->ws.async_write(asio::buffer(self->header), [self](beast::error_code e2, std::size_t) {
          if (e2) return void(self->failed = true);
          self->open = true;
          self->ws.binary(true);
          self->started = Clock::now();
          self->tick();
        });
      });
    });
  }
  void tick() {
    timer.expires_after(std::chrono::milliseconds(20));
    timer.async_wait([self = shared_from_this()](beast::error_code ec) {
      if (ec || !self->open) return;
      if (!self->writing) {
        const double due_s = std::chrono::duration<double>(Clock::now() - self->started).count();
        const auto due = static_cast<std::uint64_t>(due_s * self->rate);
        const std::size_t n = static_cast<std::size_t>(
            std::min<std::uint64_t>(due - std::min(due, self->sent), 48000));
        if (n > 0) {
          self->block.resize(n);
          for (std::size_t i = 0; i < n; ++i) {
            self->block[i] = self->song[self->cursor];
            self->cursor = (self->cursor + 1) % self->song.size();
          }
          self->sent += n;
          self->writing = true;
          self->ws.async_write(asio::buffer(self->block.data(), n * sizeof(float)),
                               [self](beast::error_code e, std::size_t) {
                                 self->writing = false;
                                 if (e) self->open = false;
                               });
        }
      }
      self->tick();
    });
  }
};

struct Result {
  int viewers = 0, connected = 0;
  double seconds = 0, p50_ms = 0, p99_ms = 0, max_ms = 0, frames_per_viewer_per_s = 0;
  std::uint64_t gaps = 0;
  long rss_before_kib = 0, rss_after_kib = 0;
  // Kiosk sessions (--sessions): how many heard music and danced, audio the server dropped
  // (an analyzer that fell behind), the server's CPU per second of wall time.
  int sessions = 0, hearing = 0, dancing = 0;
  // Transitions the sessions' dancers made since they started (settling included), and how
  // many of them the transition worker planned too late for their switch frame (rejoined
  // where the dance had got).
  long transitions = 0, late_switches = 0;
  std::uint64_t samples_sent = 0, samples_in = 0, samples_dropped = 0;
  double server_cpu = 0;
};

// `sessions` > 0: kiosk load (one viewer and one audio sender per session, main idle).
Result run(const std::string& cli, const std::string& song, const std::string& library, int viewers,
           double seconds, int sessions = 0, const std::vector<float>* audio = nullptr,
           double audio_rate = 0) {
  const Child server = start_serve(cli, sessions > 0 ? "" : song, library);
  std::this_thread::sleep_for(std::chrono::seconds(2));  // the library loaded, the clock ticking
  Result r;
  r.viewers = viewers;
  r.rss_before_kib = rss_kib(server.pid);
  asio::io_context ioc;
  const tcp::endpoint ep(asio::ip::make_address("127.0.0.1"), server.port);
  Clock::time_point t0 = Clock::now();
  bool measuring = false;
  std::vector<std::shared_ptr<Viewer>> all;
  std::vector<std::shared_ptr<AudioSender>> senders;
  if (sessions > 0) viewers = sessions;
  for (int i = 0; i < viewers; ++i) {
    auto v = std::make_shared<Viewer>(ioc);
    v->t0 = &t0;
    v->measuring = &measuring;
    if (sessions > 0) v->target = "/ws?session=k" + std::to_string(i);
    v->start(ep);
    all.push_back(v);
  }
  for (int i = 0; i < sessions; ++i) {
    // Each kiosk plays the song from its own place, so the analyzers' hops do not all coincide
    // by content (their timing still does: all started together).
    auto a = std::make_shared<AudioSender>(ioc, *audio, audio_rate,
                                           static_cast<std::size_t>(i * 7.3 * audio_rate));
    a->target = "/ws/audio?session=k" + std::to_string(i);
    a->start(ep);
    senders.push_back(a);
  }
  // Connect everyone (bounded), then measure for `seconds`.
  const auto connect_deadline = Clock::now() + std::chrono::seconds(30);
  while (Clock::now() < connect_deadline) {
    ioc.run_for(std::chrono::milliseconds(100));
    const auto n =
        std::count_if(all.begin(), all.end(), [](const auto& v) { return v->open || v->failed; });
    if (n == viewers) break;
  }
  // Settle: kiosks need their first 3 s window and a transition before they dance.
  ioc.run_for(std::chrono::seconds(sessions > 0 ? 5 : 1));
  t0 = Clock::now();
  const double cpu0 = cpu_s(server.pid);
  measuring = true;
  ioc.run_for(std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds)));
  measuring = false;
  r.server_cpu =
      (cpu_s(server.pid) - cpu0) / std::chrono::duration<double>(Clock::now() - t0).count();
  r.rss_after_kib = rss_kib(server.pid);
  r.sessions = sessions;
  for (int i = 0; i < sessions; ++i) {
    const auto st = get_json(server.port, "/api/status?session=k" + std::to_string(i));
    if (!st.is_object() || !st.contains("audio")) continue;
    r.hearing += st.at("music").at("type") != "none" ? 1 : 0;
    r.dancing += st.at("activity") != "idle" ? 1 : 0;
    r.samples_in += st.at("audio").at("samples_in").get<std::uint64_t>();
    r.samples_dropped += st.at("audio").at("samples_dropped").get<std::uint64_t>();
    r.samples_sent += senders[static_cast<std::size_t>(i)]->sent;
    r.transitions += st.value("transitions", 0L);
    r.late_switches += st.value("late_switches", 0L);
  }
  r.seconds = seconds;
  std::vector<double> intervals;
  std::uint64_t frames = 0;
  for (const auto& v : all) {
    r.connected += v->open ? 1 : 0;
    r.gaps += v->gaps;
    frames += v->frames;
    for (std::size_t i = 1; i < v->arrivals.size(); ++i)
      intervals.push_back(1000.0 * (v->arrivals[i] - v->arrivals[i - 1]));
  }
  const Spread sp = spread(intervals);
  r.p50_ms = sp.p50;
  r.p99_ms = sp.p99;
  r.max_ms = sp.max;
  r.frames_per_viewer_per_s =
      r.connected > 0 ? static_cast<double>(frames) / r.connected / seconds : 0;
  for (const auto& v : all) {
    beast::error_code ec;
    beast::get_lowest_layer(v->ws).socket().close(ec);
  }
  for (const auto& a : senders) {
    a->open = false;
    beast::error_code ec;
    a->timer.cancel();
    beast::get_lowest_layer(a->ws).socket().close(ec);
  }
  kill(server.pid, SIGTERM);
  waitpid(server.pid, nullptr, 0);
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  std::string cli = "build/tools/dancecraft/dancecraft", library = "build/library.dclib";
  std::string song = (dancecraft::core::default_data_dir() / "audio-examples" /
                      "latin_tango_macleod_tango_de_manzana_first120s.ogg")
                         .string();
  int viewers = 1000, sessions = 0;
  double seconds = 20;
  dancecraft::bench::Cli bench_cli("bench_load", "Viewer load on one server (loopback), or kiosks");
  auto& app = bench_cli.app;
  app.add_option("--cli", cli, "the dancecraft binary");
  app.add_option("--song", song, "song the server plays");
  app.add_option("--library", library, "motion library");
  app.add_option("--viewers", viewers, "viewers (1-10000)");
  app.add_option("--sessions", sessions, "kiosk sessions instead of viewers (1-64)");
  app.add_option("--seconds", seconds, "seconds measured (1-300)");
  if (const auto rc = bench_cli.parse(argc, argv)) return *rc;
  const bool json = bench_cli.json;
  viewers = std::clamp(viewers, 1, 10000);
  if (app.count("--sessions")) sessions = std::clamp(sessions, 1, 64);
  seconds = std::clamp(seconds, 1.0, 300.0);
  bench_cli.start(1);
  // Each viewer is a socket here and one in the server.
  rlimit lim{};
  getrlimit(RLIMIT_NOFILE, &lim);
  lim.rlim_cur = std::min<rlim_t>(lim.rlim_max, static_cast<rlim_t>(2 * viewers + 256));
  setrlimit(RLIMIT_NOFILE, &lim);
  std::signal(SIGPIPE, SIG_IGN);
  try {
    if (sessions > 0) {
      const dancecraft::audio::AudioBuffer buf = dancecraft::audio::decode_file(song);
      const std::vector<float> mono = dancecraft::audio::to_mono(buf);
      std::vector<Result> results;
      for (int n : {1, sessions})
        results.push_back(run(cli, song, library, 0, seconds, n, &mono, buf.sample_rate));
      nlohmann::json out = nlohmann::json::array();
      if (!json)
        std::printf("%8s %8s %8s %10s %10s %10s %6s %14s %10s %14s %13s\n", "sessions", "hearing",
                    "dancing", "p50 ms", "p99 ms", "max ms", "gaps", "audio dropped", "server CPU",
                    "server RSS MiB", "late / jumps");
      for (const Result& r : results) {
        out.push_back({{"sessions", r.sessions},
                       {"hearing_music", r.hearing},
                       {"dancing", r.dancing},
                       {"p50_interval_ms", r.p50_ms},
                       {"p99_interval_ms", r.p99_ms},
                       {"max_interval_ms", r.max_ms},
                       {"sequence_gaps", r.gaps},
                       {"samples_sent", r.samples_sent},
                       {"samples_in", r.samples_in},
                       {"samples_dropped", r.samples_dropped},
                       {"server_cpu_cores", r.server_cpu},
                       {"seconds", r.seconds},
                       {"server_rss_after_kib", r.rss_after_kib},
                       {"transitions", r.transitions},
                       {"late_switches", r.late_switches}});
        if (!json)
          std::printf("%8d %8d %8d %10.1f %10.1f %10.1f %6llu %13.2f%% %9.2f %14.0f %5ld / %-5ld\n",
                      r.sessions, r.hearing, r.dancing, r.p50_ms, r.p99_ms, r.max_ms,
                      static_cast<unsigned long long>(r.gaps),
                      r.samples_in ? 100.0 * static_cast<double>(r.samples_dropped) /
                                         static_cast<double>(r.samples_in)
                                   : 0.0,
                      r.server_cpu, r.rss_after_kib / 1024.0, r.late_switches, r.transitions);
      }
      if (json) bench_cli.write_json(std::move(out));
      return 0;
    }
    std::vector<Result> results;
    for (int n : {1, viewers}) results.push_back(run(cli, song, library, n, seconds));
    nlohmann::json out = nlohmann::json::array();
    if (!json)
      std::printf("%8s %9s %10s %10s %10s %12s %6s %14s\n", "viewers", "connected", "p50 ms",
                  "p99 ms", "max ms", "fps/viewer", "gaps", "server RSS MiB");
    for (const Result& r : results) {
      const double per_viewer_kib =
          r.viewers > 1 ? static_cast<double>(r.rss_after_kib - r.rss_before_kib) / r.viewers : 0.0;
      out.push_back({{"viewers", r.viewers},
                     {"connected", r.connected},
                     {"seconds", r.seconds},
                     {"p50_interval_ms", r.p50_ms},
                     {"p99_interval_ms", r.p99_ms},
                     {"max_interval_ms", r.max_ms},
                     {"frames_per_viewer_per_s", r.frames_per_viewer_per_s},
                     {"sequence_gaps", r.gaps},
                     {"server_rss_before_kib", r.rss_before_kib},
                     {"server_rss_after_kib", r.rss_after_kib},
                     {"server_kib_per_viewer", per_viewer_kib}});
      if (!json)
        std::printf("%8d %9d %10.1f %10.1f %10.1f %12.2f %6llu %6.0f -> %.0f\n", r.viewers,
                    r.connected, r.p50_ms, r.p99_ms, r.max_ms, r.frames_per_viewer_per_s,
                    static_cast<unsigned long long>(r.gaps), r.rss_before_kib / 1024.0,
                    r.rss_after_kib / 1024.0);
    }
    if (json)
      bench_cli.write_json(std::move(out));
    else if (results.size() > 1)
      std::printf("server memory per viewer: %.1f KiB\n",
                  static_cast<double>(results[1].rss_after_kib - results[1].rss_before_kib) /
                      results[1].viewers);
  } catch (const std::exception& e) {
    std::cerr << "bench_load: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
