#pragma once
// Tempo and beat phase from a beat-activation signal (BeatNet's beat + downbeat probability,
// 50 frames/s), updated once per hop over the last 3 s and smoothed across hops.
//
// Each hop scores every candidate tempo with a phase comb over the window: for period P and
// phase f, S = sum of the (1-frame-dilated) activation at f, f+P, f+2P, ...; the score is
// S^2 / n for n grid points, maximised over f. S alone ties P with P/2 (half the extra points
// land on nothing), S/n ties P with 2P (every other beat); S^2/n prefers the true period in
// both cases, and still moves to P/2 when off-beats are strong. A discrete Bayes filter over
// log-spaced tempo bins then carries the estimate from hop to hop: the prediction lets the
// tempo drift about 1 % per hop and keeps a small floor for a jump, so the estimate neither
// flickers nor leaps between octaves on one ambiguous window, yet follows a real change
// within a few hops.
#include <cmath>
#include <cstddef>
#include <span>
#include <vector>

#include "dancecraft/analysis/beat_dbn.hpp"

namespace dancecraft::analysis {

struct TempoEstimate {
  float bpm = 0;         // 0 when unknown
  float confidence = 0;  // 0..1: posterior mass within ±4 % of bpm, times beat strength
  double last_beat_s = -1;
  double next_beat_s = -1;
  float beat_phase = 0;  // 0..1 at the update time
  float raw_bpm = 0;     // this window's best comb score alone, without the filter
};

// Fills next_beat_s (the first beat after now_s on the grid of last_beat_s and bpm) and
// beat_phase; leaves them alone without a last beat or a tempo.
void predict_next_beat(TempoEstimate& est, double now_s);

struct TempoTrackerOptions {
  double fps = 50;
  double window_s = 5.0;  // comb history (nothing looks ahead; 5 s beat 3 s on train)
  float min_bpm = 55;
  float max_bpm = 215;
  float bins_per_octave = 72;       // about 1 % per bin
  float drift_bins = 1.0f;          // std of the per-hop drift, in bins
  float jump_probability = 0.005f;  // floor for a change of tempo at any hop
  float sharpness = 10;             // likelihood = exp(sharpness * (score/best - 1))
  float prior_bpm = 100;            // a broad log-normal preference (listeners' preferred tempo)
  float prior_octaves = 1.0f;
  float min_activation = 0.15f;  // below this peak activation the window has no beats
  double reset_after_s = 3.0;    // forget the tempo after this long without beats
  // Comb score S^a / n^(a-1): a = 2 is the classic S^2/n; a lower exponent weakens the pull
  // of dense subdivisions (S grows with the number of grid points that land on activity).
  float comb_exponent = 3.0f;
  float downbeat_weight = 1.0f;  // the comb's activation = beat + downbeat_weight * downbeat
  // Metrical support from the downbeat column (push with two spans): for each tempo, the best
  // mean downbeat activation on a grid of 2, 3 or 4 beats over the last bar_window_s, relative
  // to the best tempo's; the likelihood is multiplied by exp(bar_weight * (support - 1)).
  float bar_weight = 10.0f;
  double bar_window_s = 6.0;
  // Metrical consistency over the last bar_window_s: m(q) = best-phase mean activation on a
  // grid of period q. A tempo whose grid at 1.5 periods is denser in activation than its own is
  // a subdivision (the 3:2 of a triplet or 12/8 feel), so its likelihood is multiplied by
  // exp(-triplet_penalty * max(0, m(1.5 p) / m(p) - 1)). The same test at 2 and 3 periods did
  // not hold out (docs/CHANGES.md, 2026-12-18).
  float triplet_penalty = 30.0f;
  // Change detection. The 5 s comb and 6 s bar window remember the previous tempo for seconds
  // after a song switch or a tempo step, and the filter's inertia adds to that. So each hop
  // also scores the newest change_window_s alone: when the tracked tempo (or its x2, x1/2)
  // scores below change_threshold of that short window's best for change_hops hops in a row,
  // the tempo changed: history older than the short window is dropped and the filter restarts
  // from the new window's likelihood. change_hops = 0 turns it off. Chosen on the training
  // split with bench_tempo_tune (docs/analysis.md); the short window is also what is kept.
  double change_window_s = 3.0;
  float change_threshold = 0.45f;
  int change_hops = 2;
  // A boundary from outside (mark_boundary(): the sound changed there, e.g. a song cut heard
  // in the YAMNet embedding) is tested once boundary_min_s of beats have come after it: if the
  // tracked tempo family scores below change_threshold of the best on those frames alone, the
  // change is taken at the boundary at once. Untested after change_window_s.
  double boundary_min_s = 1.5;
  // A second, faster hypothesis (0 = off). Its own filter reads only the newest fast_window_s
  // each hop, so after a tempo step it holds the new tempo while the main comb's 5 s and the
  // main filter still hold the old. Its tempo is reported in place of the main one for each hop
  // where it has held still, within +-2 bins, for fast_hops hops in a row outside the tracked
  // family (more than fast_family_bins from the tracked tempo, its x2 and x1/2, and no more than
  // fast_max_family_bins), and the tracked family scores below fast_threshold of the best on its
  // window. The main filter and its history are left as they are: a wrong fast reading costs
  // only the hops it is shown, and the main tracker's own change detection follows the step a
  // few hops later. Taking over instead (the main filter adopting the fast belief and dropping
  // its history) followed sooner but cost 0.4 points of held-out ACC2 (docs/analysis.md).
  // Folded into one octave, a 3:2 or 3:1 relation (a triplet feel, a fill) lies 0.415 octave
  // from the family (30 bins at 72 per octave); a step inside a song is smaller, and a larger
  // leap is a song cut (mark_boundary()): hence fast_max_family_bins. Chosen on the training
  // split with bench_tempo_tune.
  double fast_window_s = 2.0;
  int fast_hops = 2;
  float fast_jump_probability = 0.05f;
  float fast_threshold = 0.45f;
  int fast_family_bins = 5;
  int fast_max_family_bins = 26;
};

// The tempo of one window of BeatNet (beat, downbeat) activations by madmom's DBN (the bar
// decoder, or the beat-only one): 60 / median inter-beat interval, after dropping beats on the
// first or last decoded frame (artefacts of the cut window). bpm = 0 with under two such beats.
struct DbnWindowTempo {
  float bpm = 0;
  int beats = 0;            // beats left after dropping the edge ones
  double last_beat_s = -1;  // the newest of them, window start = t0_s
};
// `activations`: T x 2 row-major (beat, downbeat); `t0_s`: the time of its first frame.
// `scratch` is reused (no allocation once grown).
DbnWindowTempo dbn_window_tempo(std::span<const float> activations, double t0_s, bool bars,
                                const DbnOptions& options, DbnWorkspace& workspace,
                                std::vector<double>& scratch);

class TempoTracker {
 public:
  explicit TempoTracker(TempoTrackerOptions options = {});

  // Appends activation frames; frame i of the stream is centred at i / fps seconds. The
  // one-span form takes beat + downbeat combined (no downbeat column: no metrical support);
  // the two-span form takes BeatNet's beat and downbeat probabilities (equal sizes).
  void push(std::span<const float> activation);
  void push(std::span<const float> beat, std::span<const float> downbeat);
  // Runs the hop's observation and filter step over the last window_s seconds. `now_s` is
  // the stream time of the hop (used for the beat phase and the prediction).
  TempoEstimate update(double now_s);
  // Forgets the filter's belief; the activation heard stays in the comb's window.
  void reset();
  // Forgets the belief and every frame pushed so far, and any pending boundary: the next
  // frames start a new piece (after silence; a pause shorter than window_s would otherwise
  // let the last song's beats into the next one's tempo).
  void restart();
  // The sound changed at stream time t_s (see boundary_min_s); replaces a pending boundary.
  void mark_boundary(double t_s);

  std::size_t bins() const { return bpm_.size(); }
  float bin_bpm(std::size_t i) const { return bpm_[i]; }
  std::span<const float> observation() const { return likelihood_; }
  std::span<const float> posterior() const { return posterior_; }
  std::size_t frames() const { return total_frames_; }
  // Changes detected since construction (see change_hops).
  std::size_t changes() const { return changes_; }
  // Updates that reported the fast hypothesis' tempo (see fast_window_s).
  std::size_t fast_reports() const { return fast_reports_; }

 private:
  // Comb scores of `window` into score (and, when given, the best phase of each bin).
  void score_window(std::span<const float> window, std::vector<float>& score,
                    std::vector<int>* phase);
  // The frames to keep when the tempo changed at this hop (a boundary's test, or the newest
  // change_window_s no longer supporting the filter's tempo), 0 when it did not.
  std::size_t change_keep(std::span<const float> window);
  // This hop's likelihood of each tempo bin into likelihood_: comb, bar support, the triplet
  // penalty and the prior (the comb's best phases into best_phase_).
  void observe(std::span<const float> window);
  // The reported tempo, confidence and beat grid from `belief`'s bin `map`.
  void estimate_from(const std::vector<float>& belief, std::size_t map,
                     std::span<const float> window, float peak, double now_s,
                     TempoEstimate& est) const;
  // True when the newest change_window_s no longer support the filter's tempo (see options).
  bool tempo_unsupported(std::span<const float> window);
  // The family test alone on `window` (short_score_ is overwritten).
  bool family_fits(std::span<const float> window);
  // One step of the fast hypothesis on the newest frames of `window`; true when its tempo is
  // the one to report (see fast_window_s).
  bool fast_holds(std::span<const float> window);
  // The filter's predict step from `from` into predicted_ (no belief: the prior alone).
  void predict(const std::vector<float>& from, bool have_belief, float jump_probability);
  // Its correct step: belief = predicted_ x likelihood(bin), normalised; false when nothing is
  // left. Shared by the main filter and the fast hypothesis (defined in the .cpp, used there).
  template <class Likelihood>
  bool correct(std::vector<float>& belief, Likelihood&& likelihood);
  // The hand-set likelihood of bin b from a comb whose best score is `best`, with the prior.
  float comb_likelihood(std::span<const float> score, std::size_t b, float best) const {
    return best > 0 ? std::exp(options_.sharpness * (score[b] / best - 1.f)) * prior_[b] : 0.f;
  }
  bool score_bars(std::size_t have);  // fills bar_support_; false without downbeats
  float grid_mean(std::span<const float> w, float period) const;
  void fill_long_window();

  TempoTrackerOptions options_;
  std::vector<float> bpm_;     // bin centres
  std::vector<float> period_;  // frames per beat of each bin
  std::vector<float> prior_;   // log-normal tempo preference
  std::vector<float> kernel_;  // drift kernel
  std::vector<float> posterior_, predicted_, likelihood_, score_, short_score_;
  std::vector<int> best_phase_;
  std::vector<float> count_norm_;                  // n^(-(a-1)/a) by grid-point count
  std::vector<float> history_;                     // ring of the last window's activation
  std::vector<float> long_history_, long_window_;  // combined activation over bar_window_s
  std::vector<float> down_history_;  // ring of the last bar window's downbeat activation
  std::vector<float> window_, dilated_, down_window_, bar_support_, bar_relative_;
  std::size_t long_frames_ = 0;  // valid frames in long_window_
  std::size_t total_frames_ = 0;
  double last_beat_seen_s_ = -1e9;
  std::size_t history_start_ = 0;    // frames before this one belong to the tempo before a change
  std::size_t change_frames_ = 0;    // change_window_s in frames
  std::size_t min_test_frames_ = 0;  // the shortest window a change test reads
  int unsupported_hops_ = 0;
  std::size_t changes_ = 0;
  std::size_t fast_reports_ = 0;
  std::size_t fast_frames_ = 0;  // fast_window_s in frames
  std::vector<float> fast_posterior_, fast_score_;
  bool fast_have_ = false;
  long fast_bin_ = -1;        // its tempo bin at the last hop
  int fast_still_ = 0;        // hops in a row it held still outside the family
  long boundary_frame_ = -1;  // a pending mark_boundary(), or -1
  std::size_t map_bin_ = 0;   // the filter's tempo bin at the last update
  bool have_posterior_ = false;
};

}  // namespace dancecraft::analysis
