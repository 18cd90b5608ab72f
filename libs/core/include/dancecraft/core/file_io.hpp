#pragma once
// Whole-file reads and atomic writes. Reads open gzip files (name.bvh.gz) and plain files
// alike, so callers never care how shared/ stores a file.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

namespace dancecraft::core {

// Upper bound on what one read may inflate to; guards against gzip bombs.
inline constexpr std::size_t kMaxFileBytes = std::size_t{1} << 30;

// Reads a file, inflating it if it is gzip. Throws Error naming the path on failure.
std::string read_file(const std::filesystem::path& path, std::size_t max_bytes = kMaxFileBytes);

// Writes to a temporary file beside `path`, then renames over it: readers never see a
// half-written file and a failed write leaves the old file intact.
void write_file_atomic(const std::filesystem::path& path, std::span<const std::byte> bytes);

// Strips a trailing ".gz" and returns the remaining extension in lower case (".bvh").
std::string logical_extension(const std::filesystem::path& path);
// The file name without ".gz" and without the logical extension ("60_01_scaled").
std::string logical_stem(const std::filesystem::path& path);

}  // namespace dancecraft::core
