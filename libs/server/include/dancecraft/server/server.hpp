#pragma once
// The HTTP and WebSocket server (Boost.Beast on one Asio thread) and the 30 fps frame clock
// (its own thread) around sessions, each one Stage (one listener, one dancer):
//   GET  /                 the web client (web/dist), and its other static files
//   GET  /api/status       a session's state as JSON (music, activity, viewers, counters)
//   GET  /api/sessions     every session: name, viewers, audio sources, activity, music (operator)
//   GET  /api/avatars      the avatars under the avatars folder, as JSON
//   GET  /avatars/NAME     one of them
//   GET  /api/export.bvh   a session's dance so far (operator)
//   GET  /api/edges        the gathering's live edges (ServerOptions::edges), for failover
//   WS   /ws               viewer: a JSON hello, then binary pose frames (pose_frame.hpp);
//                          ?since=SEQ (a viewer back from another edge) first gets the kept
//                          frames after SEQ, so it misses none; without it the last
//                          join_frames, so a late joiner can draw at once
//   WS   /ws/audio         audio in (operator; one source per session at a time): a JSON
//                          header {"rate", "channels", "format": "f32"|"s16"}, then binary
//                          PCM blocks, interleaved, little endian, at most about
//                          audio_speed x real time (the excess is dropped and counted)
// Every endpoint but the avatars takes ?session=NAME (letters, digits, '-' and '_', at most
// 40): "main" when absent. A kiosk opens its own session (its page's microphone drives its
// own dancer); a gathering is one session whose audio comes from one source and whose frames
// go to every viewer that names it. Named sessions are made on first use by the StageFactory
// (by the operator; on an edge by any viewer, within a per-address budget) and closed when no
// viewer and no audio source has used them for session_idle_s; "main" always exists (its
// stage is the one given to the constructor, with the looped audio).
//
// Everything from the network is hostile (issue 25). Every input is bounded: request headers
// 8 KiB, request bodies 64 KiB, a whole request within 10 s, WebSocket messages 4 KiB for
// viewers and 1 MiB for audio, sockets that answer no ping in 20 s close, a slow viewer loses
// its oldest frames (counted), never the server's memory; connections (upgraded ones too),
// requests being read, fetches and new sessions are capped per address. A refused input is
// counted by reason (/api/status "refusals") and logged at most once per reason every few
// seconds; a handler that throws loses its one connection, never the process. The operator's
// rights, Host and Origin checks are in access.hpp; with tls_cert/tls_key the same port
// also speaks https and wss.
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "dancecraft/server/avatar_fetch.hpp"
#include "dancecraft/server/edge_directory.hpp"
#include "dancecraft/server/stage.hpp"

namespace dancecraft::server {

struct ServerOptions {
  std::string address = "127.0.0.1";
  unsigned short port = 8080;         // 0: any free port (see Server::port())
  std::filesystem::path web_root;     // the built client (web/dist)
  std::filesystem::path avatars_dir;  // *.vrm / *.glb offered to viewers
  std::size_t max_connections = 4096;
  std::size_t viewer_queue_frames = 8;  // frames a viewer may fall behind before losing some
  double fps = 30.0;
  FetchPolicy fetch;              // GET /api/avatar?url=: the visitor's avatar, fetched safely
  std::size_t max_fetches = 8;    // at once; more get 503
  std::size_t max_sessions = 64;  // named sessions besides main; a new one past this gets 503
  double session_idle_s = 60;     // a named session unused this long is closed
  unsigned analysis_threads = 2;  // workers that run the sessions' analyzers, off the frame clock
  // Every session keeps its last recent_frames (3 s at 30 fps); an edge keeps them for every
  // gathering it hears, watched here or not, so a viewer failing over finds them (within
  // max_sessions: an unwatched one gives way to a viewer's new session). A viewer may ask
  // for all of them, so keep this to seconds (serve --keep-frames allows up to 300).
  std::size_t recent_frames = 90;
  std::size_t join_frames = 2;  // kept frames a new viewer gets at once (0: it waits for the next)
  std::shared_ptr<const EdgeDirectory> edges;  // GET /api/edges; null: an empty list
  // Who may do what: the operator's secret ("": a random one, Server::operator_token()),
  // whether the kiosk's own loopback page is the operator without it (turn off behind a
  // reverse proxy on the same machine), Host names served besides IP literals, loopback and
  // this machine's names, and origins whose pages may open sockets besides the server's own.
  std::string operator_token;
  bool local_operator = true;
  std::vector<std::string> allowed_hosts, allowed_origins;
  // Both set: the port also speaks TLS (https, wss), told apart by the first bytes.
  std::filesystem::path tls_cert, tls_key;
  // Per client address: open connections, requests still being read, avatar fetches in
  // flight, sessions made per minute. A venue behind one NAT is one address: keep them wide.
  std::size_t max_connections_per_address = 1024, max_pending_per_address = 512;
  std::size_t max_fetches_per_address = 2, max_sessions_per_minute_per_address = 20;
  double audio_speed = 1.5;  // how much faster than real time a source may push, past a 1 s burst
  // Conductor (issue 8): every session's encoded frame, as the clock makes it (clock thread;
  // must not block: NatsLink::publish never does).
  std::function<void(const std::string& session, std::span<const std::byte> frame)> frame_sink;
};

// Makes the stage of a new named session (its name, e.g. to seed its dancer); empty: only
// "main" exists, and other names get 404.
using StageFactory = std::function<std::unique_ptr<Stage>(const std::string& name)>;

// Audio the server plays to its own stage, looped (`serve --audio FILE`).
struct LoopedAudio {
  std::vector<float> mono;
  double rate = 0;
};

struct ServerCounters {
  std::size_t viewers = 0, audio_sources = 0, connections = 0, sessions = 0;  // sessions: with main
  std::uint64_t frames_sent = 0, frames_dropped = 0, bad_requests = 0, bad_messages = 0;
  std::uint64_t frames_delivered = 0,
                foreign_messages = 0;  // edge: frames from deliver(), and refused ones
  std::uint64_t frames_replayed =
      0;  // kept frames written to joining viewers (join_frames, ?since=)
  std::uint64_t frames_unkept =
      0;                          // edge: frames of a gathering new to it, with no room to keep it
  std::uint64_t refusals = 0;     // inputs refused, every reason (/api/status names them)
  std::uint64_t audio_paced = 0;  // audio samples dropped for arriving too fast
  std::uint64_t handler_failures = 0;  // exceptions caught around handlers (the connection went)
  std::uint64_t accept_errors = 0;     // failed accepts (EMFILE...), each followed by a pause
  std::size_t connection_cap = 0;      // max_connections as the descriptor limit allows
  std::uint64_t frames_shed = 0;  // edge: frames from NATS dropped with its delivery queue full
};

class Server {
 public:
  // Binds and listens (throws Error naming the address if it cannot); serves once start()ed.
  Server(ServerOptions options, Stage& stage, LoopedAudio looped = {}, StageFactory factory = {});
  // An edge (issue 8): no stages and no audio; its sessions' frames come from deliver(), and
  // a session exists while a viewer watches it or frames arrive for it.
  explicit Server(ServerOptions options);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  void start();  // the network thread and the frame clock
  void stop();   // closes every connection and joins the threads (also on destruction)
  unsigned short port() const;
  bool tls() const;
  // The operator's secret (given or made at start): print it, or show it as a QR code.
  const std::string& operator_token() const;
  ServerCounters counters() const;
  // Edge: one encoded pose frame for `session` from elsewhere (any thread). A frame that does
  // not decode, or names no valid session, is dropped and counted, never sent on. A session
  // new to this edge is made (within max_sessions) so that its recent frames are kept.
  void deliver(std::string_view session, std::span<const std::byte> frame);

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace dancecraft::server
