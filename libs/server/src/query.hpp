#pragma once
// The parts of a request target the server reads. Private to the server (and its fuzzers).
#include <string>
#include <string_view>

namespace dancecraft::server {

// Letters, digits, '-' and '_', 1..40 characters: safe in URLs, logs and JSON.
bool valid_session_name(std::string_view n);
// The value of `key` in a query string, percent-decoded ("" if absent or malformed).
std::string query_value(std::string_view target, std::string_view key);

}  // namespace dancecraft::server
