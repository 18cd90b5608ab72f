#include "dancecraft/motion/skeleton.hpp"

#include <gtest/gtest.h>

#include "dancecraft/core/error.hpp"

namespace dancecraft::motion {
namespace {

TEST(Skeleton, FindsJointsAndSites) {
  Skeleton s;
  s.add_joint("hips", -1, Vec3::Zero());
  s.add_joint("spine", 0, Vec3(0, 1, 0));
  s.sites.push_back({"spine_end", 1, Vec3(0, 1, 0)});
  EXPECT_EQ(s.find("spine"), 1);
  EXPECT_EQ(s.find("nope"), -1);
  EXPECT_EQ(s.find_site("spine_end"), 0);
  EXPECT_NO_THROW(s.validate("test"));
}

TEST(Skeleton, ValidateRejectsBadHierarchies) {
  Skeleton s;
  s.add_joint("a", -1, Vec3::Zero());
  s.add_joint("b", 0, Vec3::Zero());
  s.parents[1] = 1;  // its own parent
  EXPECT_THROW(s.validate("test"), Error);
  s.parents[1] = 0;
  s.names[1] = "a";
  EXPECT_THROW(s.validate("test"), Error);
  s.names[1] = "b";
  s.offsets[1] = Vec3(std::nanf(""), 0, 0);
  EXPECT_THROW(s.validate("test"), Error);
}

}  // namespace
}  // namespace dancecraft::motion
