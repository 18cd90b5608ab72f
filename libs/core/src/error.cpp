#include "dancecraft/core/error.hpp"

namespace dancecraft {

void fail(std::string_view source, std::size_t line, std::string_view message) {
  std::string text(source);
  if (line > 0) text += ":" + std::to_string(line);
  text += ": ";
  text += message;
  throw Error(text);
}

}  // namespace dancecraft
