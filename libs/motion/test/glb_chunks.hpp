#pragma once
// A GLB's JSON chunk read and replaced in the tests, to make hostile or altered avatars from
// the shared ones (the BIN chunk kept as it is).
#include <cstdint>
#include <cstring>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <vector>

namespace dancecraft::motion::test {

inline nlohmann::json glb_json(std::span<const std::byte> glb) {
  std::uint32_t length = 0;
  std::memcpy(&length, glb.data() + 12, 4);
  const char* p = reinterpret_cast<const char*>(glb.data() + 20);
  return nlohmann::json::parse(p, p + length);
}

// `glb` with its JSON chunk replaced by `doc`.
inline std::vector<std::byte> with_json(std::span<const std::byte> glb, const nlohmann::json& doc) {
  std::string text = doc.dump();
  text.resize((text.size() + 3) / 4 * 4, ' ');
  std::uint32_t old_length = 0;
  std::memcpy(&old_length, glb.data() + 12, 4);
  std::vector<std::byte> out(20 + text.size());
  std::memcpy(out.data(), glb.data(), 20);
  std::memcpy(out.data() + 20, text.data(), text.size());
  out.insert(out.end(), glb.begin() + 20 + old_length, glb.end());
  const auto total = static_cast<std::uint32_t>(out.size()),
             json_length = static_cast<std::uint32_t>(text.size());
  std::memcpy(out.data() + 8, &total, 4);
  std::memcpy(out.data() + 12, &json_length, 4);
  return out;
}

}  // namespace dancecraft::motion::test
