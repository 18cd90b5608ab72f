#pragma once
// Every completion handler of network input runs its body through guarded(): an exception
// (a bug, a bad_alloc, a library throwing on odd input) becomes the end of that one
// connection, counted and logged, instead of unwinding through the I/O loop. The loop itself
// catches what still escapes (Server::Impl::run_network). Private to the server.
#include <exception>
#include <string_view>

#include "server_state.hpp"

namespace dancecraft::server {

template <class Body, class OnFailure>
void guarded(Server::Impl* server, std::string_view where, Body&& body,
             OnFailure&& on_failure) noexcept {
  try {
    body();
    return;
  } catch (const std::exception& e) {
    ++server->handler_failures;
    server->refuse(Refusal::kInternal, std::string(where) + ": " + e.what());
  } catch (...) {
    ++server->handler_failures;
    server->refuse(Refusal::kInternal, std::string(where) + ": unknown exception");
  }
  try {
    on_failure();
  } catch (...) {
  }
}

}  // namespace dancecraft::server
