// The listener: binds, accepts, and gives each connection to an HTTP session, plain or TLS
// (told apart by its first bytes when the server has a certificate). At capacity, or past an
// address's share, a connection is closed at once rather than queued; an accept that fails
// (out of descriptors: EMFILE) pauses accepting briefly instead of spinning on the error.
#include <boost/beast/ssl.hpp>
#include <iostream>

#include "dancecraft/core/error.hpp"
#include "guard.hpp"
#include "http_session.hpp"
#include "server_state.hpp"

namespace dancecraft::server {

namespace {

constexpr auto kAcceptPause = std::chrono::milliseconds(100);
constexpr auto kDetectTimeout = std::chrono::seconds(10);

// Reads the first bytes of a connection to tell TLS from plain HTTP.
class DetectSession : public std::enable_shared_from_this<DetectSession> {
 public:
  DetectSession(Server::Impl* server, tcp::socket socket, Peer peer, AddressTicket connection)
      : server_(server),
        stream_(std::move(socket)),
        peer_(std::move(peer)),
        connection_(std::move(connection)) {}

  void run() {
    stream_.expires_after(kDetectTimeout);
    beast::async_detect_ssl(
        stream_, buffer_, [self = shared_from_this()](beast::error_code ec, bool tls) {
          if (ec) return;
          guarded(
              self->server_, "tls detect", [&] { tls ? self->handshake() : self->plain(); }, [] {});
        });
  }

 private:
  void plain() {
    std::make_shared<HttpSession<beast::tcp_stream>>(
        server_, std::move(stream_), std::move(buffer_), std::move(peer_), std::move(connection_))
        ->read();
  }
  void handshake() {
    auto tls =
        std::make_shared<beast::ssl_stream<beast::tcp_stream>>(std::move(stream_), *server_->tls);
    beast::get_lowest_layer(*tls).expires_after(kDetectTimeout);
    tls->async_handshake(asio::ssl::stream_base::server, buffer_.data(),
                         [self = shared_from_this(), tls](beast::error_code ec, std::size_t used) {
                           if (ec) {
                             self->server_->refuse(
                                 Refusal::kMalformedRequest,
                                 self->peer_.address + ": TLS handshake: " + ec.message());
                             return;
                           }
                           self->buffer_.consume(used);
                           std::make_shared<HttpSession<beast::ssl_stream<beast::tcp_stream>>>(
                               self->server_, std::move(*tls), std::move(self->buffer_),
                               std::move(self->peer_), std::move(self->connection_))
                               ->read();
                         });
  }

  Server::Impl* server_;
  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
  Peer peer_;
  AddressTicket connection_;
};

}  // namespace

// Checks the options and binds; throws Error naming the address if it cannot listen.
void Server::Impl::listen() {
  if (!(options.fps > 0 && options.fps <= 240)) fail("server", "fps must be in (0, 240]");
  if (!(options.audio_speed >= 1.0 && options.audio_speed <= 100))
    fail("server", "audio_speed must be in [1, 100]");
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

void Server::Impl::accept() {
  acceptor.async_accept([self = this](beast::error_code ec, tcp::socket socket) {
    if (!self->running) return;
    if (ec) {
      // Out of descriptors (or another transient failure): pause, so the loop does not spin
      // on the same error while connections that end give descriptors back.
      ++self->accept_errors;
      self->refuse(Refusal::kServerFull, "accept: " + ec.message());
      self->accept_pause.expires_after(kAcceptPause);
      self->accept_pause.async_wait([self](beast::error_code) {
        if (self->running) self->accept();
      });
      return;
    }
    guarded(
        self, "accept", [&] { self->on_connection(std::move(socket)); }, [] {});
    self->accept();
  });
}

void Server::Impl::on_connection(tcp::socket socket) {
  beast::error_code ec;
  const tcp::endpoint remote = socket.remote_endpoint(ec);
  if (ec) return;
  asio::ip::address a = remote.address();
  if (a.is_v6() && a.to_v6().is_v4_mapped())
    a = asio::ip::make_address_v4(asio::ip::v4_mapped, a.to_v6());
  Peer peer{a.to_string(), fetch_client_key(a.to_string()), a.is_loopback()};
  if (connections >= connection_cap) {
    refuse(Refusal::kServerFull,
           peer.address + ": at " + std::to_string(connection_cap) + " connections");
    socket.close(ec);  // at capacity: refuse rather than queue
    return;
  }
  if (!addresses.take(peer.key, Hold::kConnection)) {
    refuse(
        Refusal::kAddressBusy,
        peer.address + ": holds " + std::to_string(addresses.caps().connections) + " connections");
    socket.close(ec);
    return;
  }
  AddressTicket ticket(&addresses, peer.key, Hold::kConnection);
  socket.set_option(tcp::no_delay(true), ec);
  if (tls) {
    std::make_shared<DetectSession>(this, std::move(socket), std::move(peer), std::move(ticket))
        ->run();
  } else {
    std::make_shared<HttpSession<beast::tcp_stream>>(this, beast::tcp_stream(std::move(socket)),
                                                     beast::flat_buffer{}, std::move(peer),
                                                     std::move(ticket))
        ->read();
  }
}

// A handler that throws past its guard unwinds out of run(); the loop counts it and runs on.
void Server::Impl::run_network() {
  for (;;) {
    try {
      ioc.run();
      return;
    } catch (const std::exception& e) {
      ++handler_failures;
      refuse(Refusal::kInternal, std::string("network loop: ") + e.what());
    } catch (...) {
      ++handler_failures;
      refuse(Refusal::kInternal, "network loop: unknown exception");
    }
  }
}

void Server::Impl::refuse(Refusal reason, std::string_view detail, bool message) {
  if (message)
    ++bad_messages;
  else
    ++bad_requests;
  refusals.refuse(reason, detail);
}

}  // namespace dancecraft::server
