#pragma once
// Files the server hands out: the built web client and the avatars. Private to the server.
// A request path never reaches outside its folder: no "..", no hidden names, no backslashes
// or NULs, and the resolved file must lie inside the folder (symlinks included).
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace dancecraft::server {

struct StaticFile {
  bool found = false;
  std::string content_type;
  std::string body;
};

// A file to stream: the server never reads a whole file on its network thread.
struct FoundFile {
  std::filesystem::path path;  // resolved, inside the folder
  std::string content_type;
  std::uintmax_t size = 0;
};

// The MIME type for a file name's extension (application/octet-stream when unknown).
std::string_view content_type_for(const std::filesystem::path& file);
// `url_path` as requested ("/" is index.html). Not found for anything unsafe or missing.
std::optional<FoundFile> find_static(const std::filesystem::path& root, std::string_view url_path);
// One of list_avatars(dir) by name; anything else is not found.
std::optional<FoundFile> find_avatar(const std::filesystem::path& dir, std::string_view name);
// find_static / find_avatar, read whole (tests and the fuzzer).
StaticFile read_static(const std::filesystem::path& root, std::string_view url_path);
// File names of the *.vrm and *.glb files directly in `dir`, sorted.
std::vector<std::string> list_avatars(const std::filesystem::path& dir);
// One of list_avatars(dir) by name; anything else is not found.
StaticFile read_avatar(const std::filesystem::path& dir, std::string_view name);

}  // namespace dancecraft::server
