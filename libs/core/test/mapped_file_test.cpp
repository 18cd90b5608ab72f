#include "dancecraft/core/mapped_file.hpp"

#include <gtest/gtest.h>

#include <fstream>

#include "dancecraft/core/error.hpp"

namespace dancecraft::core {
namespace {

TEST(MappedFile, MapsWholeFile) {
  const auto p = std::filesystem::temp_directory_path() / "dancecraft_mapped.bin";
  const std::string text(100000, 'q');
  std::ofstream(p, std::ios::binary) << text << "end";
  const MappedFile m(p);
  EXPECT_EQ(m.bytes().size(), text.size() + 3);
  EXPECT_EQ(m.bytes().substr(text.size()), "end");
}

TEST(MappedFile, EmptyFileIsEmpty) {
  const auto p = std::filesystem::temp_directory_path() / "dancecraft_mapped_empty.bin";
  std::ofstream(p, std::ios::binary | std::ios::trunc).flush();
  EXPECT_TRUE(MappedFile(p).bytes().empty());
}

TEST(MappedFile, MissingOrFolderNamesThePath) {
  try {
    MappedFile m("/nonexistent/lib.dclib");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/lib.dclib"), std::string::npos);
  }
  EXPECT_THROW(MappedFile(std::filesystem::temp_directory_path()), Error);
}

}  // namespace
}  // namespace dancecraft::core
