// Seam blending: a generated gap that ignores the motion around it (here, a held pose) is
// corrected to leave the past and join the target at their pose and velocity, while frames
// away from the seams stay as generated.
#include "dancecraft/inbetween/seam_blend.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "dancecraft/core/error.hpp"

namespace dancecraft::inbetween {
namespace {

constexpr int kJoints = 3;

// A motion whose joint j turns about its own axis at `speed` rad/frame from `start`, and whose
// root moves at `velocity` per frame from `origin`.
motion::Motion turning(int frames, float start, float speed, const Vec3& origin,
                       const Vec3& velocity) {
  motion::Motion m = motion::Motion::with_size(frames, kJoints, 30.0f);
  const Vec3 axes[kJoints] = {Vec3::UnitY(), Vec3::UnitX(), Vec3(1, 1, 0).normalized()};
  for (int f = 0; f < frames; ++f) {
    for (int j = 0; j < kJoints; ++j)
      m.rotation(f, j) = Quat(Eigen::AngleAxisf(start + speed * f, axes[j]));
    m.root_translation[static_cast<std::size_t>(f)] = origin + velocity * static_cast<float>(f);
  }
  return m;
}

// The largest angle of a rotation's second difference over the joints, at frame f of the
// sequence a..b..c (radians per frame squared).
float kink(const Quat& a, const Quat& b, const Quat& c) {
  return (c * b.inverse()).angularDistance(b * a.inverse());
}

TEST(SeamBlend, MatchesPoseAndVelocityAtBothSeamsAndLeavesTheMiddleAlone) {
  const motion::Motion past = turning(10, 0.0f, 0.05f, Vec3(0, 1, 0), Vec3(0.01f, 0, 0));
  // The target starts elsewhere, turning the other way.
  const motion::Motion target = turning(10, 2.0f, -0.04f, Vec3(0.6f, 1, 0.2f), Vec3(0, 0, 0.02f));
  // A generator that holds one pose for the 30 frames: a jolt at each seam.
  motion::Motion gap = turning(30, 1.0f, 0.0f, Vec3(0.3f, 1, 0.1f), Vec3::Zero());
  const motion::Motion raw = gap;
  blend_seams(past, gap, target, {.frames = 10});
  for (int j = 0; j < kJoints; ++j) {
    // First frame: the past's last, moved on by the past's velocity.
    const Quat v = past.rotation(9, j) * past.rotation(8, j).inverse();
    EXPECT_LT(gap.rotation(0, j).angularDistance(v * past.rotation(9, j)), 1e-4f);
    // Last frame: the target's first, moved back by the target's velocity.
    const Quat w = target.rotation(1, j) * target.rotation(0, j).inverse();
    EXPECT_LT(gap.rotation(29, j).angularDistance(w.inverse() * target.rotation(0, j)), 1e-4f);
    // The kinks at the seams all but vanish (they were the whole jump of about a radian).
    const float before_in = kink(past.rotation(9, j), raw.rotation(0, j), raw.rotation(1, j));
    const float after_in = kink(past.rotation(9, j), gap.rotation(0, j), gap.rotation(1, j));
    EXPECT_GT(before_in, 0.04f);
    EXPECT_LT(after_in, 0.2f * before_in);
    const float before_out = kink(raw.rotation(28, j), raw.rotation(29, j), target.rotation(0, j));
    const float after_out = kink(gap.rotation(28, j), gap.rotation(29, j), target.rotation(0, j));
    EXPECT_LT(after_out, 0.2f * before_out);
    // Away from both seams the generated frames are kept.
    for (int f = 10; f <= 19; ++f)
      EXPECT_LT(gap.rotation(f, j).angularDistance(raw.rotation(f, j)), 1e-6f) << f;
  }
  EXPECT_LT((gap.root_translation[0] - Vec3(0.1f, 1, 0)).norm(), 1e-5f);  // past's 9th + velocity
  EXPECT_LT((gap.root_translation[29] - Vec3(0.6f, 1, 0.18f)).norm(),
            1e-5f);  // target's 0th - velocity
  EXPECT_LT((gap.root_translation[15] - raw.root_translation[15]).norm(), 1e-6f);
}

TEST(SeamBlend, AGapThatAlreadyFitsIsLeftAsItIs) {
  // One continuous motion cut in three: nothing to correct.
  const motion::Motion whole = turning(50, 0.0f, 0.03f, Vec3(0, 1, 0), Vec3(0.01f, 0, 0.005f));
  const motion::Motion past = whole.slice(0, 10), target = whole.slice(40, 50);
  motion::Motion gap = whole.slice(10, 40);
  blend_seams(past, gap, target);
  for (int f = 0; f < 30; ++f) {
    for (int j = 0; j < kJoints; ++j)
      EXPECT_LT(gap.rotation(f, j).angularDistance(whole.rotation(10 + f, j)), 1e-4f);
    EXPECT_LT((gap.root_translation[static_cast<std::size_t>(f)] -
               whole.root_translation[static_cast<std::size_t>(10 + f)])
                  .norm(),
              1e-5f);
  }
}

// Rotations about changing axes (a joint that turns and tilts at once): the seams still
// continue the motion on either side.
TEST(SeamBlend, ContinuesMotionAboutChangingAxes) {
  const auto wobble = [](int frames, float start, float speed) {
    motion::Motion m = motion::Motion::with_size(frames, 1, 30.0f);
    for (int f = 0; f < frames; ++f) {
      const float t = start + speed * static_cast<float>(f);
      m.rotation(f, 0) = (Quat(Eigen::AngleAxisf(t, Vec3::UnitY())) *
                          Quat(Eigen::AngleAxisf(0.7f * t, Vec3::UnitX())) *
                          Quat(Eigen::AngleAxisf(0.3f, Vec3::UnitZ())))
                             .normalized();
      m.root_translation[static_cast<std::size_t>(f)] = Vec3::Zero();
    }
    return m;
  };
  const motion::Motion past = wobble(10, 0.0f, 0.06f), target = wobble(10, 2.5f, -0.05f);
  motion::Motion gap = wobble(30, 1.2f, 0.0f);  // held: jolts at both seams
  const motion::Motion raw = gap;
  blend_seams(past, gap, target);
  const Quat a = past.rotation(8, 0), b = past.rotation(9, 0);
  EXPECT_LT(kink(a, b, gap.rotation(0, 0)), 1e-3f);  // frame 0 continues the past exactly
  EXPECT_LT(kink(gap.rotation(29, 0), target.rotation(0, 0), target.rotation(1, 0)), 1e-3f);
  // One frame further in, the kink is a small part of the raw gap's.
  EXPECT_LT(kink(b, gap.rotation(0, 0), gap.rotation(1, 0)),
            0.1f * kink(b, raw.rotation(0, 0), raw.rotation(1, 0)));
  EXPECT_LT(kink(gap.rotation(28, 0), gap.rotation(29, 0), target.rotation(0, 0)),
            0.1f * kink(raw.rotation(28, 0), raw.rotation(29, 0), target.rotation(0, 0)));
}

TEST(SeamBlend, RefusesMismatchedSizes) {
  const motion::Motion past = turning(1, 0, 0, Vec3::Zero(), Vec3::Zero());
  const motion::Motion target = turning(10, 0, 0, Vec3::Zero(), Vec3::Zero());
  motion::Motion gap = turning(30, 0, 0, Vec3::Zero(), Vec3::Zero());
  EXPECT_THROW(blend_seams(past, gap, target), Error);
  motion::Motion other = motion::Motion::with_size(30, kJoints + 1, 30.0f);
  EXPECT_THROW(blend_seams(target, other, target), Error);
}

}  // namespace
}  // namespace dancecraft::inbetween
