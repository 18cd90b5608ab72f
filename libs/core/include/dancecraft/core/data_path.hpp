#pragma once
// Where the shared data lives: the --data flag, else $DANCECRAFT_DATA, else ../shared/data
// beside the repository root (baked in at configure time).
#include <filesystem>
#include <optional>
#include <string>

namespace dancecraft::core {

std::filesystem::path default_data_dir();
std::filesystem::path resolve_data_dir(const std::optional<std::string>& flag);

}  // namespace dancecraft::core
