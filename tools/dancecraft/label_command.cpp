// dancecraft label-dwm-tempo [--data DIR] [--json]: tempo labels for the Dance-with-Melody
// sequences, whose music is absent from ../shared. Each labelled sequence has an onset-strength
// envelope of its track (music_onset_25fps.csv, rows at 25 fps from the start of the track);
// the reading is envelope_tempo() over the rows the dance covers (start_position..end_position),
// and the label is that reading (or the second one), halved or doubled to fall nearest the
// style's dance-sport tempo range.
#include <cmath>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>

#include "commands.hpp"
#include "dancecraft/analysis/envelope_tempo.hpp"
#include "dancecraft/core/data_path.hpp"
#include "dancecraft/core/error.hpp"
#include "dancecraft/core/file_io.hpp"
#include "dancecraft/motion/dance_with_melody.hpp"

namespace dancecraft::cli {
namespace {

// Dance-sport tempo ranges (WDSF, bars per minute times beats per bar), used to pick the octave
// of a reading: an onset envelope pulses on eighth notes as readily as on beats.
struct StyleRange {
  const char* style;
  float lo, hi;
};
constexpr StyleRange kRanges[] = {
    {"waltz", 84, 90}, {"tango", 124, 132}, {"cha-cha", 120, 128}, {"rumba", 100, 108}};

// Log distance from x to [lo, hi] (0 inside).
float range_distance(float x, const StyleRange& r) {
  if (x <= 0) return 1e9f;
  if (x < r.lo) return std::log(r.lo / x);
  if (x > r.hi) return std::log(x / r.hi);
  return 0;
}

// The reading (first or second, times 1/2, 1 or 2) nearest the style's range; the first
// reading wins ties.
float fold_to_style(const analysis::EnvelopeTempo& t, const std::string& style) {
  const StyleRange* range = nullptr;
  for (const auto& r : kRanges)
    if (style == r.style) range = &r;
  if (range == nullptr) return t.bpm;
  float best = t.bpm, best_d = 1e9f;
  for (float reading : {t.bpm, t.second_bpm})
    for (float m : {1.f, 0.5f, 2.f}) {
      const float d = range_distance(reading * m, *range);
      if (d < best_d - 1e-6f) {
        best_d = d;
        best = reading * m;
      }
    }
  return best;
}

}  // namespace

void add_label_command(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "label-dwm-tempo",
      "Tempo labels for the Dance-with-Melody sequences from their onset envelopes");
  static std::optional<std::string> data;
  static bool json = false;
  cmd->add_option("--data", data, "Shared data folder");
  cmd->add_flag("--json", json, "JSON instead of CSV");
  cmd->callback([] {
    const auto folder = core::resolve_data_dir(data) / "dance-with-melody";
    nlohmann::json j = nlohmann::json::array();
    if (!json) std::printf("sequence,style,tempo_bpm,raw_bpm,stability,second_bpm,hops\n");
    for (const auto& clip : motion::list_dwm_clips(folder)) {
      if (!clip.has_onset) continue;
      const auto env = analysis::read_onset_csv(folder / clip.name / "music_onset_25fps.csv");
      const auto a = static_cast<std::size_t>(std::max(0, clip.start_position));
      const auto b = std::min(env.size(), static_cast<std::size_t>(std::max(clip.end_position, 0)));
      const analysis::EnvelopeTempo t = analysis::envelope_tempo(
          std::span<const float>(env).subspan(std::min(a, b), b - std::min(a, b)), 25.0);
      const float label = fold_to_style(t, clip.style);
      if (json) {
        j.push_back({{"sequence", clip.name},
                     {"style", clip.style},
                     {"tempo_bpm", label},
                     {"raw_bpm", t.bpm},
                     {"stability", t.stability},
                     {"second_bpm", t.second_bpm},
                     {"hops", t.hops}});
      } else {
        std::printf("%s,%s,%.1f,%.1f,%.2f,%.1f,%zu\n", clip.name.c_str(), clip.style.c_str(), label,
                    t.bpm, t.stability, t.second_bpm, t.hops);
      }
    }
    if (json) std::cout << j.dump(1) << "\n";
  });
}

}  // namespace dancecraft::cli
