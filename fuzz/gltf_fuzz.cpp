// libFuzzer target for the GLB parser: bad input may only throw dancecraft::Error, and what
// it accepts must pass the skeleton's and the clips' own checks.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>

#include "dancecraft/core/error.hpp"
#include "dancecraft/motion/gltf.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::optional<dancecraft::motion::GltfRig> rig;
  try {
    rig = dancecraft::motion::parse_glb(std::as_bytes(std::span(data, size)), "fuzz.glb");
  } catch (const dancecraft::Error&) {
    return 0;
  }
  rig->skeleton.validate("fuzz.glb");
  for (const auto& a : rig->animations) a.motion.validate("fuzz.glb");
  return 0;
}
