// libFuzzer target for the BVH parser. The parser's contract (core/error.hpp) is that bad
// input only ever throws dancecraft::Error, so that is the one exception caught here: any
// other exception escapes and libFuzzer reports it, as it does crashes and sanitizer errors.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>

#include "dancecraft/core/error.hpp"
#include "dancecraft/motion/bvh.hpp"

namespace {

std::optional<dancecraft::motion::BvhClip> parse(std::string_view text) {
  try {
    return dancecraft::motion::parse_bvh(text, "fuzz.bvh");
  } catch (const dancecraft::Error&) {
    return std::nullopt;  // rejected input: the expected outcome for most mutations
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const auto clip = parse(text);
  if (!clip) return 0;
  // What the parser accepts must pass the types' own checks. These run outside the try on
  // purpose: an Error from them means parse_bvh let something bad through, and escaping
  // makes libFuzzer stop and save the input.
  clip->skeleton.validate("fuzz.bvh");
  clip->motion.validate("fuzz.bvh");
  return 0;
}
