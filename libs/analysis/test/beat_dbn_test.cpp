#include "dancecraft/analysis/beat_dbn.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "dancecraft/core/data_path.hpp"
#include "dancecraft/core/error.hpp"
#include "dancecraft/core/safetensors.hpp"

namespace dancecraft::analysis {
namespace {

constexpr double kFps = 50.0;

int frame_of(const Beat& b) { return static_cast<int>(std::lround(b.time_s * kFps)); }

// Synthetic BeatNet-like activations: T x 2, a peak (0.1, 0.8, 0.1 over three frames) at every
// beat, in the downbeat column every `meter`-th beat, uniform noise below 0.04 elsewhere.
std::vector<float> synthetic(const std::vector<double>& beat_frames, int t_count, int meter,
                             unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> noise(0.0f, 0.04f);
  std::vector<float> a(2 * static_cast<std::size_t>(t_count));
  for (float& v : a) v = noise(rng);
  for (std::size_t k = 0; k < beat_frames.size(); ++k) {
    const int f = static_cast<int>(std::lround(beat_frames[k]));
    const int col = (meter > 0 && k % static_cast<std::size_t>(meter) == 0) ? 1 : 0;
    const float shape[3] = {0.1f, 0.8f, 0.1f};
    for (int d = -1; d <= 1; ++d)
      if (f + d >= 0 && f + d < t_count)
        a[2 * static_cast<std::size_t>(f + d) + static_cast<std::size_t>(col)] = shape[d + 1];
  }
  return a;
}

std::vector<double> regular(double period, double start, int t_count) {
  std::vector<double> f;
  for (double x = start; x < t_count - 0.5; x += period) f.push_back(x);
  return f;
}

double median_interval(const std::vector<Beat>& beats, double from_s, double to_s) {
  std::vector<double> d;
  for (std::size_t i = 1; i < beats.size(); ++i)
    if (beats[i - 1].time_s >= from_s && beats[i].time_s <= to_s)
      d.push_back((beats[i].time_s - beats[i - 1].time_s) * kFps);
  if (d.empty()) return 0;
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
  return d[d.size() / 2];
}

// A direct transcription of madmom's generic code path for comparison: BarStateSpace,
// BarTransitionModel as a CSR matrix (rows = states, sorted predecessors), the per-state
// pointer observation model, HiddenMarkovModel.viterbi with a back-pointer per state and frame,
// and DBNDownBeatTrackingProcessor.process (threshold, best meter, `correct`).
struct RefHmm {
  int beats = 0, per_beat = 0;
  std::vector<double> pos;
  std::vector<int> om;
  std::vector<std::uint32_t> ptr, prev_state;
  std::vector<double> logp;
};

RefHmm ref_build(int beats, bool downbeat_model) {
  RefHmm h;
  h.beats = beats;
  std::vector<int> iv;
  for (int i = 14; i <= 55; ++i) iv.push_back(i);
  std::vector<int> st_iv;
  std::vector<std::vector<int>> first(static_cast<std::size_t>(beats)),
      last(static_cast<std::size_t>(beats));
  for (int b = 0; b < beats; ++b)
    for (int p : iv) {
      first[static_cast<std::size_t>(b)].push_back(static_cast<int>(h.pos.size()));
      for (int j = 0; j < p; ++j) {
        h.pos.push_back(j * (1.0 / p) + b);
        st_iv.push_back(p);
      }
      last[static_cast<std::size_t>(b)].push_back(static_cast<int>(h.pos.size()) - 1);
    }
  const auto n = h.pos.size();
  struct Edge {
    std::uint32_t to, from;
    double p;
  };
  std::vector<Edge> e;
  std::vector<bool> is_first(n, false);
  for (const auto& f : first)
    for (int s : f) is_first[static_cast<std::size_t>(s)] = true;
  for (std::size_t s = 0; s < n; ++s)
    if (!is_first[s])
      e.push_back({static_cast<std::uint32_t>(s), static_cast<std::uint32_t>(s - 1), 1.0});
  for (int b = 0; b < beats; ++b) {
    const auto& to = first[static_cast<std::size_t>(b)];
    const auto& from = last[static_cast<std::size_t>((b + beats - 1) % beats)];
    for (std::size_t i = 0; i < from.size(); ++i) {
      std::vector<double> row(to.size());
      double sum = 0;
      for (std::size_t j = 0; j < to.size(); ++j) {
        const double ratio = static_cast<double>(st_iv[static_cast<std::size_t>(to[j])]) /
                             st_iv[static_cast<std::size_t>(from[i])];
        double v = std::exp(-100.0 * std::abs(ratio - 1.0));
        if (v <= std::numeric_limits<double>::epsilon()) v = 0;
        row[j] = v;
        sum += v;
      }
      for (std::size_t j = 0; j < to.size(); ++j)
        if (row[j] != 0)
          e.push_back({static_cast<std::uint32_t>(to[j]), static_cast<std::uint32_t>(from[i]),
                       row[j] / sum});
    }
  }
  std::sort(e.begin(), e.end(), [](const Edge& a, const Edge& b) {
    return a.to != b.to ? a.to < b.to : a.from < b.from;
  });
  h.ptr.assign(n + 1, 0);
  for (const Edge& x : e) {
    ++h.ptr[x.to + 1];
    h.prev_state.push_back(x.from);
    h.logp.push_back(std::log(x.p));
  }
  for (std::size_t s = 0; s < n; ++s) h.ptr[s + 1] += h.ptr[s];
  h.om.assign(n, 0);
  for (std::size_t s = 0; s < n; ++s) {
    if (downbeat_model) {
      if (std::fmod(h.pos[s], 1.0) < 1.0 / 16) h.om[s] = 1;
      if (h.pos[s] < 1.0 / 16) h.om[s] = 2;
    } else if (h.pos[s] < 1.0 / 16) {
      h.om[s] = 1;
    }
  }
  return h;
}

double ref_viterbi(const RefHmm& h, const std::vector<double>& dens,
                   std::vector<std::uint32_t>& path) {
  const std::size_t n = h.pos.size(), t_count = dens.size() / 3;
  std::vector<double> prev(n, std::log(1.0 / static_cast<double>(n))), cur(n);
  std::vector<std::uint32_t> bt(t_count * n, 0);
  for (std::size_t t = 0; t < t_count; ++t) {
    for (std::size_t s = 0; s < n; ++s) {
      cur[s] = -std::numeric_limits<double>::infinity();
      const double density = dens[3 * t + static_cast<std::size_t>(h.om[s])];
      for (std::uint32_t k = h.ptr[s]; k < h.ptr[s + 1]; ++k) {
        const double v = prev[h.prev_state[k]] + h.logp[k] + density;
        if (v > cur[s]) {
          cur[s] = v;
          bt[t * n + s] = h.prev_state[k];
        }
      }
    }
    prev = cur;
  }
  auto state = static_cast<std::uint32_t>(std::max_element(cur.begin(), cur.end()) - cur.begin());
  const double logp = cur[state];
  path.assign(t_count, 0);
  for (std::size_t t = t_count; t-- > 0;) {
    path[t] = state;
    state = bt[t * n + state];
  }
  return logp;
}

DbnResult ref_downbeats(const std::vector<float>& act, const std::vector<RefHmm>& hmms) {
  DbnResult r;
  const int t_all = static_cast<int>(act.size() / 2);
  int first = 0, last = t_all;
  std::vector<int> idx;
  for (int t = 0; t < t_all; ++t)
    for (int c = 0; c < 2; ++c)
      if (act[2 * static_cast<std::size_t>(t) + static_cast<std::size_t>(c)] >= 0.05f)
        idx.push_back(t);
  bool any = false;
  for (int i : idx) any = any || i != 0;
  if (any) {
    first = *std::min_element(idx.begin(), idx.end());
    last = *std::max_element(idx.begin(), idx.end()) + 1;
  } else {
    last = first;
  }
  const int count = last - first;
  if (count <= 0) return r;
  std::vector<double> dens(3 * static_cast<std::size_t>(count));
  for (int t = 0; t < count; ++t) {
    const float b = act[2 * static_cast<std::size_t>(t + first)],
                d = act[2 * static_cast<std::size_t>(t + first) + 1];
    dens[3 * static_cast<std::size_t>(t)] = std::log((1.0f - (b + d)) / 15.0f);
    dens[3 * static_cast<std::size_t>(t) + 1] = std::log(b);
    dens[3 * static_cast<std::size_t>(t) + 2] = std::log(d);
  }
  std::vector<std::uint32_t> path, best_path;
  int best = 0;
  for (std::size_t m = 0; m < hmms.size(); ++m) {
    const double lp = ref_viterbi(hmms[m], dens, path);
    if (m == 0 || lp > r.log_probability) {
      r.log_probability = lp;
      best = static_cast<int>(m);
      best_path = path;
    }
  }
  const RefHmm& h = hmms[static_cast<std::size_t>(best)];
  r.beats_per_bar = h.beats;
  r.first_frame = first;
  r.num_frames = count;
  for (int t = 0; t < count;) {
    if (h.om[best_path[static_cast<std::size_t>(t)]] == 0) {
      ++t;
      continue;
    }
    const int left = t;
    while (t < count && h.om[best_path[static_cast<std::size_t>(t)]] != 0) ++t;
    int peak = left;
    float m = -1;
    for (int f = left; f < t; ++f)
      for (int c = 0; c < 2; ++c)
        if (act[2 * static_cast<std::size_t>(f + first) + static_cast<std::size_t>(c)] > m) {
          m = act[2 * static_cast<std::size_t>(f + first) + static_cast<std::size_t>(c)];
          peak = f;
        }
    r.beats.push_back({(peak + first) / kFps,
                       static_cast<int>(h.pos[best_path[static_cast<std::size_t>(peak)]]) + 1});
  }
  return r;
}

TEST(BeatDbn, SameAsMadmomsGenericViterbi) {
  const std::vector<RefHmm> hmms = {ref_build(2, true), ref_build(3, true), ref_build(4, true)};
  std::vector<std::vector<float>> inputs;
  std::mt19937 rng(42);
  std::uniform_real_distribution<float> u(0.0f, 0.5f);
  for (int k = 0; k < 3; ++k) {  // pure noise: no structure, many near-ties
    std::vector<float> a(300);
    for (float& v : a) v = u(rng);
    inputs.push_back(a);
  }
  inputs.push_back(synthetic(regular(23.7, 4, 150), 150, 3, 2));
  inputs.push_back(synthetic(regular(41.0, 30, 150), 150, 4, 3));
  std::vector<double> change = regular(18.0, 2, 90);
  for (double x = change.back() + 18.0; x < 199.5; x += 26.0) change.push_back(x);
  inputs.push_back(synthetic(change, 200, 2, 4));
  const auto golden = core::resolve_models_dir(std::nullopt) / "beatnet" / "golden.safetensors";
  if (std::filesystem::exists(golden)) {
    const std::vector<float> soft =
        core::SafeTensors(golden).floats("model3.click.softmax", {300, 3});
    std::vector<float> a(600);
    for (std::size_t t = 0; t < 300; ++t) {
      a[2 * t] = soft[3 * t];
      a[2 * t + 1] = soft[3 * t + 1];
    }
    inputs.push_back(a);
  }
  DbnWorkspace ws;
  for (std::size_t i = 0; i < inputs.size(); ++i) {
    const DbnResult want = ref_downbeats(inputs[i], hmms);
    const DbnResult got = decode_downbeats(inputs[i], DbnOptions{}, ws);
    EXPECT_EQ(got.beats_per_bar, want.beats_per_bar) << "input " << i;
    EXPECT_NEAR(got.log_probability, want.log_probability, 1e-9 * std::abs(want.log_probability))
        << "input " << i;
    EXPECT_EQ(got.first_frame, want.first_frame);
    EXPECT_EQ(got.num_frames, want.num_frames);
    ASSERT_EQ(got.beats.size(), want.beats.size()) << "input " << i;
    for (std::size_t k = 0; k < want.beats.size(); ++k) {
      EXPECT_EQ(got.beats[k].time_s, want.beats[k].time_s) << "input " << i << " beat " << k;
      EXPECT_EQ(got.beats[k].number_in_bar, want.beats[k].number_in_bar)
          << "input " << i << " beat " << k;
    }
  }
}

TEST(BeatDbn, ClickTrackModel1BeatsAtTheActivationPeaks) {
  const auto golden = core::resolve_models_dir(std::nullopt) / "beatnet" / "golden.safetensors";
  if (!std::filesystem::exists(golden)) {
    GTEST_SKIP() << "no " << golden.string();
  }
  const core::SafeTensors g(golden);
  const std::vector<float> soft = g.floats("model1.click.softmax", {300, 3});
  std::vector<float> act(600);
  for (std::size_t t = 0; t < 300; ++t) {
    act[2 * t] = soft[3 * t];
    act[2 * t + 1] = soft[3 * t + 1];
  }
  // The peak frame of each click: the largest of either column within 5 frames of the onset.
  std::vector<int> peaks;
  for (int k = 0; k < 11; ++k) {
    const int onset = 25 + 25 * k;
    int best = onset - 5;
    for (int f = onset - 5; f <= onset + 5; ++f)
      if (std::max(act[2 * static_cast<std::size_t>(f)], act[2 * static_cast<std::size_t>(f) + 1]) >
          std::max(act[2 * static_cast<std::size_t>(best)],
                   act[2 * static_cast<std::size_t>(best) + 1]))
        best = f;
    peaks.push_back(best);
    // GOLDEN.md: each peak is one frame (20 ms) before the onset.
    EXPECT_EQ(best, onset - 1) << "click " << k;
  }
  DbnWorkspace ws;
  for (int variant = 0; variant < 2; ++variant) {
    const DbnResult r = variant == 0 ? decode_downbeats(act, DbnOptions{}, ws)
                                     : decode_beats(act, DbnOptions{}, ws);
    std::printf("%s: meter %d, log p %.3f, decoded frames %d..%d, beats:",
                variant == 0 ? "downbeat" : "beat", r.beats_per_bar, r.log_probability,
                r.first_frame, r.first_frame + r.num_frames - 1);
    for (const Beat& b : r.beats) std::printf(" %.2f(%d)", b.time_s, b.number_in_bar);
    std::printf("\n");
    // What madmom outputs for this input: `correct` puts each beat on its activation peak,
    // frame 24 + 25 k (0.48, 0.98, ... 5.48 s); and the path (period 25) is also inside a beat
    // state at frames 0 and 299, where the beat-state runs are cut by the ends of the input, so
    // madmom emits a beat at the first and the last frame too.
    std::vector<int> want = {0};
    want.insert(want.end(), peaks.begin(), peaks.end());
    want.push_back(299);
    ASSERT_EQ(r.beats.size(), want.size());
    for (std::size_t k = 0; k < want.size(); ++k) {
      EXPECT_EQ(frame_of(r.beats[k]), want[k]);
      EXPECT_NEAR(r.beats[k].time_s, want[k] / kFps, 1e-12);
    }
    EXPECT_TRUE(std::isfinite(r.log_probability));
    if (variant == 0) {
      // Bar numbers count up within the winning meter.
      for (std::size_t k = 1; k < r.beats.size(); ++k) {
        EXPECT_EQ(r.beats[k].number_in_bar, r.beats[k - 1].number_in_bar % r.beats_per_bar + 1);
      }
    }
  }
}

TEST(BeatDbn, RecoversThePeriodAcrossTempi) {
  DbnWorkspace ws;
  for (double bpm : {60.0, 75.0, 96.0, 120.0, 137.0, 160.0, 200.0}) {
    const double period = 60.0 * kFps / bpm;
    for (int t_count : {150, 500}) {
      const auto frames = regular(period, 7.3, t_count);
      const std::vector<float> act = synthetic(frames, t_count, 4, static_cast<unsigned>(bpm));
      const DbnResult bar = decode_downbeats(act, DbnOptions{}, ws);
      const DbnResult beat = decode_beats(act, DbnOptions{}, ws);
      for (const DbnResult* r : {&bar, &beat}) {
        const double med = median_interval(r->beats, 0, 1e9);
        EXPECT_NEAR(med, period, 1.0) << bpm << " BPM, " << t_count << " frames";
        // Every synthetic beat is found, within a frame of its peak: `correct` searches only the
        // path's beat-state run (2 frames at 160 BPM), which can end just before the peak.
        if (r->beats.size() == frames.size()) {
          for (std::size_t k = 0; k < frames.size(); ++k) {
            EXPECT_LE(std::abs(frame_of(r->beats[k]) - std::lround(frames[k])), 1)
                << bpm << " BPM beat " << k;
          }
        } else {
          ADD_FAILURE() << bpm << " BPM, " << t_count << " frames: " << r->beats.size()
                        << " beats, want " << frames.size();
        }
      }
    }
  }
}

TEST(BeatDbn, FindsTheMeterAndTheDownbeats) {
  DbnWorkspace ws;
  for (int meter : {3, 4}) {
    const double period = 25.0;  // 120 BPM
    const auto frames = regular(period, 10, 500);
    const DbnResult r = decode_downbeats(synthetic(frames, 500, meter, 3), DbnOptions{}, ws);
    EXPECT_EQ(r.beats_per_bar, meter);
    ASSERT_EQ(r.beats.size(), frames.size());
    for (std::size_t k = 0; k < frames.size(); ++k) {
      EXPECT_EQ(r.beats[k].number_in_bar, static_cast<int>(k % static_cast<std::size_t>(meter)) + 1)
          << k;
    }
  }
}

TEST(BeatDbn, FollowsATempoChange) {
  DbnWorkspace ws;
  // 100 BPM (30 frames) for 12 s, then 140 BPM (21.43 frames) for 12 s.
  std::vector<double> frames = regular(30.0, 5, 600);
  const double start2 = frames.back() + 30.0;
  for (double x = start2; x < 1199.5; x += 3000.0 / 140.0) frames.push_back(x);
  const std::vector<float> act = synthetic(frames, 1200, 4, 11);
  for (int variant = 0; variant < 2; ++variant) {
    const DbnResult r = variant == 0 ? decode_downbeats(act, DbnOptions{}, ws)
                                     : decode_beats(act, DbnOptions{}, ws);
    EXPECT_NEAR(median_interval(r.beats, 0, 11.5), 30.0, 0.6) << variant;
    EXPECT_NEAR(median_interval(r.beats, 13.5, 24), 3000.0 / 140.0, 1.0) << variant;
  }
}

TEST(BeatDbn, NoActivationNoBeats) {
  DbnWorkspace ws;
  const std::vector<float> zeros(2 * 150, 0.0f);
  for (int variant = 0; variant < 2; ++variant) {
    const DbnResult r = variant == 0 ? decode_downbeats(zeros, DbnOptions{}, ws)
                                     : decode_beats(zeros, DbnOptions{}, ws);
    EXPECT_TRUE(r.beats.empty());
    EXPECT_EQ(r.num_frames, 0);
    EXPECT_EQ(r.log_probability, -std::numeric_limits<double>::infinity());
  }
  // Below the threshold everywhere: nothing decoded either.
  const std::vector<float> low(2 * 150, 0.02f);
  EXPECT_TRUE(decode_downbeats(low, DbnOptions{}, ws).beats.empty());
  EXPECT_TRUE(decode_downbeats({}, DbnOptions{}, ws).beats.empty());
  // madmom quirk, kept: if frame 0 is the only one above the threshold nothing is decoded.
  std::vector<float> only0(2 * 150, 0.0f);
  only0[0] = 0.9f;
  EXPECT_TRUE(decode_downbeats(only0, DbnOptions{}, ws).beats.empty());
  EXPECT_TRUE(decode_beats(only0, DbnOptions{}, ws).beats.empty());
}

TEST(BeatDbn, ThresholdCutsTheDecodedStretch) {
  DbnWorkspace ws;
  std::vector<float> act = synthetic(regular(25, 40, 260), 300, 4, 5);
  for (std::size_t i = 0; i < 2 * 30; ++i) act[i] = 0.0f;  // silence before frame 30
  const DbnResult r = decode_downbeats(act, DbnOptions{}, ws);
  EXPECT_GE(r.first_frame, 30);
  ASSERT_FALSE(r.beats.empty());
  EXPECT_EQ(frame_of(r.beats.front()), 40);  // times include the offset of the cut
}

TEST(BeatDbn, BadInputIsAnError) {
  DbnWorkspace ws;
  std::vector<float> act = synthetic(regular(25, 3, 150), 150, 4, 1);
  act[77] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(decode_downbeats(act, DbnOptions{}, ws), Error);
  EXPECT_THROW(decode_beats(act, DbnOptions{}, ws), Error);
  act[77] = std::numeric_limits<float>::infinity();
  EXPECT_THROW(decode_downbeats(act, DbnOptions{}, ws), Error);
  act.pop_back();
  EXPECT_THROW(decode_downbeats(act, DbnOptions{}, ws), Error);
  DbnOptions bad;
  bad.min_bpm = 0;
  EXPECT_THROW(decode_downbeats(std::vector<float>(10, 0.5f), bad, ws), Error);
  // Out-of-range values are clamped, not an error: a softmax summing to just over 1 decodes.
  std::vector<float> over = synthetic(regular(25, 3, 150), 150, 4, 1);
  for (std::size_t t = 0; t < 150; ++t) over[2 * t] = 1.0f - over[2 * t + 1] + 1e-6f;
  over[10] = 1.5f;
  EXPECT_NO_THROW(decode_downbeats(over, DbnOptions{}, ws));
  EXPECT_NO_THROW(decode_beats(over, DbnOptions{}, ws));
}

TEST(BeatDbn, OptionsChangeRebuildsTheModel) {
  DbnWorkspace ws;
  const std::vector<float> act = synthetic(regular(25, 3, 300), 300, 4, 9);
  DbnOptions four_only;
  four_only.beats_per_bar = {4};
  EXPECT_EQ(decode_downbeats(act, four_only, ws).beats_per_bar, 4);
  DbnOptions three_only;
  three_only.beats_per_bar = {3};
  EXPECT_EQ(decode_downbeats(act, three_only, ws).beats_per_bar, 3);
  // Without `correct`, beats come from beat-number changes; still on the grid within a frame.
  DbnOptions raw;
  raw.correct = false;
  const DbnResult r = decode_downbeats(act, raw, ws);
  ASSERT_GE(r.beats.size(), 10u);
  EXPECT_NEAR(median_interval(r.beats, 0, 1e9), 25.0, 1.0);
  const DbnResult rb = decode_beats(act, raw, ws);
  ASSERT_GE(rb.beats.size(), 10u);
  EXPECT_NEAR(median_interval(rb.beats, 0, 1e9), 25.0, 1.0);
}

}  // namespace
}  // namespace dancecraft::analysis
