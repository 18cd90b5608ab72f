#pragma once
// The streaming analyzer: push PCM blocks of any size, get a Descriptor every 0.3 s hop over
// the last 3 s. No look-ahead, so it runs on a live microphone. One Analyzer per stream; the
// models are loaded once and shared read-only between analyzers (AnalyzerModels).
#include <filesystem>
#include <memory>
#include <span>
#include <vector>

#include "dancecraft/analysis/bass_onsets.hpp"
#include "dancecraft/analysis/descriptor.hpp"
#include "dancecraft/analysis/music_type.hpp"

namespace dancecraft::analysis {

struct AnalyzerModels;  // YAMNet, BeatNet, the music-type head

// Loads the weights from `models_dir` (../shared/models layout) and the repository's own
// trained heads. Throws Error naming the file on missing or corrupt weights.
std::shared_ptr<const AnalyzerModels> load_analyzer_models(const std::filesystem::path& models_dir);
// The same with the music-type head from `head_file` (must exist) instead of the repository's
// models/music_type_head.json (used when present; without it a documented rule decides).
// `head_file` = "none" loads no head: the rule decides (training, comparisons).
std::shared_ptr<const AnalyzerModels> load_analyzer_models(const std::filesystem::path& models_dir,
                                                           const std::filesystem::path& head_file);
bool has_music_type_head(const AnalyzerModels& models);
std::filesystem::path default_music_type_head();
// The repository's models/tempo_octave.json (tempo_octave.hpp), loaded when present.
bool has_tempo_octave(const AnalyzerModels& models);
std::filesystem::path default_tempo_octave();

// How the tempo is estimated from BeatNet's activations.
enum class TempoMethod {
  kComb,       // ours: phase comb over the window + Bayes filter across hops (tempo_tracker.hpp)
  kDbnWindow,  // the paper's: madmom's bar DBN on each 3 s window, tempo = 60 / median
               // inter-beat interval, median over the last 5 hops (kept for comparison)
};

struct AnalyzerOptions {
  TempoMethod tempo_method = TempoMethod::kComb;
  // kHybrid needs the trained head (models/music_type_head.json); without it the rule decides.
  MusicTypeMethod music_type_method = MusicTypeMethod::kHybrid;
  int beatnet_model = 1;  // 1, 2 or 3 (see shared/models/beatnet/SOURCE.md)
  // The comb tracker reads the mean beat and downbeat probabilities of all three BeatNet
  // models (each with its own LSTM state; trained with GTZAN, Ballroom and the Rock corpus
  // left out), as madmom's beat processors average their ensembles. Off: beatnet_model alone.
  // Beat strength (a music-type input) and the DBN method (which then skips the other two)
  // read beatnet_model alone either way; the tempo and confidence the music type reads come
  // from this tracker.
  bool beatnet_ensemble = true;
  bool run_yamnet = true;  // off: music type from energy and beat strength alone (tests, fuzzing)
  // Apply the tempo-octave corrector (models/tempo_octave.json) to the comb tracker's tempo.
  bool tempo_octave = false;
  // Read slow/fast (the hybrid's and the rule's pace) from the corrected tempo even when the
  // reported tempo is not corrected: it gets the octave right more often per track, which is
  // what the 100 BPM split needs, while per window its tempo is worse (docs/analysis.md).
  bool pace_from_octave = true;
  // Kick and bass onsets added to BeatNet's beat activation before the comb tracker
  // (bass_onsets.hpp); zero weights: BeatNet alone. The DBN method always reads BeatNet alone.
  BassOnsetOptions bass_onsets;
  // Descriptor::cut: the song-cut evidence (docs/analysis.md "Song cuts") must reach this on
  // cut_hops hops in a row (1 to 4). A higher threshold trades cuts found within 1 s for fewer
  // false ones (bench_song_cut's evidence rows on the training split; the trade-off's figures
  // are in docs/analysis.md "Song cuts").
  float cut_threshold = 1.0f;
  int cut_hops = 2;
};

class Analyzer {
 public:
  // `input_rate`: sample rate of the mono blocks that will be pushed (8 000 .. 192 000 Hz).
  Analyzer(std::shared_ptr<const AnalyzerModels> models, double input_rate,
           AnalyzerOptions options = {});
  ~Analyzer();
  Analyzer(const Analyzer&) = delete;
  Analyzer& operator=(const Analyzer&) = delete;

  // Feeds mono samples in [-1, 1]; NaN/inf are replaced by 0 and counted. Appends one
  // Descriptor per completed hop to `out` (zero or more) and returns how many it appended.
  std::size_t push(std::span<const float> samples, std::vector<Descriptor>& out);

  // Seconds of audio pushed so far.
  double time_s() const;

  // The music-type head's input at the last hop (kHeadFeatures values, see music_type.hpp),
  // for training the head on a labelled corpus. Empty before the first hop.
  std::span<const float> head_features() const;
  // The tempo-octave corrector's input at the last hop (kOctaveFeatures values) and the
  // tracker's own tempo before any correction, for training the corrector.
  std::span<const float> tempo_octave_features() const;
  float tracker_bpm() const;
  // The song-cut detector's terms at the last hop (kCutTerms values: the evidence, then the
  // five views it weighs; docs/analysis.md "Song cuts"), for tuning it (bench_song_cut --dump).
  static constexpr int kCutTerms = 6;
  std::span<const float> cut_terms() const;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

// Streams mono samples already in memory through a fresh Analyzer in 20 ms blocks, as a live
// source would deliver them, and returns every hop's descriptor.
std::vector<Descriptor> analyze_samples(std::span<const float> mono, double rate,
                                        std::shared_ptr<const AnalyzerModels> models,
                                        AnalyzerOptions options = {});

// Whole-file convenience: decode, mix to mono, analyze_samples.
std::vector<Descriptor> analyze_file(const std::filesystem::path& audio,
                                     std::shared_ptr<const AnalyzerModels> models,
                                     AnalyzerOptions options = {});

}  // namespace dancecraft::analysis
