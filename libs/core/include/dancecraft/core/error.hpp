#pragma once
// Errors at the boundaries: every failure to read an input names the input, and the line
// where the format has lines. Callers catch dancecraft::Error; nothing else is thrown on
// bad input.
#include <cstddef>
#include <stdexcept>
#include <string>
#include <string_view>

namespace dancecraft {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

// "path: message" or "path:line: message" (line is 1-based; 0 means none).
[[noreturn]] void fail(std::string_view source, std::size_t line, std::string_view message);
[[noreturn]] inline void fail(std::string_view source, std::string_view message) {
  fail(source, 0, message);
}

}  // namespace dancecraft
