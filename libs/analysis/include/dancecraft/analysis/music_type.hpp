#pragma once
// Music type (paper section 4.2): none / slow-paced / fast-paced, from YAMNet and the tempo.
//
// Two parts, as in the paper: YAMNet's own AudioSet classes say whether there is music at all
// and, if not, whether it is silence, speech or noise; a small head trained by this project
// (softmax regression on the YAMNet embedding plus tempo and energy features, see
// `dancecraft train-music-type`) gives the three probabilities. Without a trained head the
// classifier falls back to a documented rule (music evidence from YAMNet, slow below 100 BPM).
#include <array>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "dancecraft/analysis/descriptor.hpp"
#include "dancecraft/analysis/softmax_regression.hpp"

namespace dancecraft::analysis {

// Tempo at or above which music counts as fast-paced in the rule and in the training labels.
inline constexpr float kFastTempoBpm = 100.f;

// YAMNet class indices the classifier reads.
inline constexpr int kYamnetSpeech = 0;
inline constexpr int kYamnetMusic = 132;
inline constexpr int kYamnetSilence = 494;

// Inputs of the head for one hop.
struct MusicTypeInput {
  std::span<const float> embedding;  // 1024, mean over the hop's recent YAMNet patches
  float tempo_bpm = 0;
  float tempo_confidence = 0;
  float energy = 0;
  float loudness_lufs = -70;
  float beat_strength = 0;  // mean peak BeatNet activation over the window
  float music_score = 0;    // smoothed YAMNet "Music"
  float speech_score = 0;   // smoothed YAMNet "Speech"
  // The tempo slow/fast is read from by the hybrid and the rule (<= 0: tempo_bpm): the
  // reported tempo, after the octave corrector when it runs.
  float pace_bpm = 0;
};

// After the embedding: log2(tempo / 100), tempo confidence, energy, loudness / 70, beat
// strength, YAMNet music and speech scores, and the rule's own slow/fast split, so that the
// head starts from what the rule knows and learns corrections from the embedding.
inline constexpr int kHeadExtraFeatures = 8;
inline constexpr int kHeadFeatures = 1024 + kHeadExtraFeatures;

// The rule's probability that music at this tempo is fast-paced.
float rule_fast_probability(float tempo_bpm);

// Writes the head's feature vector (kHeadFeatures values).
void head_features(const MusicTypeInput& in, std::span<float> out);

// Softmax regression: probabilities = softmax(W (x - mean) / std + b).
struct MusicTypeHead {
  std::vector<float> mean, inv_std;  // kHeadFeatures each
  std::vector<float> weight;         // [3][kHeadFeatures]
  std::array<float, 3> bias{};
  std::string trained_on;  // provenance note stored with the weights

  std::array<float, 3> predict(std::span<const float> features) const;
};

// JSON file with the fields above. load throws Error naming the file if it is malformed or
// its sizes are wrong; save writes atomically.
MusicTypeHead load_music_type_head(const std::filesystem::path& file);
void save_music_type_head(const MusicTypeHead& head, const std::filesystem::path& file);

// The decision of one hop, from the smoothed YAMNet scores and the head (or the rule).
struct MusicTypeDecision {
  MusicType type = MusicType::kNone;
  NoneReason reason = NoneReason::kNoInput;
  std::array<float, 3> probability = {1, 0, 0};
};

// Which part decides: the rule alone; the trained head alone; or the head for "is there
// music" and the tempo rule for "slow or fast" (the head's presence is quicker at starts, the
// tempo rule is better at pace; docs/analysis.md has the held-out comparison).
enum class MusicTypeMethod { kRule, kHead, kHybrid };

struct MusicTypeRule {
  float silence_lufs = -55;       // quieter than this is silence whatever YAMNet says
  float music_threshold = 0.35f;  // smoothed YAMNet "Music" score for music to be present
};

// `head` may be null: then the rule decides whatever `method` says.
MusicTypeDecision decide_music_type(const std::array<float, 521>& smoothed_scores,
                                    const MusicTypeInput& input, const MusicTypeHead* head,
                                    MusicTypeMethod method = MusicTypeMethod::kHead,
                                    const MusicTypeRule& rule = {});

}  // namespace dancecraft::analysis
