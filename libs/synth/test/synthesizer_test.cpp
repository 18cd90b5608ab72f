#include "dancecraft/synth/synthesizer.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <limits>
#include <random>
#include <thread>

#include "dancecraft/core/error.hpp"
#include "dancecraft/synth/beat_align.hpp"
#include "dancecraft/synth/kinematic_beats.hpp"
#include "dancecraft/synth/transition_worker.hpp"
#include "synth_test_clips.hpp"
#include "synth_test_world.hpp"

namespace dancecraft::synth {
namespace {

using motion::ClipKind;

using test::World;

// The dancer's own answers, hop by hop, to the state the presence gate passes: these tests
// hand it that state directly (the gate is tested on its own and in the Presence tests).
SynthOptions ungated(SynthOptions o = {}) {
  o.presence.enabled = false;
  return o;
}

analysis::Descriptor music(float bpm) {
  analysis::Descriptor d;
  d.type = analysis::MusicType::kFast;
  d.type_probability = {0, 0, 1};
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

// A seam shows no jump: root within 5 cm and every joint within 0.2 rad of the frame before.
void expect_continuous(const Pose& a, const Pose& b) {
  EXPECT_LT((a.root - b.root).norm(), 0.05f);
  for (std::size_t j = 0; j < a.rotations.size(); ++j)
    EXPECT_LT(a.rotations[j].angularDistance(b.rotations[j]), 0.2f) << "joint " << j;
}

// Cuts the showing transition short: 5 more frames of it, then descriptor d; the new
// transition (of `reason`) must start at the lead, 3 frames on, continuing what showed.
void expect_cut_short(Synthesizer& s, const analysis::Descriptor& d, SwitchReason reason,
                      std::vector<Pose>& shown) {
  for (int f = 0; f < 5; ++f) shown.push_back(s.next_frame());
  const std::int64_t at = s.frames_out();
  s.update(d);
  ASSERT_TRUE(s.transition_planned());
  for (int f = 0; f < 4; ++f) shown.push_back(s.next_frame());  // the lead, then its first frame
  ASSERT_EQ(s.transitions().back().reason, reason);
  EXPECT_EQ(s.transitions().back().frame, at + 3);
  expect_continuous(shown[shown.size() - 2], shown.back());
}

// The words the reports (dance --report, the benches) print for each reason.
TEST(Synthesizer, SwitchReasonsReadAsTheReportsPrintThem) {
  const std::pair<SwitchReason, std::string_view> words[] = {
      {SwitchReason::kMusicStarted, "music started"},
      {SwitchReason::kSilence, "silence"},
      {SwitchReason::kCut, "cut"},
      {SwitchReason::kTempo, "tempo"},
      {SwitchReason::kMeter, "meter"},
      {SwitchReason::kRandom, "random"},
      {SwitchReason::kSegmentEnd, "segment end"},
      {SwitchReason::kRoutine, "routine"},
      {SwitchReason::kRoutineEnd, "routine end"},
      {SwitchReason::kRoutineLost, "routine lost"}};
  TransitionEvent e;
  for (const auto& [reason, word] : words) {
    EXPECT_EQ(to_string(reason), word);
    e.reason = reason;
    if (reason != SwitchReason::kRoutine) {
      EXPECT_EQ(reason_text(e), word);
    }
  }
  e.reason = SwitchReason::kRoutine;
  e.routine = "tango-de-manzana";
  EXPECT_EQ(reason_text(e), "routine:tango-de-manzana");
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
    EXPECT_EQ(e.reason, SwitchReason::kSegmentEnd);
  }
  // The idle clip stands still; the breathing layer still moves the chest.
  float chest = 0;
  for (const Pose& p : poses)
    chest =
        std::max(chest, p.rotations[motion::canonical::kChest].angularDistance(Quat::Identity()));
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

// Idle segments that start in the pose the dancer is in are preferred (idle_pose_sigma), so
// idling does not turn into gestures between two unlike standing poses; without it the dancer
// swaps between them.
TEST(Synthesizer, IdlePrefersSegmentsThatStartInThePoseItIsIn) {
  World w;
  motion::Motion raised = test::flapping(0.0f, 10.0f);
  for (int f = 0; f < raised.num_frames; ++f)
    for (int j = 1; j < raised.num_joints; ++j)
      raised.rotation(f, j) = Quat(Eigen::AngleAxisf(0.5f, Vec3::UnitX()));
  w.lib.clips.push_back(test::clip("i/raised", ClipKind::kIdle, "idle", raised));
  w.segments = cut_segments(w.lib);
  int idle_segments[2] = {0, 0};
  for (const Segment& seg : w.segments)
    if (seg.idle && seg.clip >= 2) ++idle_segments[seg.clip - 2];
  ASSERT_GT(idle_segments[0], 0);
  ASSERT_GT(idle_segments[1], 0);
  const auto swaps = [&w](float sigma) {
    SynthOptions o;
    o.idle_pose_sigma = sigma;
    Synthesizer s(w.lib, w.segments, w.slerp, o);
    run(s, analysis::Descriptor{}, 90.0);
    int n = 0;
    for (const TransitionEvent& e : s.transitions())
      n += w.segments[static_cast<std::size_t>(e.from_segment)].clip !=
           w.segments[static_cast<std::size_t>(e.to_segment)].clip;
    EXPECT_GE(s.transitions().size(), 10u);
    return n;
  };
  EXPECT_EQ(swaps(SynthOptions{}.idle_pose_sigma), 0);
  EXPECT_GE(swaps(0.0f), 3);
}

TEST(Synthesizer, DancesWithinAHopOfMusicAndReturnsToIdleInSilence) {
  World w;
  SynthOptions o;
  o.lead_frames = 6;
  Synthesizer s(w.lib, w.segments, w.slerp, ungated(o));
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
  EXPECT_EQ(s.transitions().front().reason, SwitchReason::kMusicStarted);
  EXPECT_FALSE(s.transitions().front().learned);  // the SLERP fallback here
  EXPECT_FALSE(w.segments[static_cast<std::size_t>(s.current_segment())].idle);
  // Silence: back to idle through a transition.
  const std::vector<Activity> quiet = run(s, analysis::Descriptor{}, 3.0);
  EXPECT_EQ(quiet.back(), Activity::kIdle);
  bool saw_silence = false;
  for (const TransitionEvent& e : s.transitions())
    saw_silence |= e.reason == SwitchReason::kSilence;
  EXPECT_TRUE(saw_silence);
}

// Silence that arrives while a transition into a dance shows cuts it short: the way to idle
// starts at the lead, from the frames the transition was about to show. Reactions do not wait
// for a beat.
// Whether the dancer is on the dancing side: dancing, or in a transition into a dance.
bool on_dance_side(const Synthesizer& s, const World& w) {
  if (s.activity() == Activity::kDance) return true;
  if (s.activity() == Activity::kIdle || s.transitions().empty()) return false;
  const int to = s.transitions().back().to_segment;
  return to >= 0 && static_cast<std::size_t>(to) < w.segments.size() &&
         !w.segments[static_cast<std::size_t>(to)].idle;
}

// Frames at which the dancer went from idle to dancing or back, for hops heard[i] (music or
// none, reason `none`), 9 frames a hop.
std::vector<int> activity_changes(const std::vector<bool>& heard,
                                  analysis::NoneReason none = analysis::NoneReason::kNoise,
                                  float p_music = 0.6f) {
  World w;
  Synthesizer s(w.lib, w.segments, w.slerp);
  std::vector<int> at;
  bool dancing = false;
  for (std::size_t i = 0; i < heard.size(); ++i) {
    analysis::Descriptor d = music(120);
    d.time_s = static_cast<double>(i + 1) * 0.3;
    d.type_probability = {1 - p_music, 0, p_music};
    if (!heard[i])
      d = analysis::Descriptor{}, d.time_s = static_cast<double>(i + 1) * 0.3, d.reason = none;
    s.update(d);
    for (int f = 0; f < 9; ++f) {
      (void)s.next_frame();
      if (on_dance_side(s, w) != dancing)
        dancing = !dancing, at.push_back(static_cast<int>(s.frames_out()));
    }
  }
  return at;
}

TEST(Presence, FlickeringMusicChangesTheDancersActivityAtMostOncePerTwoSeconds) {
  std::mt19937 rng(3);
  for (double share : {0.3, 0.5, 0.7}) {
    std::bernoulli_distribution coin(share);
    std::vector<bool> heard;
    for (int i = 0; i < 200; ++i) heard.push_back(coin(rng));  // 60 s of flicker
    const std::vector<int> at = activity_changes(heard);
    for (std::size_t i = 1; i < at.size(); ++i)
      EXPECT_GE(at[i] - at[i - 1], 60)
          << "share " << share << ": changes at frames " << at[i - 1] << " and " << at[i];
  }
  // Every other hop heard as none: the dancer starts once and dances on.
  std::vector<bool> half;
  for (int i = 0; i < 200; ++i) half.push_back(i % 2 == 0);
  EXPECT_EQ(activity_changes(half).size(), 1u);
}

TEST(Presence, TheDancerStartsWithinASecondOfMusicThatHoldsAndStopsWithinASecondOfSilence) {
  // 3 s of noise, 10 s of (unsure) music, then silence proper, and the same with noise after.
  for (analysis::NoneReason after :
       {analysis::NoneReason::kSilence, analysis::NoneReason::kNoise}) {
    std::vector<bool> heard(10, false);
    heard.resize(10 + 33, true);
    heard.resize(10 + 33 + 20, false);
    const std::vector<int> at = activity_changes(heard, after);
    ASSERT_EQ(at.size(), 2u);
    // Music is first heard at the hop ending at 3.3 s (frame 90 on): dancing by 1 s later.
    EXPECT_LE(at[0] - 90, 30);
    EXPECT_LE(at[1] - 43 * 9, 30);
  }
}

TEST(Presence, ATempoThatWobblesNeverCutsASegmentShorterThanTwoSeconds) {
  World w;
  Synthesizer s(w.lib, w.segments, w.slerp);
  for (int hop = 0; hop < 200; ++hop) {
    analysis::Descriptor d = music(hop % 4 < 2 ? 100.0f : 150.0f);  // 0.6 s at each
    d.time_s = (hop + 1) * 0.3;
    s.update(d);
    for (int f = 0; f < 9; ++f) (void)s.next_frame();
  }
  const auto& ev = s.transitions();
  ASSERT_GE(ev.size(), 3u);
  int tempo_jumps = 0;
  for (std::size_t i = 1; i < ev.size(); ++i) {
    if (ev[i].reason != SwitchReason::kTempo) continue;
    ++tempo_jumps;
    // The segment before it was entered when the transition before ended (30 frames on).
    EXPECT_GE(ev[i].frame - (ev[i - 1].frame + 30), 60) << "jump " << i;
  }
  EXPECT_GT(tempo_jumps, 0);
}

TEST(Presence, TripleTimeIsDancedAsAWaltzAndAChangeOfMetreJumpsOnceASegmentHasShownTwoSeconds) {
  World w;  // clip 0 salsa (4/4), clip 1 waltz (3/4)
  Synthesizer s(w.lib, w.segments, w.slerp);
  const auto metre = [](int beats, double t) {
    analysis::Descriptor d = music(150);
    d.beats_per_bar = static_cast<std::uint8_t>(beats);
    d.meter_confidence = 0.8f;
    d.time_s = t;
    return d;
  };
  const auto clip_now = [&] {
    return s.current_segment() < 0 ? -1
                                   : w.segments[static_cast<std::size_t>(s.current_segment())].clip;
  };
  int hop = 0;
  int waltz_frames = 0, dance_frames = 0;
  for (; hop < 60; ++hop) {  // 18 s in 3/4
    s.update(metre(3, (hop + 1) * 0.3));
    for (int f = 0; f < 9; ++f) {
      (void)s.next_frame();
      if (s.activity() == Activity::kDance) ++dance_frames, waltz_frames += clip_now() == 1;
    }
  }
  EXPECT_GT(dance_frames, 300);
  EXPECT_EQ(waltz_frames, dance_frames);
  const std::size_t before = s.transitions().size();
  int salsa_from = -1;
  for (; hop < 100; ++hop) {  // then 4/4
    s.update(metre(4, (hop + 1) * 0.3));
    for (int f = 0; f < 9; ++f) {
      (void)s.next_frame();
      if (salsa_from < 0 && s.activity() == Activity::kDance && clip_now() == 0)
        salsa_from = (hop - 60) * 9 + f;
    }
  }
  ASSERT_GT(s.transitions().size(), before);
  EXPECT_GE(salsa_from, 0);
  // Within the 2 s the waltz segment may still need, the transition's second and a hop.
  EXPECT_LE(salsa_from, 30 * 2 + 30 + 9 + 3);
  for (std::size_t i = before; i < s.transitions().size(); ++i)
    EXPECT_NE(w.segments[static_cast<std::size_t>(s.transitions()[i].to_segment)].clip, 1)
        << "a waltz in 4/4";
}

TEST(Synthesizer, SilenceDuringATransitionLeavesItForIdleAtOnce) {
  World w;
  Synthesizer s(w.lib, w.segments, w.slerp, ungated());
  run(s, analysis::Descriptor{}, 1.5);
  analysis::Descriptor d = music(120);
  d.next_beat_s = s.frames_out() / 30.0 + 0.45;  // a beat grid that a jump would wait for
  s.update(d);
  std::vector<Pose> shown;
  while (s.activity() != Activity::kTransition) shown.push_back(s.next_frame());
  EXPECT_LE(s.transitions().back().frame, 1 + 3 + 45);  // lead 3 frames, not a beat's wait
  expect_cut_short(s, analysis::Descriptor{}, SwitchReason::kSilence,
                   shown);  // 6 frames into the transition
  for (int f = 0; f < 60; ++f) (void)s.next_frame();
  EXPECT_EQ(s.activity(), Activity::kIdle);
}

// Music that starts while an idle-to-idle transition shows cuts it short too: the dance
// starts at the lead, not after the idle transition's second.
TEST(Synthesizer, MusicDuringAnIdleTransitionLeavesItForADanceAtOnce) {
  World w;
  Synthesizer s(w.lib, w.segments, w.slerp, ungated());
  std::vector<Pose> shown;
  for (int hop = 0; hop < 200 && s.activity() != Activity::kTransition; ++hop) {
    s.update(analysis::Descriptor{});
    for (int f = 0; f < 9 && s.activity() != Activity::kTransition; ++f)
      shown.push_back(s.next_frame());
  }
  ASSERT_EQ(s.activity(), Activity::kTransition);
  ASSERT_EQ(s.transitions().back().reason, SwitchReason::kSegmentEnd);  // idle to idle
  expect_cut_short(s, music(120), SwitchReason::kMusicStarted, shown);
  for (int f = 0; f < 60; ++f) (void)s.next_frame();
  EXPECT_EQ(s.activity(), Activity::kDance);
}

// Music that flickers on and off every hop: a transition that cut another one short is never
// cut short itself, so the dancer is not kept in transitions that each last a few frames.
TEST(Synthesizer, FlickeringMusicNeverCutsShortTwoTransitionsInARow) {
  World w;
  Synthesizer s(w.lib, w.segments, w.slerp, ungated());
  run(s, analysis::Descriptor{}, 1.5);
  for (int hop = 0; hop < 40; ++hop) {
    s.update(hop % 2 ? analysis::Descriptor{} : music(120));
    for (int f = 0; f < 9; ++f) (void)s.next_frame();
  }
  const std::vector<TransitionEvent>& e = s.transitions();
  ASSERT_GE(e.size(), 4u);
  int short_ones = 0;
  for (std::size_t i = 2; i < e.size(); ++i) {
    const bool cut_short = e[i - 1].frame - e[i - 2].frame < 30;  // the one before was cut short
    short_ones += cut_short;
    if (cut_short) {
      EXPECT_GE(e[i].frame - e[i - 1].frame, 30) << "transition " << i;
    }
  }
  EXPECT_GT(short_ones, 0);  // the flicker did cut some short
}

// Silence that arrives while a jump is planned but not yet showing (waiting for its beat)
// drops that jump: the dancer goes to idle at once instead of dancing on into it first.
TEST(Synthesizer, SilenceCancelsAPlannedJumpThatIsNotShowingYet) {
  World w;
  SynthOptions o;
  o.jump_probability = 1.0f;  // a random jump at every hop once min_bars have played
  Synthesizer s(w.lib, w.segments, w.slerp, ungated(o));
  run(s, analysis::Descriptor{}, 1.5);
  run(s, music(120), 3.0);
  ASSERT_EQ(s.activity(), Activity::kDance);
  bool planned = false;
  for (int hop = 0; hop < 40 && !planned; ++hop) {
    analysis::Descriptor d = music(120);
    // The beat a jump lands on is 0.45 s past the earliest it could end: it waits.
    d.next_beat_s = (s.frames_out() + 3 + 30) / 30.0 + 0.45;
    s.update(d);
    planned = s.transition_planned() && s.activity() == Activity::kDance;
    if (!planned)
      for (int f = 0; f < 9; ++f) (void)s.next_frame();
  }
  ASSERT_TRUE(planned);
  const std::size_t before = s.transitions().size();
  (void)s.next_frame();
  const std::int64_t quiet_at = s.frames_out();
  s.update(analysis::Descriptor{});
  while (s.transitions().size() == before) (void)s.next_frame();
  EXPECT_EQ(s.transitions().back().reason, SwitchReason::kSilence);
  EXPECT_LE(s.transitions().back().frame, quiet_at + 3);  // lead 3: no waiting for the old jump
  EXPECT_EQ(s.transitions().size(), before + 1);
  for (int f = 0; f < 60; ++f) (void)s.next_frame();
  EXPECT_EQ(s.activity(), Activity::kIdle);
  EXPECT_EQ(s.transitions().size(), before + 1);  // the dropped jump never shows
}

// The analyzer's cut (the music changed sharply) is a reaction: the dancer moves on at its
// lead, not at the next beat of the old song's grid, once its segment has shown
// min_cut_segment_s (here 1 s; by default 0, checked in ACutLeavesAJumpPickedForTheOldMusic).
TEST(Synthesizer, ACutInTheMusicJumpsAtOnce) {
  World w;
  SynthOptions o;
  o.jump_probability = 0.0f;  // no random jumps: any jump here is the cut's
  o.min_cut_segment_s = 1.0f;
  Synthesizer s(w.lib, w.segments, w.slerp, o);
  run(s, analysis::Descriptor{}, 1.5);
  run(s, music(120), 3.0);
  ASSERT_EQ(s.activity(), Activity::kDance);
  const std::size_t before = s.transitions().size();
  analysis::Descriptor d = music(120);
  d.next_beat_s = (s.frames_out() + 3 + 30) / 30.0 + 0.45;  // a beat a jump would wait for
  d.cut = true;
  const std::int64_t cut_at = s.frames_out();
  s.update(d);
  for (int f = 0; f < 9; ++f) (void)s.next_frame();
  ASSERT_EQ(s.transitions().size(), before + 1);
  EXPECT_EQ(s.transitions().back().reason, SwitchReason::kCut);
  EXPECT_EQ(s.transitions().back().frame, cut_at + 3);  // the lead alone
  // Right after that jump a second cut waits until the new segment has shown 1 s, then is
  // answered (within 2 s of it); with react_to_cuts off none is.
  while (s.activity() == Activity::kTransition) (void)s.next_frame();
  const std::int64_t second_at = s.frames_out();
  d.time_s = static_cast<double>(second_at) / 30.0;
  s.update(d);
  for (int f = 0; f < 9; ++f) (void)s.next_frame();
  EXPECT_EQ(s.transitions().size(), before + 1);
  analysis::Descriptor later = music(120);
  for (int hop = 0; hop < 4 && s.transitions().size() == before + 1; ++hop) {
    later.time_s = static_cast<double>(s.frames_out()) / 30.0;
    s.update(later);
    for (int f = 0; f < 9; ++f) (void)s.next_frame();
  }
  ASSERT_EQ(s.transitions().size(), before + 2);
  EXPECT_EQ(s.transitions().back().reason, SwitchReason::kCut);
  EXPECT_GE(s.transitions().back().frame, second_at + 30);
  EXPECT_LE(s.transitions().back().frame, second_at + 60);
  d.time_s = 0;
  o.react_to_cuts = false;
  Synthesizer off(w.lib, w.segments, w.slerp, o);
  run(off, analysis::Descriptor{}, 1.5);
  run(off, music(120), 3.0);
  const std::size_t off_before = off.transitions().size();
  run(off, d, 0.6);
  EXPECT_EQ(off.transitions().size(), off_before);
}

// A cut while a jump picked for the old music shows, or waits for its beat, leaves that jump:
// the cut is answered at the lead from the frames the dancer was about to show. A transition
// out of idle ("music started") is not cut short: the analyzer's cut often comes with the
// music's start.
TEST(Synthesizer, ACutLeavesAJumpPickedForTheOldMusic) {
  World w;
  SynthOptions o;
  o.jump_probability = 1.0f;  // a random jump at every hop once min_bars have played
  Synthesizer s(w.lib, w.segments, w.slerp, ungated(o));
  run(s, analysis::Descriptor{}, 1.5);
  run(s, music(120), 3.0);
  // A random jump waits for a beat 0.45 s past the earliest it could end.
  bool waiting = false;
  for (int hop = 0; hop < 40 && !waiting; ++hop) {
    analysis::Descriptor d = music(120);
    d.next_beat_s = (s.frames_out() + 3 + 30) / 30.0 + 0.45;
    d.time_s = s.frames_out() / 30.0;
    s.update(d);
    waiting = s.transition_planned() && s.activity() == Activity::kDance;
    if (!waiting)
      for (int f = 0; f < 9; ++f) (void)s.next_frame();
  }
  ASSERT_TRUE(waiting);
  std::size_t before = s.transitions().size();
  (void)s.next_frame();
  analysis::Descriptor cut = music(120);
  cut.cut = true;
  cut.time_s = s.frames_out() / 30.0;
  std::int64_t cut_at = s.frames_out();
  s.update(cut);
  while (s.transitions().size() == before) (void)s.next_frame();
  EXPECT_EQ(s.transitions().back().reason, SwitchReason::kCut);
  EXPECT_EQ(s.transitions().back().frame, cut_at + 3);  // not the waiting jump's beat
  // Next, a random jump that shows: 6 frames into it, a cut cuts it short at the lead.
  while (s.activity() == Activity::kTransition) (void)s.next_frame();
  std::vector<Pose> shown;
  bool showing = false;
  for (int hop = 0; hop < 40 && !showing; ++hop) {
    analysis::Descriptor d = music(120);
    d.time_s = s.frames_out() / 30.0;
    s.update(d);
    for (int f = 0; f < 9 && !showing; ++f) {
      shown.push_back(s.next_frame());
      showing = s.activity() == Activity::kTransition &&
                s.transitions().back().reason == SwitchReason::kRandom;
    }
  }
  ASSERT_TRUE(showing);
  before = s.transitions().size();
  cut.time_s = (s.frames_out() + 5) / 30.0;  // the hop expect_cut_short hears it on
  expect_cut_short(s, cut, SwitchReason::kCut, shown);
  ASSERT_EQ(s.transitions().size(), before + 1);
  // A cut heard right after that jump ends (by default there is no wait) is answered at the
  // lead too, though the new segment has barely shown.
  while (s.activity() == Activity::kTransition) (void)s.next_frame();
  before = s.transitions().size();
  cut.time_s = s.frames_out() / 30.0;
  cut_at = s.frames_out();
  s.update(cut);
  for (int f = 0; f < 4; ++f) (void)s.next_frame();
  ASSERT_EQ(s.transitions().size(), before + 1);
  EXPECT_EQ(s.transitions().back().reason, SwitchReason::kCut);
  EXPECT_EQ(s.transitions().back().frame, cut_at + 3);
  // A "music started" transition out of idle plays out; the cut heard during it is held.
  Synthesizer fresh(w.lib, w.segments, w.slerp, ungated(o));
  run(fresh, analysis::Descriptor{}, 1.5);
  analysis::Descriptor start = music(120);
  start.time_s = 1.5;
  fresh.update(start);
  while (fresh.activity() != Activity::kTransition) (void)fresh.next_frame();
  before = fresh.transitions().size();
  cut.time_s = 1.8;
  fresh.update(cut);
  EXPECT_FALSE(fresh.transition_planned());
  while (fresh.activity() == Activity::kTransition) (void)fresh.next_frame();
  EXPECT_EQ(fresh.transitions().size(), before);
}

// A cut held while a transition shows is forgotten when the stream's time starts over (the
// server makes a new analyzer when the input rate changes), not answered later out of turn.
TEST(Synthesizer, AHeldCutIsForgottenWhenTheStreamTimeStartsOver) {
  World w;
  SynthOptions o;
  o.jump_probability = 0.0f;
  Synthesizer s(w.lib, w.segments, w.slerp, ungated(o));
  run(s, analysis::Descriptor{}, 1.5);
  analysis::Descriptor d = music(120);
  d.time_s = 20;
  s.update(d);  // music started: a transition
  while (s.activity() != Activity::kTransition) (void)s.next_frame();
  d.cut = true;
  d.time_s = 20.3;
  s.update(d);  // heard mid-transition: held
  const std::size_t before = s.transitions().size();
  analysis::Descriptor fresh = music(120);
  for (int hop = 0; hop < 12; ++hop) {
    fresh.time_s = 0.3 * (hop + 1);  // a new analyzer's clock
    s.update(fresh);
    for (int f = 0; f < 9; ++f) (void)s.next_frame();
  }
  EXPECT_EQ(s.transitions().size(), before);
}

// Live, a worker that is late lets the segment play on past the planned switch. The
// transition, made to follow the frame before the switch, must then start from what did show,
// not jump back by the frames it waited.
TEST(Synthesizer, ALateWorkerIsRejoinedWhereTheDanceHasGot) {
  World w;
  SynthOptions o;
  o.wait_for_worker = false;
  o.jump_probability = 0.0f;
  o.worker = std::make_shared<TransitionWorker>();
  Synthesizer s(w.lib, w.segments, w.slerp, ungated(o));
  const auto wait_for = [&s](auto done) {
    for (int i = 0; i < 5000 && !done(); ++i) {
      (void)s.next_frame();
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  };
  run(s, analysis::Descriptor{}, 1.5);
  s.update(music(120));
  wait_for([&s] { return s.activity() == Activity::kDance; });
  run(s, music(120), 1.5);
  ASSERT_EQ(s.activity(), Activity::kDance);
  const int late_before = s.late_switches();
  // The worker is busy with another job until released.
  std::atomic<bool> released{false};
  auto gate = o.worker->submit([&released] {
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    while (!released && std::chrono::steady_clock::now() < until)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    return motion::Motion{};
  });
  analysis::Descriptor cut = music(120);
  cut.cut = true;
  s.update(cut);
  ASSERT_TRUE(s.transition_planned());
  std::vector<Pose> shown;
  for (int f = 0; f < 15; ++f) shown.push_back(s.next_frame());  // 12 frames past the switch
  EXPECT_EQ(s.activity(), Activity::kDance);
  float segment_step = 0;
  for (std::size_t f = 1; f < shown.size(); ++f)
    for (std::size_t j = 0; j < shown[f].rotations.size(); ++j)
      segment_step =
          std::max(segment_step, shown[f].rotations[j].angularDistance(shown[f - 1].rotations[j]));
  ASSERT_GT(segment_step, 0.05f);  // the arms are moving
  released = true;
  gate.wait();
  for (int i = 0; i < 5000 && s.activity() != Activity::kTransition; ++i) {
    shown.push_back(s.next_frame());
    if (s.activity() != Activity::kTransition)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ASSERT_EQ(s.activity(), Activity::kTransition);
  EXPECT_EQ(s.late_switches(), late_before + 1);
  EXPECT_GE(s.late_frames(), 12);
  // Into the transition and through its first 12 frames, where a blend would undo what the
  // dance did while it waited, no step is larger than the dance's own (half as much again).
  const std::size_t into = shown.size() - 1;  // the transition's first frame
  for (int f = 0; f < 12; ++f) shown.push_back(s.next_frame());
  for (std::size_t f = into; f < shown.size(); ++f)
    for (std::size_t j = 0; j < shown[f].rotations.size(); ++j)
      EXPECT_LT(shown[f - 1].rotations[j].angularDistance(shown[f].rotations[j]),
                1.5f * segment_step)
          << "frame " << f - into << " joint " << j;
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
      EXPECT_LT(b.rotations[static_cast<std::size_t>(j)].angularDistance(
                    a.rotations[static_cast<std::size_t>(j)]),
                0.35f)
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
  d.energy = 0.75f;                     // and this energy admits all of its segments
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
  EXPECT_LE(missing, 6)
      << "frames of the fitting clip never shown";  // a rate > 1 may step over a few
  EXPECT_TRUE(seen.front());
  EXPECT_TRUE(seen[590]);
  int random = 0;
  for (const TransitionEvent& e : s.transitions())
    if (e.reason == SwitchReason::kRandom) {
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
  const float expected =
      seg.pulse_bpm > 100 ? 132.0f / seg.pulse_bpm : 132.0f / (2 * seg.pulse_bpm);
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
struct GridRun {
  double bas = 0;
  double rate_step = 0;  // mean |rate change| from one hop to the next within one segment
};

// 100 hops of a 120 BPM grid with its beats at 0.23 + k/2 s, danced with `o`.
GridRun grid_run(SynthOptions o) {
  World w;
  Synthesizer s(w.lib, w.segments, w.slerp, o);
  const double first = 0.23, period = 0.5;
  std::vector<Pose> poses;
  double steps = 0;
  int n = 0, last_segment = -1;
  float last_rate = 0;
  for (int hop = 0; hop < 100; ++hop) {
    analysis::Descriptor d = music(120);
    d.time_s = (hop + 1) * 0.3;
    d.next_beat_s = first + period * std::ceil((d.time_s - first) / period);
    s.update(d);
    for (int f = 0; f < 9; ++f) poses.push_back(s.next_frame());
    const bool dancing = s.activity() == Activity::kDance;
    if (dancing && s.current_segment() == last_segment)
      steps += std::abs(s.rate() - last_rate), ++n;
    last_segment = dancing ? s.current_segment() : -1;
    last_rate = s.rate();
  }
  const motion::Motion m = to_motion(poses);
  // Score the last 20 s (after the first transition has settled).
  std::vector<double> music_beats, motion_beats;
  for (double t = first; t < poses.size() / 30.0; t += period)
    if (t > 10) music_beats.push_back(t);
  for (int b : kinematic_beats(m))
    if (b / 30.0 > 9.5) motion_beats.push_back(b / 30.0);
  return {beat_align_score(music_beats, motion_beats), n > 0 ? steps / n : 0};
}

double grid_bas(bool sync) {
  SynthOptions o;
  o.beat_sync = sync;
  return grid_run(o).bas;
}

TEST(Synthesizer, BeatSyncPutsKinematicBeatsOnTheMusicsBeats) {
  const double with = grid_bas(true), without = grid_bas(false);
  // Measured 0.85 against 0.07 (0.66 before segments were entered with their first kinematic
  // beat on a music beat). Transitions (a second each, every few bars) are not steered.
  EXPECT_GT(with, 0.7) << "without sync: " << without;
  EXPECT_GT(with, without + 0.5);
}

TEST(Synthesizer, RefusesRateLimitsThatCannotBeMet) {
  World w;
  for (float bad : {-0.1f, std::nanf(""), std::numeric_limits<float>::infinity()}) {
    SynthOptions a, b, c;
    a.max_phase_correction = bad;
    b.max_rate_change = bad;
    c.phase_horizon_s = bad;
    for (const SynthOptions& o : {a, b, c})
      EXPECT_THROW(Synthesizer(w.lib, w.segments, w.slerp, o), Error);
  }
}

TEST(Synthesizer, BeatSyncKeepsTheRateSteady) {
  // The first phase lock took half the error out by the next kinematic beat, uncapped, and
  // entered segments with their first frame on a beat: its rate swung between the limits.
  SynthOptions first;
  first.phase_horizon_s = 0;
  first.max_phase_correction = 1;
  first.align_entry = false;
  const GridRun now = grid_run({}), before = grid_run(first);
  std::cout << "rate step per hop: " << now.rate_step << " (first version " << before.rate_step
            << "); BAS " << now.bas << " (" << before.bas << ")\n";
  EXPECT_LT(now.rate_step, 0.02);
  EXPECT_LT(now.rate_step, 0.5 * before.rate_step);
  EXPECT_GT(now.bas, before.bas);
}

// Routines: a world whose song is at `song_at(t)` seconds at stream time t, with a routine
// bound to its 40 .. 55 s on a clip of its own (not among the segments).
struct RoutineWorld : World {
  BoundRoutine routine{
      .name = "steps", .track = 0, .start_s = 40, .end_s = 55, .clip = 3, .clip_start_s = 2};
  RoutineWorld() {
    lib.clips.push_back(
        test::clip("r/steps", ClipKind::kDance, "tango", test::flapping(0.7f, 30.0f, 1.0f)));
  }
};

struct Trace {
  std::vector<int> shown_clip, shown_frame, routine;
  std::vector<double> song;  // song time of each frame
};

// Hops of 120 BPM music for `seconds`; the locator's answer comes from `song_at` (none where
// it returns a negative time).
template <typename F>
Trace run_song(Synthesizer& s, double seconds, F song_at) {
  Trace t;
  for (int hop = 0; hop < static_cast<int>(seconds / 0.3); ++hop) {
    const double now = s.frames_out() / 30.0;
    const double at = song_at(now);
    s.set_song_position(
        at < 0 ? std::nullopt
               : std::optional<analysis::SongMatch>(
                     {.track = 0, .position_s = at, .time_s = now, .bit_error_rate = 0.2f}));
    s.update(music(120));
    for (int f = 0; f < 9; ++f) {
      (void)s.next_frame();
      t.shown_clip.push_back(s.shown_clip());
      t.shown_frame.push_back(s.shown_frame());
      t.routine.push_back(s.routine());
      t.song.push_back(song_at(static_cast<double>(s.frames_out() - 1) / 30.0));
    }
  }
  return t;
}

const TransitionEvent* find_event(const Synthesizer& s, SwitchReason reason) {
  for (const TransitionEvent& e : s.transitions())
    if (e.reason == reason) return &e;
  return nullptr;
}

TEST(Synthesizer, EntersARoutineAtItsRangePlaysItInStepAndLeavesAtItsEnd) {
  RoutineWorld w;
  Synthesizer s(w.lib, w.segments, w.slerp);
  s.set_routines({w.routine});
  // The song started 30 s before the stream: its 40 s come at stream time 10 s.
  const Trace t = run_song(s, 40.0, [](double now) { return now + 30.0; });
  const TransitionEvent* in = find_event(s, SwitchReason::kRoutine);
  const TransitionEvent* out = find_event(s, SwitchReason::kRoutineEnd);
  ASSERT_NE(in, nullptr);
  ASSERT_NE(out, nullptr);
  EXPECT_EQ(in->routine, "steps");
  EXPECT_EQ(reason_text(*in), "routine:steps");
  EXPECT_EQ(reason_text(*out), "routine end");
  // The entry transition fills the second before the range; the exit starts at its end.
  EXPECT_NEAR((in->frame + 30) / 30.0 + 30.0, 40.0, 1.5 / 30);
  EXPECT_NEAR(out->frame / 30.0 + 30.0, 55.0, 1.5 / 30);
  EXPECT_EQ(in->to_segment, static_cast<int>(w.segments.size()));
  // Inside the range every frame is the routine's clip at the song's time (to a frame).
  int inside = 0;
  for (std::size_t f = 0; f < t.song.size(); ++f) {
    if (t.song[f] < 40.05 || t.song[f] > 54.95) continue;
    ++inside;
    ASSERT_EQ(t.shown_clip[f], 3) << t.song[f];
    EXPECT_NEAR(t.shown_frame[f], (2 + t.song[f] - 40) * 30, 1.0) << t.song[f];
    EXPECT_EQ(t.routine[f], 0);
  }
  EXPECT_GT(inside, 440);
  // Before and after: improvisation, never the routine's clip.
  for (std::size_t f = 0; f < t.song.size(); ++f)
    if (t.song[f] < 39 || t.song[f] > 56.1) {
      EXPECT_NE(t.shown_clip[f], 3) << t.song[f];
    }
  EXPECT_EQ(s.routine(), -1);
  EXPECT_GE(s.current_segment(), 0);
  EXPECT_EQ(s.activity(), Activity::kDance);
}

TEST(Synthesizer, ARoutineFollowsASongThatRunsFastAndLeavesWhenTheSongIsLost) {
  RoutineWorld w;
  Synthesizer s(w.lib, w.segments, w.slerp);
  s.set_routines({w.routine});
  // The song runs 4 % fast against the frame clock (a drifting source) and is lost at 48 s.
  const Trace t = run_song(s, 30.0, [](double now) {
    const double at = 30.0 + 1.04 * now;
    return at > 48 ? -1.0 : at;
  });
  ASSERT_NE(find_event(s, SwitchReason::kRoutine), nullptr);
  EXPECT_EQ(find_event(s, SwitchReason::kRoutine)->routine, "steps");
  int checked = 0;
  for (std::size_t f = 0; f < t.song.size(); ++f) {
    if (t.song[f] < 41 || t.song[f] > 47.9) continue;
    ASSERT_EQ(t.shown_clip[f], 3);
    EXPECT_NEAR(t.shown_frame[f], (2 + t.song[f] - 40) * 30, 3.0) << t.song[f];
    ++checked;
  }
  EXPECT_GT(checked, 150);
  // Lost: the routine plays on by its own clock for the grace (1.5 s), then the dancer leaves.
  const TransitionEvent* lost = find_event(s, SwitchReason::kRoutineLost);
  ASSERT_NE(lost, nullptr);
  const double lost_at = (48.0 - 30.0) / 1.04;
  EXPECT_GT(lost->frame / 30.0, lost_at + 1.4);
  EXPECT_LT(lost->frame / 30.0, lost_at + 2.0);
  EXPECT_EQ(find_event(s, SwitchReason::kRoutineEnd), nullptr);
}

TEST(Synthesizer, SilenceLeavesARoutineAtOnce) {
  RoutineWorld w;
  Synthesizer s(w.lib, w.segments, w.slerp, ungated());
  s.set_routines({w.routine});
  (void)run_song(s, 14.0, [](double now) { return now + 30.0; });
  ASSERT_EQ(s.routine(), 0);
  ASSERT_EQ(s.shown_clip(), 3);
  // The song stops at 44 s, but the locator still places it (its window holds the song).
  const std::int64_t stop = s.frames_out();
  s.set_song_position(analysis::SongMatch{.track = 0, .position_s = 44.0, .time_s = stop / 30.0});
  s.update(analysis::Descriptor{});
  for (int f = 0; f < 9; ++f) (void)s.next_frame();
  ASSERT_FALSE(s.transitions().empty());
  EXPECT_EQ(s.transitions().back().reason, SwitchReason::kSilence);
  EXPECT_LE(s.transitions().back().frame - stop, 4);
  // Nor is the routine entered again while the locator goes on placing the song in silence.
  for (int hop = 0; hop < 20; ++hop) {
    s.set_song_position(analysis::SongMatch{
        .track = 0, .position_s = 44.3 + 0.3 * hop, .time_s = s.frames_out() / 30.0});
    s.update(analysis::Descriptor{});
    for (int f = 0; f < 9; ++f) (void)s.next_frame();
    EXPECT_EQ(s.routine(), -1);
  }
}

// A song lost soon after the analyzer heard a cut has most likely changed: the routine is left
// at once, not after the grace. A cut while the song is still placed (a new section) changes
// nothing.
TEST(Synthesizer, ARoutineWhoseSongIsLostAfterACutIsLeftAtOnce) {
  RoutineWorld w;
  Synthesizer s(w.lib, w.segments, w.slerp);
  s.set_routines({w.routine});
  (void)run_song(s, 14.0, [](double now) { return now + 30.0; });
  ASSERT_EQ(s.routine(), 0);
  const auto hop = [&s](bool cut, bool located) {
    const double now = s.frames_out() / 30.0;
    if (located)
      s.set_song_position(analysis::SongMatch{.track = 0, .position_s = now + 30.0, .time_s = now});
    else
      s.set_song_position(std::nullopt);
    analysis::Descriptor d = music(120);
    d.time_s = now;
    d.cut = cut;
    s.update(d);
    for (int f = 0; f < 9; ++f) (void)s.next_frame();
  };
  hop(true, true);  // a new section: the song is still placed
  for (int i = 0; i < 6; ++i) hop(false, true);
  ASSERT_EQ(s.routine(), 0);
  hop(true, true);  // a switch: heard at once, the old song still placed for a while
  hop(false, true);
  hop(false, true);
  const std::int64_t lost = s.frames_out();
  hop(false, false);
  hop(false, false);
  const TransitionEvent* left = find_event(s, SwitchReason::kRoutineLost);
  ASSERT_NE(left, nullptr);
  EXPECT_EQ(left->frame - lost, 9 + 3);  // the second hop without it and the lead, not 1.5 s later
  EXPECT_EQ(s.routine(), -1);
}

TEST(Synthesizer, NoRoutineWithoutTheSongOrOnAnotherTrack) {
  RoutineWorld w;
  Synthesizer s(w.lib, w.segments, w.slerp);
  s.set_routines({w.routine});
  (void)run_song(s, 20.0, [](double) { return -1.0; });
  BoundRoutine other = w.routine;
  other.track = 1;  // the song locator's track 0 is not this routine's
  Synthesizer s2(w.lib, w.segments, w.slerp);
  s2.set_routines({other});
  (void)run_song(s2, 20.0, [](double now) { return now + 35; });
  for (const Synthesizer* d : {&s, &s2})
    for (const TransitionEvent& e : d->transitions())
      EXPECT_EQ(to_string(e.reason).rfind("routine", 0), std::string_view::npos);
  // A routine on a clip the library lacks is refused.
  BoundRoutine bad = w.routine;
  bad.clip = 9;
  EXPECT_THROW(s.set_routines({bad}), dancecraft::Error);
}

}  // namespace
}  // namespace dancecraft::synth
