#pragma once
// Offline beat decoding of BeatNet's activations: ports of madmom's DBNDownBeatTrackingProcessor
// (bar-pointer HMM per meter, Viterbi, best meter wins) and DBNBeatTrackingProcessor (beat-only
// pointer HMM on beat + downbeat activation), with madmom's defaults as BeatNet calls them
// (ARCHITECTURE.md, section 4). The Viterbi uses the model's structure: inside a beat the
// pointer moves one state per frame with probability 1, so only the first state of each
// (beat, period) block takes a max over predecessors (details in beat_dbn.cpp).
#include <cstdint>
#include <limits>
#include <memory>
#include <span>
#include <vector>

namespace dancecraft::analysis {

struct Beat {
  double time_s = 0;      // frame / fps (frame 0 is centred on t = 0)
  int number_in_bar = 0;  // 1 = downbeat, 2..beats_per_bar; 0 from the beat-only decoder
};

struct DbnOptions {
  std::vector<int> beats_per_bar{2, 3, 4};  // one HMM per meter (downbeat decoder only)
  double min_bpm = 55.0;
  double max_bpm = 215.0;
  int num_tempi = 60;  // >= the number of integer periods -> every integer period is used
  double transition_lambda = 100.0;
  double observation_lambda = 16.0;
  // Only the frames from the first to the last one with an activation >= threshold are decoded.
  // madmom's DBNBeatTrackingProcessor defaults to 0 (no cut); both decoders here take this one.
  double threshold = 0.05;
  bool correct = true;  // move each beat to the activation peak inside its beat-state run
  double fps = 50.0;

  bool operator==(const DbnOptions&) const = default;
};

struct DbnResult {
  std::vector<Beat> beats;
  // Log-probability of the winning Viterbi path; -inf when nothing was decoded.
  double log_probability = -std::numeric_limits<double>::infinity();
  int beats_per_bar = 0;  // the winning meter (downbeat decoder); 1 for the beat-only decoder
  int first_frame = 0;    // decoded stretch [first_frame, first_frame + num_frames) after threshold
  int num_frames = 0;
};

// The HMMs (built on first use and again when the options change) and the Viterbi buffers.
// One per thread or stream; reusing it means a decode allocates nothing but the result's beats
// (once the buffers have grown to the longest input seen).
class DbnWorkspace {
 public:
  DbnWorkspace();
  ~DbnWorkspace();
  DbnWorkspace(DbnWorkspace&&) noexcept;
  DbnWorkspace& operator=(DbnWorkspace&&) noexcept;

  struct Impl;
  Impl& impl() { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

// `activations`: T x 2 row-major (beat, downbeat), BeatNet's softmax columns 0 and 1.
// Values are clamped to [0, 1] and 1 - beat - downbeat to >= 0 (float rounding of a softmax
// can push the sum just over 1, where madmom would take the log of a negative number).
// Non-finite values throw Error (madmom would silently return garbage or nothing).
// Throws Error on an odd length or invalid options.
DbnResult decode_downbeats(std::span<const float> activations, const DbnOptions& options,
                           DbnWorkspace& workspace);

// madmom DBNBeatTrackingProcessor on beat + downbeat (the same T x 2 input); beats_per_bar is
// ignored. About 1/9 of the downbeat decoder's states.
DbnResult decode_beats(std::span<const float> activations, const DbnOptions& options,
                       DbnWorkspace& workspace);

}  // namespace dancecraft::analysis
