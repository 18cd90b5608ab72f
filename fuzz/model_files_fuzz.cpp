// libFuzzer target for the JSON weight files this project trains and ships: the music-type
// head (models/music_type_head.json) and the tempo-octave corrector (models/tempo_octave.json).
// A damaged file in models/ or one named with --head must give an Error naming it, never a
// crash; the first input byte picks the loader.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "dancecraft/analysis/music_type.hpp"
#include "dancecraft/analysis/tempo_octave.hpp"
#include "dancecraft/core/error.hpp"

namespace {

// The loaders read files: one per process, rewritten for every input.
const std::filesystem::path& scratch() {
  static const std::filesystem::path p =
      std::filesystem::temp_directory_path() /
      ("dancecraft-model-fuzz-" + std::to_string(getpid()) + ".json");
  return p;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  {
    std::ofstream out(scratch(), std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data + 1), static_cast<std::streamsize>(size - 1));
  }
  try {
    if (data[0] % 2 == 0) {
      const auto head = dancecraft::analysis::load_music_type_head(scratch());
      (void)head;
    } else {
      const auto octave = dancecraft::analysis::load_tempo_octave(scratch());
      (void)octave;
    }
  } catch (const dancecraft::Error&) {
  }
  return 0;
}
