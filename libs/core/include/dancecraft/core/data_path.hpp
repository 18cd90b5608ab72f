#pragma once
// Where the shared data lives: the --data flag, else $DANCECRAFT_DATA, else ../shared/data
// beside the repository root (baked in at configure time).
// Weights shipped in this repository (small trained heads) live under models/ in the source tree.
#include <filesystem>
#include <optional>
#include <string>

namespace dancecraft::core {

std::filesystem::path default_data_dir();
std::filesystem::path resolve_data_dir(const std::optional<std::string>& flag);

// Pretrained weights (../shared/models): the --models flag, else $DANCECRAFT_MODELS, else the
// `models` folder beside the data folder resolved above.
std::filesystem::path resolve_models_dir(const std::optional<std::string>& flag);

}  // namespace dancecraft::core
