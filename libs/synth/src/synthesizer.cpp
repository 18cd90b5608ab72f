#include "dancecraft/synth/synthesizer.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "dancecraft/core/error.hpp"
#include "dancecraft/inbetween/seam_blend.hpp"
#include "dancecraft/inbetween/window.hpp"
#include "dancecraft/synth/transition_feet.hpp"
#include "dancecraft/synth/transition_worker.hpp"

namespace dancecraft::synth {

namespace {

constexpr int kJoints = motion::canonical::kJointCount;
constexpr int kPast = inbetween::TransitionGenerator::kPast;
constexpr int kGap = inbetween::TransitionGenerator::kGap;
constexpr int kFuture = inbetween::TransitionGenerator::kFuture;

// Reactions (music started, silence, a cut) are planned at once, without waiting for a beat.
bool is_reaction(SwitchReason reason) {
  return reason == SwitchReason::kMusicStarted || reason == SwitchReason::kSilence ||
         reason == SwitchReason::kCut;
}

// Jumps picked for the music as it was, which a cut in the music makes stale: the random
// ones, a segment's end, a tempo change.
bool picked_for_old_music(SwitchReason reason) {
  return reason == SwitchReason::kRandom || reason == SwitchReason::kSegmentEnd ||
         reason == SwitchReason::kTempo || reason == SwitchReason::kMeter;
}

// The rotation about +Y that turns floor direction `from` onto `to`.
Quat yaw_between(const Vec3& from, const Vec3& to) {
  const float a = std::atan2(from.x(), from.z());
  const float b = std::atan2(to.x(), to.z());
  return Quat(Eigen::AngleAxisf(b - a, Vec3::UnitY()));
}

// Where a segment plays in the world: world = yaw * (clip - anchor) + offset.
struct Placement {
  Quat yaw = Quat::Identity();
  Vec3 anchor = Vec3::Zero();
  Vec3 offset = Vec3::Zero();
};

// Frame `begin + position` of clip m, placed. Past the clip's end its last frame holds.
Pose sample_clip(const motion::Motion& m, int begin, double position, const Placement& at) {
  const double f = std::clamp(begin + position, 0.0, static_cast<double>(m.num_frames - 1));
  const int a = static_cast<int>(std::floor(f));
  const int b = std::min(a + 1, m.num_frames - 1);
  const float t = static_cast<float>(f - a);
  Pose p;
  for (int j = 0; j < kJoints; ++j)
    p.rotations[static_cast<std::size_t>(j)] = m.rotation(a, j).slerp(t, m.rotation(b, j));
  const Vec3 root = m.root_translation[static_cast<std::size_t>(a)] * (1 - t) +
                    m.root_translation[static_cast<std::size_t>(b)] * t;
  p.rotations[0] = (at.yaw * p.rotations[0]).normalized();
  p.root = at.yaw * (root - at.anchor) + at.offset;
  return p;
}

// Breathing (chest pitch, 0.27 Hz) and a slow weight shift (hips roll, 0.11 Hz), never in
// step, so a held idle pose still lives. A function of the output frame alone.
void add_breath(Pose& p, std::int64_t frame, float breath) {
  if (breath <= 0) return;
  const double t = static_cast<double>(frame) / 30.0;
  const float chest_pitch = breath * static_cast<float>(std::sin(2 * kPi * 0.27 * t));
  const float hips_roll = 0.7f * breath * static_cast<float>(std::sin(2 * kPi * 0.11 * t));
  auto& chest = p.rotations[motion::canonical::kChest];
  chest = (chest * Quat(Eigen::AngleAxisf(chest_pitch, Vec3::UnitX()))).normalized();
  auto& hips = p.rotations[motion::canonical::kHips];
  hips = (hips * Quat(Eigen::AngleAxisf(hips_roll, Vec3::UnitZ()))).normalized();
}

// Frames of a playing segment, from output frame `frame0` on: what the worker samples.
struct Stretch {
  const motion::Motion* clip = nullptr;
  int begin = 0;
  double position = 0;  // of the first frame
  float rate = 1.0f;
  Placement at;
  std::int64_t frame0 = 0;
  float breath = 0;  // the idle layer's amplitude, 0 when not idle
  int frames = 0;

  Pose frame(int i) const {
    Pose p = sample_clip(*clip, begin, position + rate * static_cast<float>(i), at);
    add_breath(p, frame0 + i, breath);
    return p;
  }
  void append_to(std::vector<Pose>& out) const {
    for (int i = 0; i < frames; ++i) out.push_back(frame(i));
  }
};

// A transition's computation, handed to the worker with all it needs by value: the frame
// clock's thread then allocates only in the hand-off itself (TransitionWorker::submit: the
// std::function's copy of this job, the packaged_task's state), not for the frames shown.
struct TransitionJob {
  std::shared_ptr<const inbetween::TransitionGenerator> generator;
  std::array<Pose, kPast> past;  // the first past_frames: shown, or (interrupting) to show
  int past_frames = 0;
  Stretch lead;    // the lead frames the playing segment will still show (none interrupting)
  Stretch target;  // the new segment's first frames
  int seam_blend_frames = 0;
  bool plant_feet = false;

  motion::Motion operator()() const {
    std::vector<Pose> frames;
    frames.reserve(kPast);
    frames.assign(past.begin(), past.begin() + past_frames);
    lead.append_to(frames);
    std::vector<Pose> future;
    future.reserve(kFuture);
    target.append_to(future);
    const motion::Motion p = to_motion(frames), t = to_motion(future);
    motion::Motion gap = generator->generate(p, t);
    // Feet first: the blend then smooths what pinning changed at the seams (the other
    // order: seams 1.19x, skating 4.3x).
    if (plant_feet) plant_transition_feet(p, gap, t);
    if (seam_blend_frames > 0) inbetween::blend_seams(p, gap, t, {.frames = seam_blend_frames});
    return gap;
  }
};

}  // namespace

std::string_view to_string(Activity a) {
  switch (a) {
    case Activity::kIdle:
      return "idle";
    case Activity::kDance:
      return "dance";
    case Activity::kTransition:
      return "transition";
  }
  return "?";
}

std::string_view to_string(SwitchReason r) {
  switch (r) {
    case SwitchReason::kMusicStarted:
      return "music started";
    case SwitchReason::kSilence:
      return "silence";
    case SwitchReason::kCut:
      return "cut";
    case SwitchReason::kTempo:
      return "tempo";
    case SwitchReason::kMeter:
      return "meter";
    case SwitchReason::kRandom:
      return "random";
    case SwitchReason::kSegmentEnd:
      return "segment end";
    case SwitchReason::kRoutine:
      return "routine";
    case SwitchReason::kRoutineEnd:
      return "routine end";
    case SwitchReason::kRoutineLost:
      return "routine lost";
  }
  return "?";
}

std::string reason_text(const TransitionEvent& e) {
  if (e.reason == SwitchReason::kRoutine) return "routine:" + e.routine;
  return std::string(to_string(e.reason));
}

// A transition being computed on the worker: where and how the target segment will play.
struct Synthesizer::Planned {
  std::future<motion::Motion> frames;
  std::int64_t switch_frame = 0;
  int to_segment = -1;
  Quat yaw = Quat::Identity();
  Vec3 anchor = Vec3::Zero();
  Vec3 offset = Vec3::Zero();
  float rate = 1.0f;
  float tempo = 0;
  SwitchReason reason = SwitchReason::kSegmentEnd;
  std::string routine;  // kRoutine: its name
  // Cuts a showing transition short: its past ends with that transition's frames up to the
  // switch, so it can only start exactly at switch_frame.
  bool interrupts = false;
  int late_frames = 0;  // live: frames the segment played on past switch_frame, waiting
};

Synthesizer::Synthesizer(const motion::Library& library, const std::vector<Segment>& segments,
                         std::shared_ptr<const inbetween::TransitionGenerator> transitions,
                         SynthOptions options)
    : library_(&library),
      segments_(&segments),
      lookup_(segments, options.lookup),
      transitions_(std::move(transitions)),
      options_(options),
      rng_(options.seed),
      face_(FaceOptions{.seed = options.seed ^ 0x9e3779b97f4a7c15ull}),
      gate_(options.presence),
      worker_(options.worker ? options.worker : std::make_shared<TransitionWorker>()) {
  if (segments.empty()) fail("synthesizer", "the library has no segments to dance");
  if (!transitions_) fail("synthesizer", "no transition generator");
  const auto bad = [](float x) { return !std::isfinite(x) || x < 0; };
  if (bad(options_.max_rate_change) || bad(options_.max_phase_correction) ||
      bad(options_.phase_horizon_s))
    fail("synthesizer",
         "max_rate_change, max_phase_correction and phase_horizon_s must be finite and >= 0");
  for (const Segment& s : segments)
    if (s.clip < 0 || static_cast<std::size_t>(s.clip) >= library.clips.size() ||
        library.clips[static_cast<std::size_t>(s.clip)].motion.num_joints != kJoints)
      fail("synthesizer", "a segment does not name a canonical clip of the library");
  options_.lead_frames = std::clamp(options_.lead_frames, 1, kPast);
  play_counts_.assign(segments.size(), 0);
  // What the frame clock's thread fills, sized once, so that next_frame() allocates nothing
  // (the test SynthesizerAllocations): pick()'s and idle_pose_affinity()'s buffers, the gap,
  // the dropped jobs, rejoin_late()'s motions, and room for the first switches (update()
  // makes more before they are needed).
  pick_scratch_ = lookup_.pick_scratch();
  affinity_.reserve(segments.size());
  gap_.reserve(static_cast<std::size_t>(kGap));
  abandoned_.reserve(4);
  events_.reserve(64);
  late_shown_ = motion::Motion::with_size(2, kJoints, 30.0f);
  late_target_ = motion::Motion::with_size(2, kJoints, 30.0f);
  // The first frame of every idle segment, for idle_pose_sigma: joint-major, then w/x/y/z,
  // then segment.
  for (std::size_t i = 0; i < segments.size(); ++i)
    if (segments[i].idle) idle_ids_.push_back(static_cast<int>(i));
  const std::size_t idle_count = idle_ids_.size();
  idle_distance_.reserve(idle_count);
  idle_first_.resize(static_cast<std::size_t>(kJoints - 1) * 4 * idle_count);
  for (std::size_t k = 0; k < idle_count; ++k) {
    const Segment& s = segments[static_cast<std::size_t>(idle_ids_[k])];
    const motion::Motion& m = library.clips[static_cast<std::size_t>(s.clip)].motion;
    for (int j = 1; j < kJoints; ++j) {
      const Quat q = m.rotation(s.begin, j);
      float* at = idle_first_.data() + static_cast<std::size_t>(j - 1) * 4 * idle_count;
      at[k] = q.w(), at[idle_count + k] = q.x(), at[2 * idle_count + k] = q.y(),
      at[3 * idle_count + k] = q.z();
    }
  }
  unseen_.assign(segments.size(), 1.0f);
  shown_.resize(library.clips.size());
  clip_segments_.resize(library.clips.size());
  for (std::size_t i = 0; i < segments.size(); ++i) {
    const std::size_t c = static_cast<std::size_t>(segments[i].clip);
    if (shown_[c].empty())
      shown_[c].assign(static_cast<std::size_t>(library.clips[c].motion.num_frames), 0);
    clip_segments_[c].push_back(static_cast<int>(i));
  }
  int first = pick(music_);  // music_ says "no music": an idle segment
  if (first < 0) first = 0;
  Pose origin;
  origin.rotations.fill(Quat::Identity());
  start_segment(first, origin, true);
  activity_ =
      (*segments_)[static_cast<std::size_t>(first)].idle ? Activity::kIdle : Activity::kDance;
}

// Jobs hold pointers into the library, and a shared worker (SynthOptions::worker) may outlive
// this synthesizer, and so the library: wait for this one's jobs.
Synthesizer::~Synthesizer() {
  if (planned_ && planned_->frames.valid()) planned_->frames.wait();
  for (auto& f : abandoned_)
    if (f.valid()) f.wait();
}

bool Synthesizer::plan_contradicts_music() const {
  if (!planned_) return false;
  const bool to_idle =
      planned_->to_segment != routine_index() && segment_at(planned_->to_segment).idle;
  return to_idle == heard_music_;
}

void Synthesizer::cancel_planned() {
  if (planned_->to_segment != routine_index())
    --play_counts_[static_cast<std::size_t>(planned_->to_segment)];
  // The worker cannot be stopped; its answer is dropped when it comes. It is kept to count
  // the dropped jobs still computing (update() allows one).
  abandoned_.push_back(std::move(planned_->frames));
  spare_plan_ = std::move(planned_);
}

std::span<const float> Synthesizer::idle_pose_affinity() {
  // Local rotations below the hips (the hips' yaw and place are aligned at the switch), one
  // joint at a time over all idle segments, so the loop runs over contiguous floats.
  const Pose& now = history_.back();
  const std::size_t n = idle_ids_.size();
  idle_distance_.assign(n, 0.0f);
  for (int j = 1; j < kJoints; ++j) {
    const Quat& c = now.rotations[static_cast<std::size_t>(j)];
    const float* q = idle_first_.data() + static_cast<std::size_t>(j - 1) * 4 * n;
    for (std::size_t k = 0; k < n; ++k) {
      const float dot =
          std::abs(q[k] * c.w() + q[n + k] * c.x() + q[2 * n + k] * c.y() + q[3 * n + k] * c.z());
      // 2 sqrt(2 (1 - |dot|)): the angle between the two rotations for small angles (within
      // 2 % up to 0.7 rad), without an acos per joint.
      idle_distance_[k] += 2.0f * std::sqrt(std::max(0.0f, 2.0f * (1.0f - dot)));
    }
  }
  affinity_.assign(segments_->size(), 1.0f);
  const float scale = 1.0f / (static_cast<float>(kJoints - 1) * options_.idle_pose_sigma);
  for (std::size_t k = 0; k < n; ++k) {
    const float x = idle_distance_[k] * scale;
    // Never 0: some segment must stay pickable.
    affinity_[static_cast<std::size_t>(idle_ids_[k])] = std::max(1e-6f, std::exp(-x * x));
  }
  return affinity_;
}

int Synthesizer::pick(const analysis::Descriptor& d) {
  const bool match_pose = d.type == analysis::MusicType::kNone && options_.idle_pose_sigma > 0 &&
                          !history_.empty() && !idle_ids_.empty();
  const std::span<const float> affinity =
      match_pose ? idle_pose_affinity() : std::span<const float>{};
  const int i = lookup_.pick(d, rng_, pick_scratch_, play_counts_, unseen_, affinity);
  if (i >= 0) ++play_counts_[static_cast<std::size_t>(i)];
  return i;
}

Pose Synthesizer::sample(int segment, double position) const {
  const Segment& s = segment_at(segment);
  // Past the segment's end the clip goes on (a transition may still be computing).
  return sample_clip(library_->clips[static_cast<std::size_t>(s.clip)].motion, s.begin, position,
                     {yaw_, anchor_, offset_});
}

void Synthesizer::add_idle_layer(Pose& p) const {
  if (activity_ == Activity::kIdle) add_breath(p, frame_, options_.idle_breath);
}

void Synthesizer::start_segment(int segment, const Pose& from, bool align) {
  segment_ = segment;
  position_ = 0;
  segment_seconds_ = 0;
  if (!align) return;
  const Segment& s = segment_at(segment);
  const motion::Motion& m = library_->clips[static_cast<std::size_t>(s.clip)].motion;
  yaw_ = yaw_between(inbetween::facing_direction(m.rotation(s.begin, 0)),
                     inbetween::facing_direction(from.rotations[0]));
  anchor_ = m.root_translation[static_cast<std::size_t>(s.begin)];
  anchor_.y() = 0;
  offset_ = from.root;
  offset_.y() = 0;
}

float Synthesizer::tempo_rate(const Segment& s) const {
  if (s.idle || s.pulse_bpm <= 0 || music_.tempo_bpm <= 0) return 1.0f;
  float base = 1.0f, best_err = 1e9f;
  for (float k : LookupOptions{}.pulse_ratios) {
    const float r = music_.tempo_bpm / (s.pulse_bpm * k);
    const float err = std::abs(std::log(r));
    if (err < best_err) best_err = err, base = r;
  }
  return std::clamp(base, 1.0f - options_.max_rate_change, 1.0f + options_.max_rate_change);
}

void Synthesizer::choose_rate() {
  rate_ = 1.0f;
  if (segment_ < 0 || activity_ != Activity::kDance || music_.tempo_bpm <= 0) return;
  const Segment& s = segment_at(segment_);
  if (s.pulse_bpm <= 0) return;
  const float lo = 1.0f - options_.max_rate_change, hi = 1.0f + options_.max_rate_change;
  const float base = tempo_rate(s);
  rate_ = base;
  if (!options_.beat_sync || music_.next_beat_s < 0) return;
  // Phase: the next kinematic beat of the segment should land on a music beat. Time to it at
  // the base rate, against the time to the next music beat, modulo the beat period; half the
  // error is taken out over the next phase_horizon_s (or until that beat, if later), within
  // max_phase_correction of the base rate: a phase-locked loop, re-aimed every hop.
  const double now = frame_ / 30.0 + options_.stream_offset_s;
  const double period = 60.0 / music_.tempo_bpm;
  double to_music = music_.next_beat_s - now;
  if (to_music < 0) to_music += period * std::ceil(-to_music / period);
  const auto next =
      std::upper_bound(s.beats.begin(), s.beats.end(), static_cast<int>(std::floor(position_)));
  if (next == s.beats.end()) return;
  const double to_kin = (*next - position_) / (30.0 * base);
  if (to_kin < 0.1) return;  // too close to steer
  double error = std::fmod(to_kin - to_music, period);
  if (error > period / 2) error -= period;
  if (error < -period / 2) error += period;
  const double horizon = std::max(to_kin, static_cast<double>(options_.phase_horizon_s));
  const double target = std::max(0.05, horizon - 0.5 * error);
  const float c = options_.max_phase_correction;
  const float steer = std::clamp(static_cast<float>(horizon / target), 1.0f - c, 1.0f + c);
  rate_ = std::clamp(base * steer, lo, hi);
}

void Synthesizer::plan_transition(int to_segment, SwitchReason reason, int exact_lead) {
  // Silence, music or a cut may cut a showing transition short (update()); nothing else
  // plans during one.
  const bool interrupt = !gap_.empty();
  if (to_segment < 0 || planned_ || (interrupt && !is_reaction(reason))) return;
  int lead = exact_lead >= 0 ? std::clamp(exact_lead, 1, kPast) : options_.lead_frames;
  if (interrupt && gap_.size() - gap_index_ <= static_cast<std::size_t>(lead))
    return;           // it ends first anyway
  cut_heard_s_ = -1;  // any jump from here on answers a cut heard before it
  // Reactions (music started, silence, a cut) go at once; other jumps wait for a beat to land
  // on. After a cut the beat grid is the old song's, so there is none to wait for yet.
  if (exact_lead < 0 && !is_reaction(reason) && options_.beat_sync && music_.tempo_bpm > 0 &&
      music_.next_beat_s >= 0 && music_.type != analysis::MusicType::kNone) {
    // Land the new segment's first kinematic beat on a music beat (its first frame, if it has
    // none): wait up to one beat more than the worker needs. The phase lock then has only
    // drift to take out, not a whole entry's misalignment.
    const double period = 60.0 / music_.tempo_bpm;
    const Segment& next = segment_at(to_segment);
    const double first_beat_s = options_.align_entry && !next.beats.empty()
                                    ? next.beats.front() / (30.0 * tempo_rate(next))
                                    : 0.0;
    const double end = (frame_ + lead + kGap) / 30.0 + options_.stream_offset_s + first_beat_s;
    double wait = std::fmod(music_.next_beat_s - end, period);
    if (wait < 0) wait += period;
    // ... but never past the end of the clip the current segment is cut from.
    const Segment& seg = segment_at(segment_);
    const int clip_frames = library_->clips[static_cast<std::size_t>(seg.clip)].motion.num_frames;
    const int room =
        static_cast<int>((clip_frames - 1 - seg.begin - position_) / std::max(rate_, 0.01f));
    const int extra =
        std::min(static_cast<int>(std::lround(wait * 30.0)), std::max(0, room - lead));
    lead = std::min(kPast, lead + extra);
  }
  // Past: what has been shown, then the `lead` frames the current segment will still show
  // while the worker computes (the rate is frozen until the switch, so they are exact). Only
  // what is cheap is done here, on the frame clock's thread: the shown frames are copied, and
  // one pose (the last of the lead, where the target is placed) is sampled. The worker samples
  // the other lead frames and the target's (TransitionWorker's first comment).
  TransitionJob job;
  const int from_history = kPast - lead;
  const int have = static_cast<int>(history_.size());
  for (int i = 0; i < from_history; ++i) {
    const int h = have - from_history + i;
    job.past[static_cast<std::size_t>(job.past_frames++)] =
        h >= 0 ? history_[static_cast<std::size_t>(h)]
               : (have > 0 ? history_.front() : sample(segment_, position_));
  }
  const std::int64_t now = frame_;
  Pose last_lead;
  if (interrupt) {  // the transition's own next frames, as they will show
    std::copy(gap_.begin() + static_cast<std::ptrdiff_t>(gap_index_),
              gap_.begin() + static_cast<std::ptrdiff_t>(gap_index_) + lead,
              job.past.begin() + job.past_frames);
    job.past_frames += lead;
    last_lead = job.past[static_cast<std::size_t>(job.past_frames - 1)];
  } else {
    const Segment& from = segment_at(segment_);
    job.lead = {.clip = &library_->clips[static_cast<std::size_t>(from.clip)].motion,
                .begin = from.begin,
                .position = position_,
                .rate = rate_,
                .at = {yaw_, anchor_, offset_},
                .frame0 = now,
                .breath = activity_ == Activity::kIdle ? options_.idle_breath : 0.0f,
                .frames = lead};
    last_lead = sample(segment_, position_ + rate_ * static_cast<float>(lead - 1));
    frame_ = now + lead - 1;
    add_idle_layer(last_lead);
    frame_ = now;
  }
  // Target: the new segment's first frames, placed where and as the dancer faces at the end
  // of the past, at the rate it will play.
  std::unique_ptr<Planned> plan =
      spare_plan_ ? std::move(spare_plan_) : std::make_unique<Planned>();
  *plan = Planned{};
  plan->to_segment = to_segment;
  plan->switch_frame = now + lead;
  plan->reason = reason;
  // (Routines are entered from update(), off the frame clock: the name may allocate.)
  if (reason == SwitchReason::kRoutine)
    plan->routine = routines_[static_cast<std::size_t>(routine_)].name;
  plan->tempo = music_.tempo_bpm;
  plan->interrupts = interrupt;
  const Quat keep_yaw = yaw_;
  const Vec3 keep_anchor = anchor_, keep_offset = offset_;
  const int keep_segment = segment_;
  const double keep_position = position_, keep_seconds = segment_seconds_;
  const Activity keep_activity = activity_;
  const float keep_rate = rate_;
  start_segment(to_segment, last_lead, true);
  activity_ = segment_at(to_segment).idle ? Activity::kIdle : Activity::kDance;
  // The phase is aimed from the new segment's first frame, after the gap, not from now.
  frame_ = now + lead + kGap;
  choose_rate();
  frame_ = now;
  plan->yaw = yaw_;
  plan->anchor = anchor_;
  plan->offset = offset_;
  plan->rate = rate_;
  const Segment& to = segment_at(to_segment);
  job.target = {.clip = &library_->clips[static_cast<std::size_t>(to.clip)].motion,
                .begin = to.begin,
                .position = 0,
                .rate = rate_,
                .at = {yaw_, anchor_, offset_},
                .frame0 = now + lead + kGap,
                .breath = to.idle ? options_.idle_breath : 0.0f,
                .frames = kFuture};
  yaw_ = keep_yaw, anchor_ = keep_anchor, offset_ = keep_offset;
  segment_ = keep_segment, activity_ = keep_activity, rate_ = keep_rate;
  position_ = keep_position, segment_seconds_ = keep_seconds;
  job.generator = transitions_;
  job.seam_blend_frames = options_.seam_blend_frames;
  job.plant_feet = options_.plant_feet;
  // The one step that allocates on this thread: the hand-off to the worker.
  plan->frames = worker_->submit(std::move(job));
  planned_ = std::move(plan);
  ++plans_made_;
}

void Synthesizer::set_routines(std::vector<BoundRoutine> routines) {
  for (const BoundRoutine& r : routines)
    if (r.clip < 0 || static_cast<std::size_t>(r.clip) >= library_->clips.size() ||
        library_->clips[static_cast<std::size_t>(r.clip)].motion.num_joints != kJoints)
      fail("synthesizer",
           "routine \"" + r.name + "\" does not name a canonical clip of the library");
  routines_ = std::move(routines);
  shown_.resize(library_->clips.size());
}

void Synthesizer::set_song_position(const std::optional<analysis::SongMatch>& song) {
  song_ = song;
}

int Synthesizer::routine() const {
  const bool entering = planned_ && planned_->to_segment == routine_index();
  return segment_ == routine_index() || entering ? routine_ : -1;
}

std::optional<double> Synthesizer::song_now() const {
  if (!song_) return std::nullopt;
  return song_->position_s + (frame_ / 30.0 + options_.stream_offset_s - song_->time_s);
}

// The routines' part of a hop: enter one when its range comes, follow the song while it
// plays, leave at its end or when the song is lost. True when it decided the hop (the
// improvisation's own decisions then wait).
bool Synthesizer::update_routine() {
  if (routines_.empty()) return false;
  const double now = frame_ / 30.0 + options_.stream_offset_s;
  const std::optional<double> song = song_now();
  if (segment_ == routine_index()) {
    const BoundRoutine& r = routines_[static_cast<std::size_t>(routine_)];
    // Silence is answered at once, as out of improvisation: the locator's 8 s window goes on
    // matching the song for seconds after it stops.
    if (!heard_music_) {
      plan_transition(pick(music_), SwitchReason::kSilence);
      return true;
    }
    const bool located = song && song_->track == r.track;
    if (located) song_seen_s_ = now;
    // Where the song is: located, else carried on by the routine's own clock.
    const double clip_s = (routine_segment_.begin + position_) / 30.0;
    const double at = located ? *song : r.start_s + clip_s - r.clip_start_s;
    const double error = (r.clip_start_s + at - r.start_s - clip_s) * 30.0;  // frames behind
    // A jump (the song was sought) or a song lost for long: leave, and enter again if the
    // range still plays.
    const bool after_cut =
        last_cut_s_ >= 0 && music_.time_s - last_cut_s_ <= options_.routine_cut_window_s;
    const double grace = after_cut ? options_.routine_cut_grace_s : options_.routine_grace_s;
    if (now - song_seen_s_ > grace || std::abs(error) > 30.0) {
      plan_transition(pick(music_), SwitchReason::kRoutineLost);
      return true;
    }
    // Follow the song: half the error out over the next hop (9 frames).
    const float m = options_.routine_max_rate_change;
    rate_ = std::clamp(static_cast<float>(1.0 + 0.5 * error / 9.0), 1.0f - m, 1.0f + m);
    // Leave so that the exit transition's first frame is the range's end.
    const int left = static_cast<int>(std::lround((r.end_s - at) * 30.0));
    if (left <= kPast)
      plan_transition(pick(music_), SwitchReason::kRoutineEnd,
                      std::max(left, options_.lead_frames));
    return true;
  }
  // No entry in silence either, though the locator may still place the song's last seconds.
  if (!song || !heard_music_) return false;
  bool soon = false;
  for (std::size_t i = 0; i < routines_.size(); ++i) {
    const BoundRoutine& r = routines_[i];
    if (r.track != song_->track) continue;
    // Frames until the entry transition must start for the routine's first frame to show
    // at start_s: the transition fills the second before the range.
    const int until = static_cast<int>(std::lround((r.start_s - *song) * 30.0)) - kGap;
    if (until > kPast) {
      // Coming within two hops of the window: no other jump now, so none is still
      // playing when the entry is due.
      soon |= until <= kPast + 2 * 9 + kGap + options_.lead_frames;
      continue;
    }
    const int lead = std::max(until, options_.lead_frames);
    const double first_s = *song + (lead + kGap) / 30.0;  // song time of its first frame
    if (first_s > r.end_s - 1.0) continue;                // too little of the range left
    const motion::Motion& m = library_->clips[static_cast<std::size_t>(r.clip)].motion;
    Segment s;
    s.clip = r.clip;
    s.begin =
        std::clamp(static_cast<int>(std::lround((r.clip_start_s + first_s - r.start_s) * 30.0)), 0,
                   m.num_frames - 2);
    s.end = m.num_frames;
    s.dance = true;
    s.style = library_->clips[static_cast<std::size_t>(r.clip)].info.style;
    routine_segment_ = std::move(s);
    routine_ = static_cast<int>(i);
    song_seen_s_ = now;
    plan_transition(routine_index(), SwitchReason::kRoutine, lead);
    return true;
  }
  if (soon) choose_rate();
  return soon;
}

void Synthesizer::update(const analysis::Descriptor& heard) {
  // Room for the switches to come, made at a hop so that no switch frame grows the record.
  if (events_.capacity() - events_.size() < 4) events_.reserve(2 * events_.capacity() + 4);
  music_ = gate_.apply(heard);
  const analysis::Descriptor& d = music_;
  face_.update(d, activity_ != Activity::kIdle);
  heard_music_ = d.type != analysis::MusicType::kNone;
  // At most one dropped worker still computing: music that flickers on and off cannot pile
  // them up; past that the planned transition is kept and answered when it ends. Offline the
  // dropped one is waited for, so whether a plan is dropped never depends on thread timing.
  if (options_.wait_for_worker)
    for (auto& f : abandoned_) f.wait();
  std::erase_if(abandoned_, [](const auto& f) {
    return f.wait_for(std::chrono::seconds(0)) == std::future_status::ready;
  });
  if (gap_.empty() && abandoned_.empty() && plan_contradicts_music()) cancel_planned();
  if (d.cut) cut_heard_s_ = last_cut_s_ = d.time_s;
  // A new analyzer (the input rate changed) restarted time.
  if (d.time_s < cut_heard_s_) cut_heard_s_ = -1;
  if (d.time_s < last_cut_s_) last_cut_s_ = -1;
  // Silence while a transition into a dance shows: leave it for idle now rather than dance its
  // last second first (a jump that began just before the music stopped). Music while a
  // transition into idle shows (idle to idle, or a dance's way to idle): leave it for a dance
  // now, rather than wait up to a second for its end.
  // Not a transition that was itself such an interrupt: music that flickers every hop would
  // then keep the dancer in transitions without end.
  if (!planned_ && !gap_.empty() && !gap_interrupted_ && abandoned_.empty() &&
      segment_ != routine_index() && segment_at(segment_).idle == heard_music_ &&
      gap_.size() - gap_index_ > static_cast<std::size_t>(options_.lead_frames))
    plan_transition(pick(d), heard_music_ ? SwitchReason::kMusicStarted : SwitchReason::kSilence);
  // A cut while a jump picked for the old music waits for its beat, or shows: that jump is
  // left and the cut answered at the lead. Waiting for its end and then for the new segment's
  // min_cut_segment_s took up to 2.3 s (bench_reaction).
  if (d.cut && options_.react_to_cuts && options_.cut_interrupts_jumps && heard_music_ &&
      abandoned_.empty()) {
    if (planned_ && gap_.empty() && picked_for_old_music(planned_->reason)) cancel_planned();
    // (segment_seconds_ is 0 while a transition shows: a wait after a jump rules this out.)
    if (!planned_ && !gap_.empty() && !events_.empty() &&
        picked_for_old_music(events_.back().reason) &&
        segment_seconds_ >= options_.min_cut_segment_s &&
        gap_.size() - gap_index_ > static_cast<std::size_t>(options_.lead_frames))
      plan_transition(pick(d), SwitchReason::kCut);
  }
  if (planned_ || !gap_.empty()) return;  // one transition at a time
  if (update_routine()) return;
  if (activity_ == Activity::kIdle && heard_music_) {
    plan_transition(pick(d), SwitchReason::kMusicStarted);
  } else if (activity_ == Activity::kDance && !heard_music_) {
    plan_transition(pick(d), SwitchReason::kSilence);
  } else if (activity_ == Activity::kDance && heard_music_) {
    const float bars = static_cast<float>(segment_seconds_) * std::max(d.tempo_bpm, 60.0f) / 240.0f;
    const bool tempo_moved =
        d.tempo_bpm > 0 && segment_tempo_ > 0 &&
        std::abs(d.tempo_bpm - segment_tempo_) > options_.tempo_change * segment_tempo_;
    std::uniform_real_distribution<float> coin(0.0f, 1.0f);
    // A cut heard while a transition showed, or early in a segment, is answered when it can
    // be, within kCutPatience_s.
    if (cut_heard_s_ >= 0 && d.time_s - cut_heard_s_ > kCutPatience_s) cut_heard_s_ = -1;
    if (cut_heard_s_ >= 0 && options_.react_to_cuts &&
        segment_seconds_ >= options_.min_cut_segment_s) {
      // The music changed (a song cut, or a section inside one): move on at once. The target
      // is picked for the tempo heard so far; a "tempo" jump follows if the new song's differs.
      plan_transition(pick(d), SwitchReason::kCut);
    } else if (tempo_moved && segment_seconds_ >= options_.min_segment_s &&
               !lookup_.tempo_fits((*segments_)[static_cast<std::size_t>(segment_)], d.tempo_bpm)) {
      plan_transition(pick(d), SwitchReason::kTempo);
    } else if (segment_seconds_ >= options_.min_segment_s && lookup_.offers_meter(d) &&
               !lookup_.meter_fits((*segments_)[static_cast<std::size_t>(segment_)], d)) {
      // Triple time heard while a 4/4 dance plays, or the other way round.
      plan_transition(pick(d), SwitchReason::kMeter);
    } else if (bars >= options_.min_bars &&
               !(*segments_)[static_cast<std::size_t>(segment_)].plays_to_end &&
               coin(rng_) < options_.jump_probability) {
      plan_transition(pick(d), SwitchReason::kRandom);
    } else {
      choose_rate();
    }
  }
}

Pose Synthesizer::advance_segment() {
  Pose p = sample(segment_, position_);
  {
    const Segment& seg = segment_at(segment_);
    const int n = library_->clips[static_cast<std::size_t>(seg.clip)].motion.num_frames;
    shown_clip_ = seg.clip;
    shown_frame_ = std::min(n - 1, seg.begin + static_cast<int>(std::lround(position_)));
    mark_shown(shown_clip_, shown_frame_);
  }
  add_idle_layer(p);
  position_ += rate_;
  segment_seconds_ += 1.0 / 30.0;
  const Segment& s = segment_at(segment_);
  // Near the segment's end: move on to another, planned once this frame is out.
  // (With beat sync the transition may wait up to a beat longer, played on into the clip.)
  const int margin = options_.lead_frames + 1;
  segment_ending_ = !planned_ && position_ + rate_ * margin >= s.frames();
  return p;
}

void Synthesizer::rejoin_late(motion::Motion& gap) {
  // The gap was made to follow the frame before switch_frame, but the segment played on for
  // late_frames more: started as it is, it would jump back that far (a step of 2-5 rad/s per
  // bone in a 100 ms frame, seen live). So the gap's first late_frames are dropped (as many
  // as leave 20), and the target still shows at its planned frame, on its beat. The rest is
  // blended onto the frames shown, over 10 frames whatever seam_blend_frames says, and its
  // end again onto the target's first frames, as the worker made them, so it still joins the
  // target.
  ++late_switches_;
  late_frames_ += planned_->late_frames;
  if (history_.size() < 2) return;
  const int skip = std::clamp(planned_->late_frames, 0, gap.num_frames - 20);
  if (skip > 0) {  // gap.slice(skip, num_frames), in place
    const auto joints = static_cast<std::ptrdiff_t>(gap.num_joints);
    gap.rotations.erase(gap.rotations.begin(), gap.rotations.begin() + skip * joints);
    gap.root_translation.erase(gap.root_translation.begin(), gap.root_translation.begin() + skip);
    if (!gap.joint_translation.empty())
      gap.joint_translation.erase(gap.joint_translation.begin(),
                                  gap.joint_translation.begin() + skip * joints);
    gap.num_frames -= skip;
  }
  // The last two frames shown, and the target's first two (into motions made once).
  write_pose(history_[history_.size() - 2], late_shown_, 0);
  write_pose(history_.back(), late_shown_, 1);
  const Segment& to = segment_at(planned_->to_segment);
  const Stretch head = {.clip = &library_->clips[static_cast<std::size_t>(to.clip)].motion,
                        .begin = to.begin,
                        .position = 0,
                        .rate = planned_->rate,
                        .at = {planned_->yaw, planned_->anchor, planned_->offset},
                        .frame0 = planned_->switch_frame + kGap,
                        .breath = to.idle ? options_.idle_breath : 0.0f,
                        .frames = 2};
  for (int i = 0; i < head.frames; ++i) write_pose(head.frame(i), late_target_, i);
  inbetween::blend_seams(late_shown_, gap, late_target_, {.frames = 10});
}

void Synthesizer::mark_shown(int clip, int frame) {
  if (shown_[static_cast<std::size_t>(clip)].empty()) return;  // a routine's own clip: no segments
  char& seen = shown_[static_cast<std::size_t>(clip)][static_cast<std::size_t>(frame)];
  if (seen) return;
  seen = 1;
  for (int i : clip_segments_[static_cast<std::size_t>(clip)]) {
    const Segment& s = (*segments_)[static_cast<std::size_t>(i)];
    if (frame >= s.begin && frame < s.end)
      unseen_[static_cast<std::size_t>(i)] = std::max(
          0.0f, unseen_[static_cast<std::size_t>(i)] - 1.0f / static_cast<float>(s.frames()));
  }
}

Pose Synthesizer::next_frame() {
  Pose out;
  const bool switch_due =
      planned_ && frame_ >= planned_->switch_frame &&
      (options_.wait_for_worker ||
       planned_->frames.wait_for(std::chrono::seconds(0)) == std::future_status::ready);
  if (planned_ && planned_->interrupts && !switch_due && frame_ >= planned_->switch_frame) {
    // Live, its worker late: starting it later would jump back to the frame it was planned
    // from. The showing transition plays out instead, and its end answers the silence; a cut
    // is held again, to be answered once the segment has shown min_cut_segment_s.
    if (planned_->reason == SwitchReason::kCut) cut_heard_s_ = music_.time_s;
    cancel_planned();
  }
  if (planned_ && !planned_->interrupts && !switch_due && frame_ >= planned_->switch_frame)
    ++planned_->late_frames;
  if (!gap_.empty() && !switch_due) {
    shown_clip_ = shown_frame_ = -1;
    out = gap_[gap_index_++];
    if (gap_index_ == gap_.size()) {
      gap_.clear();
      gap_index_ = 0;
      activity_ = segment_at(segment_).idle ? Activity::kIdle : Activity::kDance;
      // Music that started or stopped during the transition is answered now, not at the
      // next hop.
      gap_ended_ = true;
    }
  } else if (switch_due) {
    // A transition cut short by silence or a cut ends here; the new one starts from where it was.
    // The segment it was heading for showed nothing, so it gives its play count back.
    if (planned_->interrupts && segment_ != routine_index() &&
        play_counts_[static_cast<std::size_t>(segment_)] > 0)
      --play_counts_[static_cast<std::size_t>(segment_)];
    motion::Motion m = planned_->frames.get();
    if (planned_->late_frames > 0) rejoin_late(m);
    gap_index_ = 0;
    gap_.resize(static_cast<std::size_t>(m.num_frames));
    for (int f = 0; f < m.num_frames; ++f) {
      std::copy(m.frame(f).begin(), m.frame(f).end(),
                gap_[static_cast<std::size_t>(f)].rotations.begin());
      gap_[static_cast<std::size_t>(f)].root = m.root_translation[static_cast<std::size_t>(f)];
    }
    events_.push_back({frame_, segment_, planned_->to_segment, planned_->reason,
                       transitions_->learned(), std::move(planned_->routine)});
    gap_interrupted_ = planned_->interrupts;
    // The new segment starts right after the gap, placed as planned.
    segment_ = planned_->to_segment;
    position_ = 0;
    segment_seconds_ = 0;
    yaw_ = planned_->yaw, anchor_ = planned_->anchor, offset_ = planned_->offset;
    rate_ = planned_->rate;
    segment_tempo_ = planned_->tempo;
    spare_plan_ = std::move(planned_);
    activity_ = Activity::kTransition;
    shown_clip_ = shown_frame_ = -1;
    out = gap_[gap_index_++];
  } else {
    // Also when a planned switch is due but the worker is late: the segment plays on.
    out = advance_segment();
  }
  out.face = face_.next_frame();
  history_.push_back(out);
  ++frame_;
  if (gap_ended_) {
    gap_ended_ = false;
    if (segment_ == routine_index()) {
      // A routine follows the song, not the music type (update_routine decides).
    } else if (activity_ == Activity::kIdle && heard_music_) {
      plan_transition(pick(music_), SwitchReason::kMusicStarted);
    } else if (activity_ == Activity::kDance && !heard_music_) {
      plan_transition(pick(music_), SwitchReason::kSilence);
    }
  }
  if (segment_ending_) {
    segment_ending_ = false;
    analysis::Descriptor d = music_;  // the same kind: idle stays idle
    if (activity_ == Activity::kIdle) d.type = analysis::MusicType::kNone;
    plan_transition(pick(d), SwitchReason::kSegmentEnd);
  }
  return out;
}

void write_pose(const Pose& pose, motion::Motion& m, int f) {
  std::copy(pose.rotations.begin(), pose.rotations.end(), m.frame(f).begin());
  m.root_translation[static_cast<std::size_t>(f)] = pose.root;
}

motion::Motion to_motion(std::span<const Pose> poses) {
  motion::Motion m = motion::Motion::with_size(static_cast<int>(poses.size()), kJoints, 30.0f);
  for (std::size_t f = 0; f < poses.size(); ++f) write_pose(poses[f], m, static_cast<int>(f));
  return m;
}

motion::Motion dance_offline(Synthesizer& dancer, std::span<const analysis::Descriptor> hops,
                             int frames, const std::function<void(int)>& after_frame,
                             std::span<const std::optional<analysis::SongMatch>> songs,
                             std::vector<FaceWeights>* faces) {
  if (!songs.empty() && songs.size() != hops.size())
    fail("dance", "one song position per hop expected");
  motion::Motion m = motion::Motion::with_size(std::max(0, frames), kJoints, 30.0f);
  if (faces) faces->assign(static_cast<std::size_t>(std::max(0, frames)), FaceWeights{});
  std::size_t next = 0;
  for (int f = 0; f < frames; ++f) {
    while (next < hops.size() && hops[next].time_s <= f / 30.0) {
      if (!songs.empty()) dancer.set_song_position(songs[next]);
      dancer.update(hops[next++]);
    }
    const Pose pose = dancer.next_frame();
    write_pose(pose, m, f);
    if (faces) (*faces)[static_cast<std::size_t>(f)] = pose.face;
    if (after_frame) after_frame(f);
  }
  return m;
}

}  // namespace dancecraft::synth
