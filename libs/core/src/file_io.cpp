#include "dancecraft/core/file_io.hpp"

#include <zlib.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <fstream>
#include <memory>

#include "dancecraft/core/error.hpp"

namespace dancecraft::core {

std::string read_file(const std::filesystem::path& path, std::size_t max_bytes) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) fail(path.string(), "not a readable file");
  // gzread reads plain files transparently, so one path serves both.
  gzFile file = gzopen(path.c_str(), "rb");
  if (file == nullptr) fail(path.string(), "cannot open");
  std::unique_ptr<gzFile_s, int (*)(gzFile)> guard(file, gzclose);
  gzbuffer(file, 1 << 17);
  std::string out;
  std::vector<char> chunk(1 << 17);
  for (;;) {
    const int n = gzread(file, chunk.data(), static_cast<unsigned>(chunk.size()));
    if (n < 0) {
      int errnum = 0;
      const char* msg = gzerror(file, &errnum);
      fail(path.string(), std::string("read error: ") + (msg ? msg : "unknown"));
    }
    if (n == 0) break;
    if (out.size() + static_cast<std::size_t>(n) > max_bytes)
      fail(path.string(), "larger than " + std::to_string(max_bytes) + " bytes");
    out.append(chunk.data(), static_cast<std::size_t>(n));
  }
  // A truncated gzip stream ends without error from gzread but flags it here.
  int errnum = 0;
  gzerror(file, &errnum);
  if (errnum != Z_OK) fail(path.string(), "corrupt or truncated gzip stream");
  if (!gzeof(file)) fail(path.string(), "read stopped before the end");
  return out;
}

void write_file_atomic(const std::filesystem::path& path, std::span<const std::byte> bytes) {
  const auto tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) fail(tmp, "cannot open for writing");
    out.write(reinterpret_cast<const char*>(bytes.data()),
              static_cast<std::streamsize>(bytes.size()));
    out.flush();
    if (!out) {
      std::remove(tmp.c_str());
      fail(tmp, "write failed");
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::remove(tmp.c_str());
    fail(path.string(), "cannot replace: " + ec.message());
  }
}

std::string logical_extension(const std::filesystem::path& path) {
  std::filesystem::path p = path;
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext == ".gz") return logical_extension(p.replace_extension());
  return ext;
}

std::string logical_stem(const std::filesystem::path& path) {
  std::filesystem::path p = path.filename();
  if (p.extension() == ".gz") p.replace_extension();
  return p.stem().string();
}

}  // namespace dancecraft::core
