#pragma once
// The GLB container (glTF 2.0 binary): a 12-byte header, a JSON chunk, an optional BIN chunk.
// Private to the motion library: the importer checks every length here before tinygltf sees
// the bytes, and the exporter writes its files through write_glb.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace dancecraft::motion::glb {

using Bytes = std::span<const unsigned char>;

inline constexpr std::uint32_t kMagic = 0x46546C67u;      // "glTF"
inline constexpr std::uint32_t kJsonChunk = 0x4E4F534Au;  // "JSON"
inline constexpr std::uint32_t kBinChunk = 0x004E4942u;   // "BIN\0"
inline constexpr std::size_t kHeaders = 20;               // file header + first chunk header

std::uint32_t u32_at(Bytes b, std::size_t at);
bool has_magic(Bytes b);

struct Layout {
  std::size_t length = 0;  // bytes the header claims (the rest of the input is ignored)
  std::string_view json;
  std::size_t after_json = 0;  // offset of the chunk after the JSON chunk
  Bytes bin;                   // the BIN chunk's bytes when it follows the JSON; else empty
};

// Checks every length in the container; throws Error naming `source` on damage.
Layout check(Bytes b, std::string_view source);
// A new GLB with `json` as its JSON chunk and the original chunks after it.
std::vector<unsigned char> with_json_chunk(Bytes b, const Layout& g, std::string json,
                                           std::string_view source);
// A GLB of `json` and, when `bin` is not empty, a BIN chunk (both padded to 4 bytes as the
// spec asks: the JSON with spaces, the BIN with zeros).
std::vector<unsigned char> write(std::string json, Bytes bin, std::string_view source);

}  // namespace dancecraft::motion::glb
