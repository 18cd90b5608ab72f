#include "dancecraft/audio/sanitize.hpp"

#include <gtest/gtest.h>

#include <limits>
#include <vector>

namespace dancecraft::audio {
namespace {

TEST(Sanitize, ZeroesNonFiniteClampsAndCounts) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  std::vector<float> x{0.5f, nan, inf, -inf, 1.5f, -3.0f, 0.9995f, -0.999f, 0.998f, 1.0f};
  const float* before = x.data();
  const SampleHealth h = sanitize(x);
  EXPECT_EQ(x.data(), before);  // in place
  EXPECT_EQ(
      x, (std::vector<float>{0.5f, 0.0f, 0.0f, 0.0f, 1.0f, -1.0f, 0.9995f, -0.999f, 0.998f, 1.0f}));
  EXPECT_EQ(h.non_finite, 3u);
  EXPECT_EQ(h.clipped, 5u);  // 1.5, -3, 0.9995, -0.999, 1.0; not 0.998
  EXPECT_EQ(h.samples, 10u);
  EXPECT_DOUBLE_EQ(h.clipped_fraction(), 0.5);
}

TEST(Sanitize, CleanAndEmptyInputsAreUntouched) {
  std::vector<float> x{0.0f, -0.25f, 0.75f, -0.9f};
  const auto copy = x;
  const SampleHealth h = sanitize(x);
  EXPECT_EQ(x, copy);
  EXPECT_EQ(h.non_finite, 0u);
  EXPECT_EQ(h.clipped, 0u);
  const SampleHealth e = sanitize({});
  EXPECT_EQ(e.samples, 0u);
  EXPECT_EQ(e.clipped_fraction(), 0.0);
}

}  // namespace
}  // namespace dancecraft::audio
