#include "audio_session.hpp"

#include <algorithm>
#include <boost/beast/ssl.hpp>
#include <boost/beast/websocket/ssl.hpp>

#include "dancecraft/core/error.hpp"
#include "guard.hpp"

namespace dancecraft::server {

template <class Stream>
void AudioSession<Stream>::start(http::request<http::string_body> request) {
  ws_.set_option(socket_timeouts());
  ws_.read_message_max(kAudioMessageLimit);
  ws_.async_accept(request, [self = this->shared_from_this()](beast::error_code ec) {
    if (ec) return;
    // Checked again here: another source may have joined during this one's handshake.
    if (!self->session_->audio_sources.empty())
      return self->refuse(Refusal::kAudioBusy,
                          "session '" + self->session_->name + "' already has an audio source");
    self->session_->audio_sources.insert(self);
    self->joined_ = true;
    ++self->server_->audio_count;
    self->read();
  });
}

template <class Stream>
void AudioSession<Stream>::close() {
  beast::error_code ec;
  beast::get_lowest_layer(ws_).socket().close(ec);
}

template <class Stream>
void AudioSession<Stream>::read() {
  ws_.async_read(in_, [self = this->shared_from_this()](beast::error_code ec, std::size_t) {
    if (ec) {
      if (ec != websocket::error::closed && ec != asio::error::operation_aborted &&
          ec != beast::error::timeout)
        self->server_->refuse(Refusal::kBadMessage, "audio socket: " + ec.message(), true);
      return self->finish();
    }
    std::string error;
    guarded(
        self->server_, "audio socket",
        [&] {
          try {
            self->handle();
          } catch (const Error& e) {
            error = e.what();
          }
        },
        [&] { error = "internal error"; });
    self->in_.consume(self->in_.size());
    if (!error.empty()) return self->refuse(Refusal::kBadMessage, error);
    self->read();
  });
}

template <class Stream>
void AudioSession<Stream>::handle() {
  const auto data = in_.cdata();
  const std::span<const std::byte> bytes(static_cast<const std::byte*>(data.data()), data.size());
  if (ws_.got_text()) {
    const AudioHeader h = parse_audio_header(
        std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
    session_->stage->set_input_rate(h.rate);  // in range: the schema checked it
    header_ = h;
    pacer_.reset(h.rate, server_->options.audio_speed);
    configured_ = true;
    return;
  }
  if (!configured_) fail("audio", "PCM before the JSON header");
  mix_to_mono(bytes, header_.channels, header_.format, mono_);
  const std::uint64_t before = pacer_.dropped();
  const std::size_t allowed = pacer_.admit(mono_.size(), AudioPacer::Clock::now());
  if (pacer_.dropped() != before) {
    server_->audio_paced += pacer_.dropped() - before;
    server_->refusals.refuse(Refusal::kAudioTooFast,
                             "session '" + session_->name + "': audio faster than " +
                                 std::to_string(server_->options.audio_speed) + "x real time");
  }
  if (allowed > 0) session_->stage->push_audio(std::span<const float>(mono_.data(), allowed));
}

template <class Stream>
void AudioSession<Stream>::refuse(Refusal reason, const std::string& why) {
  server_->refuse(reason, why, true);
  ws_.async_close(websocket::close_reason(websocket::close_code::policy_error, why.substr(0, 120)),
                  [self = this->shared_from_this()](beast::error_code) { self->finish(); });
}

// The source left: the session listens at the rate it was made with again, so a stranger's
// odd rate (or a phone's 44.1 kHz) does not stay for the next source.
template <class Stream>
void AudioSession<Stream>::finish() {
  if (!joined_) return;
  joined_ = false;
  if (session_->audio_sources.erase(this->shared_from_this()) > 0) --server_->audio_count;
  if (session_->stage && configured_ && session_->input_rate > 0) {
    try {
      session_->stage->set_input_rate(session_->input_rate);
    } catch (const Error&) {
    }
  }
  connection_.reset();
}

template class AudioSession<beast::tcp_stream>;
template class AudioSession<beast::ssl_stream<beast::tcp_stream>>;

}  // namespace dancecraft::server
