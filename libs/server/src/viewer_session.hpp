#pragma once
// A viewer: a JSON hello, then every pose frame of its session as a binary message. A viewer
// that falls behind by a full queue loses its oldest frames (counted); one that answers no
// ping closes. Viewers say nothing the server needs: reading keeps pings and the close
// handshake working, and anything over the message limit ends the connection. Private to the
// server; instantiated for plain TCP and TLS streams in viewer_session.cpp.
#include <boost/beast/websocket.hpp>
#include <deque>
#include <memory>
#include <optional>
#include <string>

#include "address_book.hpp"
#include "server_state.hpp"

namespace dancecraft::server {

namespace websocket = beast::websocket;

// The hello a viewer gets first: the skeleton and format the frames are in.
std::string viewer_hello(const Server::Impl& server, const SessionState& session);

template <class Stream>
class ViewerSession final : public ViewerLink,
                            public std::enable_shared_from_this<ViewerSession<Stream>> {
 public:
  ViewerSession(Server::Impl* server, SessionPtr session, websocket::stream<Stream> ws,
                std::optional<std::uint32_t> since, AddressTicket connection)
      : server_(server),
        session_(std::move(session)),
        ws_(std::move(ws)),
        since_(since),
        connection_(std::move(connection)) {
    ++server_->connections;
  }
  ~ViewerSession() override { --server_->connections; }

  void start(http::request<http::string_body> request);
  void send(const Frame& frame) override;
  void close() override;

 private:
  void write_next();
  void replay();
  void read();

  Server::Impl* server_;
  SessionPtr session_;
  websocket::stream<Stream> ws_;
  beast::flat_buffer in_;
  std::deque<Frame> queue_;
  std::shared_ptr<std::string> text_;
  std::optional<std::uint32_t> since_;
  AddressTicket connection_;   // this address's share, held while the socket is open
  std::size_t replaying_ = 0;  // replayed frames still queued (they are at the front)
  bool writing_ = false, closed_ = false;
};

}  // namespace dancecraft::server
