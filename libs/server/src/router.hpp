#pragma once
// What a request asks for, decided apart from the stream it came on: an answer now (text or a
// file to stream), a socket to upgrade to, or work to do off the network thread (an avatar
// fetch, the BVH export). Every check of who asks (Host, Origin, the operator's rights, the
// per-address budgets) happens here, before anything is made. Private to the server.
#include <boost/beast/http.hpp>
#include <functional>
#include <optional>
#include <variant>

#include "address_book.hpp"
#include "server_state.hpp"

namespace dancecraft::server {

using Request = http::request<http::string_body>;
using TextResponse = http::response<http::string_body>;
using FileResponse = http::response<http::file_body>;
using EmptyResponse = http::response<http::empty_body>;  // HEAD of a file: headers only

enum class SocketKind : std::uint8_t { kViewer, kAudio };
struct Upgrade {
  SocketKind kind;
  SessionPtr session;
  std::optional<std::uint32_t> since;  // viewer: ?since=SEQ
};
// Blocking work; `own_thread` for work that may wait on the network (fetches), else the pool.
struct Deferred {
  std::function<TextResponse()> work;
  bool own_thread = false;
  AddressTicket slot;  // the per-address fetch slot, held until the work is done
};
using Reply = std::variant<TextResponse, FileResponse, EmptyResponse, Upgrade, Deferred>;

Reply route(Server::Impl& server, const Request& request, const Peer& peer);

// A plain-text answer (also used for refusals).
TextResponse text_response(http::status status, unsigned version, std::string body,
                           bool keep_alive = false);

}  // namespace dancecraft::server
