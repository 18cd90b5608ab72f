// Planted feet through a transition: a gap that slides the whole body along the floor (as
// the network's in-betweens can) gets its feet pinned where the past left them and where the
// target needs them; a gap in the air is left alone; the frames around it are not touched.
#include "dancecraft/synth/transition_feet.hpp"

#include <gtest/gtest.h>

#include "dancecraft/core/error.hpp"
#include "dancecraft/motion/canonical.hpp"
#include "dancecraft/motion/forward_kinematics.hpp"

namespace dancecraft::synth {
namespace {

namespace canon = motion::canonical;
constexpr int J = canon::kJointCount;

// Standing (rest pose, knees a little bent so a leg can reach), the root at x = `x(f)`.
template <class X>
motion::Motion standing(int frames, float height, X x) {
  motion::Motion m = motion::Motion::with_size(frames, J, 30.0f);
  const Quat bend(Eigen::AngleAxisf(-0.35f, Vec3::UnitX())),
      unbend(Eigen::AngleAxisf(0.7f, Vec3::UnitX()));
  for (int f = 0; f < frames; ++f) {
    for (int j = 0; j < J; ++j) m.rotation(f, j) = Quat::Identity();
    for (int upper : {canon::kLeftUpperLeg, canon::kRightUpperLeg}) {
      m.rotation(f, upper) = bend;
      m.rotation(f, upper + 1) = unbend;
      m.rotation(f, upper + 2) = bend;
    }
    m.root_translation[static_cast<std::size_t>(f)] = Vec3(x(f), height, 0);
  }
  return m;
}

Vec3 toes(const motion::Motion& m, int f, int side) {
  const auto p = motion::joint_positions(canon::skeleton(), m.slice(f, f + 1));
  return p[static_cast<std::size_t>(side == 0 ? canon::kLeftToes : canon::kRightToes)];
}

float horizontal(const Vec3& a, const Vec3& b) { return std::hypot(a.x() - b.x(), a.z() - b.z()); }

TEST(TransitionFeet, PinsSlidingFeetWhereThePastLeftThemAndWhereTheTargetNeedsThem) {
  const float h = canon::skeleton().offsets[0].y();
  const motion::Motion past = standing(10, h, [](int) { return 0.0f; });
  const motion::Motion target = standing(10, h, [](int) { return 0.12f; });
  // The gap slides the body 12 cm along the floor, feet and all.
  motion::Motion gap =
      standing(30, h, [](int f) { return 0.12f * static_cast<float>(f + 1) / 31.0f; });
  const motion::Motion raw = gap;
  plant_transition_feet(past, gap, target);
  for (int side = 0; side < 2; ++side) {
    const Vec3 left = toes(past, 9, side), joins = toes(target, 0, side);
    // The first frames keep the foot where the past left it, the last where the target has it.
    for (int f = 0; f < 8; ++f)
      EXPECT_LT(horizontal(toes(gap, f, side), left), 0.01f) << side << " " << f;
    for (int f = 22; f < 30; ++f)
      EXPECT_LT(horizontal(toes(gap, f, side), joins), 0.01f) << side << " " << f;
    // Sliding in total: far less than the raw gap's 12 cm spread over every frame.
    float slid = 0, raw_slid = 0;
    for (int f = 1; f < 30; ++f) {
      slid += horizontal(toes(gap, f, side), toes(gap, f - 1, side));
      raw_slid += horizontal(toes(raw, f, side), toes(raw, f - 1, side));
    }
    EXPECT_NEAR(raw_slid, 0.12f * 29 / 31, 0.005f);
    EXPECT_LE(slid, horizontal(left, joins) +
                        0.002f);  // the foot moves once, from one plant to the other
    int still = 0;
    for (int f = 1; f < 30; ++f)
      still += horizontal(toes(gap, f, side), toes(gap, f - 1, side)) < 0.0005f;
    EXPECT_GE(still, 18) << side;
  }
  // The body itself still travels as generated: only the legs change.
  for (int f = 0; f < 30; ++f) {
    EXPECT_EQ(gap.root_translation[static_cast<std::size_t>(f)],
              raw.root_translation[static_cast<std::size_t>(f)]);
    EXPECT_TRUE(gap.rotation(f, canon::kChest).isApprox(raw.rotation(f, canon::kChest)));
  }
}

TEST(TransitionFeet, LeavesAGapInTheAirAlone) {
  const float h = canon::skeleton().offsets[0].y();
  const motion::Motion past = standing(10, h, [](int) { return 0.0f; });
  const motion::Motion target = standing(10, h, [](int) { return 0.1f; });
  // A jump: the whole gap 20 cm up.
  motion::Motion gap =
      standing(30, h + 0.2f, [](int f) { return 0.1f * static_cast<float>(f) / 29.0f; });
  const motion::Motion raw = gap;
  plant_transition_feet(past, gap, target);
  for (std::size_t i = 0; i < gap.rotations.size(); ++i)
    EXPECT_TRUE(gap.rotations[i].isApprox(raw.rotations[i]));
}

TEST(TransitionFeet, RefusesOtherSkeletons) {
  motion::Motion small = motion::Motion::with_size(10, 3, 30.0f);
  motion::Motion gap = motion::Motion::with_size(30, 3, 30.0f);
  EXPECT_THROW(plant_transition_feet(small, gap, small), Error);
}

}  // namespace
}  // namespace dancecraft::synth
