#include "http_session.hpp"

#include <boost/beast/ssl.hpp>
#include <boost/beast/websocket.hpp>
#include <boost/beast/websocket/ssl.hpp>
#include <thread>

#include "audio_session.hpp"
#include "guard.hpp"
#include "viewer_session.hpp"

namespace dancecraft::server {

template <class Stream>
void HttpSession<Stream>::read() {
  if (!pending_) {
    if (!server_->addresses.take(peer_.key, Hold::kPending)) {
      server_->refuse(Refusal::kAddressBusy,
                      peer_.address + ": too many requests being read at once");
      return shutdown();
    }
    pending_ = AddressTicket(&server_->addresses, peer_.key, Hold::kPending);
  }
  parser_.emplace();
  parser_->header_limit(kHeaderLimit);
  parser_->body_limit(kBodyLimit);
  beast::get_lowest_layer(stream_).expires_after(kRequestTimeout);
  http::async_read(stream_, buffer_, *parser_,
                   [self = this->shared_from_this()](beast::error_code ec, std::size_t) {
                     self->pending_.reset();
                     if (ec == http::error::end_of_stream || ec == asio::error::operation_aborted ||
                         ec == asio::error::eof || ec == beast::error::timeout ||
                         ec == asio::error::connection_reset) {
                       return self->shutdown();
                     }
                     if (ec) {
                       // Malformed or oversized: one 400 and the connection ends.
                       self->server_->refuse(Refusal::kMalformedRequest,
                                             self->peer_.address + ": " + ec.message());
                       return self->write(text_response(http::status::bad_request, 11,
                                                        "bad request: " + ec.message()));
                     }
                     self->handle(self->parser_->release());
                   });
}

template <class Stream>
void HttpSession<Stream>::handle(Request req) {
  std::optional<Reply> reply;
  guarded(
      server_, "http request", [&] { reply = route(*server_, req, peer_); },
      [&] {
        reply = text_response(http::status::internal_server_error, req.version(), "internal error");
      });
  std::visit(
      [&](auto&& r) {
        using T = std::decay_t<decltype(r)>;
        if constexpr (std::is_same_v<T, Upgrade>)
          upgrade(std::move(req), std::move(r));
        else if constexpr (std::is_same_v<T, Deferred>)
          defer(std::move(r));
        else
          write(std::move(r));
      },
      std::move(*reply));
}

template <class Stream>
void HttpSession<Stream>::upgrade(Request req, Upgrade u) {
  beast::get_lowest_layer(stream_).expires_never();
  websocket::stream<Stream> ws(std::move(stream_));
  if (u.kind == SocketKind::kViewer) {
    std::make_shared<ViewerSession<Stream>>(server_, std::move(u.session), std::move(ws), u.since,
                                            std::move(connection_))
        ->start(std::move(req));
  } else {
    std::make_shared<AudioSession<Stream>>(server_, std::move(u.session), std::move(ws),
                                           std::move(connection_))
        ->start(std::move(req));
  }
}

// The work runs elsewhere; its answer is written back on the network thread. The session
// moves into that handler, so nothing of it is left on the worker, and a fetch's count drops
// last: stop() waits for it before the io_context goes.
template <class Stream>
void HttpSession<Stream>::defer(Deferred d) {
  Server::Impl* server = server_;
  auto run = [self = this->shared_from_this(), server, d = std::move(d)]() mutable {
    TextResponse r = text_response(http::status::internal_server_error, 11, "internal error");
    guarded(
        server, "deferred request", [&] { r = d.work(); }, [] {});
    d.slot.reset();
    asio::post(server->ioc,
               [self = std::move(self), r = std::move(r)]() mutable { self->write(std::move(r)); });
  };
  if (d.own_thread) {
    ++server->fetching;
    std::thread([run = std::move(run), server]() mutable {
      run();
      --server->fetching;
    }).detach();
  } else {
    asio::post(*server->blocking, std::move(run));
  }
}

template <class Stream>
template <class Response>
void HttpSession<Stream>::write(Response r) {
  auto res = std::make_shared<Response>(std::move(r));
  using Body = typename Response::body_type;
  auto sr = std::make_shared<http::serializer<false, Body>>(*res);
  write_some(std::move(sr), std::move(res));
}

// One chunk at a time, each with its own deadline.
template <class Stream>
template <class Serializer>
void HttpSession<Stream>::write_some(std::shared_ptr<Serializer> sr, std::shared_ptr<void> keep) {
  beast::get_lowest_layer(stream_).expires_after(kWriteTimeout);
  http::async_write_some(
      stream_, *sr, [self = this->shared_from_this(), sr, keep](beast::error_code ec, std::size_t) {
        if (ec) return self->shutdown();
        if (!sr->is_done()) return self->write_some(sr, keep);
        self->finish_write(sr->get().keep_alive());
      });
}

template <class Stream>
void HttpSession<Stream>::finish_write(bool keep_alive) {
  if (!keep_alive) return shutdown();
  read();
}

template <class Stream>
void HttpSession<Stream>::shutdown() {
  beast::error_code ignored;
  beast::get_lowest_layer(stream_).socket().shutdown(tcp::socket::shutdown_send, ignored);
}

template class HttpSession<beast::tcp_stream>;
template class HttpSession<beast::ssl_stream<beast::tcp_stream>>;

}  // namespace dancecraft::server
