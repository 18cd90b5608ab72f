#pragma once
// The real-time dancer (paper section 4.3): plays library segments that match the music and
// jumps between them through the 30-frame transition network. update() takes the analyzer's
// descriptor at every 0.3 s hop; next_frame() gives the pose at 30 fps on the canonical
// skeleton. Transitions are computed on a worker thread a few frames ahead of the switch, so
// next_frame() never waits on the network.
#include <array>
#include <cstdint>
#include <functional>
#include <future>
#include <memory>
#include <optional>
#include <random>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "dancecraft/analysis/descriptor.hpp"
#include "dancecraft/analysis/fingerprint.hpp"
#include "dancecraft/inbetween/transition_net.hpp"
#include "dancecraft/motion/canonical.hpp"
#include "dancecraft/motion/library.hpp"
#include "dancecraft/synth/face.hpp"
#include "dancecraft/synth/presence_gate.hpp"
#include "dancecraft/synth/routine.hpp"
#include "dancecraft/synth/segment_lookup.hpp"
#include "dancecraft/synth/segments.hpp"

namespace dancecraft::synth {

// One output frame: local rotations of the canonical joints and the root's position.
struct Pose {
  std::array<Quat, motion::canonical::kJointCount> rotations;
  Vec3 root = Vec3::Zero();
  FaceWeights face{};  // expression weights (face.hpp)
};

// What the dancer is doing, for the HUD, the report and the tests.
enum class Activity : std::uint8_t { kIdle, kDance, kTransition };
std::string_view to_string(Activity a);

class TransitionWorker;

struct SynthOptions {
  std::uint64_t seed = 1;
  // Random transitions while dancing: after at least `min_bars` bars of 4 beats in one segment,
  // each hop jumps with this probability (never out of a segment that plays to its end).
  float min_bars = 2.0f;
  float jump_probability = 0.15f;
  // A tempo change by more than this fraction jumps to a segment that fits the new tempo,
  // once the playing segment has shown min_segment_s (a tempo reading that wobbles for a hop
  // must not cut a phrase short).
  float tempo_change = 0.08f;
  float min_segment_s = 2.0f;
  // Music must hold before the dancer starts, and silence before it stops (presence_gate.hpp).
  PresenceGateOptions presence;
  // How segments are matched to the music (segment_lookup.hpp).
  LookupOptions lookup;
  // The analyzer's Descriptor::cut (the music changed sharply: a song cut, or a new section)
  // jumps at once, without waiting for a beat, once the playing segment has shown
  // min_cut_segment_s. A false cut costs one extra jump, and random jumps come every few
  // seconds anyway. 0: even right after a jump (a section change just before a song cut then
  // does not hold up the answer to the cut), at the price of more jumps close together
  // (bench_reaction, "cuts in songs": docs/CHANGES.md, 2026-12-22).
  bool react_to_cuts = true;
  float min_cut_segment_s = 0.0f;
  // A cut also leaves a jump picked for the old music (random, segment end, tempo) that is
  // planned or already showing, and answers at the lead from where that jump was.
  bool cut_interrupts_jumps = true;
  // Frames between deciding a transition and its first frame: the worker's head start. 3
  // frames (0.1 s) are ample for one transition (its cost: bench_transition_cost,
  // docs/inbetween.md); a late worker delays the switch (live), never the frame clock.
  int lead_frames = 3;
  // Offline (files, tests): at the switch frame, wait for the worker, so a seed repeats a run
  // exactly. Live: false, and a late worker delays the switch instead of the frame clock.
  bool wait_for_worker = true;
  // Time-warp: the playing segment's rate follows music tempo / (pulse x ratio) within this.
  float max_rate_change = 0.15f;
  // Beat sync: steer the rate so kinematic beats land on the music's beats, and start each
  // transition so that it ends on a beat. Needs the descriptors' next_beat_s.
  bool beat_sync = true;
  // The phase lock takes half the phase error out over at least this many seconds (or until
  // the next kinematic beat, if later), and moves the rate at most this far from the tempo's
  // rate. Taking it out by the next kinematic beat alone (0 and 1: the first version) swung
  // the rate between its limits from one hop to the next whenever that beat was near.
  float phase_horizon_s = 1.0f;
  float max_phase_correction = 0.05f;
  // A transition waits so that the new segment's first kinematic beat, not only its first
  // frame, lands on a music beat.
  bool align_entry = true;
  // Stream time of output frame 0 (descriptor times are stream times; offline this is 0).
  double stream_offset_s = 0;
  // Each transition's seams are blended over this many frames (inbetween/seam_blend.hpp), so
  // it leaves the past and joins the target at their velocity; 0: as generated.
  int seam_blend_frames = 10;
  // Feet on the floor during a transition stay planted (transition_feet.hpp).
  bool plant_feet = true;
  // Breathing and weight shift added to idle (radians of chest/hips sway at ~0.25 Hz).
  float idle_breath = 0.02f;
  // An idle segment is picked with weight exp(-(d / idle_pose_sigma)^2) more, d being the mean
  // angle (radians, the small-angle chord measure) between the joints below the hips of the
  // pose shown and of the segment's first frame: a
  // transition between two standing poses that differ much is a gesture, not idling.
  // 0: any idle segment alike. Without it, idle-to-idle transitions move much faster than the
  // idle segments they join (bench_seams, idle: docs/synth.md "Seams and feet").
  float idle_pose_sigma = 0.1f;
  // Routines: one plays on by its own clock this long after the song is lost (a noisy
  // stretch the locator cannot place), then the dancer leaves it.
  double routine_grace_s = 1.5;
  // ... except within routine_cut_window_s after a Descriptor::cut: then the song most likely
  // changed, and the grace is routine_cut_grace_s, one missed locator answer (hops come every
  // 0.3 s), not two more. The locator's 8 s window goes on placing the old song for seconds
  // after a switch (docs/synth.md); a cut inside the song, such as a new section, does not
  // lose it, unless the locator also misses it twice running.
  double routine_cut_window_s = 4.0;
  double routine_cut_grace_s = 0.5;
  // The routine's rate follows the song position within this (drift and locator jitter).
  float routine_max_rate_change = 0.15f;
  // The thread that computes transitions; null: the synthesizer starts its own. Several
  // synthesizers may share one (their jobs then queue behind each other).
  std::shared_ptr<TransitionWorker> worker;
};

// Why the dancer switched. Reactions to the music (kMusicStarted, kSilence, kCut) are planned
// at once; the others wait for a beat. kRoutine enters a routine (TransitionEvent::routine
// names it); kRoutineEnd and kRoutineLost leave one.
enum class SwitchReason : std::uint8_t {
  kMusicStarted,
  kSilence,
  kCut,
  kTempo,
  kMeter,
  kRandom,
  kSegmentEnd,
  kRoutine,
  kRoutineEnd,
  kRoutineLost
};
// "music started", "silence", "cut", "tempo", "meter", "random", "segment end", "routine",
// "routine end", "routine lost" (the report's words; reason_text() adds a routine's name).
std::string_view to_string(SwitchReason r);

// A record of one switch, for the report and the benchmarks.
struct TransitionEvent {
  std::int64_t frame = 0;  // output frame of the transition's first frame
  int from_segment = -1;
  int to_segment = -1;  // segments.size() into a routine
  SwitchReason reason = SwitchReason::kSegmentEnd;
  bool learned = false;  // through the network (else its SLERP fallback)
  std::string routine;   // kRoutine: the routine's name (BoundRoutine::name); else empty
};
// The reason as the reports print it: to_string(reason), but "routine:NAME" into a routine.
std::string reason_text(const TransitionEvent& e);

class Synthesizer {
 public:
  // `library` and `segments` must outlive the synthesizer, and not change while it lives (the
  // worker reads the library's clips).
  Synthesizer(const motion::Library& library, const std::vector<Segment>& segments,
              std::shared_ptr<const inbetween::TransitionGenerator> transitions,
              SynthOptions options = {});
  ~Synthesizer();
  Synthesizer(const Synthesizer&) = delete;
  Synthesizer& operator=(const Synthesizer&) = delete;

  // The descriptor goes through the presence gate (SynthOptions::presence) first.
  void update(const analysis::Descriptor& descriptor);
  // Authored routines (routine.hpp), their clips in the library. Without routines, or
  // without set_song_position() calls, the dancer only improvises.
  void set_routines(std::vector<BoundRoutine> routines);
  // The song locator's answer at this hop (none: no known song plays), before update().
  void set_song_position(const std::optional<analysis::SongMatch>& song);
  // The next frame. Once warm it allocates nothing, but in the one call that hands a
  // transition it plans to the worker (test/synthesizer_allocation_test.cpp).
  Pose next_frame();

  Activity activity() const { return activity_; }
  // The segment playing, or -1 while a routine plays.
  int current_segment() const { return segment_ == routine_index() ? -1 : segment_; }
  // The routine playing or being entered through a transition, or -1.
  int routine() const;
  // The library frame shown last (clip index and frame), or clip -1 during a transition.
  int shown_clip() const { return shown_clip_; }
  int shown_frame() const { return shown_frame_; }
  std::int64_t frames_out() const { return frame_; }
  // A transition is decided and being computed, not yet showing.
  bool transition_planned() const { return planned_ != nullptr; }
  float rate() const { return rate_; }
  const std::vector<TransitionEvent>& transitions() const { return events_; }
  // Live (wait_for_worker false): switches whose worker was late, so that the segment played
  // on past the planned switch, and the frames they waited in all.
  int late_switches() const { return late_switches_; }
  // Transitions planned so far, the dropped ones included (a bench counts the calls that plan).
  int plans_made() const { return plans_made_; }
  std::int64_t late_frames() const { return late_frames_; }

 private:
  struct Planned;
  int pick(const analysis::Descriptor& d);
  // idle_pose_sigma's weight for every segment (1 for those not idle), from the pose shown last.
  std::span<const float> idle_pose_affinity();
  Pose sample(int segment, double position) const;
  void start_segment(int segment, const Pose& from, bool align);
  // lead >= 0: switch after exactly that many frames (routines), not on a beat.
  // A kRoutine plan enters routines_[routine_].
  void plan_transition(int to_segment, SwitchReason reason, int lead = -1);
  // A planned transition not yet showing whose target no longer suits the music (to a dance
  // in silence, to idle once music plays) is dropped, so the reaction need not wait for it.
  bool plan_contradicts_music() const;
  void cancel_planned();
  void choose_rate();
  // The rate that puts segment s's pulse on the music's tempo (at its best ratio, clamped).
  float tempo_rate(const Segment& s) const;
  Pose advance_segment();
  void add_idle_layer(Pose& p) const;
  // Segment i, where i == routine_index() is the routine's clip from its entry frame on.
  const Segment& segment_at(int i) const {
    return i == routine_index() ? routine_segment_ : (*segments_)[static_cast<std::size_t>(i)];
  }
  int routine_index() const { return static_cast<int>(segments_->size()); }
  bool update_routine();
  std::optional<double> song_now() const;

  const motion::Library* library_;
  const std::vector<Segment>* segments_;
  SegmentLookup lookup_;
  std::shared_ptr<const inbetween::TransitionGenerator> transitions_;
  SynthOptions options_;
  std::mt19937_64 rng_;
  FaceAnimator face_;

  PresenceGate gate_;           // the analyzer's music type, with hysteresis
  analysis::Descriptor music_;  // the latest descriptor, as the gate passed it
  bool heard_music_ = false;
  float segment_tempo_ = 0;  // the music tempo the playing segment was chosen for
  double last_cut_s_ = -1;   // stream time of the latest Descriptor::cut, or -1
  double cut_heard_s_ = -1;  // stream time of a Descriptor::cut not yet answered, or -1
  static constexpr double kCutPatience_s = 2.0;

  Activity activity_ = Activity::kIdle;
  int segment_ = -1;
  double position_ = 0;  // frame within the segment (fractional: time-warp)
  float rate_ = 1.0f;
  double segment_seconds_ = 0;  // time spent in the current segment
  // Placement of the segment in the world: world = yaw * (clip - anchor) + offset.
  Quat yaw_ = Quat::Identity();
  Vec3 anchor_ = Vec3::Zero();
  Vec3 offset_ = Vec3::Zero();

  // The last kPast frames output, oldest first: a ring, filled in place (a deque of poses
  // allocated a node a frame).
  class PoseHistory {
   public:
    PoseHistory() : frames_(static_cast<std::size_t>(inbetween::TransitionGenerator::kPast)) {}
    bool empty() const { return size_ == 0; }
    std::size_t size() const { return size_; }
    const Pose& operator[](std::size_t i) const { return frames_[(head_ + i) % frames_.size()]; }
    const Pose& front() const { return (*this)[0]; }
    const Pose& back() const { return (*this)[size_ - 1]; }
    void push_back(const Pose& p) {  // the oldest goes once it is full
      if (size_ < frames_.size()) {
        frames_[(head_ + size_++) % frames_.size()] = p;
      } else {
        frames_[head_] = p;
        head_ = (head_ + 1) % frames_.size();
      }
    }

   private:
    std::vector<Pose> frames_;
    std::size_t head_ = 0, size_ = 0;
  };
  PoseHistory history_;
  std::unique_ptr<Planned> planned_;     // a transition being computed
  std::unique_ptr<Planned> spare_plan_;  // the last one, kept for the next (no allocation a plan)
  SegmentLookup::PickScratch pick_scratch_;             // pick()'s working memory
  std::vector<std::future<motion::Motion>> abandoned_;  // cancelled ones, still computing
  std::shared_ptr<TransitionWorker> worker_;            // computes them (transition_worker.hpp)
  int late_switches_ = 0;
  int plans_made_ = 0;
  std::int64_t late_frames_ = 0;
  std::vector<Pose> gap_;  // transition frames being played
  std::size_t gap_index_ = 0;
  bool gap_interrupted_ = false;  // the transition showing cut another one short
  int gap_target_ = -1;
  std::int64_t frame_ = 0;
  bool segment_ending_ = false;
  bool gap_ended_ = false;        // a transition just finished: check the music again
  std::vector<int> play_counts_;  // picks per segment: the lookup prefers fresh ones
  // Frames of each clip shown so far, and per segment the fraction of its frames not yet
  // shown (updated as a frame first shows: a handful of segments overlap any frame).
  std::vector<std::vector<char>> shown_;
  std::vector<std::vector<int>> clip_segments_;  // segment indices of each clip
  std::vector<float> unseen_;
  std::vector<float> affinity_;       // pick(): idle_pose_sigma's weight per segment (1: not idle)
  std::vector<int> idle_ids_;         // the idle segments
  std::vector<float> idle_first_;     // their first frames' local rotations (constructor)
  std::vector<float> idle_distance_;  // pick(): summed angle to each, per idle segment
  void mark_shown(int clip, int frame);
  // Live: a switch that came late_frames after it was planned; the gap is fitted to what showed.
  void rejoin_late(motion::Motion& gap);
  motion::Motion late_shown_, late_target_;  // rejoin_late(): 2 frames each, made once
  int shown_clip_ = -1, shown_frame_ = -1;
  std::vector<TransitionEvent> events_;

  std::vector<BoundRoutine> routines_;
  std::optional<analysis::SongMatch> song_;  // the locator's last answer
  double song_seen_s_ = -1e9;                // frame time the routine's song was last located
  Segment routine_segment_;                  // the routine's clip, from the frame it was entered at
  int routine_ = -1;                         // the routine routine_segment_ belongs to
};

// Writes a pose into frame f of a canonical motion (rotations and root).
void write_pose(const Pose& pose, motion::Motion& m, int f);
// Poses as a canonical motion at 30 fps.
motion::Motion to_motion(std::span<const Pose> poses);

// Offline dancing (files, benchmarks): `frames` frames at 30 fps, each descriptor handed to
// update() once the frame clock reaches its time_s, as the live analyzer would deliver it.
// `after_frame(f)` runs after frame f is written, for callers that log the dancer's state.
// `songs` (empty, or one per hop): the song locator's answer at each hop, handed to
// set_song_position() before that hop's update(). `faces`, when given, gets each frame's
// expression weights (the face channel), one per frame.
motion::Motion dance_offline(Synthesizer& dancer, std::span<const analysis::Descriptor> hops,
                             int frames, const std::function<void(int)>& after_frame = {},
                             std::span<const std::optional<analysis::SongMatch>> songs = {},
                             std::vector<FaceWeights>* faces = nullptr);

}  // namespace dancecraft::synth
