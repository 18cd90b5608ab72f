#pragma once
// The state every part of the server shares (Server::Impl) and one session's state, after
// Boost.Beast's multi-session examples: the listener, the HTTP session, the viewer and audio
// sessions and the frame clock each live in a file of their own and meet here. Private to
// the server.
#include <utility>  // before Boost 1.74's asio (it uses std::exchange unincluded)

#include <boost/asio.hpp>
#include <boost/asio/ssl.hpp>
#include <boost/beast.hpp>
#include <boost/beast/websocket.hpp>

#include <array>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "access.hpp"
#include "address_book.hpp"
#include "dancecraft/server/server.hpp"
#include "query.hpp"
#include "refusals.hpp"

namespace dancecraft::server {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = asio::ip::tcp;
using Frame = std::shared_ptr<const std::array<std::byte, kPoseFrameBytes>>;

inline constexpr std::size_t kHeaderLimit = 8 * 1024;
inline constexpr std::size_t kBodyLimit = 64 * 1024;
inline constexpr std::size_t kViewerMessageLimit = 4 * 1024;
inline constexpr std::size_t kAudioMessageLimit = 1024 * 1024;
// A request must arrive whole this soon after its connection opens or its last answer
// (a slowloris that sends a byte now and then is cut off here, whatever it sends).
inline constexpr auto kRequestTimeout = std::chrono::seconds(10);
inline constexpr auto kWriteTimeout = std::chrono::seconds(30);
// A WebSocket peer that answers no ping within this long is gone (one that never reads
// cannot pong, so a socket that fills up with unread frames is closed too).
inline constexpr auto kSocketIdleTimeout = std::chrono::seconds(20);

namespace websocket = beast::websocket;

// The socket's time limits: the handshake, and a ping after kSocketIdleTimeout / 2 of silence
// that must be answered (a peer that never reads never answers).
inline websocket::stream_base::timeout socket_timeouts() {
  websocket::stream_base::timeout t{};
  t.handshake_timeout = std::chrono::seconds(10);
  t.idle_timeout = kSocketIdleTimeout;
  t.keep_alive_pings = true;
  return t;
}

// What a session's viewers and audio source are to the rest of the server, whatever their
// stream (plain TCP or TLS).
class ViewerLink {
 public:
  virtual ~ViewerLink() = default;
  virtual void send(const Frame& frame) = 0;  // network thread
  virtual void close() = 0;
};
class AudioLink {
 public:
  virtual ~AudioLink() = default;
  virtual void close() = 0;
};

// One dancer and whoever watches or feeds it. The viewer and audio sets are touched on the
// network thread only; the clock thread reaches `stage` through a snapshot of the map.
struct SessionState {
  std::string name;
  Stage* stage = nullptr;  // null on an edge: frames come from Server::deliver
  double input_rate = 0;   // the rate it had when made: an audio source's leaving restores it
  PoseFrame last{};        // edge: the newest delivered frame (network thread)
  std::uint64_t delivered = 0;
  // The last ServerOptions::recent_frames frames with their sequence numbers, oldest first
  // (network thread): what a joining or failing-over viewer is sent first.
  std::deque<std::pair<std::uint32_t, Frame>> recent;
  void remember(std::uint32_t sequence, const Frame& f, std::size_t keep) {
    if (keep == 0) return;
    if (recent.size() >= keep) recent.pop_front();
    recent.emplace_back(sequence, f);
  }
  std::unique_ptr<Stage> owned;  // null for main (the caller's stage)
  std::set<std::shared_ptr<ViewerLink>> viewers;
  std::set<std::shared_ptr<AudioLink>> audio_sources;  // at most one at a time
  bool idle = false;                                   // unused since idle_since (network thread)
  std::atomic<bool> queued{false};                     // waiting for or inside an analysis worker
  std::chrono::steady_clock::time_point idle_since{};
};
using SessionPtr = std::shared_ptr<SessionState>;

// Who asks: what the listener knows of a connection.
struct Peer {
  std::string address;  // numeric, for the log
  std::string key;      // for the per-address caps: the IPv4 address, or an IPv6 address's /64
  bool loopback = false;
};

// Sessions hold a plain pointer to the Impl: it owns the io_context, whose destruction
// (after the threads are joined) destroys every session still waiting on it, and the members
// sessions touch are declared before the io_context so they outlive it.
struct Server::Impl {
  ServerOptions options;
  LoopedAudio looped;
  StageFactory factory;
  SessionPtr main_session;
  mutable std::mutex
      sessions_mutex;  // guards `sessions`: changed on the network thread, read by the clock
  std::map<std::string, SessionPtr> sessions;
  std::atomic<std::size_t> session_count{1};
  bool edge = false;
  std::atomic<std::uint64_t> frames_delivered{0}, foreign_messages{0}, frames_replayed{0},
      frames_unkept{0};
  std::atomic<bool> running{false};
  std::atomic<std::size_t> connections{0};
  std::size_t connection_cap = 0;  // options.max_connections within the descriptor limit
  std::atomic<std::uint64_t> frames_sent{0}, frames_dropped{0}, bad_requests{0}, bad_messages{0};
  std::atomic<std::size_t> viewer_count{0}, audio_count{0};
  std::atomic<std::uint64_t> audio_paced{0};       // samples dropped for arriving too fast
  std::atomic<std::uint64_t> handler_failures{0};  // exceptions caught around handlers and the loop
  std::atomic<std::uint64_t> deliveries_queued{0};  // edge: frames posted, not yet handed out
  std::atomic<std::uint64_t> frames_shed{0};        // edge: frames dropped with the queue full
  std::atomic<std::uint64_t> accept_errors{0};

  std::unique_ptr<Access> access;
  AddressBook addresses;
  Refusals refusals;
  std::optional<asio::ssl::context> tls;  // with ServerOptions::tls_cert

  asio::io_context ioc{1};
  tcp::acceptor acceptor{ioc};
  asio::steady_timer accept_pause{ioc};  // accept errors (EMFILE) back off on it
  std::thread network, clock;
  // Analysis workers (Stage::analyse), fed by the clock with sessions that have new audio.
  std::vector<std::thread> analysts;
  std::mutex jobs_mutex;
  std::condition_variable jobs_ready;
  std::deque<SessionPtr> jobs;
  std::atomic<std::size_t> fetching{0};  // avatar fetches in flight (stop waits for them)
  // Work too slow for the network thread (the BVH export); joined in stop().
  std::optional<asio::thread_pool> blocking;

  ~Impl();

  void listen();
  void accept();
  void on_connection(tcp::socket socket);
  void run_network();  // the I/O loop, surviving handlers that throw
  void run_clock();
  void run_analyst();
  void sweep_idle_sessions();  // network thread
  // The session a request names (main without ?session=), made on first use when `create`
  // (by the operator, or on an edge by anyone within the per-address budget); null with an
  // HTTP status and a message when refused. Network thread.
  SessionPtr session_for(std::string_view target, bool create, const Peer& peer, bool op,
                         http::status& status, std::string& why);
  // `op`: whether the asker is the operator (the page then shows the operator's controls).
  std::string status_json(const SessionState& session, bool op = false) const;
  std::string sessions_json() const;
  std::vector<std::string> edge_origins() const;  // the gathering's edges, for viewer sockets
  // Counts and logs one refused input (rate-limited); bad_requests / bad_messages as before.
  void refuse(Refusal reason, std::string_view detail, bool message = false);
};

}  // namespace dancecraft::server
