// libFuzzer target for what the server reads from strangers: pose frames (an edge reads them
// from NATS in a gathering past one machine) and request paths for its static files. The
// first byte picks which. A path may only ever find a file inside the served folder.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <span>
#include <string_view>

#include "../libs/server/src/static_files.hpp"
#include "dancecraft/core/error.hpp"
#include "dancecraft/server/pose_frame.hpp"

namespace fs = std::filesystem;

namespace {
const fs::path& site() {
  static const fs::path root = [] {
    const fs::path dir = fs::temp_directory_path() / "dancecraft_fuzz_site";
    fs::create_directories(dir / "web" / "js");
    std::ofstream(dir / "web" / "index.html") << "index";
    std::ofstream(dir / "web" / "js" / "app.js") << "app";
    std::ofstream(dir / "secret.txt") << "secret";
    return dir;
  }();
  return root;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const auto* bytes = reinterpret_cast<const std::byte*>(data + 1);
  if (data[0] & 1) {
    const std::string_view path(reinterpret_cast<const char*>(data + 1), size - 1);
    const dancecraft::server::StaticFile f = dancecraft::server::read_static(site() / "web", path);
    if (f.found && f.body != "index" && f.body != "app") std::abort();  // escaped the folder
    return 0;
  }
  try {
    const dancecraft::server::PoseFrame f =
        dancecraft::server::decode_pose_frame(std::span(bytes, size - 1), "fuzz");
    (void)f;
  } catch (const dancecraft::Error&) {
  }
  return 0;
}
