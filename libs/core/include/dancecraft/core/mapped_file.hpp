#pragma once
// A read-only memory map of a whole file. Loading a large binary file (the dance library)
// through a map skips the copy into a buffer and the page faults of filling it.
#include <cstddef>
#include <filesystem>
#include <string_view>

namespace dancecraft::core {

class MappedFile {
 public:
  // Throws Error naming the path if it cannot be opened or mapped.
  explicit MappedFile(const std::filesystem::path& path);
  ~MappedFile();
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;

  std::string_view bytes() const { return {data_, size_}; }

 private:
  const char* data_ = nullptr;
  std::size_t size_ = 0;
};

}  // namespace dancecraft::core
