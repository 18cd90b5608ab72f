#pragma once
// The synthesizer's material: every library clip cut into overlapping segments, each with the
// descriptors the lookup matches against the music (motion pulse tempo, kinetic energy,
// style) and whether it is idle (a low-motion standing stretch).
#include <string>
#include <string_view>
#include <vector>

#include "dancecraft/motion/library.hpp"

namespace dancecraft::synth {

struct SegmentOptions {
  float length_s = 6.0f;  // each segment's length
  float hop_s = 2.0f;     // a segment starts every hop
  // Idle: mean body-frame joint speed and horizontal hips speed below these (m/s), hips at
  // least this fraction of the canonical leg length above the floor (standing, not sitting).
  float idle_body_speed = 0.12f;
  float idle_travel_speed = 0.15f;
  float idle_min_hips_height = 0.85f;
};

struct Segment {
  int clip = -1;  // index into Library::clips
  int begin = 0;  // frames [begin, end) of that clip
  int end = 0;
  float pulse_bpm = 0;       // motion_tempo of the body-frame speed (0: none found)
  float pulse_strength = 0;  // its autocorrelation
  float energy = 0;          // mean body-frame joint speed, m/s
  float travel = 0;          // mean horizontal hips speed, m/s
  bool idle = false;
  bool dance = false;  // cut from a dance clip (else idle or transition material)
  std::string style;   // the clip's style
  // The metre the style is danced in (beats_per_bar_of_style): 3, 4, or 0 where the dance
  // keeps no bar (free-form modern dance) or for idle material.
  int beats_per_bar = 0;
  std::vector<int> beats;  // kinematic beats, frames relative to begin
  // The clip's last segment of its kind (dance, or idle): no later segment covers its tail,
  // so the dancer plays it to its end instead of jumping out at random (else the clip's
  // last seconds would show only when a coin came up the other way).
  bool plays_to_end = false;

  int frames() const { return end - begin; }
};

// Beats to the bar a dance style is danced in: 3 for waltzes, 0 for free-form styles (modern
// dance, ballet: no bar to clash with), 4 for the rest (ballroom and Latin 4/4 and 2/4, and
// the freestyle sources' eight-counts).
int beats_per_bar_of_style(std::string_view style);

// Segments of every dance and idle clip, and the idle stretches of every other clip: one
// every hop, plus one ending at the clip's last frame. Clips shorter than one segment give one
// segment of their whole length.
std::vector<Segment> cut_segments(const motion::Library& library,
                                  const SegmentOptions& options = {});

}  // namespace dancecraft::synth
