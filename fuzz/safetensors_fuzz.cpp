// libFuzzer target for the safetensors reader that loads every weight file: the pretrained
// YAMNet and BeatNet weights and the project's own transition network. Each tensor the
// header declares is also read out, so a header whose offsets lie is caught here too.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "dancecraft/core/error.hpp"
#include "dancecraft/core/safetensors.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const dancecraft::core::SafeTensors st(
        std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.safetensors");
    for (const std::string& name : st.names()) {
      const dancecraft::core::TensorView& t = st.at(name);
      if (t.dtype == dancecraft::core::DType::kI32) {
        (void)st.ints(name);
      } else {
        (void)st.floats(name);
      }
    }
  } catch (const dancecraft::Error&) {
  }
  return 0;
}
