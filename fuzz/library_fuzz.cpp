// libFuzzer target for the library file reader. The CRC would reject nearly every mutation
// before the structure is read, so the fuzzer's input is the body and the CRC is appended
// here: the parser's structural checks are what gets exercised.
#include <zlib.h>

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>

#include "dancecraft/core/error.hpp"
#include "dancecraft/motion/library.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string bytes(reinterpret_cast<const char*>(data), size);
  const auto crc = static_cast<std::uint32_t>(crc32(0L, data, static_cast<uInt>(size)));
  bytes.append(reinterpret_cast<const char*>(&crc), 4);
  try {
    const auto lib = dancecraft::motion::parse_library(bytes, "fuzz.dclib");
    for (const auto& c : lib.clips) c.motion.validate("fuzz.dclib");
  } catch (const dancecraft::Error&) {
  }
  return 0;
}
