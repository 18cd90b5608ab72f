#include "dancecraft/core/file_io.hpp"

#include <gtest/gtest.h>
#include <zlib.h>

#include <fstream>

#include "dancecraft/core/error.hpp"

namespace dancecraft::core {
namespace {

std::filesystem::path temp_path(const std::string& name) {
  return std::filesystem::temp_directory_path() / ("dancecraft_core_" + name);
}

void write_gzip(const std::filesystem::path& p, const std::string& text) {
  gzFile f = gzopen(p.c_str(), "wb9");
  ASSERT_NE(f, nullptr);
  gzwrite(f, text.data(), static_cast<unsigned>(text.size()));
  gzclose(f);
}

TEST(FileIo, ReadsPlainAndGzipAlike) {
  const std::string text = "HIERARCHY\nROOT hip\n" + std::string(100000, 'x');
  const auto plain = temp_path("plain.txt");
  std::ofstream(plain, std::ios::binary) << text;
  const auto gz = temp_path("packed.txt.gz");
  write_gzip(gz, text);
  EXPECT_EQ(read_file(plain), text);
  EXPECT_EQ(read_file(gz), text);
}

TEST(FileIo, TruncatedGzipIsAnErrorNamingTheFile) {
  const auto gz = temp_path("trunc.bvh.gz");
  write_gzip(gz, std::string(200000, 'a') + "tail");
  std::string bytes;
  {
    std::ifstream in(gz, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  std::ofstream(gz, std::ios::binary | std::ios::trunc) << bytes.substr(0, bytes.size() / 2);
  try {
    read_file(gz);
    FAIL() << "truncated gzip was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("trunc.bvh.gz"), std::string::npos) << e.what();
  }
}

TEST(FileIo, SizeLimitStopsBombs) {
  const auto gz = temp_path("bomb.gz");
  write_gzip(gz, std::string(1 << 20, '\0'));
  EXPECT_THROW(read_file(gz, 1000), Error);
}

TEST(FileIo, MissingFileNamesIt) {
  try {
    read_file("/nonexistent/dir/x.bvh");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/dir/x.bvh"), std::string::npos);
  }
}

TEST(FileIo, AtomicWriteReplacesWholeFile) {
  const auto p = temp_path("atomic.bin");
  const std::string a(1000, 'a');
  write_file_atomic(p, std::as_bytes(std::span(a)));
  const std::string b = "short";
  write_file_atomic(p, std::as_bytes(std::span(b)));
  EXPECT_EQ(read_file(p), b);
  EXPECT_FALSE(std::filesystem::exists(p.string() + ".tmp"));
}

TEST(FileIo, LogicalNamesIgnoreGz) {
  EXPECT_EQ(logical_extension("a/b/60_01_scaled.BVH.gz"), ".bvh");
  EXPECT_EQ(logical_stem("a/b/60_01_scaled.bvh.gz"), "60_01_scaled");
  EXPECT_EQ(logical_extension("x.glb"), ".glb");
  EXPECT_EQ(logical_stem("x.glb"), "x");
}

}  // namespace
}  // namespace dancecraft::core
