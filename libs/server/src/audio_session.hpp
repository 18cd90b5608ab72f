#pragma once
// An audio source: a JSON header (json_input.hpp), then binary PCM blocks that go to the
// session's stage as mono. A protocol error closes the socket with the reason; samples that
// are not finite become silence; audio past AudioPacer's budget is dropped and counted. One
// source per session at a time: when it leaves, the session's input rate is restored. Private
// to the server; instantiated for plain TCP and TLS streams in audio_session.cpp.
#include <boost/beast/websocket.hpp>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "address_book.hpp"
#include "audio_pacer.hpp"
#include "json_input.hpp"
#include "pcm.hpp"
#include "server_state.hpp"

namespace dancecraft::server {

namespace websocket = beast::websocket;

template <class Stream>
class AudioSession final : public AudioLink,
                           public std::enable_shared_from_this<AudioSession<Stream>> {
 public:
  AudioSession(Server::Impl* server, SessionPtr session, websocket::stream<Stream> ws,
               AddressTicket connection)
      : server_(server),
        session_(std::move(session)),
        ws_(std::move(ws)),
        connection_(std::move(connection)),
        pacer_(48000, server->options.audio_speed) {
    ++server_->connections;
  }
  ~AudioSession() override { --server_->connections; }

  void start(http::request<http::string_body> request);
  void close() override;

 private:
  void read();
  void handle();
  void refuse(Refusal reason, const std::string& why);
  void finish();

  Server::Impl* server_;
  SessionPtr session_;
  websocket::stream<Stream> ws_;
  AddressTicket connection_;
  beast::flat_buffer in_;
  std::vector<float> mono_;
  AudioPacer pacer_;
  AudioHeader header_;
  bool configured_ = false, joined_ = false;
};

}  // namespace dancecraft::server
