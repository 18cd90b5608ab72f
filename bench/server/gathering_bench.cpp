// A gathering spread over edge processes through NATS, on loopback: starts `nats-server`, one
// conductor (`dancecraft serve --audio SONG --nats URL`) and E edges (`serve --edge --nats
// URL`), connects V viewers spread round-robin over the edges plus one reference viewer on
// the conductor itself, and measures for the edge viewers: frames in order (sequence gaps,
// reordering), frame intervals, and the latency a frame gains on its way through NATS and an
// edge (arrival at an edge viewer minus arrival of the same frame at the reference viewer,
// which the conductor sends as the synthesizer makes it). NATS bytes per second come from the
// server's /varz. Side by side: the same viewers on the conductor directly (no NATS).
// With --faults it then measures the fault cases (faults.hpp): late joiners, an edge killed
// under its viewers, NATS killed and restarted.
// With --check it is the integration test: exit 1 unless every viewer connected and got
// frames, gaps stay within --max-loss of the frames, nothing arrived out of order, and (with
// --faults) every fault case stayed within the issue's bounds.
// With --auth NATS runs as on an open network (issue 25, docs/gathering.md "NATS security"):
// users with per-subject permissions, the conductor's password in its URL, the edges' from
// DANCECRAFT_NATS_PASSWORD with --nats-user, and a stranger (an NKey user who may listen but
// publish nothing) running an edge of its own. Then also: the conductor's /api/edges lists the
// edges and never the stranger, the stranger's refused announcements do not stop it, and no
// process printed a password.
// Usage: bench_gathering [--cli FILE] [--nats-server FILE] [--song FILE] [--library FILE]
//                        [--edges 3] [--viewers 300] [--seconds 10] [--faults] [--auth] [--check]
//                        [--max-loss 0.001]
//                        [--json]
#include <sys/resource.h>

#include <algorithm>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <map>
#include <random>

#include "common/harness.hpp"
#include "common_loopback.hpp"
#include "dancecraft/core/data_path.hpp"
#include "faults.hpp"

using namespace dancecraft::bench;

namespace {

struct Stats {
  std::string setup;
  int viewers = 0, connected = 0, got_frames = 0;
  std::uint64_t frames = 0, gaps = 0, reordered = 0;
  double p50_ms = 0, p99_ms = 0, max_ms = 0, lat_p50_ms = 0, lat_p99_ms = 0;
  double nats_in_bytes_s = 0, nats_out_bytes_s = 0;
};

double pct(std::vector<double>& v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())))];
}

// Viewers on `ports` (round-robin) plus one reference viewer on `reference`; frames keyed by
// sequence to compare arrivals.
Stats measure(const std::string& setup, unsigned short reference,
              const std::vector<unsigned short>& ports, int viewers, double seconds) {
  Stats st;
  st.setup = setup;
  st.viewers = viewers;
  asio::io_context ioc;
  Clock::time_point t0 = Clock::now();
  bool measuring = false;
  const auto make = [&](unsigned short port) {
    auto v = std::make_shared<Viewer>(ioc);
    v->t0 = &t0;
    v->measuring = &measuring;
    v->keep_sequences = true;
    v->start(tcp::endpoint(asio::ip::make_address("127.0.0.1"), port));
    return v;
  };
  auto ref = make(reference);
  std::vector<std::shared_ptr<Viewer>> all;
  for (int i = 0; i < viewers; ++i)
    all.push_back(make(ports[static_cast<std::size_t>(i) % ports.size()]));
  const auto deadline = Clock::now() + std::chrono::seconds(30);
  while (Clock::now() < deadline) {
    ioc.run_for(std::chrono::milliseconds(100));
    if (std::all_of(all.begin(), all.end(), [](const auto& v) { return v->open || v->failed; }) &&
        (ref->open || ref->failed))
      break;
  }
  ioc.run_for(std::chrono::seconds(1));
  t0 = Clock::now();
  measuring = true;
  ioc.run_for(std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds)));
  measuring = false;
  std::map<std::uint32_t, double> ref_at;
  for (std::size_t i = 0; i < ref->sequences.size(); ++i)
    ref_at[ref->sequences[i]] = ref->arrivals[i];
  std::vector<double> intervals, latency;
  for (const auto& v : all) {
    st.connected += v->open ? 1 : 0;
    st.got_frames += v->frames > 0 ? 1 : 0;
    st.frames += v->frames;
    st.gaps += v->gaps;
    for (std::size_t i = 1; i < v->arrivals.size(); ++i) {
      intervals.push_back(1000.0 * (v->arrivals[i] - v->arrivals[i - 1]));
      if (v->sequences[i] <= v->sequences[i - 1]) ++st.reordered;
    }
    for (std::size_t i = 0; i < v->sequences.size(); ++i)
      if (const auto it = ref_at.find(v->sequences[i]); it != ref_at.end())
        latency.push_back(1000.0 * (v->arrivals[i] - it->second));
  }
  st.p50_ms = pct(intervals, 0.5);
  st.p99_ms = pct(intervals, 0.99);
  st.max_ms = intervals.empty() ? 0 : intervals.back();
  st.lat_p50_ms = pct(latency, 0.5);
  st.lat_p99_ms = pct(latency, 0.99);
  for (auto& v : all) {
    beast::error_code ec;
    beast::get_lowest_layer(v->ws).socket().close(ec);
  }
  beast::error_code ec;
  beast::get_lowest_layer(ref->ws).socket().close(ec);
  return st;
}

// --auth: who may do what on the gathering's NATS (the permissions docs/gathering.md shows).
constexpr const char* kConductorPassword = "bench-conductor-pw-41c9";
constexpr const char* kEdgePassword = "bench-edge-pw-0b7e";
// nats.io's documented example user NKey (nkey_auth.md): a public test pair, no secret.
constexpr const char* kStrangerNKey =
    "SUACSSL3UAHUDXKFSNVUZRF5UHPMWZ6BFDTJ7M6USDXIEDNPPQYYYCU3VY\n"
    "UDXU4RCSJNZOIQHZNWXHXORDPRTGNJAHAHFRGZNEEJCPQTT2M7NLCNF4\n";
std::string authorization_config() {
  return std::string(R"(authorization {
  users = [
    { user: conductor, password: ")") +
         kConductorPassword + R"(",
      permissions: { publish: ["dancecraft.gathering.*.frames"], subscribe: ["dancecraft.edges"] } }
    { user: edge, password: ")" +
         kEdgePassword + R"(",
      permissions: { publish: ["dancecraft.edges"], subscribe: ["dancecraft.gathering.*.frames", "dancecraft.edges"] } }
    { nkey: UDXU4RCSJNZOIQHZNWXHXORDPRTGNJAHAHFRGZNEEJCPQTT2M7NLCNF4,
      permissions: { publish: { deny: [">"] }, subscribe: [">"] } }
  ]
}
)";
}

}  // namespace

int main(int argc, char** argv) {
  std::string cli = "build/tools/dancecraft/dancecraft", nats_server = "/usr/sbin/nats-server",
              library = "build/library.dclib";
  std::string song = (dancecraft::core::default_data_dir() / "audio-examples" /
                      "latin_tango_macleod_tango_de_manzana_first120s.ogg")
                         .string();
  int edges = 3, viewers = 300;
  double seconds = 10, max_loss = 0.001;
  bool check = false, faults = false, auth = false;
  dancecraft::bench::Cli bench_cli("bench_gathering",
                                   "Viewer load on one gathering over NATS (loopback), faults");
  auto& app = bench_cli.app;
  app.add_option("--cli", cli, "the dancecraft binary");
  app.add_option("--nats-server", nats_server, "the nats-server binary");
  app.add_option("--song", song, "song the conductor plays");
  app.add_option("--library", library, "motion library");
  app.add_option("--edges", edges, "edges (1-16)");
  app.add_option("--viewers", viewers, "viewers, spread over the edges (1-5000)");
  app.add_option("--seconds", seconds, "seconds measured (1-120)");
  app.add_option("--max-loss", max_loss, "--check: the largest share of frames lost");
  app.add_flag("--check", check, "exit 1 when a viewer misses frames or a fault case fails");
  app.add_flag("--faults", faults, "late joiners, an edge killed, NATS restarted");
  app.add_flag("--auth", auth, "NATS with users and per-subject permissions");
  if (const auto rc = bench_cli.parse(argc, argv)) return *rc;
  const bool json = bench_cli.json;
  edges = std::clamp(edges, 1, 16);
  viewers = std::clamp(viewers, 1, 5000);
  seconds = std::clamp(seconds, 1.0, 120.0);
  bench_cli.start(1);
  rlimit lim{};
  getrlimit(RLIMIT_NOFILE, &lim);
  lim.rlim_cur = std::min<rlim_t>(lim.rlim_max, static_cast<rlim_t>(4 * viewers + 256));
  setrlimit(RLIMIT_NOFILE, &lim);
  std::signal(SIGPIPE, SIG_IGN);
  std::vector<Child> children;
  int rc = 0;
  const std::filesystem::path auth_dir = std::filesystem::temp_directory_path() /
                                         ("dancecraft_bench_gathering_" + std::to_string(getpid()));
  try {
    // Ports for NATS from the process id, so parallel runs on one machine do not collide.
    const int port = 20000 + static_cast<int>(getpid() % 20000), monitor = port + 20000;
    const std::string url = "nats://127.0.0.1:" + std::to_string(port);
    // The conductor's URL and the edges' NATS options: with --auth, each its own user.
    std::string conductor_url = url;
    std::vector<std::string> edge_auth;
    const std::string conf = (auth_dir / "nats.conf").string(),
                      stranger_nkey = (auth_dir / "stranger.nk").string();
    if (auth) {
      std::filesystem::create_directories(auth_dir);
      std::ofstream(conf) << authorization_config();
      std::ofstream(stranger_nkey) << kStrangerNKey;
      conductor_url = "nats://conductor:" + std::string(kConductorPassword) +
                      "@127.0.0.1:" + std::to_string(port);
      edge_auth = {"--nats-user", "edge"};
      setenv("DANCECRAFT_NATS_PASSWORD", kEdgePassword,
             1);  // before any thread: the edges inherit it
    }
    const auto edge_args = [&](std::vector<std::string> extra) {
      std::vector<std::string> args = {"serve",  "--edge", "--port",    "0",
                                       "--nats", url,      "--seconds", "600"};
      args.insert(args.end(), edge_auth.begin(), edge_auth.end());
      args.insert(args.end(), extra.begin(), extra.end());
      return args;
    };
    // `settle`: wait for it to listen. The restart in the fault cases does not, so the bench
    // keeps reading its viewers' sockets meanwhile.
    const auto start_nats = [&](bool settle) {
      const pid_t pid = fork();
      if (pid == 0) {
        // The command line's listen and monitor ports win over the configuration's.
        if (auth)
          execl(nats_server.c_str(), nats_server.c_str(), "-c", conf.c_str(), "-a", "127.0.0.1",
                "-p", std::to_string(port).c_str(), "-m", std::to_string(monitor).c_str(),
                static_cast<char*>(nullptr));
        else
          execl(nats_server.c_str(), nats_server.c_str(), "-a", "127.0.0.1", "-p",
                std::to_string(port).c_str(), "-m", std::to_string(monitor).c_str(),
                static_cast<char*>(nullptr));
        _exit(127);
      }
      if (settle) std::this_thread::sleep_for(std::chrono::milliseconds(500));
      return pid;
    };
    children.push_back({start_nats(true), 0});
    const std::size_t nats_child = children.size() - 1;
    const std::vector<std::string> conductor_args = {"serve",       "--port",    "0",     "--audio",
                                                     song,          "--library", library, "--nats",
                                                     conductor_url, "--seconds", "600"};
    const Child conductor = start_child(cli, conductor_args);
    children.push_back(conductor);
    const std::size_t conductor_child = children.size() - 1;
    std::vector<unsigned short> edge_ports;
    for (int e = 0; e < edges; ++e) {
      const Child c = start_child(cli, edge_args({}));
      children.push_back(c);
      edge_ports.push_back(c.port);
    }
    // --auth: a stranger who may connect and listen runs an edge and announces it, refused.
    const std::string stranger_url = "http://127.0.0.1:9/";
    std::size_t stranger_child = 0;
    if (auth) {
      children.push_back(
          start_child(cli, {"serve", "--edge", "--port", "0", "--nats", url, "--nats-nkey",
                            stranger_nkey, "--public-url", stranger_url, "--seconds", "600"}));
      stranger_child = children.size() - 1;
    }
    std::this_thread::sleep_for(
        std::chrono::seconds(2));  // subscriptions in place, the clock ticking
    std::vector<std::string> auth_failures;
    if (auth) {
      const nlohmann::json listed = get_json(conductor.port, "/api/edges");
      std::vector<std::string> urls;
      if (listed.is_object() && listed.contains("edges") && listed["edges"].is_array())
        for (const auto& e : listed["edges"]) urls.push_back(e.value("url", ""));
      const bool stranger_listed = std::find(urls.begin(), urls.end(), stranger_url) != urls.end();
      const bool stranger_alive = waitpid(children[stranger_child].pid, nullptr, WNOHANG) == 0;
      const bool stranger_refused = children[stranger_child].log->snapshot().find(
                                        "Permissions Violation") != std::string::npos;
      if (!json)
        std::printf(
            "NATS authorization: the conductor lists %zu edges (of %d), the stranger %s; the "
            "stranger %s, %s\n\n",
            urls.size() - (stranger_listed ? 1 : 0), edges, stranger_listed ? "LISTED" : "not",
            stranger_refused ? "refused" : "NOT refused",
            stranger_alive ? "still running" : "GONE");
      if (stranger_listed)
        auth_failures.push_back("the stranger announced an edge the conductor lists");
      if (static_cast<int>(urls.size()) != edges)
        auth_failures.push_back("the conductor does not list every edge");
      if (!stranger_refused)
        auth_failures.push_back(
            "the stranger's announcements were not refused (no Permissions Violation)");
      if (!stranger_alive) auth_failures.push_back("the stranger's edge stopped when refused");
    }
    const auto varz = [&] { return get_json(static_cast<unsigned short>(monitor), "/varz"); };
    const nlohmann::json v0 = varz();
    const auto w0 = Clock::now();
    Stats through = measure(std::to_string(edges) + " edges via NATS", conductor.port, edge_ports,
                            viewers, seconds);
    const nlohmann::json v1 = varz();
    const double dt = std::chrono::duration<double>(Clock::now() - w0).count();
    through.nats_in_bytes_s = (v1.value("in_bytes", 0.0) - v0.value("in_bytes", 0.0)) / dt;
    through.nats_out_bytes_s = (v1.value("out_bytes", 0.0) - v0.value("out_bytes", 0.0)) / dt;
    const Stats direct =
        measure("conductor directly", conductor.port, {conductor.port}, viewers, seconds);
    const std::vector<Stats> rows = {direct, through};
    nlohmann::json out = nlohmann::json::array();
    nlohmann::json fault_json = nlohmann::json::object();
    FaultChecks fault_checks;
    const auto run_fault_cases = [&] {
      FaultSetup f;
      f.conductor = conductor.port;
      f.keeping = edge_ports[0];
      const Child forgetful = start_child(cli, edge_args({"--keep-frames", "0"}));
      children.push_back(forgetful);
      const Child doomed = start_child(cli, edge_args({}));
      children.push_back(doomed);
      const std::size_t doomed_child = children.size() - 1;
      std::this_thread::sleep_for(std::chrono::seconds(2));  // subscribed, frames kept
      f.forgetful = forgetful.port;
      f.doomed = doomed.port;
      const auto kill_child = [&](std::size_t i) {
        kill(children[i].pid, SIGKILL);
        waitpid(children[i].pid, nullptr, 0);
        children[i].pid = -1;
      };
      f.kill_doomed = [&] { kill_child(doomed_child); };
      f.kill_nats = [&] { kill_child(nats_child); };
      f.restart_nats = [&] { children[nats_child].pid = start_nats(false); };
      f.kill_conductor = [&] { kill_child(conductor_child); };
      f.restart_conductor = [&] { children[conductor_child] = start_child(cli, conductor_args); };
      run_faults(f, !json, fault_json, fault_checks);
    };
    if (!json)
      std::printf("%-22s %7s %9s %9s %9s %8s %8s %8s %9s %9s %12s %12s\n", "setup", "viewers",
                  "connected", "frames", "gaps", "reorder", "p50 ms", "p99 ms", "lat p50",
                  "lat p99", "NATS in B/s", "NATS out B/s");
    for (const Stats& r : rows) {
      out.push_back({{"setup", r.setup},
                     {"viewers", r.viewers},
                     {"connected", r.connected},
                     {"got_frames", r.got_frames},
                     {"frames", r.frames},
                     {"sequence_gaps", r.gaps},
                     {"reordered", r.reordered},
                     {"p50_interval_ms", r.p50_ms},
                     {"p99_interval_ms", r.p99_ms},
                     {"max_interval_ms", r.max_ms},
                     {"latency_p50_ms", r.lat_p50_ms},
                     {"latency_p99_ms", r.lat_p99_ms},
                     {"nats_in_bytes_per_s", r.nats_in_bytes_s},
                     {"nats_out_bytes_per_s", r.nats_out_bytes_s},
                     {"seconds", seconds}});
      if (!json)
        std::printf(
            "%-22s %7d %9d %9llu %9llu %8llu %8.1f %8.1f %9.2f %9.2f %12.0f %12.0f\n",
            r.setup.c_str(), r.viewers, r.connected, static_cast<unsigned long long>(r.frames),
            static_cast<unsigned long long>(r.gaps), static_cast<unsigned long long>(r.reordered),
            r.p50_ms, r.p99_ms, r.lat_p50_ms, r.lat_p99_ms, r.nats_in_bytes_s, r.nats_out_bytes_s);
    }
    if (faults) run_fault_cases();
    if (json)
      bench_cli.write_json(faults ? nlohmann::json{{"load", out}, {"faults", fault_json}} : out);
    if (auth) {
      // No process printed a password: every line that names a NATS URL redacts it.
      for (const Child& c : children) {
        const std::string log = c.log->snapshot();
        if (log.find(kConductorPassword) != std::string::npos ||
            log.find(kEdgePassword) != std::string::npos)
          auth_failures.push_back("a password in the log of process " + std::to_string(c.pid));
      }
      if (!json) std::printf("NATS authorization: %zu check(s) failed\n", auth_failures.size());
    }
    if (check && !auth_failures.empty()) {
      for (const std::string& f : auth_failures)
        std::fprintf(stderr, "bench_gathering: FAIL — %s\n", f.c_str());
      rc = 1;
    }
    if (check && !fault_checks.ok) {
      for (const std::string& f : fault_checks.failures)
        std::fprintf(stderr, "bench_gathering: FAIL — %s\n", f.c_str());
      rc = 1;
    }
    if (check) {
      const double loss =
          through.frames ? static_cast<double>(through.gaps) / static_cast<double>(through.frames)
                         : 1.0;
      if (through.connected != viewers || through.got_frames != viewers || through.reordered > 0 ||
          loss > max_loss) {
        std::fprintf(stderr,
                     "bench_gathering: FAIL — %d/%d connected, %d got frames, %llu reordered, loss "
                     "%.4f (max %.4f)\n",
                     through.connected, viewers, through.got_frames,
                     static_cast<unsigned long long>(through.reordered), loss, max_loss);
        rc = 1;
      } else {
        std::fprintf(
            stderr,
            "bench_gathering: ok — %d viewers on %d edges, every frame in order (loss %.4f)\n",
            viewers, edges, loss);
      }
    }
  } catch (const std::exception& e) {
    std::cerr << "bench_gathering: " << e.what() << "\n";
    rc = 1;
  }
  for (auto it = children.rbegin(); it != children.rend(); ++it) stop_child(*it);
  std::error_code ec;
  std::filesystem::remove_all(auth_dir, ec);
  return rc;
}
