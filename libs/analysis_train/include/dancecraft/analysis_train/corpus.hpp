#pragma once
// The labelled audio corpus that scripts/make_audio_corpus.sh renders (docs/audio-corpus.md):
// a manifest.json naming each item's file, kind, split, music type, tempo map and the times
// music starts and stops. Read by the music-type trainer and by the benches in bench/analysis/
// and bench/synth/, so all of them agree on labels and on which part is held out.
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "dancecraft/analysis/descriptor.hpp"

namespace dancecraft::analysis {

struct CorpusItem {
  std::string id, kind, split, source, family;
  std::filesystem::path path;         // absolute (resolved against the manifest's folder)
  MusicType type = MusicType::kNone;  // the type while music plays (kNone: no music)
  bool is_music = false;              // music plays in [onset, offset)
  bool pace_known = false;  // false for music labelled only "music" (slow or fast unknown)
  std::vector<std::pair<double, double>> tempo_map;  // (from time s, bpm), sorted
  double onset_s = -1, offset_s = -1;  // music plays in [onset, offset); -1 = no music
  double duration_s = 0;
  // What kind of material, for the benches' rows: the manifest's "category" where it has one
  // (percussion, solo, voice, crowd, traffic, appliance...), else from the source: "groove"
  // (mma), "song" (openmsx), "produced" (wesnoth), "recording" (shared), "mix:<mix>", or the kind.
  std::string category;
  std::string meter;  // "3/4", "4/4", "2/4", "6/8"...; empty where not labelled
  // One tempo, one style, one level from start to end: a music item (not a mixture) whose
  // tempo never changes. A cut reported inside it is a false one.
  bool steady = false;
};

// Throws Error naming the manifest on malformed JSON or items without path/kind/split.
std::vector<CorpusItem> load_corpus(const std::filesystem::path& manifest);

// The label of the audio at time t: the item's type while music plays, else none. Empty when
// t lies within `margin_s` of a start or stop (the truth there is a matter of definition),
// and while music of unknown pace plays.
std::optional<MusicType> type_at(const CorpusItem& item, double t, double margin_s);
// Whether music plays at time t; empty within `margin_s` of a start or stop.
std::optional<bool> music_at(const CorpusItem& item, double t, double margin_s);

// Per-clip scoring, shared by bench_musictype and train-music-type --cv: a clip has a label of
// its own unless it is music of unknown pace, and a hop whose label is `truth` votes for the clip
// only where that label is the clip's own (inside its music, or anywhere in a no-music clip).
inline bool has_clip_label(const CorpusItem& item) { return item.pace_known || !item.is_music; }
inline bool votes_for_clip(const CorpusItem& item, MusicType truth) {
  return truth == item.type || !item.is_music;
}

// The tempo over the window [t - window_s, t]: the tempo map's value if it holds one tempo
// for the whole window inside the music, else empty (windows across a change are not scored).
std::optional<double> tempo_over(const CorpusItem& item, double t, double window_s);

// The tempo scores every bench and trainer reads the same way: ACC1, within 4 % of the label;
// ACC2, ACC1 at x1, x2, x1/2, x3 or x1/3 of it. An estimate of 0 (unknown) is never right.
inline bool tempo_acc1(double est, double truth) {
  return est > 0 && std::abs(est - truth) <= 0.04 * truth;
}
inline bool tempo_acc2(double est, double truth) {
  for (double f : {1.0, 2.0, 0.5, 3.0, 1.0 / 3.0})
    if (tempo_acc1(est, truth * f)) return true;
  return false;
}

// FNV-1a (32 bit) of the item's style family, or of its id when it has none. The tuning tools
// split the training items with it (bench_tempo_tune --fold, train-tempo-octave's check part),
// so a style's two tempi always fall on the same side.
std::uint32_t family_hash(const CorpusItem& item);

}  // namespace dancecraft::analysis
