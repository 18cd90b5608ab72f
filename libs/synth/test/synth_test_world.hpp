#pragma once
// The small library the synthesizer's tests dance: two dances (salsa, waltz) of flapping arms
// and an idle, cut into segments, with the SLERP fallback for transitions (no weights).
#include <memory>
#include <vector>

#include "dancecraft/inbetween/transition_net.hpp"
#include "dancecraft/synth/segments.hpp"
#include "synth_test_clips.hpp"

namespace dancecraft::synth::test {

struct World {
  motion::Library lib;
  std::vector<Segment> segments;
  std::shared_ptr<const inbetween::TransitionGenerator> slerp =
      std::make_shared<inbetween::TransitionGenerator>("/nonexistent/weights.safetensors");
  World() {
    using motion::ClipKind;
    lib.clips.push_back(clip("d/a", ClipKind::kDance, "salsa", flapping(1.0f, 20.0f, 1.4f)));
    lib.clips.push_back(clip("d/b", ClipKind::kDance, "waltz", flapping(1.6f, 20.0f, 1.2f)));
    lib.clips.push_back(clip("i/stand", ClipKind::kIdle, "idle", flapping(0.0f, 10.0f)));
    segments = cut_segments(lib);
  }
};

}  // namespace dancecraft::synth::test
