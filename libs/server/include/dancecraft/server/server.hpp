#pragma once
// The HTTP and WebSocket server (Boost.Beast on one Asio thread) and the 30 fps frame clock
// (its own thread) around one Stage:
//   GET  /                 the web client (web/dist), and its other static files
//   GET  /api/status       the stage's state as JSON (music, activity, viewers, counters)
//   GET  /api/avatars      the avatars under the avatars folder, as JSON
//   GET  /avatars/NAME     one of them
//   WS   /ws               viewer: a JSON hello, then binary pose frames (pose_frame.hpp)
//   WS   /ws/audio         audio in: a JSON header {"rate", "channels", "format": "f32"|"s16"},
//                          then binary PCM blocks, interleaved, little endian
// Every input is bounded: request headers 8 KiB, request bodies 64 KiB, WebSocket messages
// 4 KiB for viewers and 1 MiB for audio, idle connections time out, a slow viewer loses its
// oldest frames (counted), never the server's memory.
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <thread>
#include <vector>

#include "dancecraft/server/avatar_fetch.hpp"
#include "dancecraft/server/stage.hpp"

namespace dancecraft::server {

struct ServerOptions {
  std::string address = "127.0.0.1";
  unsigned short port = 8080;  // 0: any free port (see Server::port())
  std::filesystem::path web_root;     // the built client (web/dist)
  std::filesystem::path avatars_dir;  // *.vrm / *.glb offered to viewers
  std::size_t max_connections = 4096;
  std::size_t viewer_queue_frames = 8;  // frames a viewer may fall behind before losing some
  double fps = 30.0;
  FetchPolicy fetch;              // GET /api/avatar?url=: the visitor's avatar, fetched safely
  std::size_t max_fetches = 8;    // at once; more get 503
};

// Audio the server plays to its own stage, looped (`serve --audio FILE`).
struct LoopedAudio {
  std::vector<float> mono;
  double rate = 0;
};

struct ServerCounters {
  std::size_t viewers = 0, audio_sources = 0, connections = 0;
  std::uint64_t frames_sent = 0, frames_dropped = 0, bad_requests = 0, bad_messages = 0;
};

class Server {
 public:
  // Binds and listens (throws Error naming the address if it cannot); serves once start()ed.
  Server(ServerOptions options, Stage& stage, LoopedAudio looped = {});
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  void start();  // the network thread and the frame clock
  void stop();   // closes every connection and joins the threads (also on destruction)
  unsigned short port() const;
  ServerCounters counters() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace dancecraft::server
