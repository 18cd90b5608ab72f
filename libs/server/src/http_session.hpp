#pragma once
// One HTTP connection: reads requests (bounded in size, and in time: a whole request within
// kRequestTimeout), asks route() what to do, and writes the answer, streaming files chunk by
// chunk with a deadline per chunk (a slow phone may take its time over a 30 MB avatar; a
// reader that stops is cut off). Upgrades hand the stream to a viewer or audio session.
// Private to the server; instantiated for plain TCP and TLS streams in http_session.cpp.
#include <boost/beast/http.hpp>
#include <memory>
#include <optional>

#include "address_book.hpp"
#include "router.hpp"
#include "server_state.hpp"

namespace dancecraft::server {

template <class Stream>
class HttpSession final : public std::enable_shared_from_this<HttpSession<Stream>> {
 public:
  HttpSession(Server::Impl* server, Stream stream, beast::flat_buffer buffer, Peer peer,
              AddressTicket connection)
      : server_(server),
        stream_(std::move(stream)),
        buffer_(std::move(buffer)),
        peer_(std::move(peer)),
        connection_(std::move(connection)) {
    ++server_->connections;
  }
  ~HttpSession() { --server_->connections; }

  void read();

 private:
  void handle(Request req);
  void upgrade(Request req, Upgrade u);
  void defer(Deferred d);
  template <class Response>
  void write(Response r);
  template <class Serializer>
  void write_some(std::shared_ptr<Serializer> sr, std::shared_ptr<void> keep);
  void finish_write(bool keep_alive);
  void shutdown();

  Server::Impl* server_;
  Stream stream_;
  beast::flat_buffer buffer_;
  Peer peer_;
  AddressTicket connection_;  // this address's share of connections
  AddressTicket pending_;     // while a request is being read
  std::optional<http::request_parser<http::string_body>> parser_;
};

}  // namespace dancecraft::server
