#include "dancecraft/server/server.hpp"

// Boost 1.74's asio/awaitable.hpp uses std::exchange without including <utility>.
#include <utility>

#include <boost/asio.hpp>
#include <boost/beast.hpp>
#include <boost/beast/websocket.hpp>

#include <algorithm>
#include <cctype>
#include <array>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <optional>
#include <cstring>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>

#include "dancecraft/core/error.hpp"
#include "dancecraft/motion/bvh.hpp"
#include "dancecraft/motion/canonical.hpp"
#include "static_files.hpp"

namespace dancecraft::server {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;
using Frame = std::shared_ptr<const std::array<std::byte, kPoseFrameBytes>>;

namespace {
constexpr std::size_t kHeaderLimit = 8 * 1024;
constexpr std::size_t kBodyLimit = 64 * 1024;
constexpr std::size_t kViewerMessageLimit = 4 * 1024;
constexpr std::size_t kAudioMessageLimit = 1024 * 1024;
constexpr auto kHttpTimeout = std::chrono::seconds(30);
}  // namespace

class ViewerSession;
class AudioSession;

// One dancer and whoever watches or feeds it. The viewer and audio sets are touched on the
// network thread only; the clock thread reaches `stage` through a snapshot of the map.
struct SessionState {
  std::string name;
  Stage* stage = nullptr;  // null on an edge: frames come from Server::deliver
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
  std::set<std::shared_ptr<ViewerSession>> viewers;
  std::set<std::shared_ptr<AudioSession>> audio_sources;
  bool idle = false;  // unused since idle_since (network thread)
  std::atomic<bool> queued{false};  // waiting for or inside an analysis worker
  std::chrono::steady_clock::time_point idle_since{};
};
using SessionPtr = std::shared_ptr<SessionState>;

// Letters, digits, '-' and '_', 1..40 characters: safe in URLs, logs and JSON.
bool valid_session_name(std::string_view n) {
  if (n.empty() || n.size() > 40) return false;
  return std::all_of(n.begin(), n.end(), [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_'; });
}

// Sessions hold a plain pointer to the Impl: it owns the io_context, whose destruction
// (after the threads are joined) destroys every session still waiting on it, and the members
// sessions touch are declared before the io_context so they outlive it.
struct Server::Impl {
  ServerOptions options;
  LoopedAudio looped;
  StageFactory factory;
  SessionPtr main_session;
  mutable std::mutex sessions_mutex;  // guards `sessions`: changed on the network thread, read by the clock
  std::map<std::string, SessionPtr> sessions;
  std::atomic<std::size_t> session_count{1};
  bool edge = false;
  std::atomic<std::uint64_t> frames_delivered{0}, foreign_messages{0}, frames_replayed{0}, frames_unkept{0};
  std::atomic<bool> running{false};
  std::atomic<std::size_t> connections{0};
  std::atomic<std::uint64_t> frames_sent{0}, frames_dropped{0}, bad_requests{0}, bad_messages{0};
  std::atomic<std::size_t> viewer_count{0}, audio_count{0};

  asio::io_context ioc{1};
  tcp::acceptor acceptor{ioc};
  std::thread network, clock;
  // Analysis workers (Stage::analyse), fed by the clock with sessions that have new audio.
  std::vector<std::thread> analysts;
  std::mutex jobs_mutex;
  std::condition_variable jobs_ready;
  std::deque<SessionPtr> jobs;
  std::atomic<std::size_t> fetching{0};  // avatar fetches in flight (stop waits for them)

  ~Impl();

  void listen();
  void accept();
  void run_clock();
  void run_analyst();
  void sweep_idle_sessions();  // network thread
  // The session a request names (main without ?session=), made on first use when `create`;
  // null with an HTTP status and a message when refused. Network thread.
  SessionPtr session_for(std::string_view target, bool create, http::status& status, std::string& why);
  std::string status_json(const SessionState& session) const;
  std::string sessions_json() const;
};

// --- viewers -----------------------------------------------------------------------------

class ViewerSession : public std::enable_shared_from_this<ViewerSession> {
 public:
  ViewerSession(Server::Impl* server, SessionPtr session, websocket::stream<beast::tcp_stream> ws,
                std::optional<std::uint32_t> since)
      : server_(server), session_(std::move(session)), ws_(std::move(ws)), since_(since) {}

  void start(http::request<http::string_body> request) {
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws_.read_message_max(kViewerMessageLimit);
    ws_.async_accept(request, [self = shared_from_this()](beast::error_code ec) {
      if (ec) return;
      self->session_->viewers.insert(self);
      ++self->server_->viewer_count;
      nlohmann::json joints = nlohmann::json::array(), face = nlohmann::json::array();
      for (int j = 0; j < motion::canonical::kJointCount; ++j) joints.push_back(motion::canonical::joint_name(j));
      for (std::string_view e : synth::kExpressionNames) face.push_back(e);
      // The skeleton the frames are on: VRM humanoid names, T-pose rest with identity
      // rotations, Y up, facing +Z; the hips' rest height scales the root to an avatar.
      nlohmann::json hello = {{"type", "hello"}, {"frame_version", kPoseFrameVersion},
                              {"frame_bytes", kPoseFrameBytes}, {"fps", self->server_->options.fps},
                              {"session", self->session_->name},
                              {"joints", joints}, {"face", face},
                              {"hips_height", motion::canonical::skeleton().offsets[0].y()}};
      self->text_ = std::make_shared<std::string>(hello.dump());
      self->writing_ = true;
      self->ws_.text(true);
      self->ws_.async_write(asio::buffer(*self->text_), [self](beast::error_code e, std::size_t) {
        self->writing_ = false;
        if (e) return self->close();
        self->ws_.binary(true);
        self->write_next();
      });
      self->replay();
      self->read();
    });
  }

  // A new frame: queued; when the viewer is behind by a full queue, its oldest frame goes.
  void send(const Frame& frame) {
    if (closed_) return;
    if (queue_.size() >= server_->options.viewer_queue_frames + replaying_) {
      queue_.pop_front();
      ++server_->frames_dropped;
      if (replaying_ > 0) --replaying_;  // replayed frames are at the front
    }
    queue_.push_back(frame);
    if (!writing_) write_next();
  }

  void close() {
    if (closed_) return;
    closed_ = true;
    if (session_->viewers.erase(shared_from_this()) > 0) --server_->viewer_count;
    beast::error_code ec;
    beast::get_lowest_layer(ws_).socket().close(ec);
  }

 private:
  void write_next() {
    if (closed_ || queue_.empty()) return;
    writing_ = true;
    Frame f = queue_.front();
    queue_.pop_front();
    if (replaying_ > 0) {
      --replaying_;
      ++server_->frames_replayed;
    }
    ws_.async_write(asio::buffer(f->data(), f->size()), [self = shared_from_this(), f](beast::error_code ec, std::size_t) {
      self->writing_ = false;
      if (ec) return self->close();
      ++self->server_->frames_sent;
      self->write_next();
    });
  }

  // Queued behind the hello: the kept frames after ?since= (a viewer back from another edge
  // misses nothing), or, for a new viewer, the last join_frames, so it has two poses to draw
  // between before the next frame is made. A stream that restarted (its newest sequence below
  // `since`) counts as new; one that restarted and has since passed `since` is not told apart
  // (frames carry no stream id), and the viewer gets up to recent_frames of the new stream.
  // The queue may hold these on top of its usual bound until they are written.
  void replay() {
    const auto& recent = session_->recent;
    std::size_t first = recent.size();
    const bool restarted = since_ && !recent.empty() && recent.back().first < *since_;
    if (since_ && !restarted) {
      while (first > 0 && recent[first - 1].first > *since_) --first;
    } else {
      first = recent.size() - std::min(recent.size(), server_->options.join_frames);
    }
    replaying_ = recent.size() - first;
    for (std::size_t i = first; i < recent.size(); ++i) queue_.push_back(recent[i].second);
    if (!writing_) write_next();
  }

  // Viewers say nothing the server needs yet; reading keeps pings and the close handshake
  // working, and anything over the message limit ends the connection.
  void read() {
    ws_.async_read(in_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec) {
        if (ec != websocket::error::closed && ec != asio::error::operation_aborted) ++self->server_->bad_messages;
        return self->close();
      }
      self->in_.consume(self->in_.size());
      self->read();
    });
  }

  Server::Impl* server_;
  SessionPtr session_;
  websocket::stream<beast::tcp_stream> ws_;
  beast::flat_buffer in_;
  std::deque<Frame> queue_;
  std::shared_ptr<std::string> text_;
  std::optional<std::uint32_t> since_;
  std::size_t replaying_ = 0;  // replayed frames still queued (they are at the front)
  bool writing_ = false, closed_ = false;
};

// --- audio in ----------------------------------------------------------------------------

class AudioSession : public std::enable_shared_from_this<AudioSession> {
 public:
  AudioSession(Server::Impl* server, SessionPtr session, websocket::stream<beast::tcp_stream> ws)
      : server_(server), session_(std::move(session)), ws_(std::move(ws)) {}

  void start(http::request<http::string_body> request) {
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws_.read_message_max(kAudioMessageLimit);
    ws_.async_accept(request, [self = shared_from_this()](beast::error_code ec) {
      if (ec) return;
      self->session_->audio_sources.insert(self);
      ++self->server_->audio_count;
      self->read();
    });
  }

  void close() {
    beast::error_code ec;
    beast::get_lowest_layer(ws_).socket().close(ec);
  }

 private:
  void read() {
    ws_.async_read(in_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec) return self->finish(ec != websocket::error::closed && ec != asio::error::operation_aborted);
      std::string error;
      try {
        self->handle();
      } catch (const Error& e) {
        error = e.what();
      }
      self->in_.consume(self->in_.size());
      if (!error.empty()) return self->refuse(error);
      self->read();
    });
  }

  void handle() {
    const auto data = in_.cdata();
    const auto* bytes = static_cast<const std::byte*>(data.data());
    if (ws_.got_text()) {
      const std::string text(reinterpret_cast<const char*>(bytes), data.size());
      const nlohmann::json h = nlohmann::json::parse(text, nullptr, false);
      if (h.is_discarded() || !h.is_object()) fail("audio header", "not a JSON object");
      const auto rate = h.value("rate", 0.0);
      const auto channels = h.value("channels", 1);
      const std::string format = h.value("format", std::string("f32"));
      if (format != "f32" && format != "s16") fail("audio header", "format '" + format + "' (use f32 or s16)");
      if (channels < 1 || channels > 32) fail("audio header", "channels " + std::to_string(channels) + " (1..32)");
      session_->stage->set_input_rate(rate);  // throws for a bad rate
      channels_ = channels;
      s16_ = format == "s16";
      configured_ = true;
      return;
    }
    if (!configured_) fail("audio", "PCM before the JSON header");
    const std::size_t sample_bytes = s16_ ? 2 : 4;
    const std::size_t frame_bytes = sample_bytes * static_cast<std::size_t>(channels_);
    if (data.size() % frame_bytes != 0)
      fail("audio", "a block of " + std::to_string(data.size()) + " bytes is not whole " +
                        std::to_string(channels_) + "-channel frames");
    const std::size_t frames = data.size() / frame_bytes;
    mono_.assign(frames, 0.0f);
    for (std::size_t i = 0; i < frames; ++i) {
      float sum = 0;
      for (int c = 0; c < channels_; ++c) {
        const std::byte* p = bytes + i * frame_bytes + static_cast<std::size_t>(c) * sample_bytes;
        if (s16_) {
          std::int16_t v;
          std::memcpy(&v, p, 2);
          sum += static_cast<float>(v) / 32768.0f;
        } else {
          float v;
          std::memcpy(&v, p, 4);
          sum += std::isfinite(v) ? std::clamp(v, -4.0f, 4.0f) : 0.0f;
        }
      }
      mono_[i] = sum / static_cast<float>(channels_);
    }
    session_->stage->push_audio(mono_);
  }

  void refuse(const std::string& why) {
    ++server_->bad_messages;
    std::cerr << "dancecraft serve: audio connection refused: " << why << "\n";
    ws_.async_close(websocket::close_reason(websocket::close_code::policy_error, why.substr(0, 120)),
                    [self = shared_from_this()](beast::error_code) { self->finish(false); });
  }

  void finish(bool bad) {
    if (bad) ++server_->bad_messages;
    if (session_->audio_sources.erase(shared_from_this()) > 0) --server_->audio_count;
  }

  Server::Impl* server_;
  SessionPtr session_;
  websocket::stream<beast::tcp_stream> ws_;
  beast::flat_buffer in_;
  std::vector<float> mono_;
  int channels_ = 1;
  bool s16_ = false, configured_ = false;
};

// --- HTTP --------------------------------------------------------------------------------

// The value of `key` in a query string, percent-decoded ("" if absent or malformed).
std::string query_value(std::string_view target, std::string_view key) {
  const auto q = target.find('?');
  if (q == std::string_view::npos) return "";
  std::string_view rest = target.substr(q + 1);
  while (!rest.empty()) {
    const auto amp = rest.find('&');
    const std::string_view pair = rest.substr(0, amp);
    rest = amp == std::string_view::npos ? std::string_view{} : rest.substr(amp + 1);
    const auto eq = pair.find('=');
    if (pair.substr(0, eq) != key || eq == std::string_view::npos) continue;
    std::string out;
    const std::string_view v = pair.substr(eq + 1);
    for (std::size_t i = 0; i < v.size(); ++i) {
      if (v[i] == '+') out += ' ';
      else if (v[i] == '%' && i + 2 < v.size() + 0 && std::isxdigit(static_cast<unsigned char>(v[i + 1])) &&
               std::isxdigit(static_cast<unsigned char>(v[i + 2]))) {
        out += static_cast<char>(std::stoi(std::string(v.substr(i + 1, 2)), nullptr, 16));
        i += 2;
      } else if (v[i] == '%') return "";
      else out += v[i];
    }
    return out;
  }
  return "";
}

class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(Server::Impl* server, tcp::socket socket)
      : server_(server), stream_(std::move(socket)) {
    ++server_->connections;
  }
  ~HttpSession() { --server_->connections; }

  void read() {
    parser_.emplace();
    parser_->header_limit(kHeaderLimit);
    parser_->body_limit(kBodyLimit);
    stream_.expires_after(kHttpTimeout);
    http::async_read(stream_, buffer_, *parser_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec == http::error::end_of_stream || ec == asio::error::operation_aborted || ec == beast::error::timeout) {
        beast::error_code ignored;
        self->stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
        return;
      }
      if (ec) {
        // Malformed or oversized: one 400 and the connection ends.
        ++self->server_->bad_requests;
        http::response<http::string_body> r{http::status::bad_request, 11};
        r.set(http::field::content_type, "text/plain");
        r.body() = "bad request: " + ec.message() + "\n";
        r.keep_alive(false);
        return self->write(std::move(r));
      }
      self->handle(self->parser_->release());
    });
  }

 private:
  void handle(http::request<http::string_body> req) {
    const std::string target(req.target());
    const std::string path = target.substr(0, target.find('?'));
    http::response<http::string_body> r{http::status::ok, req.version()};
    r.keep_alive(req.keep_alive());
    r.set(http::field::server, "dancecraft");
    const auto refuse = [&](http::status status, const std::string& why) {
      ++server_->bad_requests;
      r.result(status);
      r.set(http::field::content_type, "text/plain");
      r.body() = why + "\n";
      r.keep_alive(false);
      write(std::move(r));
    };
    if (websocket::is_upgrade(req)) {
      if (path != "/ws" && path != "/ws/audio") {
        ++server_->bad_requests;
        return;  // an unknown socket path: dropped
      }
      if (path == "/ws/audio" && server_->edge)
        return refuse(http::status::not_found, "an edge takes no audio: send it to the gathering's conductor");
      http::status status = http::status::ok;
      std::string why;
      SessionPtr session = server_->session_for(target, true, status, why);
      if (!session) return refuse(status, why);
      stream_.expires_never();
      websocket::stream<beast::tcp_stream> ws(std::move(stream_));
      if (path == "/ws") {
        std::optional<std::uint32_t> since;
        const std::string s = query_value(target, "since");
        if (!s.empty() && s.size() <= 10 && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; }) &&
            std::stoull(s) <= 0xffffffffull)
          since = static_cast<std::uint32_t>(std::stoull(s));
        return std::make_shared<ViewerSession>(server_, std::move(session), std::move(ws), since)->start(std::move(req));
      }
      return std::make_shared<AudioSession>(server_, std::move(session), std::move(ws))->start(std::move(req));
    }
    if (req.method() != http::verb::get && req.method() != http::verb::head) {
      r.result(http::status::method_not_allowed);
      r.set(http::field::content_type, "text/plain");
      r.body() = "GET only\n";
      return write(std::move(r));
    }
    if (path == "/api/avatar") return fetch_avatar_for(std::move(req), query_value(target, "url"));
    SessionPtr session;
    if (path == "/api/status" || path == "/api/export.bvh") {
      http::status status = http::status::ok;
      std::string why;
      session = server_->session_for(target, false, status, why);
      if (!session) return refuse(status, why);
    }
    if (path == "/api/status") {
      r.set(http::field::content_type, "application/json");
      r.set(http::field::cache_control, "no-store");
      r.set(http::field::access_control_allow_origin, "*");  // a page that failed over reads it from its new edge
      r.body() = server_->status_json(*session);
    } else if (path == "/api/edges") {
      // Read by pages served from another edge: any origin may.
      r.set(http::field::content_type, "application/json");
      r.set(http::field::cache_control, "no-store");
      r.set(http::field::access_control_allow_origin, "*");
      r.body() = server_->options.edges ? server_->options.edges->json() : R"({"edges":[]})";
    } else if (path == "/api/sessions") {
      r.set(http::field::content_type, "application/json");
      r.set(http::field::cache_control, "no-store");
      r.body() = server_->sessions_json();
    } else if (path == "/api/export.bvh" && !session->stage) {
      return refuse(http::status::not_found, "an edge keeps no recording: export from the gathering's conductor");
    } else if (path == "/api/export.bvh") {
      // The dance so far on the canonical skeleton, as a download.
      const std::vector<synth::Pose> poses = session->stage->recorded();
      r.set(http::field::content_type, "application/octet-stream");
      r.set(http::field::content_disposition, "attachment; filename=\"dancecraft.bvh\"");
      r.set(http::field::cache_control, "no-store");
      r.body() = motion::write_bvh(motion::canonical::skeleton(), synth::to_motion(poses));
    } else if (path == "/api/avatars") {
      r.set(http::field::content_type, "application/json");
      nlohmann::json list = nlohmann::json::array();
      for (const std::string& name : list_avatars(server_->options.avatars_dir))
        list.push_back({{"name", name}, {"url", "/avatars/" + name}});
      r.body() = list.dump();
    } else {
      StaticFile f = path.rfind("/avatars/", 0) == 0
                               ? read_avatar(server_->options.avatars_dir, path.substr(9))
                               : read_static(server_->options.web_root, path);
      if (!f.found) {
        r.result(http::status::not_found);
        r.set(http::field::content_type, "text/plain");
        r.body() = "not found: " + path.substr(0, 200) + "\n";
      } else {
        r.set(http::field::content_type, f.content_type);
        r.body() = std::move(f.body);
      }
    }
    if (req.method() == http::verb::head) {
      r.content_length(r.body().size());
      r.body().clear();
    }
    write(std::move(r));
  }

  // The fetch blocks (DNS, connect, up to its timeout), so it runs on a thread of its own and
  // the answer is written back on the network thread.
  void fetch_avatar_for(http::request<http::string_body> req, std::string url) {
    http::response<http::string_body> r{http::status::ok, req.version()};
    r.keep_alive(req.keep_alive());
    r.set(http::field::server, "dancecraft");
    if (url.empty()) {
      r.result(http::status::bad_request);
      r.set(http::field::content_type, "text/plain");
      r.body() = "/api/avatar needs ?url=<http(s) URL of a .vrm or .glb>\n";
      return write(std::move(r));
    }
    if (server_->fetching >= server_->options.max_fetches) {
      r.result(http::status::service_unavailable);
      r.set(http::field::content_type, "text/plain");
      r.body() = "too many avatar fetches at once; try again\n";
      return write(std::move(r));
    }
    ++server_->fetching;
    Server::Impl* server = server_;
    std::thread([self = shared_from_this(), server, r = std::move(r), url = std::move(url)]() mutable {
      try {
        r.body() = fetch_avatar(url, server->options.fetch);
        r.set(http::field::content_type, "model/gltf-binary");
      } catch (const Error& e) {
        r.result(http::status::forbidden);
        r.set(http::field::content_type, "text/plain");
        r.body() = std::string(e.what()) + "\n";
      }
      // The session moves into the handler, so nothing of it is left on this thread, and the
      // count drops last: stop() waits for it before the io_context goes.
      asio::post(server->ioc, [self = std::move(self), r = std::move(r)]() mutable { self->write(std::move(r)); });
      --server->fetching;
    }).detach();
  }

  void write(http::response<http::string_body> r) {
    r.prepare_payload();
    auto res = std::make_shared<http::response<http::string_body>>(std::move(r));
    stream_.expires_after(kHttpTimeout);
    http::async_write(stream_, *res, [self = shared_from_this(), res](beast::error_code ec, std::size_t) {
      if (ec) return;
      if (!res->keep_alive()) {
        beast::error_code ignored;
        self->stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
        return;
      }
      self->read();
    });
  }

  Server::Impl* server_;
  beast::tcp_stream stream_;
  beast::flat_buffer buffer_{kHeaderLimit + kBodyLimit};
  std::optional<http::request_parser<http::string_body>> parser_;
};

// --- the server --------------------------------------------------------------------------

void Server::Impl::accept() {
  acceptor.async_accept([self = this](beast::error_code ec, tcp::socket socket) {
    if (!self->running) return;
    if (!ec) {
      if (self->connections >= self->options.max_connections) {
        beast::error_code ignored;
        socket.close(ignored);  // at capacity: refuse rather than queue
      } else {
        std::make_shared<HttpSession>(self, std::move(socket))->read();
      }
    }
    self->accept();
  });
}

SessionPtr Server::Impl::session_for(std::string_view target, bool create, http::status& status, std::string& why) {
  std::string name = query_value(target, "session");
  if (name.empty()) name = "main";
  if (!valid_session_name(name)) {
    status = http::status::bad_request;
    why = "bad session name (use 1-40 letters, digits, '-' or '_')";
    return nullptr;
  }
  std::unique_lock lock(sessions_mutex);
  if (const auto it = sessions.find(name); it != sessions.end()) return it->second;
  const std::size_t count = sessions.size();
  // Only this thread adds sessions, so the stage is made without holding up the clock.
  lock.unlock();
  if (!create || (!factory && !edge)) {
    status = http::status::not_found;
    why = "no session '" + name + "'" + (factory || edge ? "" : " (this server has only main)");
    return nullptr;
  }
  if (count > options.max_sessions && edge) {
    // An edge keeps unwatched gatherings only while it has room: a viewer's comes first.
    lock.lock();
    for (auto it = sessions.begin(); it != sessions.end(); ++it)
      if (it->second != main_session && it->second->viewers.empty()) {
        sessions.erase(it);
        break;
      }
    session_count = sessions.size();
    const bool room = sessions.size() <= options.max_sessions;
    lock.unlock();
    if (room) return session_for(target, create, status, why);
  }
  if (count > options.max_sessions) {
    status = http::status::service_unavailable;
    why = "too many sessions (" + std::to_string(options.max_sessions) + "); try again later";
    return nullptr;
  }
  auto s = std::make_shared<SessionState>();
  s->name = name;
  if (edge) {  // a viewer's session on an edge: it shows what the conductor sends
    lock.lock();
    sessions.emplace(name, s);
    session_count = sessions.size();
    return s;
  }
  try {
    s->owned = factory(name);
    if (s->owned) s->owned->set_inline_analysis(false);
  } catch (const Error& e) {
    status = http::status::internal_server_error;
    why = std::string("cannot start session '") + name + "': " + e.what();
    return nullptr;
  }
  if (!s->owned) {
    status = http::status::internal_server_error;
    why = "cannot start session '" + name + "'";
    return nullptr;
  }
  s->stage = s->owned.get();
  lock.lock();
  sessions.emplace(name, s);
  session_count = sessions.size();
  return s;
}

void Server::Impl::sweep_idle_sessions() {
  const auto now = std::chrono::steady_clock::now();
  const auto limit = std::chrono::duration<double>(options.session_idle_s);
  std::lock_guard lock(sessions_mutex);
  for (auto it = sessions.begin(); it != sessions.end();) {
    SessionState& s = *it->second;
    if (it->second == main_session || !s.viewers.empty() || !s.audio_sources.empty()) {
      s.idle = false;
    } else if (!s.idle) {
      s.idle = true;
      s.idle_since = now;
    } else if (now - s.idle_since > limit) {
      it = sessions.erase(it);  // its stage goes with the last frame the clock still holds
      continue;
    }
    ++it;
  }
  session_count = sessions.size();
}

void Server::Impl::run_clock() {
  using Clock = std::chrono::steady_clock;
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / options.fps));
  auto next = Clock::now();
  double owed = 0;  // looped-audio samples due, fractional
  std::size_t cursor = 0;
  std::vector<float> block;
  std::vector<SessionPtr> snapshot;
  std::uint64_t tick = 0;
  while (running) {
    {
      std::lock_guard lock(sessions_mutex);
      snapshot.clear();
      for (const auto& [name, s] : sessions) snapshot.push_back(s);
    }
    if (!looped.mono.empty() && main_session->stage) {
      owed += looped.rate / options.fps;
      const auto n = static_cast<std::size_t>(owed);
      owed -= static_cast<double>(n);
      block.resize(n);
      for (std::size_t i = 0; i < n; ++i) {
        block[i] = looped.mono[cursor];
        cursor = (cursor + 1) % looped.mono.size();
      }
      main_session->stage->push_audio(block);
    }
    for (const SessionPtr& s : snapshot)
      if (s->stage && s->stage->has_pending_audio() && !s->queued.exchange(true)) {
        const std::lock_guard lock(jobs_mutex);
        jobs.push_back(s);
        jobs_ready.notify_one();
      }
    for (SessionPtr& s : snapshot) {
      if (!s->stage) continue;  // an edge's session: frames arrive through deliver()
      const PoseFrame f = s->stage->next_frame();
      auto bytes = std::make_shared<std::array<std::byte, kPoseFrameBytes>>();
      encode_pose_frame(f, *bytes);
      if (options.frame_sink) options.frame_sink(s->name, *bytes);
      // No copy of the viewer set per frame: send() only queues and starts an asynchronous
      // write, whose failure (which erases the viewer) is handled later on this thread.
      asio::post(ioc, [self = this, s = std::move(s), sequence = f.sequence, frame = Frame(std::move(bytes))] {
        s->remember(sequence, frame, self->options.recent_frames);
        for (const auto& v : s->viewers) v->send(frame);
      });
    }
    if (++tick % static_cast<std::uint64_t>(std::max(1.0, options.fps)) == 0)
      asio::post(ioc, [self = this] { self->sweep_idle_sessions(); });
    next += period;
    const auto now = Clock::now();
    if (now - next > std::chrono::seconds(1)) next = now;  // far behind (a stall): start the beat again
    std::this_thread::sleep_until(next);
  }
}

void Server::Impl::run_analyst() {
  for (;;) {
    SessionPtr s;
    {
      std::unique_lock lock(jobs_mutex);
      jobs_ready.wait(lock, [&] { return !jobs.empty() || !running; });
      if (!running) return;
      s = std::move(jobs.front());
      jobs.pop_front();
    }
    try {
      s->stage->analyse();
    } catch (const std::exception& e) {
      std::cerr << "dancecraft serve: session " << s->name << ": analysis failed: " << e.what() << "\n";
    }
    s->queued = false;
  }
}

std::string Server::Impl::sessions_json() const {
  nlohmann::json list = nlohmann::json::array();
  std::lock_guard lock(sessions_mutex);
  for (const auto& [name, session] : sessions) {
    StageStatus s;
    if (session->stage) s = session->stage->status();
    else {
      s.frames = session->last.sequence;
      s.activity = session->last.activity;
      s.music.type = session->last.music_type;
      s.music.tempo_bpm = session->last.tempo_bpm;
    }
    list.push_back({{"name", name},
                    {"viewers", session->viewers.size()},
                    {"audio_sources", session->audio_sources.size()},
                    {"activity", synth::to_string(s.activity)},
                    {"music", analysis::to_string(s.music.type)},
                    {"tempo_bpm", s.music.tempo_bpm},
                    {"frames", s.frames}});
  }
  return nlohmann::json{{"sessions", list}, {"max_sessions", options.max_sessions}, {"named_sessions", bool(factory)}}.dump();
}

std::string Server::Impl::status_json(const SessionState& session) const {
  StageStatus s;
  if (session.stage) s = session.stage->status();
  else {  // an edge: what the last delivered frame says
    s.frames = static_cast<std::uint32_t>(session.delivered);
    s.time_s = session.last.time_s;
    s.activity = session.last.activity;
    s.music.type = session.last.music_type;
    s.music.tempo_bpm = session.last.tempo_bpm;
    s.music.energy = session.last.energy;
  }
  const analysis::Descriptor& m = s.music;
  nlohmann::json genres = nlohmann::json::object(), moods = nlohmann::json::object();
  for (std::size_t g = 0; g < analysis::kGenreNames.size(); ++g) genres[std::string(analysis::kGenreNames[g])] = m.genre[g];
  for (std::size_t g = 0; g < analysis::kMoodNames.size(); ++g) moods[std::string(analysis::kMoodNames[g])] = m.mood[g];
  nlohmann::json j = {
      {"session", session.name},
      {"sessions", session_count.load()},
      {"edge", edge},
      {"frames_delivered", frames_delivered.load()},
      {"foreign_messages", foreign_messages.load()},
      {"frames_replayed", frames_replayed.load()},
      {"frames_unkept", frames_unkept.load()},
      {"frames", s.frames},
      {"time_s", s.time_s},
      {"fps", options.fps},
      {"activity", synth::to_string(s.activity)},
      {"clip", s.clip},
      {"style", s.style},
      {"routine", s.routine},
      {"transitions", s.transitions},
      {"late_switches", s.late_switches},
      {"music",
       {{"time_s", m.time_s},
        {"type", analysis::to_string(m.type)},
        {"reason", analysis::to_string(m.reason)},
        {"tempo_bpm", m.tempo_bpm},
        {"tempo_confidence", m.tempo_confidence},
        {"energy", m.energy},
        {"loudness_lufs", m.loudness_lufs},
        {"genre", genres},
        {"mood", moods}}},
      {"audio",
       {{"rate", s.input_rate},
        {"samples_in", s.samples_in},
        {"samples_dropped", s.samples_dropped},
        {"sources", session.audio_sources.size()},
        {"looped_file", &session == main_session.get() && !looped.mono.empty()}}},
      {"viewers", session.viewers.size()},
      {"all_viewers", viewer_count.load()},
      {"connections", connections.load()},
      {"frames_sent", frames_sent.load()},
      {"frames_dropped", frames_dropped.load()},
      {"bad_requests", bad_requests.load()},
      {"bad_messages", bad_messages.load()}};
  return j.dump();
}

// Checks the options and binds; throws Error naming the address if it cannot listen.
void Server::Impl::listen() {
  if (!(options.fps > 0 && options.fps <= 240)) fail("server", "fps must be in (0, 240]");
  const std::string where = options.address + ":" + std::to_string(options.port);
  try {
    const tcp::endpoint endpoint(asio::ip::make_address(options.address), options.port);
    acceptor.open(endpoint.protocol());
    acceptor.set_option(asio::socket_base::reuse_address(true));
    acceptor.bind(endpoint);
    acceptor.listen(asio::socket_base::max_listen_connections);
  } catch (const boost::system::system_error& e) {
    fail(where, std::string("cannot listen: ") + e.what());
  }
}

// Viewers and audio sources hold their session: clearing the sets breaks those cycles.
Server::Impl::~Impl() {
  for (auto& [name, s] : sessions) {
    s->viewers.clear();
    s->audio_sources.clear();
  }
}

Server::Server(ServerOptions options, Stage& stage, LoopedAudio looped, StageFactory factory)
    : impl_(std::make_unique<Impl>()) {
  impl_->options = std::move(options);
  impl_->looped = std::move(looped);
  impl_->factory = std::move(factory);
  impl_->main_session = std::make_shared<SessionState>();
  impl_->main_session->name = "main";
  impl_->main_session->stage = &stage;
  stage.set_inline_analysis(false);
  impl_->sessions.emplace("main", impl_->main_session);
  if (!impl_->looped.mono.empty() && !(impl_->looped.rate >= 8000 && impl_->looped.rate <= 192000))
    fail("server", "looped audio needs a rate in 8000..192000 Hz");
  impl_->listen();
}

Server::Server(ServerOptions options) : impl_(std::make_unique<Impl>()) {
  impl_->options = std::move(options);
  impl_->edge = true;
  impl_->main_session = std::make_shared<SessionState>();
  impl_->main_session->name = "main";
  impl_->sessions.emplace("main", impl_->main_session);
  impl_->listen();
}

void Server::deliver(std::string_view session, std::span<const std::byte> frame) {
  Impl* impl = impl_.get();
  if (!impl->running || !valid_session_name(session) || frame.size() != kPoseFrameBytes) {
    ++impl->foreign_messages;
    return;
  }
  PoseFrame f;
  try {
    f = decode_pose_frame(frame, "gathering frame");
  } catch (const Error&) {
    ++impl->foreign_messages;
    return;
  }
  auto bytes = std::make_shared<std::array<std::byte, kPoseFrameBytes>>();
  std::memcpy(bytes->data(), frame.data(), kPoseFrameBytes);
  ++impl->frames_delivered;
  asio::post(impl->ioc, [impl, name = std::string(session), f, frame = Frame(std::move(bytes))] {
    SessionPtr s;
    {
      std::lock_guard lock(impl->sessions_mutex);
      const auto it = impl->sessions.find(name);
      if (it != impl->sessions.end()) {
        s = it->second;
      } else {
        // Kept even while nobody here watches, so a viewer failing over from another edge
        // finds its recent frames; past the cap the gathering's frames are dropped.
        if (impl->sessions.size() > impl->options.max_sessions) {
          ++impl->frames_unkept;
          return;
        }
        s = std::make_shared<SessionState>();
        s->name = name;
        impl->sessions.emplace(name, s);
        impl->session_count = impl->sessions.size();
      }
    }
    s->last = f;
    ++s->delivered;
    s->idle = false;  // frames still come: the sweep keeps it
    s->remember(f.sequence, frame, impl->options.recent_frames);
    for (const auto& v : s->viewers) v->send(frame);
  });
}

Server::~Server() { stop(); }

void Server::start() {
  if (impl_->running.exchange(true)) return;
  impl_->accept();
  impl_->network = std::thread([impl = impl_.get()] { impl->ioc.run(); });
  impl_->clock = std::thread([impl = impl_.get()] { impl->run_clock(); });
  const unsigned workers = std::clamp(impl_->options.analysis_threads, 1u, 16u);
  for (unsigned i = 0; i < workers; ++i) impl_->analysts.emplace_back([impl = impl_.get()] { impl->run_analyst(); });
}

void Server::stop() {
  if (!impl_->running.exchange(false)) return;
  impl_->clock.join();
  {
    const std::lock_guard lock(impl_->jobs_mutex);
    impl_->jobs_ready.notify_all();
  }
  for (auto& t : impl_->analysts) t.join();
  impl_->analysts.clear();
  impl_->jobs.clear();
  // Fetches end by their own timeouts; their answers post to the io_context, still alive.
  while (impl_->fetching > 0) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  asio::post(impl_->ioc, [impl = impl_.get()] {
    beast::error_code ec;
    impl->acceptor.close(ec);
    std::vector<SessionPtr> all;
    {
      std::lock_guard lock(impl->sessions_mutex);
      for (const auto& [name, s] : impl->sessions) all.push_back(s);
    }
    for (const auto& session : all) {
      const std::vector<std::shared_ptr<ViewerSession>> v(session->viewers.begin(), session->viewers.end());
      for (const auto& s : v) s->close();
      const std::vector<std::shared_ptr<AudioSession>> a(session->audio_sources.begin(), session->audio_sources.end());
      for (const auto& s : a) s->close();
    }
    impl->ioc.stop();  // what is still pending is destroyed with the io_context
  });
  impl_->network.join();
}

unsigned short Server::port() const { return impl_->acceptor.local_endpoint().port(); }

ServerCounters Server::counters() const {
  ServerCounters c;
  c.viewers = impl_->viewer_count;
  c.audio_sources = impl_->audio_count;
  c.connections = impl_->connections;
  c.sessions = impl_->session_count;
  c.frames_delivered = impl_->frames_delivered;
  c.foreign_messages = impl_->foreign_messages;
  c.frames_replayed = impl_->frames_replayed;
  c.frames_unkept = impl_->frames_unkept;
  c.frames_sent = impl_->frames_sent;
  c.frames_dropped = impl_->frames_dropped;
  c.bad_requests = impl_->bad_requests;
  c.bad_messages = impl_->bad_messages;
  return c;
}

}  // namespace dancecraft::server
