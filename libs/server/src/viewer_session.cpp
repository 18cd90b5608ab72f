#include "viewer_session.hpp"

#include <boost/beast/ssl.hpp>
#include <boost/beast/websocket/ssl.hpp>
#include <nlohmann/json.hpp>

#include "dancecraft/motion/canonical.hpp"
#include "guard.hpp"

namespace dancecraft::server {

std::string viewer_hello(const Server::Impl& server, const SessionState& session) {
  nlohmann::json joints = nlohmann::json::array(), face = nlohmann::json::array();
  for (int j = 0; j < motion::canonical::kJointCount; ++j)
    joints.push_back(motion::canonical::joint_name(j));
  for (std::string_view e : synth::kExpressionNames) face.push_back(e);
  // The skeleton the frames are on: VRM humanoid names, T-pose rest with identity rotations,
  // Y up, facing +Z; the hips' rest height scales the root to an avatar.
  const nlohmann::json hello = {{"type", "hello"},
                                {"frame_version", kPoseFrameVersion},
                                {"frame_bytes", kPoseFrameBytes},
                                {"fps", server.options.fps},
                                {"session", session.name},
                                {"joints", joints},
                                {"face", face},
                                {"hips_height", motion::canonical::skeleton().offsets[0].y()}};
  return hello.dump();
}

template <class Stream>
void ViewerSession<Stream>::start(http::request<http::string_body> request) {
  ws_.set_option(socket_timeouts());
  ws_.read_message_max(kViewerMessageLimit);
  ws_.async_accept(request, [self = this->shared_from_this()](beast::error_code ec) {
    if (ec) return;
    guarded(
        self->server_, "viewer socket",
        [&] {
          self->session_->viewers.insert(self);
          ++self->server_->viewer_count;
          self->text_ =
              std::make_shared<std::string>(viewer_hello(*self->server_, *self->session_));
          self->writing_ = true;
          self->ws_.text(true);
          self->ws_.async_write(asio::buffer(*self->text_),
                                [self](beast::error_code e, std::size_t) {
                                  self->writing_ = false;
                                  if (e) return self->close();
                                  self->ws_.binary(true);
                                  self->write_next();
                                });
          self->replay();
          self->read();
        },
        [&] { self->close(); });
  });
}

template <class Stream>
void ViewerSession<Stream>::send(const Frame& frame) {
  if (closed_) return;
  if (queue_.size() >= server_->options.viewer_queue_frames + replaying_) {
    queue_.pop_front();
    ++server_->frames_dropped;
    if (replaying_ > 0) --replaying_;  // replayed frames are at the front
  }
  queue_.push_back(frame);
  if (!writing_) write_next();
}

template <class Stream>
void ViewerSession<Stream>::close() {
  if (closed_) return;
  closed_ = true;
  queue_.clear();
  if (session_->viewers.erase(this->shared_from_this()) > 0) --server_->viewer_count;
  beast::error_code ec;
  beast::get_lowest_layer(ws_).socket().close(ec);
  connection_.reset();
}

template <class Stream>
void ViewerSession<Stream>::write_next() {
  if (closed_ || queue_.empty()) return;
  writing_ = true;
  Frame f = queue_.front();
  queue_.pop_front();
  if (replaying_ > 0) {
    --replaying_;
    ++server_->frames_replayed;
  }
  ws_.async_write(asio::buffer(f->data(), f->size()),
                  [self = this->shared_from_this(), f](beast::error_code ec, std::size_t) {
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
template <class Stream>
void ViewerSession<Stream>::replay() {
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

template <class Stream>
void ViewerSession<Stream>::read() {
  ws_.async_read(in_, [self = this->shared_from_this()](beast::error_code ec, std::size_t) {
    if (ec) {
      if (ec != websocket::error::closed && ec != asio::error::operation_aborted &&
          ec != beast::error::timeout)
        self->server_->refuse(Refusal::kBadMessage, "viewer socket: " + ec.message(), true);
      return self->close();
    }
    self->in_.consume(self->in_.size());
    self->read();
  });
}

template class ViewerSession<beast::tcp_stream>;
template class ViewerSession<beast::ssl_stream<beast::tcp_stream>>;

}  // namespace dancecraft::server
