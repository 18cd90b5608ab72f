#include "dancecraft/analysis/tempo_tracker.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "dancecraft/core/error.hpp"

namespace dancecraft::analysis {

TempoTracker::TempoTracker(TempoTrackerOptions options) : options_(options) {
  if (!(options_.min_bpm > 0 && options_.max_bpm > options_.min_bpm && options_.fps > 0 &&
        options_.window_s > 0 && options_.bins_per_octave > 1))
    fail("TempoTracker", "invalid options");
  const float octaves = std::log2(options_.max_bpm / options_.min_bpm);
  const auto n = static_cast<std::size_t>(std::ceil(octaves * options_.bins_per_octave)) + 1;
  bpm_.resize(n);
  period_.resize(n);
  prior_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    bpm_[i] = options_.min_bpm * std::exp2(static_cast<float>(i) / options_.bins_per_octave);
    period_[i] = static_cast<float>(60.0 * options_.fps / bpm_[i]);
    const float o = std::log2(bpm_[i] / options_.prior_bpm) / options_.prior_octaves;
    prior_[i] = std::exp(-0.5f * o * o);
  }
  const int half = static_cast<int>(std::ceil(3 * options_.drift_bins));
  for (int k = -half; k <= half; ++k)
    kernel_.push_back(std::exp(-0.5f * (k / options_.drift_bins) * (k / options_.drift_bins)));
  const float ksum = std::accumulate(kernel_.begin(), kernel_.end(), 0.f);
  for (float& k : kernel_) k /= ksum;
  posterior_.assign(n, 0.f);
  predicted_.assign(n, 0.f);
  likelihood_.assign(n, 0.f);
  score_.assign(n, 0.f);
  short_score_.assign(n, 0.f);
  best_phase_.assign(n, 0);
  const auto window_frames =
      static_cast<std::size_t>(std::lround(options_.window_s * options_.fps));
  history_.assign(window_frames, 0.f);
  // A short window holds at least the slowest tempo's period and two frames.
  min_test_frames_ =
      static_cast<std::size_t>(std::ceil(60.0 * options_.fps / options_.min_bpm)) + 2;
  const std::size_t shortest = std::max(min_test_frames_, static_cast<std::size_t>(options_.fps));
  change_frames_ = std::clamp<std::size_t>(
      static_cast<std::size_t>(std::lround(std::max(0.0, options_.change_window_s) * options_.fps)),
      shortest, std::max(window_frames, shortest));
  fast_frames_ =
      options_.fast_window_s > 0
          ? std::clamp<std::size_t>(
                static_cast<std::size_t>(std::lround(options_.fast_window_s * options_.fps)),
                shortest, std::max(window_frames, shortest))
          : 0;
  fast_posterior_.assign(n, 0.f);
  fast_score_.assign(n, 0.f);
  window_.assign(window_frames, 0.f);
  dilated_.assign(window_frames, 0.f);
  const auto bar_frames = std::max<std::size_t>(
      1, static_cast<std::size_t>(std::lround(options_.bar_window_s * options_.fps)));
  down_history_.assign(bar_frames, 0.f);
  long_history_.assign(bar_frames, 0.f);
  long_window_.assign(bar_frames, 0.f);
  down_window_.assign(bar_frames, 0.f);
  bar_support_.assign(n, 1.f);
  bar_relative_.assign(n, 1.f);
  // S^a / n^(a-1) is maximised where S * n^(-(a-1)/a) is: one table lookup per phase.
  count_norm_.resize(window_frames + 2);
  for (std::size_t c = 0; c < count_norm_.size(); ++c)
    count_norm_[c] = c == 0 ? 0.f
                            : std::pow(static_cast<float>(c),
                                       -(options_.comb_exponent - 1) / options_.comb_exponent);
  reset();
}

void TempoTracker::reset() {
  std::fill(posterior_.begin(), posterior_.end(), 0.f);
  have_posterior_ = false;
  unsupported_hops_ = 0;
}

void TempoTracker::restart() {
  reset();
  history_start_ = total_frames_;
  boundary_frame_ = -1;
  std::fill(fast_posterior_.begin(), fast_posterior_.end(), 0.f);
  fast_have_ = false;
  fast_bin_ = -1;
  fast_still_ = 0;
}

namespace {
float clean(float a) { return std::isfinite(a) ? std::clamp(a, 0.f, 1.f) : 0.f; }
}  // namespace

void TempoTracker::push(std::span<const float> activation) {
  for (float a : activation) {
    history_[total_frames_ % history_.size()] =
        long_history_[total_frames_ % long_history_.size()] = clean(a);
    down_history_[total_frames_ % down_history_.size()] = 0.f;
    ++total_frames_;
  }
}

void TempoTracker::push(std::span<const float> beat, std::span<const float> downbeat) {
  if (beat.size() != downbeat.size())
    fail("TempoTracker", "beat and downbeat spans differ in size");
  for (std::size_t i = 0; i < beat.size(); ++i) {
    const float d = clean(downbeat[i]);
    history_[total_frames_ % history_.size()] =
        long_history_[total_frames_ % long_history_.size()] =
            std::min(1.f, clean(beat[i]) + options_.downbeat_weight * d);
    down_history_[total_frames_ % down_history_.size()] = d;
    ++total_frames_;
  }
}

void TempoTracker::score_window(std::span<const float> w, std::vector<float>& score,
                                std::vector<int>* phase) {
  const std::size_t n = w.size();
  // A beat may fall a frame off the grid of a fractional period: dilate by one frame.
  for (std::size_t t = 0; t < n; ++t) {
    float m = w[t];
    if (t > 0) m = std::max(m, w[t - 1]);
    if (t + 1 < n) m = std::max(m, w[t + 1]);
    dilated_[t] = m;
  }
  for (std::size_t b = 0; b < bpm_.size(); ++b) {
    const float p = period_[b];
    // No more phases than frames: a window shorter than a period must not start its grid walk
    // before frame 0.
    const int phases = std::min(std::max(1, static_cast<int>(std::ceil(p))), static_cast<int>(n));
    float best = 0;
    int best_f = 0;
    for (int f = 0; f < phases; ++f) {
      float s = 0;
      int count = 0;
      // Walk the grid back from the window's end so the phase is anchored at "now".
      for (float t = static_cast<float>(n - 1 - f); t >= 0; t -= p) {
        s += dilated_[static_cast<std::size_t>(t + 0.5f)];
        ++count;
      }
      const float v = s * count_norm_[static_cast<std::size_t>(count)];
      if (v > best) {
        best = v;
        best_f = f;
      }
    }
    score[b] = options_.comb_exponent == 2.f ? best * best : std::pow(best, options_.comb_exponent);
    if (phase) (*phase)[b] = best_f;
  }
}

namespace {
// The best comb score of the tracked tempo's family (its bin, x2 and x1/2, `radius` bins either
// side) over the best of all, 1 without a score: an octave a short window prefers is the usual
// ambiguity of a few beats, not a change.
float family_share(std::span<const float> score, std::size_t map_bin, float bins_per_octave,
                   long radius) {
  const float best = *std::max_element(score.begin(), score.end());
  if (!(best > 0)) return 1.f;
  const auto nb = static_cast<long>(score.size());
  const auto octave = std::lround(bins_per_octave);
  float family = 0;
  for (const long centre : {static_cast<long>(map_bin), static_cast<long>(map_bin) + octave,
                            static_cast<long>(map_bin) - octave})
    for (long d = -radius; d <= radius; ++d)
      if (centre + d >= 0 && centre + d < nb)
        family = std::max(family, score[static_cast<std::size_t>(centre + d)]);
  return family / best;
}

// Bins from `bin` to the nearest of the tracked tempo, its x2 and x1/2.
long family_distance(long bin, std::size_t map_bin, float bins_per_octave) {
  const auto octave = std::lround(bins_per_octave);
  const auto m = static_cast<long>(map_bin);
  return std::min({std::abs(bin - m), std::abs(bin - m - octave), std::abs(bin - m + octave)});
}
}  // namespace

bool TempoTracker::family_fits(std::span<const float> w) {
  score_window(w, short_score_, nullptr);
  // Two bins either side absorb the short window's coarser resolution.
  return family_share(short_score_, map_bin_, options_.bins_per_octave, 2) >=
         options_.change_threshold;
}

void TempoTracker::predict(const std::vector<float>& from, bool have_belief,
                           float jump_probability) {
  // Drift, plus the jump floor spread by the prior.
  const float prior_sum = std::accumulate(prior_.begin(), prior_.end(), 0.f);
  const int half = static_cast<int>(kernel_.size() / 2);
  const auto nb = static_cast<int>(bpm_.size());
  for (int b = 0; b < nb; ++b) {
    float v = 0;
    if (have_belief)
      for (int k = -half; k <= half; ++k) {
        const int j = std::clamp(b + k, 0, nb - 1);
        v += kernel_[static_cast<std::size_t>(k + half)] * from[static_cast<std::size_t>(j)];
      }
    const float floor = have_belief ? jump_probability : 1.f;
    predicted_[static_cast<std::size_t>(b)] =
        (have_belief ? (1.f - floor) * v : 0.f) +
        floor * prior_[static_cast<std::size_t>(b)] / prior_sum;
  }
}

template <class Likelihood>
bool TempoTracker::correct(std::vector<float>& belief, Likelihood&& likelihood) {
  float total = 0;
  for (std::size_t b = 0; b < bpm_.size(); ++b) total += belief[b] = predicted_[b] * likelihood(b);
  if (!(total > 0)) return false;
  for (float& p : belief) p /= total;
  return true;
}

bool TempoTracker::fast_holds(std::span<const float> w) {
  if (w.size() < min_test_frames_) {
    fast_still_ = 0;
    return false;
  }
  const std::span<const float> seg = w.last(std::min(w.size(), fast_frames_));
  score_window(seg, fast_score_, nullptr);
  const float best = *std::max_element(fast_score_.begin(), fast_score_.end());
  if (!(best > 0)) {
    fast_still_ = 0;
    return false;
  }
  predict(fast_posterior_, fast_have_, options_.fast_jump_probability);
  fast_have_ = correct(fast_posterior_,
                       [&](std::size_t b) { return comb_likelihood(fast_score_, b, best); });
  if (!fast_have_) {
    fast_still_ = 0;
    return false;
  }
  const auto bin = static_cast<long>(
      std::max_element(fast_posterior_.begin(), fast_posterior_.end()) - fast_posterior_.begin());
  const long distance = family_distance(bin, map_bin_, options_.bins_per_octave);
  const bool outside = have_posterior_ && distance > options_.fast_family_bins &&
                       distance <= options_.fast_max_family_bins;
  const bool still = fast_bin_ >= 0 && std::abs(bin - fast_bin_) <= 2;
  fast_still_ = outside ? (still ? fast_still_ + 1 : 1) : 0;
  fast_bin_ = bin;
  // Only once the main filter has read a change window of its own (at a piece's start both
  // hypotheses are young, and the main one reads more beats), and only while the main comb
  // still reads frames older than the fast window.
  if (fast_still_ < std::max(1, options_.fast_hops) ||
      w.size() <= std::max(seg.size(), change_frames_))
    return false;
  return family_share(fast_score_, map_bin_, options_.bins_per_octave, 2) < options_.fast_threshold;
}

bool TempoTracker::tempo_unsupported(std::span<const float> w) {
  unsupported_hops_ = family_fits(w.last(change_frames_)) ? 0 : unsupported_hops_ + 1;
  return unsupported_hops_ >= options_.change_hops;
}

void TempoTracker::mark_boundary(double t_s) {
  // Only a time within the frames pushed so far means anything; NaN or a far future is ignored.
  const double frame = t_s * options_.fps;
  if (!(frame >= 0 && frame <= static_cast<double>(total_frames_))) return;
  boundary_frame_ = std::lround(frame);
}

float TempoTracker::grid_mean(std::span<const float> w, float q) const {
  const std::size_t n = w.size();
  if (q * 1.5f > static_cast<float>(n)) return -1.f;  // under two periods in the window
  const int phases = std::max(1, static_cast<int>(std::ceil(q)));
  float best = 0;
  for (int f = 0; f < phases; ++f) {
    float s = 0;
    int count = 0;
    for (float t = static_cast<float>(n - 1 - static_cast<std::size_t>(f)); t >= 0; t -= q) {
      s += w[static_cast<std::size_t>(t + 0.5f)];
      ++count;
    }
    best = std::max(best, s / static_cast<float>(count));
  }
  return best;
}

bool TempoTracker::score_bars(std::size_t have) {
  const std::size_t wn = down_history_.size();
  const std::size_t n = std::min(have, wn);
  float peak = 0;
  for (std::size_t i = 0; i < n; ++i) {
    // Dilated by a frame, like the beat comb.
    const std::size_t age = n - i;  // 1 = newest
    float m = down_history_[(total_frames_ - age) % wn];
    if (age > 1) m = std::max(m, down_history_[(total_frames_ - age + 1) % wn]);
    if (age < n) m = std::max(m, down_history_[(total_frames_ - age - 1) % wn]);
    down_window_[i] = m;
    peak = std::max(peak, m);
  }
  if (peak < options_.min_activation) return false;
  float top = 0;
  for (std::size_t b = 0; b < bpm_.size(); ++b) {
    float best = 0;
    for (int m = 2; m <= 4; ++m) {
      const float q = period_[b] * static_cast<float>(m);
      if (q * 1.5f > static_cast<float>(n)) break;  // under two bars in the window
      const int phases = std::max(1, static_cast<int>(std::ceil(q)));
      for (int f = 0; f < phases; ++f) {
        float s = 0;
        int count = 0;
        for (float t = static_cast<float>(n - 1 - static_cast<std::size_t>(f)); t >= 0; t -= q) {
          s += down_window_[static_cast<std::size_t>(t + 0.5f)];
          ++count;
        }
        best = std::max(best, s / static_cast<float>(count));
      }
    }
    bar_support_[b] = best;
    top = std::max(top, best);
  }
  if (top <= 0) return false;
  for (std::size_t b = 0; b < bpm_.size(); ++b) {
    bar_relative_[b] = bar_support_[b] / top;
    bar_support_[b] = std::exp(options_.bar_weight * (bar_relative_[b] - 1.f));
  }
  return true;
}

// The combined activation of the last bar_window_s, dilated by a frame like the comb's.
void TempoTracker::fill_long_window() {
  const std::size_t ln = std::min(total_frames_ - history_start_, long_history_.size());
  const std::size_t lw = long_history_.size();
  for (std::size_t i = 0; i < ln; ++i) {
    const std::size_t age = ln - i;
    float m = long_history_[(total_frames_ - age) % lw];
    if (age > 1) m = std::max(m, long_history_[(total_frames_ - age + 1) % lw]);
    if (age < ln) m = std::max(m, long_history_[(total_frames_ - age - 1) % lw]);
    long_window_[i] = m;
  }
  long_frames_ = ln;
}

std::size_t TempoTracker::change_keep(std::span<const float> w) {
  // A boundary from outside: once enough frames follow it, test them alone.
  if (boundary_frame_ >= 0) {
    const long since = static_cast<long>(total_frames_) - boundary_frame_;
    if (since > static_cast<long>(change_frames_) || since > static_cast<long>(w.size())) {
      boundary_frame_ = -1;
    } else if (have_posterior_ &&
               static_cast<double>(since) >= options_.boundary_min_s * options_.fps &&
               static_cast<std::size_t>(since) >= min_test_frames_) {
      boundary_frame_ = -1;
      if (!family_fits(w.last(static_cast<std::size_t>(since)))) {
        unsupported_hops_ = 0;
        return static_cast<std::size_t>(since);
      }
    }
  }
  if (options_.change_hops > 0 && have_posterior_ && w.size() > change_frames_)
    return tempo_unsupported(w) ? change_frames_ : 0;
  unsupported_hops_ = 0;
  return 0;
}

void TempoTracker::observe(std::span<const float> w) {
  score_window(w, score_, &best_phase_);
  const float best = *std::max_element(score_.begin(), score_.end());
  for (std::size_t b = 0; b < bpm_.size(); ++b) likelihood_[b] = comb_likelihood(score_, b, best);
  if (options_.bar_weight > 0 && score_bars(total_frames_ - history_start_))
    for (std::size_t b = 0; b < bpm_.size(); ++b) likelihood_[b] *= bar_support_[b];
  if (options_.triplet_penalty > 0) {
    fill_long_window();
    const std::span<const float> lwin(long_window_.data(), long_frames_);
    for (std::size_t b = 0; b < bpm_.size(); ++b) {
      const float own = grid_mean(lwin, period_[b]);
      if (own <= 0) continue;
      const float other = grid_mean(lwin, period_[b] * 1.5f);
      if (other > own) likelihood_[b] *= std::exp(-options_.triplet_penalty * (other / own - 1.f));
    }
  }
}

void TempoTracker::estimate_from(const std::vector<float>& belief, std::size_t map,
                                 std::span<const float> w, float peak, double now_s,
                                 TempoEstimate& est) const {
  // Parabolic refinement between neighbouring bins, in log tempo.
  float offset = 0;
  if (map > 0 && map + 1 < bpm_.size()) {
    const float l = belief[map - 1], c = belief[map], r = belief[map + 1];
    const float d = l - 2 * c + r;
    if (d < 0) offset = std::clamp(0.5f * (l - r) / d, -0.5f, 0.5f);
  }
  est.bpm =
      options_.min_bpm * std::exp2((static_cast<float>(map) + offset) / options_.bins_per_octave);
  float mass = 0;
  const float tol = std::log2(1.04f) * options_.bins_per_octave;
  for (std::size_t b = 0; b < bpm_.size(); ++b)
    if (std::abs(static_cast<float>(b) - static_cast<float>(map)) <= tol) mass += belief[b];
  est.confidence = std::clamp(mass * std::min(1.f, peak / 0.5f), 0.f, 1.f);

  // Beat grid: the comb's best phase for this tempo, refined to the nearest activation peak.
  if (peak >= options_.min_activation) {
    const std::size_t have = w.size();
    const std::size_t last = have - 1 - static_cast<std::size_t>(best_phase_[map]);
    std::size_t beat = last;
    for (std::size_t t = (last >= 2 ? last - 2 : 0); t <= std::min(have - 1, last + 2); ++t)
      if (w[t] > w[beat]) beat = t;
    const double newest_frame_s = static_cast<double>(total_frames_ - 1) / options_.fps;
    est.last_beat_s = newest_frame_s - static_cast<double>(have - 1 - beat) / options_.fps;
  }
  predict_next_beat(est, now_s);
}

TempoEstimate TempoTracker::update(double now_s) {
  TempoEstimate est;
  const std::size_t wn = history_.size();
  const std::size_t have = std::min(total_frames_ - history_start_, wn);
  if (have < static_cast<std::size_t>(options_.fps)) return est;  // under 1 s of activation
  // Unroll the ring into window_ (oldest first); the window may be short at the start.
  std::span<float> w(window_.data(), have);
  for (std::size_t i = 0; i < have; ++i) w[i] = history_[(total_frames_ - have + i) % wn];
  // Beats present: judged on the newest 3 s whatever the comb's history, so a longer window
  // does not delay the silence reset.
  const std::size_t recent =
      std::min(have, static_cast<std::size_t>(std::lround(3.0 * options_.fps)));
  const float peak = *std::max_element(w.end() - static_cast<std::ptrdiff_t>(recent), w.end());

  bool show_fast = false;  // this hop reports the fast hypothesis' tempo
  if (peak < options_.min_activation) {
    unsupported_hops_ = 0;  // "in a row" means hops with beats, one after the other
    fast_still_ = 0;
    if (now_s - last_beat_seen_s_ > options_.reset_after_s) restart();
  } else {
    last_beat_seen_s_ = now_s;
    const std::size_t keep = change_keep(w);
    // The fast hypothesis steps every hop with beats, so it is ready when a step comes.
    if (fast_frames_ > 0) {
      show_fast = fast_holds(w) && keep == 0;
      fast_reports_ += show_fast ? 1 : 0;
    }
    if (keep > 0) {
      // The tempo changed: forget what came before, and the filter's belief.
      history_start_ = total_frames_ - keep;
      w = w.last(keep);
      reset();
      ++changes_;
    }
    observe(w);
    std::size_t raw = 0;
    for (std::size_t b = 1; b < bpm_.size(); ++b)
      if (likelihood_[b] > likelihood_[raw]) raw = b;
    est.raw_bpm = bpm_[raw];

    predict(posterior_, have_posterior_, options_.jump_probability);
    have_posterior_ = correct(posterior_, [&](std::size_t b) { return likelihood_[b]; });
  }
  if (!have_posterior_) return est;

  map_bin_ = static_cast<std::size_t>(std::max_element(posterior_.begin(), posterior_.end()) -
                                      posterior_.begin());
  if (show_fast)
    estimate_from(fast_posterior_, static_cast<std::size_t>(fast_bin_), w, peak, now_s, est);
  else
    estimate_from(posterior_, map_bin_, w, peak, now_s, est);
  return est;
}

DbnWindowTempo dbn_window_tempo(std::span<const float> activations, double t0_s, bool bars,
                                const DbnOptions& options, DbnWorkspace& workspace,
                                std::vector<double>& scratch) {
  DbnWindowTempo out;
  const DbnResult r = bars ? decode_downbeats(activations, options, workspace)
                           : decode_beats(activations, options, workspace);
  // Beats on the first or last decoded frame are artefacts of the cut window (the path is in
  // a beat state there): drop them before reading the intervals.
  scratch.clear();
  double previous = 0;
  for (const Beat& b : r.beats) {
    const double f = b.time_s * options.fps;
    if (f <= r.first_frame + 0.5 || f >= r.first_frame + r.num_frames - 1.5) continue;
    // Absolute times, as the analyzer always read them.
    const double t = t0_s + b.time_s;
    if (out.beats > 0) scratch.push_back(t - previous);
    previous = t;
    ++out.beats;
  }
  if (out.beats < 2) return out;
  out.last_beat_s = previous;
  std::nth_element(scratch.begin(),
                   scratch.begin() + static_cast<std::ptrdiff_t>(scratch.size() / 2),
                   scratch.end());
  out.bpm = static_cast<float>(60.0 / scratch[scratch.size() / 2]);
  return out;
}

void predict_next_beat(TempoEstimate& est, double now_s) {
  if (est.last_beat_s < 0 || est.bpm <= 0) return;
  const double period_s = 60.0 / est.bpm;
  // Whole periods at once: a stale last beat must not cost a loop per missed beat.
  const double ahead = std::max(1.0, std::floor((now_s - est.last_beat_s) / period_s) + 1.0);
  double next = est.last_beat_s + ahead * period_s;
  if (next <= now_s) next += period_s;
  est.next_beat_s = next;
  est.beat_phase = static_cast<float>(1.0 - (next - now_s) / period_s);
}

}  // namespace dancecraft::analysis
