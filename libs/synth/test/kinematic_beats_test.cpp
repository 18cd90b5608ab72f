#include "dancecraft/synth/kinematic_beats.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include "dancecraft/motion/canonical.hpp"
#include "dancecraft/motion/library_build.hpp"

namespace dancecraft::synth {
namespace {

// Arms swinging with `period_s`: the body pauses at both ends of the swing, two beats a period.
motion::Motion swinging(float period_s, int frames, float fps = 30.0f) {
  motion::Motion m = motion::Motion::with_size(frames, motion::canonical::kJointCount, fps);
  for (int f = 0; f < frames; ++f) {
    for (int j = 0; j < m.num_joints; ++j) m.rotation(f, j) = Quat::Identity();
    const float a = 0.8f * std::sin(2.0f * kPi * f / fps / period_s);
    m.rotation(f, motion::canonical::kLeftUpperArm) = Quat(Eigen::AngleAxisf(a, Vec3::UnitZ()));
    m.rotation(f, motion::canonical::kRightUpperArm) = Quat(Eigen::AngleAxisf(-a, Vec3::UnitZ()));
    m.root_translation[static_cast<std::size_t>(f)] = Vec3(0, 0.95f, 0);
  }
  return m;
}

TEST(GaussianSmooth, MatchesScipyOnAnImpulseAndKeepsTheSum) {
  std::vector<float> x(41, 0.0f);
  x[20] = 1.0f;
  const std::vector<float> y = gaussian_smooth(x, 2.0f);
  // Away from the edges: the normalised kernel itself; radius int(4 * 2 + 0.5) = 8.
  double total = 0;
  for (int k = -8; k <= 8; ++k) total += std::exp(-0.5 * k * k / 4.0);
  EXPECT_NEAR(y[20], 1.0 / total, 1e-6);
  EXPECT_NEAR(y[23], std::exp(-0.5 * 9 / 4.0) / total, 1e-6);
  EXPECT_FLOAT_EQ(y[17], y[23]);
  EXPECT_EQ(y[11], 0.0f);  // beyond the truncation radius
  EXPECT_NEAR(std::accumulate(y.begin(), y.end(), 0.0), 1.0, 1e-6);
  // At an edge, 'reflect' folds the kernel back: an impulse at 0 keeps its mass.
  std::vector<float> e(20, 0.0f);
  e[0] = 1.0f;
  const std::vector<float> ye = gaussian_smooth(e, 2.0f);
  EXPECT_NEAR(std::accumulate(ye.begin(), ye.end(), 0.0), 1.0, 1e-6);
  EXPECT_GT(ye[0], y[20]);
}

TEST(LocalMinima, AreStrictAsArgrelextremaLess) {
  const std::vector<float> x{3, 1, 2, 2, 1, 1, 2, 0, 5};
  // 1 at index 1 is a minimum; the plateau 1, 1 is not (not strict); 0 at index 7 is.
  EXPECT_EQ(local_minima(x), (std::vector<int>{1, 7}));
  EXPECT_TRUE(local_minima(std::vector<float>{1, 2}).empty());
}

TEST(KinematicBeats, FallAtTheEndsOfASwing) {
  const motion::Motion m = swinging(1.0f, 300);
  const std::vector<int> beats = kinematic_beats(m);
  ASSERT_GE(beats.size(), 18u);
  // Extremes of sin(2 pi t) are at t = 0.25 + k / 2 s: frames 7.5, 22.5, ...
  for (std::size_t i = 1; i + 1 < beats.size(); ++i) {
    const double phase = std::fmod(beats[i] / 30.0 - 0.25, 0.5);
    EXPECT_LT(std::min(phase, 0.5 - phase), 1.01 / 30.0) << beats[i];
  }
  // A still body has no beats.
  EXPECT_TRUE(kinematic_beats(swinging(1.0f, 1)).empty());
}

TEST(MotionTempo, CountsOnePauseAsOneBeat) {
  for (float period : {0.8f, 1.0f, 1.2f, 1.6f}) {
    const motion::Motion m = swinging(period, 600);
    const MotionTempo t = motion_tempo(kinetic_speed(m), m.fps);
    EXPECT_NEAR(t.bpm, 120.0f / period, 1.5f) << period;  // two pauses per swing
    EXPECT_GT(t.strength, 0.8f);
  }
  // Too short for two periods of the slowest tempo, or flat: no tempo.
  EXPECT_EQ(motion_tempo(std::vector<float>(20, 1.0f), 30.0f).bpm, 0.0f);
  EXPECT_EQ(motion_tempo(std::vector<float>(200, 1.0f), 30.0f).bpm, 0.0f);
}

// A real waltz: the body rises and falls once a bar, so its pulse is a third of the music's
// tempo (87.1 BPM for DANCE_W_1, docs/dance-with-melody-tempo.csv, from its onset envelope).
TEST(MotionTempo, OfARealWaltzIsItsBarRate) {
  for (motion::SourceFile& f : motion::list_sources(DANCECRAFT_TEST_DATA)) {
    if (f.info.name != "dance-with-melody/DANCE_W_1") continue;
    const motion::LibraryClip clip = motion::import_source(f).at(0);
    const MotionTempo t =
        motion_tempo(kinetic_speed(clip.motion, SpeedFrame::kBody), clip.motion.fps);
    EXPECT_NEAR(3.0f * t.bpm, 87.1f, 0.06f * 87.1f);
    // Its kinematic beats (world frame, as AIST++ defines them) come at least once a bar.
    const std::vector<int> beats = kinematic_beats(clip.motion);
    EXPECT_GT(beats.size(), static_cast<std::size_t>(clip.duration_s() * 87.1f / 60.0f / 3.0f));
    return;
  }
  FAIL() << "DANCE_W_1 not found in " << DANCECRAFT_TEST_DATA;
}

}  // namespace
}  // namespace dancecraft::synth
