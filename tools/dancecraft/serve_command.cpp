// dancecraft serve: the web page, its avatars, and the "main" dancer that listens to the
// browser's microphone (default), the machine's sound device, or an audio file played in a
// loop; pages that name a session (/?session=NAME) get a dancer of their own.
#include <unistd.h>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <functional>
#include <iostream>
#include <optional>
#include <thread>

#include "commands.hpp"
#include "dancecraft/analysis/analyzer.hpp"
#include "dancecraft/audio/audio_buffer.hpp"
#include "dancecraft/audio/capture.hpp"
#include "dancecraft/audio/decode.hpp"
#include "dancecraft/core/data_path.hpp"
#include "dancecraft/core/error.hpp"
#include "dancecraft/inbetween/transition_net.hpp"
#include "dancecraft/motion/library.hpp"
#include "dancecraft/server/nats_link.hpp"
#include "dancecraft/server/server.hpp"
#include "dancecraft/server/stage.hpp"
#include "nats_options.hpp"
#include "serve_access.hpp"

namespace dancecraft::cli {

namespace {

std::atomic<bool> g_stop{false};
extern "C" void on_signal(int) { g_stop = true; }

struct ServeOptions {
  std::string address = "127.0.0.1";
  unsigned short port = 8080;
  std::string audio = "browser";
  std::optional<std::string> data;
  std::optional<std::string> models;
  std::string library = "build/library.dclib";
  std::string web = DANCECRAFT_REPO_WEB "/dist";
  std::string weights;
  std::uint64_t seed = 1;
  double seconds = 0;                 // 0: until Ctrl-C
  std::string nats;                   // "": no NATS
  server::NatsOptions nats_security;  // --nats-user, --nats-tls ... (nats_options.cpp)
  AccessCli access;                   // --operator-token, --tls-cert ... (serve_access.cpp)
  bool edge = false;
  std::string public_url;  // edge: how browsers reach it; "": http://ADDRESS:PORT
  std::size_t keep_frames = 90;
  std::string routines;  // "" = none
};

// An edge (issue 8): the page and its viewers, with every gathering's frames from NATS. It
// loads no library and no models, and takes no audio.
void run_edge(const ServeOptions& o) {
  const std::filesystem::path data = core::resolve_data_dir(o.data);
  if (o.nats.empty())
    fail("serve --edge", "needs --nats URL (the NATS server the conductor publishes to)");
  if (!std::filesystem::exists(std::filesystem::path(o.web) / "index.html"))
    fail(o.web, "no built web client here (scripts/build.sh runs `npm run build` in web/)");
  server::ServerOptions so;
  so.address = o.address;
  so.port = o.port;
  so.web_root = o.web;
  so.avatars_dir = data / "avatars";
  so.recent_frames = o.keep_frames;
  if (o.keep_frames == 0) so.join_frames = 0;
  const auto directory = std::make_shared<server::EdgeDirectory>();
  so.edges = directory;
  apply_access_options(o.access, so);
  server::Server srv(so);
  server::NatsLink link(nats_options(o.nats, o.nats_security));
  std::atomic<std::uint64_t> foreign{0};
  link.subscribe(std::string(server::kAllGatherings),
                 [&](std::string_view subject, std::span<const std::byte> bytes) {
                   const std::string session = server::session_of_subject(subject);
                   if (session.empty())
                     ++foreign;  // not ours: dropped, counted
                   else
                     srv.deliver(session, bytes);
                 });
  link.subscribe(
      std::string(server::kEdgeSubject),
      [&](std::string_view, std::span<const std::byte> bytes) { directory->heard(bytes); });
  srv.start();
  std::string host = o.address;
  if (host == "0.0.0.0") {
    char name[256] = {};
    host = gethostname(name, sizeof name - 1) == 0 ? name : "localhost";
  }
  const std::string public_url =
      o.public_url.empty() ? "http://" + host + ":" + std::to_string(srv.port()) : o.public_url;
  if (!server::EdgeDirectory::valid_url(public_url))
    fail("serve --public-url",
         "'" + public_url.substr(0, 80) + "' is not an http(s) URL other edges would accept");
  std::fprintf(stderr,
               "dancecraft serve: edge http://%s:%u/  (gatherings from %s; announced as %s)\n",
               o.address == "0.0.0.0" ? "localhost" : o.address.c_str(), srv.port(),
               server::redact_nats_url(o.nats).c_str(), public_url.c_str());
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  const auto start = std::chrono::steady_clock::now();
  // Once a second, on NATS: this edge's address and load, for the gathering's other pages.
  auto next_announcement = start;
  while (!g_stop) {
    const auto now = std::chrono::steady_clock::now();
    if (now >= next_announcement) {
      const std::string a = server::EdgeDirectory::announcement(public_url, srv.counters().viewers);
      link.publish(std::string(server::kEdgeSubject), std::as_bytes(std::span(a.data(), a.size())));
      next_announcement = now + std::chrono::seconds(1);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    if (o.seconds > 0 &&
        std::chrono::steady_clock::now() - start > std::chrono::duration<double>(o.seconds))
      break;
  }
  // The last word: the other edges and pages forget this one now, not 3 s later.
  const std::string bye = server::EdgeDirectory::announcement(public_url, 0, true);
  link.publish(std::string(server::kEdgeSubject), std::as_bytes(std::span(bye.data(), bye.size())));
  srv.stop();
  const server::ServerCounters c = srv.counters();
  const server::NatsCounters n = link.counters();
  std::fprintf(stderr,
               "dancecraft serve: edge stopped; %llu frames from NATS, %llu delivered, %llu "
               "refused, %llu sent\n",
               static_cast<unsigned long long>(n.received),
               static_cast<unsigned long long>(c.frames_delivered),
               static_cast<unsigned long long>(c.foreign_messages + foreign),
               static_cast<unsigned long long>(c.frames_sent));
}

void run(const ServeOptions& o) {
  if (o.edge) return run_edge(o);
  const std::filesystem::path data = core::resolve_data_dir(o.data);
  if (!std::filesystem::exists(std::filesystem::path(o.web) / "index.html"))
    fail(o.web, "no built web client here (scripts/build.sh runs `npm run build` in web/)");
  motion::Library library = motion::load_library(o.library);
  // Segments first: a routine's own motion file plays only as that routine.
  const std::vector<synth::Segment> segments = synth::cut_segments(library);
  synth::RoutineSet routines;
  if (!o.routines.empty())
    routines = synth::bind_routines(synth::load_routines(o.routines, data), library);
  const auto transitions = std::make_shared<inbetween::TransitionGenerator>(
      o.weights.empty() ? inbetween::default_transition_weights()
                        : std::filesystem::path(o.weights));
  const auto models = analysis::load_analyzer_models(core::resolve_models_dir(o.models));

  server::LoopedAudio looped;
  double rate = 48000;
  if (o.audio != "browser" && o.audio != "device") {
    const audio::AudioBuffer buffer = audio::decode_file(o.audio);
    looped.mono = audio::to_mono(buffer);
    looped.rate = buffer.sample_rate;
    rate = buffer.sample_rate;
    if (looped.mono.empty()) fail(o.audio, "no audio in the file");
  }
  server::StageOptions stage_options;
  stage_options.synth.seed = o.seed;
  stage_options.routines = std::move(routines);
  server::Stage stage(library, segments, transitions, models, rate, stage_options);

  server::ServerOptions so;
  so.address = o.address;
  so.port = o.port;
  so.web_root = o.web;
  so.avatars_dir = data / "avatars";
  // A kiosk (or a gathering) that names its own session gets its own dancer, listening to
  // its own audio socket; the seed differs by name so two kiosks do not dance alike.
  const server::StageFactory factory = [&](const std::string& name) {
    server::StageOptions opt = stage_options;
    opt.synth.seed = o.seed + std::hash<std::string>{}(name);
    return std::make_unique<server::Stage>(library, segments, transitions, models, 48000.0, opt);
  };
  // Conductor: with --nats, every session's frames also go to NATS for the edges.
  so.recent_frames = o.keep_frames;
  if (o.keep_frames == 0) so.join_frames = 0;
  std::unique_ptr<server::NatsLink> link;
  if (!o.nats.empty()) {
    link = std::make_unique<server::NatsLink>(nats_options(o.nats, o.nats_security));
    so.frame_sink = [l = link.get()](const std::string& session, std::span<const std::byte> frame) {
      l->publish(server::gathering_subject(session), frame);
    };
    // The conductor lists the gathering's edges too (GET /api/edges), for its operator.
    const auto directory = std::make_shared<server::EdgeDirectory>();
    link->subscribe(std::string(server::kEdgeSubject),
                    [directory](std::string_view, std::span<const std::byte> bytes) {
                      directory->heard(bytes);
                    });
    so.edges = directory;
  }
  apply_access_options(o.access, so);
  server::Server srv(so, stage, std::move(looped), factory);
  srv.start();
  // The operator's rights (music in, export, sessions): the kiosk's own page has them; a
  // phone gets them by opening this link once (it becomes an HttpOnly cookie).
  const std::string link_url = operator_link(srv, o.address);
  std::fprintf(stderr, "dancecraft serve: operator token: %s\n", srv.operator_token().c_str());
  std::fprintf(
      stderr, "dancecraft serve: operator link (open it on the phone that plays the music): %s\n%s",
      link_url.c_str(),
      o.address == "127.0.0.1" || o.address == "::1" ? "" : terminal_qr(link_url).c_str());
  std::fprintf(
      stderr, "dancecraft serve: %s://%s:%u/  (audio: %s, %zu segments, transitions: %s)\n",
      srv.tls() ? "https" : "http", o.address == "0.0.0.0" ? "localhost" : o.address.c_str(),
      srv.port(), o.audio.c_str(), segments.size(),
      transitions->learned() ? "network" : "SLERP fallback");

  std::thread device;
  std::atomic<bool> device_failed{false};
  if (o.audio == "device") {
    device = std::thread([&] {
      try {
        audio::DeviceCapture capture(48000);
        std::vector<float> block(960);  // 20 ms
        while (!g_stop) {
          capture.read(block);
          stage.push_audio(block);
        }
      } catch (const Error& e) {
        std::cerr << "dancecraft serve: sound device: " << e.what() << "\n";
        device_failed = true;
      }
    });
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  const auto start = std::chrono::steady_clock::now();
  while (!g_stop && !device_failed) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    if (o.seconds > 0 &&
        std::chrono::steady_clock::now() - start > std::chrono::duration<double>(o.seconds))
      break;
  }
  g_stop = true;
  srv.stop();
  if (device.joinable()) device.join();
  const server::ServerCounters c = srv.counters();
  std::fprintf(stderr,
               "dancecraft serve: stopped; %llu frames sent, %llu dropped, %llu bad requests\n",
               static_cast<unsigned long long>(c.frames_sent),
               static_cast<unsigned long long>(c.frames_dropped),
               static_cast<unsigned long long>(c.bad_requests));
  if (device_failed) fail("serve", "the sound device stopped");
}

}  // namespace

void add_serve_command(CLI::App& app) {
  auto o = std::make_shared<ServeOptions>();
  auto* cmd =
      app.add_subcommand("serve", "Serve the web page and dance live to the music it hears");
  cmd->add_option("--address", o->address, "Address to listen on (0.0.0.0: every interface)");
  cmd->add_option("--port", o->port, "TCP port (0: any free one)");
  cmd->add_option(
      "--audio", o->audio,
      "browser (the page's microphone), device (this machine's), or an audio file, looped");
  cmd->add_option("--data", o->data, "Shared data folder (avatars)");
  cmd->add_option("--models", o->models,
                  "Pretrained analyzer weights folder (default: ../shared/models)");
  cmd->add_option("--library", o->library, "Library file (dancecraft library build)");
  cmd->add_option("--web", o->web, "The built web client folder");
  cmd->add_option("--transition-weights", o->weights,
                  "Transition network weights (default: the repository's)");
  cmd->add_option("--seed", o->seed, "Random seed of the dancer");
  cmd->add_option("--seconds", o->seconds, "Stop after this many seconds (0: at Ctrl-C)");
  add_nats_options(*cmd, o->nats, o->nats_security);
  add_access_options(*cmd, o->access);
  cmd->add_flag(
      "--edge", o->edge,
      "Run as an edge: serve viewers the gatherings' frames from --nats (no audio, no dancer)");
  cmd->add_option(
      "--public-url", o->public_url,
      "Edge: the address browsers reach it at, announced to the gathering's other edges for "
      "failover (default http://ADDRESS:PORT; with --address 0.0.0.0, this machine's host name)");
  cmd->add_option("--keep-frames", o->keep_frames,
                  "Frames each session keeps for late joiners and viewers failing over from "
                  "another edge (0: none)")
      ->check(CLI::Range(0, 300));
  cmd->add_option("--routines", o->routines,
                  "Folder of authored routines (*.json, e.g. routines/); default: none");
  cmd->callback([o] { run(*o); });
}

}  // namespace dancecraft::cli
