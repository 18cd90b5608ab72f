#pragma once
// From what the analyzer hears to what the dancer may do next: the segments that match the
// music's type, tempo, energy and genre, and a random pick among them (so two runs on the
// same song differ, and one seed repeats a run).
#include <array>
#include <cstdint>
#include <random>
#include <span>
#include <string_view>
#include <vector>

#include "dancecraft/analysis/descriptor.hpp"
#include "dancecraft/synth/segments.hpp"

namespace dancecraft::synth {

// Which library styles suit a genre (analysis::kGenreNames), with weights. The table is in
// segment_lookup.cpp and docs/synth.md; styles not named for any heard genre weigh 1.
struct StyleWeight {
  std::string_view style;
  float weight;
};
std::span<const StyleWeight> styles_for_genre(std::string_view genre);

struct LookupOptions {
  // A segment's pulse fits a music tempo T when pulse * k is within this fraction of T for a
  // k in `pulse_ratios` (1: a step a beat; 2: a step every other beat; 3: a waltz's bar).
  // A segment with no measurable pulse fits every tempo.
  float tempo_tolerance = 0.15f;
  std::array<float, 5> pulse_ratios{1.0f, 2.0f, 0.5f, 3.0f, 4.0f};
  // Energy: segments within this distance of the music's energy quantile, in quantiles.
  float energy_window = 0.3f;
  // A genre counts when its smoothed YAMNet score reaches this.
  float genre_threshold = 0.1f;
  // A pick's weight is divided by (1 + times played) ^ this: with 2, a segment played once
  // weighs a quarter of one not yet shown, so a dancer works through the whole library
  // before it repeats much, while a 3-5x style preference still outweighs one repeat.
  float repeat_penalty = 2.0f;
  float novelty_floor = 0.1f;
  // The metre as a rule: music heard in triple time with at least this meter_confidence is
  // danced with triple-time segments (waltzes), duple time with anything but those; each
  // narrowing kept only if some segment fits. Above 1: off.
  float min_meter_confidence = 0.3f;
};

// Index i with probability weights[i] / sum: the draw std::discrete_distribution<std::size_t>
// makes over `weights` (libstdc++'s arithmetic: the same index, the same numbers taken from
// rng), without its allocations. `weights` (none negative, a positive sum) is overwritten
// with the cumulative probabilities.
std::size_t discrete_draw(std::span<double> weights, std::mt19937_64& rng);

class SegmentLookup {
 public:
  SegmentLookup(const std::vector<Segment>& segments, LookupOptions options = {});

  // Indices of the segments that suit the descriptor: idle ones when there is no music;
  // otherwise dance segments, narrowed by metre (when sure), tempo (when known), then energy,
  // each narrowing kept only if it leaves some segment. Never empty while the index has a
  // matching kind.
  std::vector<int> candidates(const analysis::Descriptor& d) const;
  // One candidate, weighted by how well its style suits the heard genres and, when
  // `play_counts` (one per segment) is given, by 1 / (1 + times played)^repeat_penalty: the dancer
  // prefers what it has not shown yet, which spreads it over the whole library. -1 if none. When
  // `unseen` (one per segment: the fraction of its frames not shown yet) is given, the weight is
  // also multiplied by novelty_floor + unseen, so a segment holding frames nothing else shows (a
  // clip's first and last seconds) wins over ones whose frames all played. When `affinity` (one per
  // segment) is given, the weight is also multiplied by it (the synthesizer's preference for idle
  // segments that start in the pose it is in).
  int pick(const analysis::Descriptor& d, std::mt19937_64& rng,
           std::span<const int> play_counts = {}, std::span<const float> unseen = {},
           std::span<const float> affinity = {}) const;
  // Working memory of a pick. Kept from one pick to the next (pick_scratch() sizes it for this
  // index), a pick allocates nothing: the synthesizer picks on the frame clock's thread.
  struct PickScratch {
    std::vector<int> candidates, kept;
    std::vector<float> style_weights;
    std::vector<double> weights;
  };
  PickScratch pick_scratch() const;
  // The same pick, in `scratch`.
  int pick(const analysis::Descriptor& d, std::mt19937_64& rng, PickScratch& scratch,
           std::span<const int> play_counts = {}, std::span<const float> unseen = {},
           std::span<const float> affinity = {}) const;

  // The fraction of dance segments with energy below e (the music's energy is compared with
  // this rank, so loud music picks the library's most energetic dance whatever the units).
  float energy_rank(float segment_energy) const;
  bool tempo_fits(const Segment& s, float music_bpm) const;
  // Whether segment s may be danced to the descriptor's metre: always when the metre is
  // unknown or unsure or the segment keeps no bar; else triple with triple, duple with duple.
  bool meter_fits(const Segment& s, const analysis::Descriptor& d) const;
  // The metre the descriptor's is sure enough to count (0: none).
  int heard_beats_per_bar(const analysis::Descriptor& d) const;
  // Whether some dance segment is of the heard metre (so leaving one that is not can help).
  bool offers_meter(const analysis::Descriptor& d) const;
  float style_weight(const Segment& s, const analysis::Descriptor& d) const;

 private:
  // style_weight() for each of styles_, for one descriptor, into `weight`.
  void style_weights(const analysis::Descriptor& d, std::vector<float>& weight) const;
  // candidates(), into `out` (`kept`: working memory).
  void candidates(const analysis::Descriptor& d, std::vector<int>& out,
                  std::vector<int>& kept) const;

  const std::vector<Segment>* segments_;
  LookupOptions options_;
  std::vector<float> dance_energies_;  // sorted
  // Fixed per segment, worked out once: a pick runs on the frame clock's thread, where the
  // binary search per segment and the style comparisons were most of the planning call's cost
  // (bench_synth_cost; docs/CHANGES.md, 2026-12-22).
  std::vector<int> idle_, dance_;                // idle segments; dance segments that are not idle
  std::vector<float> rank_;                      // energy_rank() of each segment
  std::vector<std::string_view> styles_;         // the distinct styles
  bool has_triple_ = false, has_duple_ = false;  // dance segments of 3 / of 4 beats to the bar
  std::vector<std::uint16_t> style_of_;          // each segment's index in styles_
};

}  // namespace dancecraft::synth
