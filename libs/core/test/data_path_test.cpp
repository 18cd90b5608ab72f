#include "dancecraft/core/data_path.hpp"

#include <gtest/gtest.h>

#include <cstdlib>

namespace dancecraft::core {
namespace {

TEST(DataPath, FlagBeatsEnvBeatsDefault) {
  ::unsetenv("DANCECRAFT_DATA");
  EXPECT_EQ(resolve_data_dir(std::nullopt), default_data_dir());
  EXPECT_EQ(default_data_dir().filename(), "data");
  ::setenv("DANCECRAFT_DATA", "/from/env", 1);
  EXPECT_EQ(resolve_data_dir(std::nullopt), "/from/env");
  EXPECT_EQ(resolve_data_dir(std::string("/from/flag")), "/from/flag");
  ::unsetenv("DANCECRAFT_DATA");
}

TEST(DataPath, DefaultPointsAtSharedData) {
  EXPECT_TRUE(std::filesystem::exists(default_data_dir() / "motion"))
      << default_data_dir() << " should be ../shared/data beside the repository";
}

}  // namespace
}  // namespace dancecraft::core
