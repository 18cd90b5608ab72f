#pragma once
// The stage: one listener and one dancer. Audio goes in as it arrives (any thread, any block
// size); the frame clock takes one pose frame every 1/30 s. analyse() drains the audio that
// came since and runs the analyzer; the next frame hands its descriptors to the dancer. Alone,
// a stage analyses inside next_frame(); the server instead runs analyse() on its analysis
// workers (set_inline_analysis(false)), so the hops of fifty kiosks falling due in the same
// frame never hold up the frame clock (a hop's cost: docs/analysis.md "Cost").
//
// A kiosk session is one stage; a gathering is one stage whose frames many viewers receive.
#include <atomic>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "dancecraft/analysis/analyzer.hpp"
#include "dancecraft/analysis/fingerprint.hpp"
#include "dancecraft/inbetween/transition_net.hpp"
#include "dancecraft/motion/library.hpp"
#include "dancecraft/server/pose_frame.hpp"
#include "dancecraft/synth/routine.hpp"
#include "dancecraft/synth/segments.hpp"
#include "dancecraft/synth/synthesizer.hpp"

namespace dancecraft::server {

struct StageOptions {
  synth::SynthOptions synth;
  analysis::AnalyzerOptions analyzer;
  // Audio waiting for the clock beyond this many seconds is dropped (oldest first) and
  // counted: a source that floods cannot grow memory or put the dance behind the music.
  double max_pending_s = 2.0;
  // The dance so far, for export: the last this many frames are kept (10 min at 30 fps).
  std::size_t record_frames = 18000;
  // Authored routines (synth/routine.hpp), their clips in the library: the stage then runs
  // the song locator on the input too, every 0.3 s on the clock's thread (its cost:
  // docs/synth.md).
  synth::RoutineSet routines;
};

// What the HUD and /api/status show.
struct StageStatus {
  std::uint32_t frames = 0;
  double time_s = 0;
  synth::Activity activity = synth::Activity::kIdle;
  std::string clip;            // the library clip shown ("" during a transition)
  std::string style;           // its style
  analysis::Descriptor music;  // the last hop's descriptor
  double input_rate = 0;
  std::uint64_t samples_in = 0, samples_dropped = 0;
  std::size_t transitions = 0;
  int late_switches = 0;  // transitions whose worker was late (synth::Synthesizer::late_switches)
  std::string routine;    // the routine playing or being entered, or ""
};

class Stage {
 public:
  // `library` and `segments` must outlive the stage.
  Stage(const motion::Library& library, const std::vector<synth::Segment>& segments,
        std::shared_ptr<const inbetween::TransitionGenerator> transitions,
        std::shared_ptr<const analysis::AnalyzerModels> models, double input_rate,
        StageOptions options = {});

  // Mono samples in [-1, 1] at the current input rate (thread-safe).
  void push_audio(std::span<const float> mono);
  // A new source with another rate: the analyzer starts over (thread-safe). Throws Error for
  // a rate outside 8 000 .. 192 000 Hz.
  void set_input_rate(double rate);
  // The frame clock's call: the descriptors analysed since the last frame go to the dancer
  // (after analysing pending audio itself when inline), then the next 30 fps frame.
  PoseFrame next_frame();
  // Analyses the audio pushed so far (any one thread at a time; thread-safe against the
  // other calls). Returns the number of descriptors it made.
  std::size_t analyse();
  bool has_pending_audio() const;  // thread-safe
  // false: next_frame() no longer analyses; someone must call analyse().
  void set_inline_analysis(bool on) { inline_analysis_ = on; }
  StageStatus status() const;  // thread-safe
  // The recorded poses, oldest first (thread-safe): what "export the dance so far" writes.
  std::vector<synth::Pose> recorded() const;

 private:
  const motion::Library* library_;
  const std::vector<synth::Segment>* segments_;
  std::shared_ptr<const analysis::AnalyzerModels> models_;
  StageOptions options_;
  synth::Synthesizer dancer_;

  mutable std::mutex audio_mutex_;  // guards pending_, rate_, counters
  std::vector<float> pending_;
  double rate_ = 0, pending_rate_ = 0;
  std::uint64_t samples_in_ = 0, samples_dropped_ = 0;

  std::atomic<bool> inline_analysis_{true};
  // The analysing thread only.
  std::unique_ptr<analysis::Analyzer> analyzer_;
  std::unique_ptr<analysis::SongLocator> locator_;  // null without routines
  std::vector<float> block_;
  std::vector<analysis::Descriptor> made_;
  double analysed_rate_ = 0;

  std::mutex ready_mutex_;  // guards ready_: descriptors made, not yet given to the dancer
  std::vector<analysis::Descriptor> ready_;
  std::optional<analysis::SongMatch> ready_song_;  // the locator's newest answer, with ready_
  bool song_ready_ = false;
  std::vector<analysis::Descriptor> hops_;  // the clock thread's copy

  mutable std::mutex status_mutex_;  // guards status_ and recorded_
  StageStatus status_;
  std::deque<synth::Pose> recorded_;
  std::uint32_t sequence_ = 0;
};

}  // namespace dancecraft::server
