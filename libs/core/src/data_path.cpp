#include "dancecraft/core/data_path.hpp"

#include <cstdlib>

namespace dancecraft::core {

std::filesystem::path default_data_dir() { return DANCECRAFT_DEFAULT_DATA; }

std::filesystem::path resolve_data_dir(const std::optional<std::string>& flag) {
  if (flag && !flag->empty()) return *flag;
  if (const char* env = std::getenv("DANCECRAFT_DATA"); env != nullptr && *env != '\0') return env;
  return default_data_dir();
}

std::filesystem::path resolve_models_dir(const std::optional<std::string>& flag) {
  if (flag && !flag->empty()) return *flag;
  if (const char* env = std::getenv("DANCECRAFT_MODELS"); env != nullptr && *env != '\0')
    return env;
  return resolve_data_dir(std::nullopt).parent_path() / "models";
}

}  // namespace dancecraft::core
