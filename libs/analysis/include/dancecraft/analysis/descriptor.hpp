#pragma once
// What the analyzer says about the music every 0.3 s hop (paper section 4.2), computed over
// the last 3 s of audio with no look-ahead. Plain values, so it can be copied to the
// synthesizer's thread and serialised as it is.
#include <array>
#include <cstdint>
#include <string_view>

namespace dancecraft::analysis {

inline constexpr double kHopSeconds = 0.3;
inline constexpr double kWindowSeconds = 3.0;

// The paper's three classes: no music (idle), slow-paced music, fast-paced music.
enum class MusicType : std::uint8_t { kNone = 0, kSlow = 1, kFast = 2 };
// Why the type is kNone (kMusic when it is not).
enum class NoneReason : std::uint8_t {
  kMusic = 0,
  kSilence,
  kSpeech,
  kNoise,
  kNoInput,
  kBadInput,
  kNoModel
};

// Genres and moods read off YAMNet's AudioSet music classes (indices in yamnet_class_map.csv).
inline constexpr std::array<std::string_view, 16> kGenreNames = {
    "pop",  "hip-hop", "rock",      "rhythm-and-blues", "reggae", "country", "swing",    "funk",
    "jazz", "disco",   "classical", "electronic",       "latin",  "salsa",   "flamenco", "blues"};
inline constexpr std::array<int, 16> kGenreClasses = {211, 212, 214, 221, 223, 224, 225, 227,
                                                      230, 231, 232, 234, 243, 244, 245, 246};
inline constexpr std::array<std::string_view, 6> kMoodNames = {"happy",    "sad",   "tender",
                                                               "exciting", "angry", "scary"};
inline constexpr std::array<int, 6> kMoodClasses = {271, 272, 273, 274, 275, 276};

struct Descriptor {
  double time_s = 0;  // end of the analysed window, in seconds of audio since the stream began

  // Energy. `intensity` is the window's mean square relative to a full-scale sine (1.0);
  // `energy` = intensity^0.67 (Stevens' power law for loudness), about 0..1;
  // `loudness_lufs` is EBU R128 short-term loudness (3 s window), -70 for silence.
  float intensity = 0;
  float energy = 0;
  float loudness_lufs = -70;

  // Tempo and beats, smoothed over hops. Tempo 0 means unknown (confidence 0).
  float tempo_bpm = 0;
  float tempo_confidence = 0;  // 0..1
  float beat_phase = 0;        // fraction of the beat period elapsed at time_s, 0..1
  double next_beat_s = -1;     // predicted time of the next beat (stream time), -1 if unknown
  double last_beat_s = -1;     // the last beat detected in the window, -1 if none
  // The metre (meter.hpp): beats to the bar, 2, 3 or 4, from the downbeats, beats, kick and
  // bass of the last 12 s; 0 while unknown. meter_confidence (0..1) is how far triple and duple
  // time lie apart.
  std::uint8_t beats_per_bar = 0;
  float meter_confidence = 0;

  // Music type with its probabilities (none, slow, fast), summing to 1.
  MusicType type = MusicType::kNone;
  NoneReason reason = NoneReason::kNoInput;
  std::array<float, 3> type_probability = {1, 0, 0};
  float music_score = 0;   // YAMNet "Music" (class 132), smoothed
  float speech_score = 0;  // YAMNet "Speech" (class 0), smoothed

  // Smoothed YAMNet scores for kGenreNames / kMoodNames (sigmoid outputs, not a distribution).
  std::array<float, kGenreNames.size()> genre{};
  std::array<float, kMoodNames.size()> mood{};

  // How far the sound has moved: the cosine distance (0..2) between the mean YAMNet embedding
  // of the newest two patches (the last 1.275 s) and the mean of the ten patches that ended
  // before those began (4.5 s to 1.5 s ago). A song cut reads 0.5-0.8, a section change inside
  // a song up to about 0.5; -1 for the first 15 hops (4.5 s) and without YAMNet; 0 for silence.
  float novelty = -1;
  // A song cut, read sooner than the novelty can (song_cut_score() in analyzer.cpp):
  // the newest patch's embedding and the newest 0.6 s of log-mel against the seconds before,
  // each over the value where it alone would report, averaged. `cut` reads a wider evidence
  // (docs/analysis.md "Song cuts": these two views, whether anything heard in the last 12 s is
  // like the newest patch, and whether the beats left the tracked grid): true on the hop it has
  // stayed at AnalyzerOptions::cut_threshold for two hops, while music plays, without silence
  // in the newest 0.3 s (a stop is not a cut), at most once in 3 s. It still fires at some
  // section changes inside songs (how often: docs/analysis.md "Song cuts"), so a consumer
  // should treat it as "the music changed", not as a new song. Without YAMNet: -1 and
  // false; otherwise -1 for the first 13 hops.
  float cut_score = -1;
  bool cut = false;

  // Health of the input over the hop: samples replaced because they were NaN/inf, and the
  // fraction of samples at or beyond full scale.
  std::uint32_t bad_samples = 0;
  float clipped_fraction = 0;

  // Cost of this hop's analysis in microseconds of thread CPU time.
  float cost_us = 0;
};

std::string_view to_string(MusicType t);
std::string_view to_string(NoneReason r);

}  // namespace dancecraft::analysis
