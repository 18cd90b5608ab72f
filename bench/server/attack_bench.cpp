// Viewers under attack (issue 25, section 3), loopback only. For each scenario a fresh
// `dancecraft serve` (dancing to a looped song, as bench_load runs it), N viewer WebSockets on
// two threads of this process that read every frame, and an attacker in a process of its own
// (this binary again, with --attacker; see attacks.hpp) that runs one attack while the
// viewers are measured. Side by side, calm first: the viewers' frame intervals (p50 / p99 /
// max, the silence after a viewer's last frame included), frames lost (skipped sequence
// numbers, and what a dropped viewer missed after it went), viewers dropped, new viewers that
// could still join (one a second, alternately on main and on a new kiosk session: hello and
// a frame within 3 s), the server's memory before the attack and at its peak (and the kernel's
// TCP buffers, machine-wide: where a socket nobody reads costs), its CPU, its
// counters from /api/status at the end (asked while the attack still runs), whether it is
// still alive and answering, and how the attacker's tries ended.
// Fixed thread counts (two viewer threads, one attacker thread, the server's own), so the
// figures do not depend on the machine's core count.
// Usage: bench_attack [--cli build/tools/dancecraft/dancecraft] [--library build/library.dclib]
//                     [--song FILE] [--viewers 1000] [--seconds 15] [--only NAME[,NAME...]]
//                     [--token TOKEN] [--scale 1] [--serve-arg ARG]... [--attacker-host NAME]
//                     [--json]
// --token: the operator's token (else the one the server prints as "operator token: ..."),
// sent by the bench's own requests and the audio-operator socket; strangers send none.
// --scale: multiplies the attacks' counts and rates (a small run).
// --attacker-host: the Host header the attackers send (default: this machine's name, as a
// stranger's browser would; 127.0.0.1 makes them a local process claiming to be the kiosk's
// own page, which a server trusting loopback as its operator lets in).
#include <poll.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <utility>  // before Boost 1.74's asio (it uses std::exchange unincluded)

#include <algorithm>
#include <boost/asio.hpp>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <future>
#include <iostream>
#include <list>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "attacks.hpp"
#include "common/harness.hpp"
#include "common_loopback.hpp"
#include "dancecraft/core/data_path.hpp"

using namespace dancecraft::bench;

namespace {

constexpr int kViewerThreads = 2;
constexpr auto kProbeEvery = std::chrono::seconds(1);
constexpr auto kProbeWait = std::chrono::seconds(3);
constexpr double kFps = 30;

struct Options {
  std::string cli = "build/tools/dancecraft/dancecraft", library = "build/library.dclib";
  std::string song = (dancecraft::core::default_data_dir() / "audio-examples" /
                      "latin_tango_macleod_tango_de_manzana_first120s.ogg")
                         .string();
  int viewers = 1000;
  double seconds = 15, scale = 1;
  std::vector<Attack> scenarios;
  std::string token;
  std::string attacker_host;  // "": this machine's host name
  std::vector<std::string> serve_args;
  bool json = false;
};

// A thread of viewers: its own io_context, and the measurement flags its viewers read (only
// ever touched on that thread, through on()).
struct Group {
  asio::io_context ioc{1};
  asio::executor_work_guard<asio::io_context::executor_type> work = asio::make_work_guard(ioc);
  Clock::time_point t0 = Clock::now(), t_end{};
  bool measuring = false;
  std::vector<std::shared_ptr<Viewer>> viewers;
  std::vector<bool> open_at_start;
  std::thread thread;
};

// Runs `f` on the group's thread and waits for its result.
template <class F>
auto on(Group& g, F f) {
  auto task = std::make_shared<std::packaged_task<decltype(f())()>>(std::move(f));
  auto result = task->get_future();
  asio::post(g.ioc, [task] { (*task)(); });
  return result.get();
}

// A new viewer during the attack: does it get its hello and a frame within kProbeWait?
struct Probe {
  std::shared_ptr<Viewer> viewer;
  Clock::time_point t0;
  bool measuring = true;
  Clock::time_point started;
};

struct Attacker {
  pid_t pid = -1;
  int out = -1;  // its stdout
  std::string text;
};

// Reads from the attacker until `want` appears in what it wrote, or `timeout` passes.
bool read_until(Attacker& a, const std::string& want, std::chrono::milliseconds timeout) {
  const auto deadline = Clock::now() + timeout;
  while (a.text.find(want) == std::string::npos) {
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
    if (left <= 0) return false;
    pollfd p{a.out, POLLIN, 0};
    if (poll(&p, 1, static_cast<int>(left)) <= 0) continue;
    char b[4096];
    const ssize_t n = read(a.out, b, sizeof b);
    if (n <= 0) return a.text.find(want) != std::string::npos;
    a.text.append(b, static_cast<std::size_t>(n));
  }
  return true;
}

Attacker start_attacker(const std::string& name, unsigned short port, const std::string& token,
                        const std::string& avatar, const std::string& host, double scale) {
  int fds[2];
  if (pipe(fds) != 0) throw std::runtime_error("pipe");
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("fork");
  if (pid == 0) {
    prctl(PR_SET_PDEATHSIG, SIGKILL);  // never left behind by a bench that died
    dup2(fds[1], STDOUT_FILENO);
    close(fds[0]);
    close(fds[1]);
    std::vector<std::string> args{
        "bench_attack", "--attacker",          name,       "--port", std::to_string(port),
        "--scale",      std::to_string(scale), "--avatar", avatar};
    if (!token.empty()) args.insert(args.end(), {"--token", token});
    args.insert(args.end(), {"--host", host});
    std::vector<char*> argv;
    for (auto& s : args) argv.push_back(s.data());
    argv.push_back(nullptr);
    execv("/proc/self/exe", argv.data());
    _exit(127);
  }
  close(fds[1]);
  return {pid, fds[0], {}};
}

struct Result {
  Attack attack = Attack::kNone;
  int viewers = 0, connected = 0, dropped = 0, starved = 0;  // starved: open, but no frame measured
  Spread interval_ms;
  std::uint64_t lost = 0, frames = 0;
  double seconds = 0, server_cpu = 0, attacker_cpu = 0;
  int probes = 0, probes_ok = 0;
  double probe_first_frame_max_ms = 0;
  long rss_before_kib = 0, rss_peak_kib = 0, rss_after_kib = 0;
  long tcp_before_kib = 0, tcp_peak_kib = 0;  // the kernel's TCP buffers, machine-wide
  bool alive = false, answered = false, answered_after = false, attacker_ready = false;
  double recovery_s = 0;  // attacker gone -> the server's next answer (when mute under attack)
  nlohmann::json status;  // /api/status at the end
  Tally tally;
  std::string server_said;  // its stderr's last lines, when it died
};

std::string largest_avatar() {
  const auto dir = dancecraft::core::default_data_dir() / "avatars";
  std::string best;
  std::uintmax_t size = 0;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    const auto ext = e.path().extension().string();
    if ((ext == ".glb" || ext == ".vrm") && e.file_size() > size) {
      size = e.file_size();
      best = e.path().filename().string();
    }
  }
  return best;
}

Result run(const Options& o, Attack attack, const std::string& avatar) {
  Result r;
  r.attack = attack;
  r.viewers = o.viewers;
  r.seconds = o.seconds;
  const Child server = start_serve(o.cli, o.song, o.library, o.serve_args);
  std::string token = o.token;
  if (token.empty())
    token = child_line_value(server, "operator token: ", std::chrono::milliseconds(1000));
  std::this_thread::sleep_for(std::chrono::seconds(2));  // the library loaded, the clock ticking
  const tcp::endpoint ep(asio::ip::make_address("127.0.0.1"), server.port);
  const std::string host = "127.0.0.1:" + std::to_string(server.port);

  std::vector<std::unique_ptr<Group>> groups;
  for (int t = 0; t < kViewerThreads; ++t) {
    groups.push_back(std::make_unique<Group>());
    Group& g = *groups.back();
    g.thread = std::thread([&g] { g.ioc.run(); });
  }
  for (int i = 0; i < o.viewers; ++i) {
    Group& g = *groups[static_cast<std::size_t>(i % kViewerThreads)];
    on(g, [&g, &ep, &host] {
      auto v = std::make_shared<Viewer>(g.ioc);
      v->t0 = &g.t0;
      v->measuring = &g.measuring;
      v->host = host;
      v->start(ep);
      g.viewers.push_back(v);
      return 0;
    });
  }
  // Everyone connected (bounded), a second to settle.
  const auto connect_deadline = Clock::now() + std::chrono::seconds(30);
  while (Clock::now() < connect_deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    int settled = 0;
    for (auto& g : groups)
      settled += on(*g, [&g] {
        return static_cast<int>(std::count_if(g->viewers.begin(), g->viewers.end(),
                                              [](const auto& v) { return v->open || v->failed; }));
      });
    if (settled == o.viewers) break;
  }
  std::this_thread::sleep_for(std::chrono::seconds(1));

  // The attack begins; the measurement with it once the attacker's connections are made.
  r.rss_before_kib = rss_kib(server.pid);
  r.tcp_before_kib = tcp_kernel_kib();
  Attacker attacker = start_attacker(std::string(attack_name(attack)), server.port, token, avatar,
                                     o.attacker_host, o.scale);
  r.attacker_ready = read_until(attacker, "ready\n", std::chrono::seconds(15));
  const double server_cpu0 = cpu_s(server.pid), attacker_cpu0 = cpu_s(attacker.pid);
  for (auto& g : groups)
    on(*g, [&g] {
      g->t0 = Clock::now();
      g->measuring = true;
      g->open_at_start.clear();
      for (const auto& v : g->viewers) g->open_at_start.push_back(v->open);
      return 0;
    });
  const auto t0 = Clock::now();

  // Join probes on the first group's thread, one a second.
  std::list<Probe> probes;
  Group& pg = *groups[0];
  asio::steady_timer probe_timer(pg.ioc);
  std::function<void()> probe_step = [&] {
    if (Clock::now() - t0 > std::chrono::duration<double>(o.seconds) - kProbeWait) return;
    Probe& p = probes.emplace_back();
    p.viewer = std::make_shared<Viewer>(pg.ioc);
    p.t0 = p.started = Clock::now();
    p.viewer->t0 = &p.t0;
    p.viewer->measuring = &p.measuring;
    p.viewer->host = host;
    if (probes.size() % 2 == 0)
      p.viewer->target = "/ws?session=probe" + std::to_string(probes.size());
    p.viewer->start(ep);
    probe_timer.expires_after(kProbeEvery);
    probe_timer.async_wait([&](boost::system::error_code ec) {
      if (!ec && probe_step) probe_step();
    });
  };
  asio::post(pg.ioc, probe_step);

  r.rss_peak_kib = r.rss_before_kib;
  r.tcp_peak_kib = r.tcp_before_kib;
  const auto t_stop =
      t0 + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o.seconds));
  while (Clock::now() < t_stop) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    r.rss_peak_kib = std::max(r.rss_peak_kib, rss_kib(server.pid));
    r.tcp_peak_kib = std::max(r.tcp_peak_kib, tcp_kernel_kib());
  }
  const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
  r.server_cpu = (cpu_s(server.pid) - server_cpu0) / wall;
  r.attacker_cpu = (cpu_s(attacker.pid) - attacker_cpu0) / wall;
  for (auto& g : groups)
    on(*g, [&g] {
      g->measuring = false;
      g->t_end = Clock::now();
      return 0;
    });
  on(pg, [&] {
    probe_timer.cancel();
    probe_step = nullptr;
    return 0;
  });

  // Asked while the attack still runs: does the server still answer its operator?
  const Answer st = get_within(server.port, "/api/status", std::chrono::seconds(3), token);
  r.answered = st.status == 200;
  r.rss_after_kib = rss_kib(server.pid);
  r.rss_peak_kib = std::max(r.rss_peak_kib, r.rss_after_kib);
  kill(attacker.pid, SIGTERM);
  if (!read_until(attacker, "}\n", std::chrono::seconds(10))) kill(attacker.pid, SIGKILL);
  waitpid(attacker.pid, nullptr, 0);
  close(attacker.out);
  if (const auto brace = attacker.text.find('{'); brace != std::string::npos)
    r.tally = Tally::from_json(nlohmann::json::parse(attacker.text.substr(brace), nullptr, false));
  // Once the attacker is gone: how long until the server answers again (up to 15 s)?
  Answer final_status = st;
  const auto gone = Clock::now();
  while (final_status.status != 200 && Clock::now() - gone < std::chrono::seconds(15)) {
    final_status = get_within(server.port, "/api/status", std::chrono::seconds(3), token);
    if (final_status.status != 200) std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  r.answered_after = final_status.status == 200;
  if (!r.answered && r.answered_after)
    r.recovery_s = std::chrono::duration<double>(Clock::now() - gone).count();
  r.status = nlohmann::json::parse(final_status.body, nullptr, false);
  if (r.status.is_discarded()) r.status = nullptr;
  r.alive = waitpid(server.pid, nullptr, WNOHANG) == 0;
  if (!r.alive) {
    const std::string said = server.log->snapshot();
    r.server_said = said.substr(said.size() - std::min<std::size_t>(said.size(), 600));
  }

  // The figures, each group read on its own thread.
  std::vector<double> intervals;
  std::uint32_t newest = 0;
  bool any = false;
  for (auto& g : groups)
    on(*g, [&] {
      for (const auto& v : g->viewers)
        if (v->have_seq && (!any || v->last_seq > newest)) {
          newest = v->last_seq;
          any = true;
        }
      return 0;
    });
  for (auto& g : groups)
    on(*g, [&] {
      const double end_s = std::chrono::duration<double>(g->t_end - g->t0).count();
      for (std::size_t i = 0; i < g->viewers.size(); ++i) {
        const Viewer& v = *g->viewers[i];
        const bool was_open = g->open_at_start[i];
        r.connected += was_open ? 1 : 0;
        if (!was_open) continue;
        r.frames += v.frames;
        r.lost += v.lost;
        if (!v.open) {
          ++r.dropped;
          if (any && v.have_seq && newest > v.last_seq) r.lost += newest - v.last_seq;
        } else if (v.arrivals.empty()) {
          ++r.starved;
        }
        for (std::size_t k = 1; k < v.arrivals.size(); ++k)
          intervals.push_back(1000.0 * (v.arrivals[k] - v.arrivals[k - 1]));
        // The silence after its last frame: a viewer the server stopped feeding shows here.
        intervals.push_back(1000.0 * (end_s - (v.arrivals.empty() ? 0.0 : v.arrivals.back())));
      }
      for (const Probe& p : probes) {
        ++r.probes;
        if (!p.viewer->arrivals.empty() &&
            p.viewer->arrivals.front() <= std::chrono::duration<double>(kProbeWait).count()) {
          ++r.probes_ok;
          r.probe_first_frame_max_ms =
              std::max(r.probe_first_frame_max_ms, 1000.0 * p.viewer->arrivals.front());
        }
      }
      for (const Probe& p : probes) {
        beast::error_code ec;
        beast::get_lowest_layer(p.viewer->ws).socket().close(ec);
      }
      probes.clear();  // counted once, on the first group's thread (probes live there)
      for (const auto& v : g->viewers) {
        beast::error_code ec;
        beast::get_lowest_layer(v->ws).socket().close(ec);
      }
      return 0;
    });
  r.interval_ms = spread(intervals);
  for (auto& g : groups) {
    g->ioc.stop();  // thread-safe; what is still pending goes with the io_context
    g->thread.join();
  }
  stop_child(server);
  return r;
}

std::string tally_detail(const Tally& t) {
  std::string s;
  for (const auto& [code, n] : t.http_status)
    s += std::to_string(code) + ":" + std::to_string(n) + " ";
  for (const auto& [code, n] : t.ws_close)
    s += "close" + std::to_string(code) + ":" + std::to_string(n) + " ";
  if (t.closed) s += "cut:" + std::to_string(t.closed) + " ";
  if (t.connect_failed) s += "noconn:" + std::to_string(t.connect_failed) + " ";
  return s.empty() ? "-" : s;
}

// A counter of /api/status (audio ones under "audio"), or -1 when it did not answer.
double counter(const nlohmann::json& st, const char* key, const char* under = nullptr) {
  if (!st.is_object()) return -1;
  const nlohmann::json& j = under ? st.value(under, nlohmann::json::object()) : st;
  return j.contains(key) && j.at(key).is_number() ? j.at(key).get<double>() : -1;
}

nlohmann::json to_json(const Result& r) {
  return {{"scenario", attack_name(r.attack)},
          {"viewers", r.viewers},
          {"connected", r.connected},
          {"dropped", r.dropped},
          {"starved", r.starved},
          {"seconds", r.seconds},
          {"p50_interval_ms", r.interval_ms.p50},
          {"p99_interval_ms", r.interval_ms.p99},
          {"max_interval_ms", r.interval_ms.max},
          {"frames_lost", r.lost},
          {"frames_per_viewer_per_s",
           r.connected ? static_cast<double>(r.frames) / r.connected / r.seconds : 0.0},
          {"joins_tried", r.probes},
          {"joins_ok", r.probes_ok},
          {"join_first_frame_max_ms", r.probe_first_frame_max_ms},
          {"server_rss_before_kib", r.rss_before_kib},
          {"server_rss_peak_kib", r.rss_peak_kib},
          {"server_rss_after_kib", r.rss_after_kib},
          {"kernel_tcp_before_kib", r.tcp_before_kib},
          {"kernel_tcp_peak_kib", r.tcp_peak_kib},
          {"server_cpu_cores", r.server_cpu},
          {"attacker_cpu_cores", r.attacker_cpu},
          {"attacker_ready", r.attacker_ready},
          {"server_alive", r.alive},
          {"server_answered_under_attack", r.answered},
          {"server_answered_after", r.answered_after},
          {"server_recovery_s", r.recovery_s},
          {"server_status", r.status},
          {"server_said", r.server_said},
          {"attacker", r.tally.json()}};
}

void print_tables(const std::vector<Result>& results, const Options& o) {
  std::printf("viewers: %d on %d threads, %.0f s per scenario, attack scale %.2g\n", o.viewers,
              kViewerThreads, o.seconds, o.scale);
  std::printf("%-15s %9s %5s %7s %7s %8s %7s %6s %6s %7s %11s %10s %6s %6s %6s\n", "scenario",
              "connected", "drop", "p50 ms", "p99 ms", "max ms", "lost", "fps/v", "joins",
              "join ms", "RSS MiB pk", "TCP MiB pk", "srvCPU", "atkCPU", "alive");
  for (const Result& r : results) {
    const std::string joins = std::to_string(r.probes_ok) + "/" + std::to_string(r.probes);
    const std::string rss =
        std::to_string(r.rss_before_kib / 1024) + "->" + std::to_string(r.rss_peak_kib / 1024);
    const std::string tcp_mem =
        std::to_string(r.tcp_before_kib / 1024) + "->" + std::to_string(r.tcp_peak_kib / 1024);
    // yes: answered /api/status within 3 s under attack; slow: only once the attacker was gone.
    const char* alive = !r.alive ? "DEAD" : r.answered ? "yes" : r.answered_after ? "slow" : "mute";
    std::printf("%-15s %9d %5d %7.1f %7.1f %8.1f %7llu %6.2f %6s %7.0f %11s %10s %6.2f %6.2f %6s\n",
                std::string(attack_name(r.attack)).c_str(), r.connected, r.dropped,
                r.interval_ms.p50, r.interval_ms.p99, r.interval_ms.max,
                static_cast<unsigned long long>(r.lost),
                r.connected ? static_cast<double>(r.frames) / r.connected / r.seconds : 0.0,
                joins.c_str(), r.probe_first_frame_max_ms, rss.c_str(), tcp_mem.c_str(),
                r.server_cpu, r.attacker_cpu, alive);
  }
  std::printf("\n%-15s %8s %8s %8s %6s %11s  %s\n", "attacker", "attempts", "accepted", "refused",
              "held", "samples",
              "how tries ended (HTTP status:n, closeCODE:n, cut: closed by the server, noconn)");
  for (const Result& r : results)
    std::printf(
        "%-15s %8llu %8llu %8llu %6llu %11llu  %s\n", std::string(attack_name(r.attack)).c_str(),
        static_cast<unsigned long long>(r.tally.attempts),
        static_cast<unsigned long long>(r.tally.accepted),
        static_cast<unsigned long long>(r.tally.refused()),
        static_cast<unsigned long long>(r.tally.held),
        static_cast<unsigned long long>(r.tally.samples_sent), tally_detail(r.tally).c_str());
  std::printf("\n%-15s %6s %8s %8s %10s %9s %9s %12s %12s\n", "server /status", "conns", "viewers",
              "sessions", "fr dropped", "bad req", "bad msg", "audio in", "audio drop");
  for (const Result& r : results) {
    const nlohmann::json& s = r.status;
    std::printf("%-15s %6.0f %8.0f %8.0f %10.0f %9.0f %9.0f %12.0f %12.0f\n",
                std::string(attack_name(r.attack)).c_str(), counter(s, "connections"),
                counter(s, "all_viewers"), counter(s, "sessions"), counter(s, "frames_dropped"),
                counter(s, "bad_requests"), counter(s, "bad_messages"),
                counter(s, "samples_in", "audio"), counter(s, "samples_dropped", "audio"));
  }
  for (const Result& r : results)
    if (!r.alive)
      std::printf("\n%s: the server died or never started; its last words:\n%s\n",
                  std::string(attack_name(r.attack)).c_str(), r.server_said.c_str());
}

}  // namespace

int main(int argc, char** argv) {
  std::signal(SIGPIPE, SIG_IGN);
  Options o;
  AttackOptions attacker;
  dancecraft::bench::Cli cli("bench_attack", "Viewers under attack, side by side with a calm run");
  auto& app = cli.app;
  std::string only, attacker_name;
  app.add_option("--cli", o.cli, "the dancecraft binary");
  app.add_option("--library", o.library, "motion library");
  app.add_option("--song", o.song, "song the server plays");
  app.add_option("--viewers", o.viewers, "viewers (1-10000)");
  app.add_option("--seconds", o.seconds, "seconds per scenario (1-300)");
  app.add_option("--scale", o.scale, "multiplies the attacks' counts and rates (0.01-10)");
  app.add_option("--token", o.token, "the operator's token (else the one the server prints)");
  // One argument a time, so that an argument of serve's own (--max-viewers) is taken as it is.
  app.add_option("--serve-arg", o.serve_args, "an argument for `dancecraft serve` (repeatable)")
      ->allow_extra_args(false);
  app.add_option("--attacker-host", o.attacker_host, "the Host header the attackers send");
  app.add_option("--only", only,
                 "NAME[,NAME...]: calm slowloris noread audio-stranger audio-operator sessions "
                 "bigget (and, only when named, bigget-hammer bigget-hoard: bigget's halves)");
  // The attacker's process (hidden: the bench starts it).
  app.add_option("--attacker", attacker_name)->group("");
  app.add_option("--port", attacker.port)->group("");
  app.add_option("--avatar", attacker.avatar)->group("");
  app.add_option("--host", attacker.host)->group("");
  if (const auto rc = cli.parse(argc, argv)) return *rc;
  o.json = cli.json;
  o.viewers = std::clamp(o.viewers, 1, 10000);
  o.seconds = std::clamp(o.seconds, 1.0, 300.0);
  o.scale = attacker.scale = std::clamp(o.scale, 0.01, 10.0);
  attacker.token = o.token;
  for (std::size_t at = 0; !only.empty() && at <= only.size();) {
    const auto comma = std::min(only.find(',', at), only.size());
    const std::string name = only.substr(at, comma - at);
    const auto s = parse_attack(name);
    if (!s) {
      std::cerr << "bench_attack: no scenario '" << name << "'\n" << app.help();
      return 2;
    }
    o.scenarios.push_back(*s);
    at = comma + 1;
  }
  const bool is_attacker = app.count("--attacker") > 0;
  if (is_attacker) {
    const auto s = parse_attack(attacker_name);
    if (!s) {
      std::cerr << "bench_attack: no scenario '" << attacker_name << "'\n";
      return 2;
    }
    attacker.attack = *s;
  }
  // Every connection is a socket here (or in the attacker) and one in the server, which
  // inherits this limit: room for the viewers and the largest attack, the same on every machine.
  rlimit lim{};
  getrlimit(RLIMIT_NOFILE, &lim);
  lim.rlim_cur = std::min<rlim_t>(lim.rlim_max, 16384);
  setrlimit(RLIMIT_NOFILE, &lim);
  if (is_attacker) return run_attacker(attacker);
  cli.start(kViewerThreads);
  if (lim.rlim_cur < static_cast<rlim_t>(o.viewers + 4000))
    std::cerr << "bench_attack: only " << lim.rlim_cur
              << " file descriptors; the attacks may hit that limit first\n";
  if (o.scenarios.empty())
    o.scenarios = {Attack::kNone,          Attack::kSlowloris,     Attack::kNoRead,
                   Attack::kAudioStranger, Attack::kAudioOperator, Attack::kSessionSpam,
                   Attack::kBigGet};
  // Calm first, always: the baseline the others are read against.
  if (std::find(o.scenarios.begin(), o.scenarios.end(), Attack::kNone) == o.scenarios.end())
    o.scenarios.insert(o.scenarios.begin(), Attack::kNone);
  const std::string avatar = largest_avatar();
  if (o.attacker_host.empty()) {
    char name[256] = {};
    o.attacker_host = gethostname(name, sizeof name - 1) == 0 && name[0] ? name : "127.0.0.1";
  }
  try {
    std::vector<Result> results;
    for (Attack a : o.scenarios) {
      if (!o.json)
        std::fprintf(stderr, "bench_attack: %s...\n", std::string(attack_name(a)).c_str());
      // A server that does not start fails its row, not the run: the other scenarios still count.
      try {
        results.push_back(run(o, a, avatar));
      } catch (const std::exception& e) {
        Result r;
        r.attack = a;
        r.viewers = o.viewers;
        r.seconds = o.seconds;
        r.server_said = std::string("did not start: ") + e.what();
        results.push_back(r);
        std::fprintf(stderr, "bench_attack: %s: %s\n", std::string(attack_name(a)).c_str(),
                     e.what());
      }
    }
    if (o.json) {
      nlohmann::json out = nlohmann::json::array();
      for (const Result& r : results) out.push_back(to_json(r));
      cli.write_json(std::move(out));
    } else {
      print_tables(results, o);
    }
    // A scenario whose server never started has no figures: the run did not do its job.
    if (std::any_of(results.begin(), results.end(),
                    [](const Result& r) { return r.server_said.rfind("did not start", 0) == 0; }))
      return 1;
  } catch (const std::exception& e) {
    std::cerr << "bench_attack: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
