#include "dancecraft/synth/segments.hpp"

#include <algorithm>
#include <cmath>

#include "dancecraft/motion/canonical.hpp"
#include "dancecraft/synth/kinematic_beats.hpp"

namespace dancecraft::synth {

namespace {

float mean_of(const std::vector<float>& v, int begin, int end) {
  double sum = 0;
  for (int i = begin; i < end; ++i) sum += v[static_cast<std::size_t>(i)];
  return end > begin ? static_cast<float>(sum / (end - begin)) : 0.0f;
}

}  // namespace

int beats_per_bar_of_style(std::string_view style) {
  if (style.find("waltz") != std::string_view::npos || style == "mazurka" || style == "minuet")
    return 3;
  // CMU's modern dance and ballet (docs/motion.md), the free-form robot and Bandai pieces
  // named after their movement rather than a count.
  for (std::string_view free :
       {"modern", "ballet", "spiral-dance", "stretch-dance", "midnight-sun", "long-dance"})
    if (style == free) return 0;
  return 4;
}

std::vector<Segment> cut_segments(const motion::Library& library, const SegmentOptions& o) {
  std::vector<Segment> out;
  const float min_hips = o.idle_min_hips_height * motion::canonical::leg_length();
  for (std::size_t c = 0; c < library.clips.size(); ++c) {
    const motion::LibraryClip& clip = library.clips[c];
    const motion::Motion& m = clip.motion;
    if (m.num_frames < 2) continue;
    const bool dance = clip.info.kind == motion::ClipKind::kDance;
    const bool idle_clip = clip.info.kind == motion::ClipKind::kIdle;
    const std::vector<float> body = kinetic_speed(m, SpeedFrame::kBody);
    const std::vector<float> smoothed =
        gaussian_smooth(kinetic_speed(m), kBeatSmoothingSeconds * m.fps);
    const std::vector<int> beats = local_minima(smoothed);
    std::vector<float> travel(static_cast<std::size_t>(m.num_frames), 0.0f);
    for (int f = 1; f < m.num_frames; ++f) {
      Vec3 d = m.root_translation[static_cast<std::size_t>(f)] -
               m.root_translation[static_cast<std::size_t>(f - 1)];
      d.y() = 0;
      travel[static_cast<std::size_t>(f)] = d.norm() * m.fps;
    }
    travel[0] = travel[1];
    const int length =
        std::min(m.num_frames, std::max(2, static_cast<int>(std::lround(o.length_s * m.fps))));
    const int hop = std::max(1, static_cast<int>(std::lround(o.hop_s * m.fps)));
    // Starts every hop, and one more ending at the clip's last frame so no tail is left out.
    std::vector<int> starts;
    for (int b = 0; b + length <= m.num_frames; b += hop) starts.push_back(b);
    if (starts.empty() || starts.back() + length < m.num_frames)
      starts.push_back(m.num_frames - length);
    const std::size_t first = out.size();
    for (int b : starts) {
      Segment s;
      s.clip = static_cast<int>(c);
      s.begin = b;
      s.end = b + length;
      s.energy = mean_of(body, b, s.end);
      s.travel = mean_of(travel, b, s.end);
      float lowest_hips = 1e9f;
      for (int f = b; f < s.end; ++f)
        lowest_hips = std::min(lowest_hips, m.root_translation[static_cast<std::size_t>(f)].y());
      s.idle = idle_clip || (s.energy < o.idle_body_speed && s.travel < o.idle_travel_speed &&
                             lowest_hips >= min_hips);
      s.dance = dance;
      // Transition material is kept only where it is idle: walking and waving are not dance.
      if (!dance && !s.idle) continue;
      const std::span<const float> window = std::span<const float>(body).subspan(
          static_cast<std::size_t>(b), static_cast<std::size_t>(length));
      MotionTempo t = motion_tempo(window, m.fps);
      // Too short for two periods at 25 BPM (a clip of a few seconds): look for faster pulses.
      if (t.bpm <= 0) t = motion_tempo(window, m.fps, 50.0f);
      s.pulse_bpm = t.bpm;
      s.pulse_strength = t.strength;
      s.style = clip.info.style;
      s.beats_per_bar = dance && !s.idle ? beats_per_bar_of_style(s.style) : 0;
      for (int beat : beats)
        if (beat >= b && beat < s.end) s.beats.push_back(beat - b);
      out.push_back(std::move(s));
    }
    // Segments are cut in order of their start: the last of each kind plays to its end.
    for (const bool idle : {false, true})
      for (std::size_t i = out.size(); i-- > first;)
        if (out[i].idle == idle) {
          out[i].plays_to_end = true;
          break;
        }
  }
  return out;
}

}  // namespace dancecraft::synth
