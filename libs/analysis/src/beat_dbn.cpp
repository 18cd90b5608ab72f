// madmom's DBN beat and downbeat trackers (madmom/features/beats_hmm.py, downbeats.py,
// ml/hmm.pyx), rewritten around the structure of the bar-pointer model:
// * state space: for each beat b of the bar and each period p (frames), p states whose position
//   is b + j/p (BarStateSpace; the beat-only BeatStateSpace is the same with one beat);
// * transitions (BarTransitionModel): state s -> s + 1 with probability 1 inside a block; the last
//   state of (b - 1, p) -> the first state of (b, q) with exponential_transition(p, q, lambda);
// * observations: RNN(Down)BeatTrackingObservationModel, 1/lambda of each beat is "beat".
// madmom's generic sparse Viterbi walks ~13k + ~6k edges per frame and stores a back-pointer for
// every state; here the fixed s - 1 edges are one vectorised shifted add, only the first states
// of the blocks (42 per beat) take a max (vectorised over the tempo band), and no back-pointers
// are stored: s - 1 is implied, and the tempo steps are redone when back-tracking. The arithmetic
// is madmom's: double log-probabilities, densities computed in float as numpy does on BeatNet's
// float32 activations, ties to the lowest predecessor (its CSR rows are sorted).
#include "dancecraft/analysis/beat_dbn.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <string>

#include "dancecraft/core/error.hpp"

namespace dancecraft::analysis {

namespace {

constexpr double kNegInf = -std::numeric_limits<double>::infinity();

// BeatStateSpace intervals: every integer period from round(min) to round(max), or madmom's
// iterative log spacing when num_intervals is smaller than that.
std::vector<int> beat_intervals(double min_interval, double max_interval, int num_intervals) {
  // np.round rounds half to even, as nearbyint in the default rounding mode.
  const int lo = static_cast<int>(std::nearbyint(min_interval));
  const int hi = static_cast<int>(std::nearbyint(max_interval));
  std::vector<int> iv;
  for (int i = lo; i <= hi; ++i) iv.push_back(i);
  if (num_intervals > 0 && num_intervals < static_cast<int>(iv.size())) {
    iv.clear();
    const double a = std::log2(min_interval), b = std::log2(max_interval);
    for (int n = num_intervals; static_cast<int>(iv.size()) < num_intervals; ++n) {
      iv.clear();
      for (int k = 0; k < n; ++k) {
        const double e = n == 1 ? a : a + k * ((b - a) / (n - 1));
        iv.push_back(static_cast<int>(std::nearbyint(std::pow(2.0, e))));
      }
      std::sort(iv.begin(), iv.end());
      iv.erase(std::unique(iv.begin(), iv.end()), iv.end());
    }
  }
  return iv;
}

// One bar-pointer HMM (num_beats = 1 with `downbeat_category` false is madmom's beat-only model).
struct BarHmm {
  int num_beats = 0;
  int num_intervals = 0;               // K
  std::vector<int> iv;                 // K periods
  std::vector<int> off;                // K + 1 block offsets inside one beat
  int per_beat = 0;                    // S = sum of periods
  int num_states = 0;                  // B * S
  std::vector<std::uint8_t> cat;       // observation pointer per state: 0 none, 1 beat, 2 downbeat
  std::vector<std::int32_t> first_id;  // b * K + k for the first state of block (b, k), else -1
  std::vector<std::int32_t> beat_rest, downbeat_rest;  // non-first states with cat 1 / cat 2
  // Tempo transitions last(b - 1, p) -> first(b, q): log prob in tlog[p * K + q] (-inf where
  // madmom has no edge), non-zero for q in [tlo[p], thi[p]) (contiguous: |q/p - 1| grows away
  // from p).
  std::vector<double> tlog;
  std::vector<int> tlo, thi;

  int first_state(int b, int k) const { return b * per_beat + off[static_cast<std::size_t>(k)]; }
  int last_state(int b, int k) const {
    return first_state(b, k) + iv[static_cast<std::size_t>(k)] - 1;
  }
};

BarHmm build_hmm(int num_beats, const DbnOptions& o, bool downbeat_category) {
  BarHmm h;
  h.num_beats = num_beats;
  h.iv = beat_intervals(60.0 * o.fps / o.max_bpm, 60.0 * o.fps / o.min_bpm, o.num_tempi);
  if (h.iv.empty() || h.iv.front() < 1)
    fail("beat dbn", "tempo range gives no beat period of at least one frame");
  h.num_intervals = static_cast<int>(h.iv.size());
  const auto k_count = static_cast<std::size_t>(h.num_intervals);
  h.off.assign(k_count + 1, 0);
  for (std::size_t k = 0; k < k_count; ++k) h.off[k + 1] = h.off[k] + h.iv[k];
  h.per_beat = h.off[k_count];
  h.num_states = num_beats * h.per_beat;
  h.cat.assign(static_cast<std::size_t>(h.num_states), 0);
  h.first_id.assign(static_cast<std::size_t>(h.num_states), -1);
  const double border = 1.0 / o.observation_lambda;
  for (int b = 0; b < num_beats; ++b) {
    for (int k = 0; k < h.num_intervals; ++k) {
      const int p = h.iv[static_cast<std::size_t>(k)];
      const double step = 1.0 / p;  // numpy linspace(0, 1, p, endpoint=False) = j * (1 / p)
      for (int j = 0; j < p; ++j) {
        const double pos = j * step + b;  // BarStateSpace stacks positions + b
        const int s = h.first_state(b, k) + j;
        std::uint8_t c = 0;
        if (downbeat_category) {
          if (std::fmod(pos, 1.0) < border) c = 1;
          if (pos < border) c = 2;
        } else if (pos < border) {
          c = 1;
        }
        h.cat[static_cast<std::size_t>(s)] = c;
        if (j == 0)
          h.first_id[static_cast<std::size_t>(s)] = b * h.num_intervals + k;
        else if (c == 1)
          h.beat_rest.push_back(s);
        else if (c == 2)
          h.downbeat_rest.push_back(s);
      }
    }
  }
  // exponential_transition(from p, to q): exp(-lambda |q/p - 1|), <= eps set to 0, rows (from)
  // normalised.
  std::vector<double> prob(k_count * k_count);  // [p][q]
  for (std::size_t p = 0; p < k_count; ++p) {
    double sum = 0;
    for (std::size_t q = 0; q < k_count; ++q) {
      const double ratio = static_cast<double>(h.iv[q]) / static_cast<double>(h.iv[p]);
      double v = std::exp(-o.transition_lambda * std::abs(ratio - 1.0));
      if (v <= std::numeric_limits<double>::epsilon()) v = 0;
      prob[p * k_count + q] = v;
      sum += v;
    }
    for (std::size_t q = 0; q < k_count; ++q) prob[p * k_count + q] /= sum;
  }
  h.tlog.assign(k_count * k_count, kNegInf);
  h.tlo.assign(k_count, 0);
  h.thi.assign(k_count, 0);
  for (std::size_t p = 0; p < k_count; ++p) {
    int lo = -1, hi = -1;
    for (std::size_t q = 0; q < k_count; ++q) {
      const double v = prob[p * k_count + q];
      if (v > 0) {
        if (lo < 0) lo = static_cast<int>(q);
        hi = static_cast<int>(q) + 1;
        h.tlog[p * k_count + q] = std::log(v);
      }
    }
    h.tlo[p] = lo < 0 ? 0 : lo;
    h.thi[p] = lo < 0 ? 0 : hi;
  }
  return h;
}

}  // namespace

struct DbnWorkspace::Impl {
  bool built = false;
  DbnOptions options;
  std::vector<BarHmm> bar;  // one per meter
  BarHmm beat;              // beat-only
  // Buffers, grown to the largest model / input seen.
  std::vector<float> acts;       // clamped, T x 2
  std::vector<float> beat_acts;  // beat + downbeat, T
  std::vector<double> dens;      // T x 3 log densities
  std::vector<double> prev, cur;
  std::vector<double>
      last_vals;  // T x B x K: prev[last(b - 1, p)] at each frame (for back-tracking)
  std::vector<double> first_max;  // K
  std::vector<int> path, best_path;

  void ensure(const DbnOptions& o) {
    if (built && o == options) return;
    if (!(o.fps > 0) || !(o.min_bpm > 0) || !(o.max_bpm >= o.min_bpm) ||
        !(o.observation_lambda > 1) || !(o.transition_lambda > 0) || !std::isfinite(o.threshold))
      fail("beat dbn",
           "invalid options (need fps, min_bpm > 0, max_bpm >= min_bpm, lambdas > 0 / > 1)");
    built = false;
    bar.clear();
    for (int b : o.beats_per_bar) {
      if (b < 1 || b > 64)
        fail("beat dbn", "beats_per_bar must be 1..64, got " + std::to_string(b));
      bar.push_back(build_hmm(b, o, true));
    }
    beat = build_hmm(1, o, false);
    options = o;
    built = true;
  }

  // Viterbi over `t_count` frames of dens (stride 3, column = observation pointer). Fills `path`
  // and returns the path's log-probability (-inf, empty path: no valid path).
  // The max into each first state is taken with vectorised element-wise maxima over q, without
  // an argmax; the predecessor values are kept instead (B x K per frame) and back-tracking
  // redoes madmom's strict-greater scan over p for the few tempo steps on the winning path.
  double viterbi(const BarHmm& h, int t_count) {
    using Arr = Eigen::Array<double, Eigen::Dynamic, 1>;
    const auto n = static_cast<std::size_t>(h.num_states);
    const int k_count = h.num_intervals;
    const std::size_t firsts =
        static_cast<std::size_t>(h.num_beats) * static_cast<std::size_t>(k_count);
    prev.assign(n, std::log(1.0 / static_cast<double>(n)));  // uniform initial distribution
    cur.resize(n);
    first_max.resize(static_cast<std::size_t>(k_count));
    last_vals.resize(static_cast<std::size_t>(t_count) * firsts);
    Eigen::Map<Arr> fm(first_max.data(), k_count);
    for (int t = 0; t < t_count; ++t) {
      const double* d = dens.data() + 3 * static_cast<std::size_t>(t);
      // Same-tempo moves s - 1 -> s (log 1 = 0); the first states are overwritten below.
      Eigen::Map<Arr>(cur.data() + 1, static_cast<Eigen::Index>(n - 1)) =
          Eigen::Map<const Arr>(prev.data(), static_cast<Eigen::Index>(n - 1)) + d[0];
      for (std::int32_t s : h.beat_rest)
        cur[static_cast<std::size_t>(s)] = prev[static_cast<std::size_t>(s) - 1] + d[1];
      for (std::int32_t s : h.downbeat_rest)
        cur[static_cast<std::size_t>(s)] = prev[static_cast<std::size_t>(s) - 1] + d[2];
      double* lv_t = last_vals.data() + static_cast<std::size_t>(t) * firsts;
      for (int b = 0; b < h.num_beats; ++b) {
        const int pb = (b + h.num_beats - 1) % h.num_beats;
        double* lv = lv_t + static_cast<std::size_t>(b) * static_cast<std::size_t>(k_count);
        fm.setConstant(kNegInf);
        for (int p = 0; p < k_count; ++p) {
          const double v = lv[p] = prev[static_cast<std::size_t>(h.last_state(pb, p))];
          const int lo = h.tlo[static_cast<std::size_t>(p)],
                    len = h.thi[static_cast<std::size_t>(p)] - lo;
          const double* tl =
              h.tlog.data() + static_cast<std::size_t>(p) * static_cast<std::size_t>(k_count) + lo;
          fm.segment(lo, len) = fm.segment(lo, len).max(Eigen::Map<const Arr>(tl, len) + v);
        }
        for (int q = 0; q < k_count; ++q) {
          const auto s = static_cast<std::size_t>(h.first_state(b, q));
          cur[s] = first_max[static_cast<std::size_t>(q)] + d[h.cat[s]];
        }
      }
      prev.swap(cur);
    }
    const auto best_it = std::max_element(prev.begin(), prev.end());  // first maximum, as argmax
    const double logp = *best_it;
    path.resize(static_cast<std::size_t>(t_count));
    if (!(logp > kNegInf)) {
      path.clear();
      return kNegInf;
    }
    int s = static_cast<int>(best_it - prev.begin());
    for (int t = t_count - 1; t >= 0; --t) {
      path[static_cast<std::size_t>(t)] = s;
      if (t == 0) break;
      const std::int32_t id = h.first_id[static_cast<std::size_t>(s)];
      if (id < 0) {
        s -= 1;
        continue;
      }
      // madmom's order: predecessors by ascending state (= ascending p), strict >.
      const int b = id / k_count, q = id % k_count;
      const double* lv = last_vals.data() + static_cast<std::size_t>(t) * firsts +
                         static_cast<std::size_t>(b) * static_cast<std::size_t>(k_count);
      double best = kNegInf;
      int arg = 0;
      for (int p = 0; p < k_count; ++p) {
        const double v =
            lv[p] + h.tlog[static_cast<std::size_t>(p) * static_cast<std::size_t>(k_count) +
                           static_cast<std::size_t>(q)];
        if (v > best) {
          best = v;
          arg = p;
        }
      }
      s = h.last_state((b + h.num_beats - 1) % h.num_beats, arg);
    }
    return logp;
  }

  // Clamps and validates T x 2 activations into `acts`; returns T.
  int load(std::span<const float> activations) {
    if (activations.size() % 2 != 0)
      fail("beat dbn", "activations must be T x 2 (beat, downbeat), got " +
                           std::to_string(activations.size()) + " values");
    if (activations.size() / 2 > static_cast<std::size_t>(std::numeric_limits<int>::max() / 4))
      fail("beat dbn", "too many frames");
    const int t_count = static_cast<int>(activations.size() / 2);
    acts.resize(activations.size());
    for (int t = 0; t < t_count; ++t) {
      float a = activations[2 * static_cast<std::size_t>(t)];
      float b = activations[2 * static_cast<std::size_t>(t) + 1];
      if (!std::isfinite(a) || !std::isfinite(b))
        fail("beat dbn", "activation at frame " + std::to_string(t) + " is not finite");
      a = std::clamp(a, 0.0f, 1.0f);
      b = std::clamp(b, 0.0f, 1.0f);
      acts[2 * static_cast<std::size_t>(t)] = a;
      acts[2 * static_cast<std::size_t>(t) + 1] = b;
    }
    return t_count;
  }
};

DbnWorkspace::DbnWorkspace() : impl_(std::make_unique<Impl>()) {}
DbnWorkspace::~DbnWorkspace() = default;
DbnWorkspace::DbnWorkspace(DbnWorkspace&&) noexcept = default;
DbnWorkspace& DbnWorkspace::operator=(DbnWorkspace&&) noexcept = default;

namespace {

// madmom's threshold step: decode only rows first..last with a value >= threshold. madmom tests
// `idx.any()` on the row indices, so when row 0 is the only one above the threshold it decodes
// nothing; copied. Returns false if nothing is left (or all of it is zero).
bool threshold_range(const float* v, int t_count, int cols, double threshold, int& first,
                     int& count) {
  first = 0;
  count = t_count;
  if (threshold != 0) {
    int lo = -1, hi = -1;
    for (int t = 0; t < t_count; ++t)
      for (int c = 0; c < cols; ++c)
        if (v[t * cols + c] >= threshold) {
          if (lo < 0) lo = t;
          hi = t;
        }
    if (hi > 0) {
      first = lo;
      count = hi + 1 - lo;
    } else {
      count = 0;
    }
  }
  for (int t = first; t < first + count; ++t)
    for (int c = 0; c < cols; ++c)
      if (v[t * cols + c] != 0) return true;
  return false;
}

// Beat-state runs of the path -> one beat per run at the activation peak (madmom `correct`).
// `peak_of(left, right)` returns the frame of the peak inside [left, right).
template <class PeakOf, class Emit>
void corrected_beats(const BarHmm& h, const std::vector<int>& path, PeakOf peak_of, Emit emit) {
  const int t_count = static_cast<int>(path.size());
  int t = 0;
  while (t < t_count) {
    if (h.cat[static_cast<std::size_t>(path[static_cast<std::size_t>(t)])] == 0) {
      ++t;
      continue;
    }
    const int left = t;
    while (t < t_count && h.cat[static_cast<std::size_t>(path[static_cast<std::size_t>(t)])] != 0)
      ++t;
    emit(peak_of(left, t));
  }
}

}  // namespace

DbnResult decode_downbeats(std::span<const float> activations, const DbnOptions& options,
                           DbnWorkspace& workspace) {
  DbnWorkspace::Impl& w = workspace.impl();
  w.ensure(options);
  const int t_all = w.load(activations);
  DbnResult r;
  int first = 0, count = 0;
  if (!threshold_range(w.acts.data(), t_all, 2, options.threshold, first, count)) return r;
  r.first_frame = first;
  r.num_frames = count;
  const float* a = w.acts.data() + 2 * static_cast<std::size_t>(first);
  // RNNDownBeatTrackingObservationModel.log_densities, in float like numpy on float32 input.
  const auto lam1 = static_cast<float>(options.observation_lambda - 1.0);
  w.dens.resize(3 * static_cast<std::size_t>(count));
  for (int t = 0; t < count; ++t) {
    const float b = a[2 * t], db = a[2 * t + 1];
    const float none = std::max(0.0f, 1.0f - (b + db));
    w.dens[3 * static_cast<std::size_t>(t)] = std::log(none / lam1);
    w.dens[3 * static_cast<std::size_t>(t) + 1] = std::log(b);
    w.dens[3 * static_cast<std::size_t>(t) + 2] = std::log(db);
  }
  int best = -1;
  for (std::size_t m = 0; m < w.bar.size(); ++m) {
    const double logp = w.viterbi(w.bar[m], count);
    if (best < 0 || logp > r.log_probability) {  // first maximum wins, as np.argmax
      best = static_cast<int>(m);
      r.log_probability = logp;
      w.best_path.swap(w.path);
    }
  }
  if (best < 0 || !(r.log_probability > kNegInf)) return r;  // madmom would fail on an empty path
  const BarHmm& h = w.bar[static_cast<std::size_t>(best)];
  r.beats_per_bar = h.num_beats;
  const std::vector<int>& path = w.best_path;
  auto number_at = [&](int t) { return path[static_cast<std::size_t>(t)] / h.per_beat + 1; };
  auto emit = [&](int t) { r.beats.push_back({(t + first) / options.fps, number_at(t)}); };
  if (options.correct) {
    // argmax over the flattened [left:right, 2] block, // 2: the first row holding the maximum.
    auto peak_of = [&](int left, int right) {
      int arg = left;
      float m = a[2 * left];
      for (int t = left; t < right; ++t)
        for (int c = 0; c < 2; ++c)
          if (a[2 * t + c] > m) {
            m = a[2 * t + c];
            arg = t;
          }
      return arg;
    };
    corrected_beats(h, path, peak_of, emit);
  } else {
    // Frames where the beat number changes (madmom notes it may miss the first/last beat).
    for (int t = 1; t < count; ++t)
      if (number_at(t) != number_at(t - 1)) emit(t);
  }
  return r;
}

DbnResult decode_beats(std::span<const float> activations, const DbnOptions& options,
                       DbnWorkspace& workspace) {
  DbnWorkspace::Impl& w = workspace.impl();
  w.ensure(options);
  const int t_all = w.load(activations);
  w.beat_acts.resize(static_cast<std::size_t>(t_all));
  for (int t = 0; t < t_all; ++t)
    w.beat_acts[static_cast<std::size_t>(t)] =
        std::min(1.0f, w.acts[2 * static_cast<std::size_t>(t)] +
                           w.acts[2 * static_cast<std::size_t>(t) + 1]);
  DbnResult r;
  int first = 0, count = 0;
  if (!threshold_range(w.beat_acts.data(), t_all, 1, options.threshold, first, count)) return r;
  r.first_frame = first;
  r.num_frames = count;
  const float* a = w.beat_acts.data() + first;
  // RNNBeatTrackingObservationModel.log_densities (float, as numpy on float32 input).
  const auto lam1 = static_cast<float>(options.observation_lambda - 1.0);
  w.dens.resize(3 * static_cast<std::size_t>(count));
  for (int t = 0; t < count; ++t) {
    w.dens[3 * static_cast<std::size_t>(t)] = std::log((1.0f - a[t]) / lam1);
    w.dens[3 * static_cast<std::size_t>(t) + 1] = std::log(a[t]);
    w.dens[3 * static_cast<std::size_t>(t) + 2] = kNegInf;  // no downbeat states in this model
  }
  r.log_probability = w.viterbi(w.beat, count);
  if (!(r.log_probability > kNegInf)) return r;
  r.beats_per_bar = 1;
  const BarHmm& h = w.beat;
  const std::vector<int>& path = w.path;
  auto emit = [&](int t) { r.beats.push_back({(t + first) / options.fps, 0}); };
  if (options.correct) {
    auto peak_of = [&](int left, int right) {
      return static_cast<int>(std::max_element(a + left, a + right) - a);  // first maximum
    };
    corrected_beats(h, path, peak_of, emit);
  } else {
    // scipy argrelmin(state_positions[path], mode='wrap'), kept if in a beat state.
    auto pos = [&](int t) {
      const int s = path[static_cast<std::size_t>(t)];
      for (int k = 0; k < h.num_intervals; ++k)
        if (s < h.off[static_cast<std::size_t>(k) + 1])
          return (s - h.off[static_cast<std::size_t>(k)]) *
                 (1.0 / h.iv[static_cast<std::size_t>(k)]);
      return 0.0;
    };
    for (int t = 0; t < count; ++t) {
      const double p = pos(t);
      if (p < pos((t + count - 1) % count) && p < pos((t + 1) % count) &&
          h.cat[static_cast<std::size_t>(path[static_cast<std::size_t>(t)])] == 1)
        emit(t);
    }
  }
  return r;
}

}  // namespace dancecraft::analysis
