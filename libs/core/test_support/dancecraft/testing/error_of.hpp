#pragma once
// Test helper shared by every stage's tests: the message of the dancecraft::Error that `f`
// throws, or "" if it throws none, so a test can assert what an error says (which input,
// which line), not only that one was thrown.
#include <string>

#include "dancecraft/core/error.hpp"

namespace dancecraft::testing_support {

template <typename F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace dancecraft::testing_support
