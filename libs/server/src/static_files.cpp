#include "static_files.hpp"

#include <algorithm>
#include <fstream>
#include <iterator>
#include <system_error>

namespace dancecraft::server {

namespace fs = std::filesystem;

namespace {

constexpr std::uintmax_t kMaxFileBytes = 256ull * 1024 * 1024;

bool safe_relative(std::string_view p) {
  if (p.empty()) return false;
  if (p.find('\0') != std::string_view::npos || p.find('\\') != std::string_view::npos)
    return false;
  std::size_t start = 0;
  while (start <= p.size()) {
    const std::size_t end = std::min(p.find('/', start), p.size());
    const std::string_view part = p.substr(start, end - start);
    if (part.empty() || part.front() == '.') return false;  // "..", ".git", "//"
    start = end + 1;
  }
  return true;
}

std::optional<FoundFile> find_inside(const fs::path& root, const fs::path& relative) {
  std::error_code ec;
  const fs::path base = fs::weakly_canonical(root, ec);
  if (ec) return std::nullopt;
  const fs::path file = fs::weakly_canonical(base / relative, ec);
  if (ec || !fs::is_regular_file(file, ec)) return std::nullopt;
  // Inside the folder after symlinks are resolved.
  const auto [b, f] = std::mismatch(base.begin(), base.end(), file.begin(), file.end());
  if (b != base.end()) return std::nullopt;
  const auto size = fs::file_size(file, ec);
  if (ec || size > kMaxFileBytes) return std::nullopt;
  return FoundFile{file, std::string(content_type_for(file)), size};
}

StaticFile read_found(const std::optional<FoundFile>& found) {
  StaticFile out;
  if (!found) return out;
  std::ifstream in(found->path, std::ios::binary);
  if (!in) return out;
  out.body.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  out.content_type = found->content_type;
  out.found = true;
  return out;
}

}  // namespace

std::string_view content_type_for(const fs::path& file) {
  const std::string ext = file.extension().string();
  if (ext == ".html") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".json" || ext == ".map") return "application/json";
  if (ext == ".png") return "image/png";
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".ico") return "image/x-icon";
  if (ext == ".glb" || ext == ".vrm") return "model/gltf-binary";
  if (ext == ".wasm") return "application/wasm";
  return "application/octet-stream";
}

std::optional<FoundFile> find_static(const fs::path& root, std::string_view url_path) {
  if (url_path.empty() || url_path.front() != '/') return std::nullopt;
  std::string_view rel = url_path.substr(1);
  if (rel.empty()) rel = "index.html";
  if (!safe_relative(rel)) return std::nullopt;
  return find_inside(root, fs::path(std::string(rel)));
}

StaticFile read_static(const fs::path& root, std::string_view url_path) {
  return read_found(find_static(root, url_path));
}

std::vector<std::string> list_avatars(const fs::path& dir) {
  std::vector<std::string> out;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const fs::path& p = it->path();
    const std::string ext = p.extension().string();
    if ((ext == ".vrm" || ext == ".glb") && it->is_regular_file(ec) &&
        safe_relative(p.filename().string()))
      out.push_back(p.filename().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::optional<FoundFile> find_avatar(const fs::path& dir, std::string_view name) {
  const std::vector<std::string> names = list_avatars(dir);
  if (std::find(names.begin(), names.end(), name) == names.end()) return std::nullopt;
  return find_inside(dir, fs::path(std::string(name)));
}

StaticFile read_avatar(const fs::path& dir, std::string_view name) {
  return read_found(find_avatar(dir, name));
}

}  // namespace dancecraft::server
