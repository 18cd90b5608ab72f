#include "dancecraft/synth/synthesizer.hpp"

#include <gtest/gtest.h>

#include "dancecraft/synth/beat_align.hpp"
#include "dancecraft/synth/kinematic_beats.hpp"
#include "synth_test_clips.hpp"

namespace dancecraft::synth {
namespace {

using motion::ClipKind;

struct World {
  motion::Library lib;
  std::vector<Segment> segments;
  std::shared_ptr<const inbetween::TransitionGenerator> slerp =
      std::make_shared<inbetween::TransitionGenerator>("/nonexistent/weights.safetensors");
  World() {
    lib.clips.push_back(test::clip("d/a", ClipKind::kDance, "salsa", test::flapping(1.0f, 20.0f, 1.4f)));
    lib.clips.push_back(test::clip("d/b", ClipKind::kDance, "waltz", test::flapping(1.6f, 20.0f, 1.2f)));
    lib.clips.push_back(test::clip("i/stand", ClipKind::kIdle, "idle", test::flapping(0.0f, 10.0f)));
    segments = cut_segments(lib);
  }
};

analysis::Descriptor music(float bpm) {
  analysis::Descriptor d;
  d.type = analysis::MusicType::kFast;
  d.tempo_bpm = bpm;
  d.energy = 0.5f;
  return d;
}

// Runs `seconds` of hops with descriptor d, 9 frames a hop (0.3 s at 30 fps).
std::vector<Activity> run(Synthesizer& s, const analysis::Descriptor& d, double seconds,
                          std::vector<Pose>* poses = nullptr) {
  std::vector<Activity> out;
  for (int hop = 0; hop < static_cast<int>(seconds / 0.3); ++hop) {
    s.update(d);
    for (int f = 0; f < 9; ++f) {
      const Pose p = s.next_frame();
      if (poses) poses->push_back(p);
      out.push_back(s.activity());
    }
  }
  return out;
}

TEST(Synthesizer, IdlesWithoutMusicAndTheIdleBreathes) {
  World w;
  Synthesizer s(w.lib, w.segments, w.slerp);
  std::vector<Pose> poses;
  // Idle segments follow one another (through transitions); nothing else plays.
  for (Activity a : run(s, analysis::Descriptor{}, 12.0, &poses)) EXPECT_NE(a, Activity::kDance);
  EXPECT_FALSE(s.transitions().empty());
  for (const TransitionEvent& e : s.transitions()) {
    EXPECT_TRUE(w.segments[static_cast<std::size_t>(e.to_segment)].idle);
    EXPECT_EQ(e.reason, "segment end");
  }
  // The idle clip stands still; the breathing layer still moves the chest.
  float chest = 0;
  for (const Pose& p : poses)
    chest = std::max(chest, p.rotations[motion::canonical::kChest].angularDistance(Quat::Identity()));
  EXPECT_GT(chest, 0.01f);
  EXPECT_LT(chest, 0.05f);
  // Every frame carries the face channel: a calm face that blinks.
  float blink = 0;
  for (const Pose& p : poses) {
    blink = std::max(blink, p.face[kBlink]);
    EXPECT_NEAR(p.face[kRelaxed], 0.3f, 0.01f);
  }
  EXPECT_GT(blink, 0.9f);
}

TEST(Synthesizer, DancesWithinAHopOfMusicAndReturnsToIdleInSilence) {
  World w;
  SynthOptions o;
  o.lead_frames = 6;
  Synthesizer s(w.lib, w.segments, w.slerp, o);
  run(s, analysis::Descriptor{}, 1.5);
  s.update(music(120));
  // The transition starts `lead_frames` after the hop that heard the music, within the hop.
  int first_transition = -1;
  for (int f = 0; f < 9; ++f) {
    (void)s.next_frame();
    if (first_transition < 0 && s.activity() == Activity::kTransition) first_transition = f;
  }
  EXPECT_EQ(first_transition, 6);
  const std::vector<Activity> later = run(s, music(120), 3.0);
  EXPECT_EQ(later.back(), Activity::kDance);
  ASSERT_FALSE(s.transitions().empty());
  EXPECT_EQ(s.transitions().front().reason, "music started");
  EXPECT_FALSE(s.transitions().front().learned);  // the SLERP fallback here
  EXPECT_FALSE(w.segments[static_cast<std::size_t>(s.current_segment())].idle);
  // Silence: back to idle through a transition.
  const std::vector<Activity> quiet = run(s, analysis::Descriptor{}, 3.0);
  EXPECT_EQ(quiet.back(), Activity::kIdle);
  bool saw_silence = false;
  for (const TransitionEvent& e : s.transitions()) saw_silence |= e.reason == "silence";
  EXPECT_TRUE(saw_silence);
}

// Silence that arrives while a transition plays is answered as soon as it ends, without
// waiting for the next hop; reactions do not wait for a beat.
TEST(Synthesizer, SilenceDuringATransitionIsAnsweredWhenItEnds) {
  World w;
  Synthesizer s(w.lib, w.segments, w.slerp);
  run(s, analysis::Descriptor{}, 1.5);
  analysis::Descriptor d = music(120);
  d.next_beat_s = s.frames_out() / 30.0 + 0.45;  // a beat grid that a jump would wait for
  s.update(d);
  while (s.activity() != Activity::kTransition) (void)s.next_frame();
  EXPECT_LE(s.transitions().back().frame, 1 + 3 + 45);  // lead 3 frames, not a beat's wait
  s.update(analysis::Descriptor{});  // silence, mid-transition: ignored for now
  while (s.activity() == Activity::kTransition) (void)s.next_frame();
  const std::size_t before = s.transitions().size();
  for (int f = 0; f < 5; ++f) (void)s.next_frame();  // no update() in between
  ASSERT_EQ(s.transitions().size(), before + 1);
  EXPECT_EQ(s.transitions().back().reason, "silence");
}

TEST(Synthesizer, NeverJumpsBetweenFrames) {
  World w;
  Synthesizer s(w.lib, w.segments, w.slerp);
  std::vector<Pose> poses;
  run(s, analysis::Descriptor{}, 2.0, &poses);
  run(s, music(120), 20.0, &poses);
  run(s, music(75), 10.0, &poses);
  run(s, analysis::Descriptor{}, 5.0, &poses);
  EXPECT_GE(s.transitions().size(), 4u);
  for (std::size_t f = 1; f < poses.size(); ++f) {
    const Pose& a = poses[f - 1];
    const Pose& b = poses[f];
    ASSERT_TRUE(b.root.allFinite());
    EXPECT_LT((b.root - a.root).norm(), 0.1f) << f;  // 3 m/s at most
    for (int j = 0; j < motion::canonical::kJointCount; ++j)
      EXPECT_LT(b.rotations[static_cast<std::size_t>(j)].angularDistance(a.rotations[static_cast<std::size_t>(j)]), 0.35f)
          << f << " " << j;
  }
}

// Coverage: the dancer works through a clip's every frame, its first and last seconds
// included (those belong to one segment each), and never jumps at random out of a clip's last
// segment.
TEST(Synthesizer, ShowsEveryFrameOfAFittingClipAndPlaysItsLastSegmentOut) {
  World w;
  Synthesizer s(w.lib, w.segments, w.slerp);
  std::vector<char> seen(600, 0);
  analysis::Descriptor d = music(120);  // only clip d/a fits 120 BPM
  d.energy = 0.75f;                      // and this energy admits all of its segments
  ASSERT_EQ(SegmentLookup(w.segments).candidates(d).size(), 8u);
  for (int hop = 0; hop < 200; ++hop) {  // one minute
    s.update(d);
    for (int f = 0; f < 9; ++f) {
      (void)s.next_frame();
      if (s.shown_clip() == 0) seen[static_cast<std::size_t>(s.shown_frame())] = 1;
    }
  }
  int missing = 0;
  for (char c : seen) missing += !c;
  EXPECT_LE(missing, 6) << "frames of the fitting clip never shown";  // a rate > 1 may step over a few
  EXPECT_TRUE(seen.front());
  EXPECT_TRUE(seen[590]);
  int random = 0;
  for (const TransitionEvent& e : s.transitions())
    if (e.reason == "random") {
      ++random;
      EXPECT_FALSE(w.segments[static_cast<std::size_t>(e.from_segment)].plays_to_end) << e.frame;
    }
  EXPECT_GT(random, 0);
}

TEST(Synthesizer, FollowsTheMusicTempoWithinFifteenPercent) {
  World w;
  Synthesizer s(w.lib, w.segments, w.slerp);
  run(s, music(132), 6.0);
  for (int f = 0; f < 60 && s.activity() != Activity::kDance; ++f) (void)s.next_frame();
  ASSERT_EQ(s.activity(), Activity::kDance);
  const Segment& seg = w.segments[static_cast<std::size_t>(s.current_segment())];
  // 132 BPM on a 120 pulse plays 10 % fast; on a 75 pulse (x2 = 150) 12 % slow.
  const float expected = seg.pulse_bpm > 100 ? 132.0f / seg.pulse_bpm : 132.0f / (2 * seg.pulse_bpm);
  EXPECT_NEAR(s.rate(), expected, 0.02f);
}

TEST(Synthesizer, ASeedRepeatsARunAndAnotherSeedDiffers) {
  World w;
  auto trace = [&](std::uint64_t seed) {
    SynthOptions o;
    o.seed = seed;
    Synthesizer s(w.lib, w.segments, w.slerp, o);
    run(s, analysis::Descriptor{}, 1.0);
    std::vector<Pose> poses;
    run(s, music(120), 30.0, &poses);
    std::vector<int> picks;
    for (const TransitionEvent& e : s.transitions()) picks.push_back(e.to_segment);
    return std::make_pair(picks, poses.back().rotations[motion::canonical::kLeftUpperArm]);
  };
  const auto a = trace(1), b = trace(1), c = trace(2);
  EXPECT_EQ(a.first, b.first);
  EXPECT_TRUE(a.second.isApprox(b.second));
  EXPECT_NE(a.first, c.first);
}

// BAS of the dance to a 120 BPM grid whose beats fall at 0.23 + k / 2 s, with and without sync.
double grid_bas(bool sync) {
  World w;
  SynthOptions o;
  o.beat_sync = sync;
  Synthesizer s(w.lib, w.segments, w.slerp, o);
  const double first = 0.23, period = 0.5;
  std::vector<Pose> poses;
  for (int hop = 0; hop < 100; ++hop) {
    analysis::Descriptor d = music(120);
    d.time_s = (hop + 1) * 0.3;
    d.next_beat_s = first + period * std::ceil((d.time_s - first) / period);
    s.update(d);
    for (int f = 0; f < 9; ++f) poses.push_back(s.next_frame());
  }
  const motion::Motion m = to_motion(poses);
  // Score the last 20 s (after the first transition has settled).
  std::vector<double> music_beats, motion_beats;
  for (double t = first; t < poses.size() / 30.0; t += period)
    if (t > 10) music_beats.push_back(t);
  for (int b : kinematic_beats(m))
    if (b / 30.0 > 9.5) motion_beats.push_back(b / 30.0);
  return beat_align_score(music_beats, motion_beats);
}

TEST(Synthesizer, BeatSyncPutsKinematicBeatsOnTheMusicsBeats) {
  const double with = grid_bas(true), without = grid_bas(false);
  // Measured 0.58 against 0.16: transitions (a second each, every few bars) are not steered,
  // so a perfect 1 is out of reach here.
  EXPECT_GT(with, 0.5) << "without sync: " << without;
  EXPECT_GT(with, without + 0.3);
}

}  // namespace
}  // namespace dancecraft::synth
