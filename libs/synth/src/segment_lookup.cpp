#include "dancecraft/synth/segment_lookup.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace dancecraft::synth {

namespace {

// Genre -> library styles. Styles come from the library's sources (docs/motion.md): ballroom
// (Dance-with-Melody), salsa (CMU), modern/ballet (CMU 05), the G1 robot's named routines,
// Bandai's and Mesh2Motion's freestyle. The pairings are a choreographer's common sense, not
// a measurement; docs/synth.md repeats them.
struct GenreStyles {
  std::string_view genre;
  std::array<StyleWeight, 6> styles;
};
constexpr StyleWeight kNone{"", 0.0f};
constexpr std::array<GenreStyles, 16> kTable{{
    {"pop",
     {{{"freestyle", 3},
       {"party", 3},
       {"tik-tok", 3},
       {"single-ladies", 3},
       {"step-touch", 2},
       {"sassy", 2}}}},
    {"hip-hop",
     {{{"hype", 3}, {"gnarly", 3}, {"blunt", 3}, {"woah", 2}, {"freestyle", 2}, {"lets-g-o", 2}}}},
    {"rock", {{{"freestyle", 2}, {"hype", 2}, {"thrilling", 2}, {"nineties", 2}, kNone, kNone}}},
    {"rhythm-and-blues",
     {{{"sassy", 3}, {"wiggle-dance", 2}, {"lush-life", 2}, {"rumba", 1}, kNone, kNone}}},
    {"reggae", {{{"step-touch", 3}, {"wiggle-dance", 2}, {"shuffle", 2}, kNone, kNone, kNone}}},
    {"country", {{{"step-touch", 3}, {"shuffle", 2}, {"dad-dance", 2}, kNone, kNone, kNone}}},
    {"swing",
     {{{"charleston", 4}, {"jazz-walk", 3}, {"west-coast", 3}, {"broadway", 2}, kNone, kNone}}},
    {"funk", {{{"disco", 3}, {"nineties", 2}, {"hype", 2}, {"wiggle-dance", 2}, kNone, kNone}}},
    {"jazz",
     {{{"jazz-walk", 4}, {"broadway", 3}, {"west-coast", 2}, {"charleston", 2}, kNone, kNone}}},
    {"disco", {{{"disco", 4}, {"party", 3}, {"freestyle", 2}, kNone, kNone, kNone}}},
    {"classical",
     {{{"waltz", 4},
       {"modern", 3},
       {"spiral-dance", 2},
       {"stretch-dance", 2},
       {"midnight-sun", 2},
       kNone}}},
    {"electronic",
     {{{"freestyle", 3}, {"hype", 2}, {"long-dance", 2}, {"peace-maker", 2}, {"party", 2}, kNone}}},
    {"latin", {{{"salsa", 3}, {"cha-cha", 3}, {"rumba", 3}, {"tango", 2}, kNone, kNone}}},
    {"salsa", {{{"salsa", 5}, {"cha-cha", 2}, kNone, kNone, kNone, kNone}}},
    {"flamenco", {{{"tango", 3}, {"modern", 2}, {"rumba", 2}, kNone, kNone, kNone}}},
    {"blues", {{{"rumba", 2}, {"lush-life", 2}, {"sassy", 2}, {"jazz-walk", 2}, kNone, kNone}}},
}};

}  // namespace

std::span<const StyleWeight> styles_for_genre(std::string_view genre) {
  for (const GenreStyles& g : kTable)
    if (g.genre == genre) {
      std::size_t n = 0;
      while (n < g.styles.size() && g.styles[n].weight > 0) ++n;
      return {g.styles.data(), n};
    }
  return {};
}

SegmentLookup::SegmentLookup(const std::vector<Segment>& segments, LookupOptions options)
    : segments_(&segments), options_(options) {
  for (const Segment& s : segments)
    if (s.dance) dance_energies_.push_back(s.energy);
  std::sort(dance_energies_.begin(), dance_energies_.end());
  rank_.reserve(segments.size());
  style_of_.reserve(segments.size());
  for (std::size_t i = 0; i < segments.size(); ++i) {
    const Segment& s = segments[i];
    if (s.idle) idle_.push_back(static_cast<int>(i));
    if (s.dance && !s.idle) {
      dance_.push_back(static_cast<int>(i));
      has_triple_ = has_triple_ || s.beats_per_bar == 3;
      has_duple_ = has_duple_ || s.beats_per_bar == 4;
    }
    rank_.push_back(energy_rank(s.energy));
    const auto known = std::find(styles_.begin(), styles_.end(), std::string_view(s.style));
    style_of_.push_back(static_cast<std::uint16_t>(known - styles_.begin()));
    if (known == styles_.end()) styles_.emplace_back(s.style);
  }
}

float SegmentLookup::energy_rank(float e) const {
  if (dance_energies_.empty()) return 0.5f;
  const auto below =
      std::lower_bound(dance_energies_.begin(), dance_energies_.end(), e) - dance_energies_.begin();
  return static_cast<float>(below) / static_cast<float>(dance_energies_.size());
}

bool SegmentLookup::tempo_fits(const Segment& s, float music_bpm) const {
  if (music_bpm <= 0) return false;
  // No measurable pulse (free-form modern dance, a one-second loop): no beat to clash with.
  if (s.pulse_bpm <= 0) return true;
  for (float k : options_.pulse_ratios)
    if (std::abs(s.pulse_bpm * k - music_bpm) <= options_.tempo_tolerance * music_bpm) return true;
  return false;
}

int SegmentLookup::heard_beats_per_bar(const analysis::Descriptor& d) const {
  return d.meter_confidence >= options_.min_meter_confidence ? d.beats_per_bar : 0;
}

bool SegmentLookup::offers_meter(const analysis::Descriptor& d) const {
  const int heard = heard_beats_per_bar(d);
  return heard == 3 ? has_triple_ : heard != 0 && has_duple_;
}

bool SegmentLookup::meter_fits(const Segment& s, const analysis::Descriptor& d) const {
  const int heard = heard_beats_per_bar(d);
  if (heard == 0 || s.beats_per_bar == 0) return true;
  return (heard == 3) == (s.beats_per_bar == 3);
}

float SegmentLookup::style_weight(const Segment& s, const analysis::Descriptor& d) const {
  float weight = 0, heard = 0;
  for (std::size_t g = 0; g < analysis::kGenreNames.size(); ++g) {
    const float score = d.genre[g];
    if (score < options_.genre_threshold) continue;
    heard += score;
    for (const StyleWeight& w : styles_for_genre(analysis::kGenreNames[g]))
      if (w.style == s.style) weight += score * w.weight;
  }
  // No genre heard: every style alike. A heard genre favours its styles but never rules out
  // the others (weight 1 of a heard genre's score sum), so the whole library stays in play.
  return heard > 0 ? weight + heard : 1.0f;
}

void SegmentLookup::style_weights(const analysis::Descriptor& d, std::vector<float>& weight) const {
  // The same sums, in the same order, as style_weight(), so a pick is the same either way.
  weight.assign(styles_.size(), 0.0f);
  float heard = 0;
  for (std::size_t g = 0; g < analysis::kGenreNames.size(); ++g) {
    const float score = d.genre[g];
    if (score < options_.genre_threshold) continue;
    heard += score;
    for (const StyleWeight& w : styles_for_genre(analysis::kGenreNames[g])) {
      const auto at = std::find(styles_.begin(), styles_.end(), w.style);
      if (at != styles_.end())
        weight[static_cast<std::size_t>(at - styles_.begin())] += score * w.weight;
    }
  }
  for (float& w : weight) w = heard > 0 ? w + heard : 1.0f;
}

std::vector<int> SegmentLookup::candidates(const analysis::Descriptor& d) const {
  std::vector<int> out, kept;
  candidates(d, out, kept);
  return out;
}

void SegmentLookup::candidates(const analysis::Descriptor& d, std::vector<int>& out,
                               std::vector<int>& kept) const {
  const std::vector<Segment>& all = *segments_;
  if (d.type == analysis::MusicType::kNone) {
    out.assign(idle_.begin(), idle_.end());
    return;
  }
  // Dance, not its standing-still stretches (those are idle material).
  out.assign(dance_.begin(), dance_.end());
  kept.reserve(out.size());
  const auto narrow = [&](auto keep) {
    kept.clear();
    for (int i : out)
      if (keep(i)) kept.push_back(i);
    if (!kept.empty()) out.swap(kept);
  };
  // Triple time: waltzes where the library has them, else the free-form styles; duple time:
  // anything but a waltz. Then the tempo among those.
  if (const int heard = heard_beats_per_bar(d); heard == 3) {
    narrow([&](int i) { return all[static_cast<std::size_t>(i)].beats_per_bar == 3; });
    narrow([&](int i) { return all[static_cast<std::size_t>(i)].beats_per_bar != 4; });
  } else if (heard != 0) {
    narrow([&](int i) { return all[static_cast<std::size_t>(i)].beats_per_bar != 3; });
  }
  if (d.tempo_bpm > 0)
    narrow([&](int i) { return tempo_fits(all[static_cast<std::size_t>(i)], d.tempo_bpm); });
  // Music energy is about 0..1 (Stevens); its place in that range picks the segments at the
  // same place among the library's dance energies.
  const float target = std::clamp(d.energy, 0.0f, 1.0f);
  narrow([&](int i) {
    return std::abs(rank_[static_cast<std::size_t>(i)] - target) <= options_.energy_window;
  });
}

std::size_t discrete_draw(std::span<double> weights, std::mt19937_64& rng) {
  // libstdc++'s discrete_distribution: fewer than two weights draw nothing and give 0; else
  // the weights over their sum, their partial sums with the last set to 1, and the first of
  // those not below a canonical double.
  if (weights.size() < 2) return 0;
  const double sum = std::accumulate(weights.begin(), weights.end(), 0.0);
  for (double& w : weights) w = w / sum;
  std::partial_sum(weights.begin(), weights.end(), weights.begin());
  weights.back() = 1.0;
  const double p = std::generate_canonical<double, std::numeric_limits<double>::digits>(rng);
  return static_cast<std::size_t>(std::lower_bound(weights.begin(), weights.end(), p) -
                                  weights.begin());
}

SegmentLookup::PickScratch SegmentLookup::pick_scratch() const {
  PickScratch s;
  const std::size_t n = std::max(idle_.size(), dance_.size());
  s.candidates.reserve(n);
  s.kept.reserve(n);
  s.weights.reserve(n);
  s.style_weights.reserve(styles_.size());
  return s;
}

int SegmentLookup::pick(const analysis::Descriptor& d, std::mt19937_64& rng,
                        std::span<const int> play_counts, std::span<const float> unseen,
                        std::span<const float> affinity) const {
  PickScratch scratch;
  return pick(d, rng, scratch, play_counts, unseen, affinity);
}

int SegmentLookup::pick(const analysis::Descriptor& d, std::mt19937_64& rng, PickScratch& scratch,
                        std::span<const int> play_counts, std::span<const float> unseen,
                        std::span<const float> affinity) const {
  candidates(d, scratch.candidates, scratch.kept);
  const std::vector<int>& c = scratch.candidates;
  if (c.empty()) return -1;
  const bool by_style = d.type != analysis::MusicType::kNone && !styles_.empty();
  if (by_style) style_weights(d, scratch.style_weights);
  std::vector<double>& weights = scratch.weights;
  weights.clear();
  for (int i : c) {
    double w = by_style ? scratch.style_weights[style_of_[static_cast<std::size_t>(i)]] : 1.0;
    // (1 + 0)^p is 1: most segments have not played, and pow costs.
    if (static_cast<std::size_t>(i) < play_counts.size() &&
        play_counts[static_cast<std::size_t>(i)] != 0)
      w /= std::pow(1.0 + play_counts[static_cast<std::size_t>(i)],
                    static_cast<double>(options_.repeat_penalty));
    if (static_cast<std::size_t>(i) < unseen.size())
      w *= options_.novelty_floor + std::clamp(unseen[static_cast<std::size_t>(i)], 0.0f, 1.0f);
    if (static_cast<std::size_t>(i) < affinity.size()) w *= affinity[static_cast<std::size_t>(i)];
    weights.push_back(w);
  }
  return c[discrete_draw(weights, rng)];
}

}  // namespace dancecraft::synth
