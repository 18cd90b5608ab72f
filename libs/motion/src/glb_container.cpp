#include "glb_container.hpp"

#include <cstring>
#include <limits>

#include "dancecraft/core/error.hpp"

namespace dancecraft::motion::glb {

std::uint32_t u32_at(Bytes b, std::size_t at) {
  std::uint32_t v = 0;
  std::memcpy(&v, b.data() + at, 4);
  return v;
}

bool has_magic(Bytes b) { return b.size() >= 4 && u32_at(b, 0) == kMagic; }

// tinygltf 2.7 lets a BIN chunk claim 8 bytes more than the file holds (it forgets the chunk
// header when it compares), and reports most damage only as "Invalid glTF binary.", so every
// length is checked here first.
Layout check(Bytes b, std::string_view source) {
  if (b.size() < kHeaders)
    fail(source,
         "truncated GLB: " + std::to_string(b.size()) + " bytes, its headers alone need 20");
  if (u32_at(b, 0) != kMagic) fail(source, "not a GLB file (it does not start with 'glTF')");
  if (const auto version = u32_at(b, 4); version != 2)
    fail(source, "GLB version " + std::to_string(version) + ", only version 2 is supported");
  Layout g;
  g.length = u32_at(b, 8);
  if (g.length > b.size())
    fail(source, "truncated GLB: its header says " + std::to_string(g.length) +
                     " bytes, the input has " + std::to_string(b.size()));
  if (g.length < kHeaders)
    fail(source, "GLB length " + std::to_string(g.length) + " is shorter than its headers");
  if (u32_at(b, 16) != kJsonChunk) fail(source, "the first GLB chunk is not JSON");
  const std::size_t json_length = u32_at(b, 12);
  if (json_length == 0 || json_length > g.length - kHeaders)
    fail(source, "JSON chunk length " + std::to_string(json_length) +
                     " does not fit in the GLB's " + std::to_string(g.length) + " bytes");
  g.json = {reinterpret_cast<const char*>(b.data() + kHeaders), json_length};
  g.after_json = kHeaders + json_length;
  const std::size_t rest = g.length - g.after_json;
  if (rest > 0 && rest < 8)
    fail(source, std::to_string(rest) + " stray bytes after the JSON chunk");
  if (rest >= 8 && u32_at(b, g.after_json) > rest - 8)
    fail(source, "chunk length " + std::to_string(u32_at(b, g.after_json)) +
                     " after the JSON chunk runs past the end of the GLB (" +
                     std::to_string(rest - 8) + " bytes left)");
  if (rest >= 8 && u32_at(b, g.after_json + 4) == kBinChunk)
    g.bin = b.subspan(g.after_json + 8, u32_at(b, g.after_json));
  return g;
}

namespace {

void put_u32(std::vector<unsigned char>& out, std::size_t at, std::size_t v) {
  const auto u = static_cast<std::uint32_t>(v);
  std::memcpy(out.data() + at, &u, 4);
}

std::vector<unsigned char> assemble(std::string json, Bytes tail, std::size_t tail_padded,
                                    bool bin_header, std::string_view source) {
  json.resize((json.size() + 3) / 4 * 4, ' ');  // chunks end on 4-byte boundaries
  const std::size_t total = kHeaders + json.size() + (bin_header ? 8 : 0) + tail_padded;
  if (total > std::numeric_limits<std::uint32_t>::max()) fail(source, "GLB larger than 4 GiB");
  std::vector<unsigned char> out(total, 0);
  put_u32(out, 0, kMagic);
  put_u32(out, 4, 2);
  put_u32(out, 8, total);
  put_u32(out, 12, json.size());
  put_u32(out, 16, kJsonChunk);
  std::memcpy(out.data() + kHeaders, json.data(), json.size());
  std::size_t at = kHeaders + json.size();
  if (bin_header) {
    put_u32(out, at, tail_padded);
    put_u32(out, at + 4, kBinChunk);
    at += 8;
  }
  if (!tail.empty()) std::memcpy(out.data() + at, tail.data(), tail.size());
  return out;
}

}  // namespace

std::vector<unsigned char> with_json_chunk(Bytes b, const Layout& g, std::string json,
                                           std::string_view source) {
  const Bytes tail = b.subspan(g.after_json, g.length - g.after_json);
  return assemble(std::move(json), tail, tail.size(), false, source);
}

std::vector<unsigned char> write(std::string json, Bytes bin, std::string_view source) {
  return assemble(std::move(json), bin, (bin.size() + 3) / 4 * 4, !bin.empty(), source);
}

}  // namespace dancecraft::motion::glb
