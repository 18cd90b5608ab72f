// bench_tempo_tune: tunes TempoTracker options on cached BeatNet activations of the audio corpus.
//
//   bench_tempo_tune [--split train|heldout] [--corpus DIR] [--models DIR] [--cache DIR]
//                    [--set name=v1,v2,...]... [--verbose] [--items] [--beatnet-models 1,2,3]
//                    [--only TEXT]  (items whose id holds TEXT, e.g. speech_over_music)
//
// The default configuration is the analyzer's: BeatNet's mean beat activation plus the kick and
// bass onsets (bass_onsets.hpp; --set kick_weight=0 --set bass_weight=0 for BeatNet alone). Besides
// ACC1/ACC2 each configuration prints its reaction to the corpus' sudden tempo steps and how often
// its change detector fires on items of one tempo (--verbose: each step's trace).
//
// Decodes each tempo-labelled music/mix item of the split once, resamples it to 22 050 Hz, runs
// the BeatNet models of --beatnet-models (default 1,2,3, the analyzer's ensemble) over it and
// caches each model's (beat, downbeat) activations under build/cache/tempo_tune (one file per
// item and model); the tracker reads their mean. Each configuration (the cartesian product of the
// --set values over the default TempoTrackerOptions) is then scored as bench_tempo scores the
// analyzer: the tracker is fed the frames the streaming front end has emitted by each 0.3 s hop,
// and its estimate at hop time t = k * 0.3 s is compared with tempo_over(item, t, 3). ACC1: within
// 4 %; ACC2: also at x2, x1/2, x3, x1/3. Tune on train; look at heldout once.
//
// The metre (meter.hpp) rides along on the tracker's grid as the analyzer runs it: each item with a
// 2/4, 3/4 or 4/4 label gets the majority of its scored hops' beats per bar (2 and 4 count as
// duple), and --meter-items lists each triple item and each miss (--set meter_margin=...,
// meter_window_s=..., meter_smoothing=..., meter_min_contrast=..., meter_min_beats=...,
// meter_w_down / _beat / _kick / _bass=..., the views' weights).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "dancecraft/analysis/bass_onsets.hpp"
#include "dancecraft/analysis/beatnet.hpp"
#include "dancecraft/analysis/meter.hpp"
#include "dancecraft/analysis/music_type.hpp"
#include "dancecraft/analysis/tempo_likelihood.hpp"
#include "dancecraft/analysis/tempo_tracker.hpp"
#include "dancecraft/analysis_train/corpus.hpp"
#include "dancecraft/audio/audio_buffer.hpp"
#include "dancecraft/audio/decode.hpp"
#include "dancecraft/audio/resample.hpp"
#include "dancecraft/core/data_path.hpp"
#include "dancecraft/core/error.hpp"
#include "tempo_steps.hpp"

namespace fs = std::filesystem;
using namespace dancecraft;
using analysis::TempoTracker;
using analysis::TempoTrackerOptions;

namespace {

constexpr double kHop = 0.3;
constexpr double kWin = 3.0;

using analysis::tempo_acc1;
using analysis::tempo_acc2;
using bench::near_octave;

double followed_after(const std::vector<std::pair<double, float>>& est, double t0, double t1,
                      double truth) {
  return bench::followed_after(est, t0, t1, truth, kHop);
}

// The seconds the YAMNet patch spans: the analyzer places a boundary at its start.
constexpr double kPatchSeconds = 0.975;

struct Item {
  analysis::CorpusItem meta;
  std::vector<float> beat, downbeat;  // 50 fps
  std::size_t samples22 = 0;
  // Per frame, the kick and bass flux (analysis::low_band_flux) for the bass onsets.
  std::vector<float> bands;
  // Per hop k = 1, 2, ...: the DBN window tempo of the last 150 fed frames (as the analyzer's
  // dbn_tempo() reads it) and its inner beat count; [0] bar decoder, [1] beat-only decoder.
  std::vector<float> dbn_bpm[2];
  std::vector<int> dbn_beats[2];
};

// How the bench fuses the DBN window tempo into the tracker (TempoTracker::hint()).
struct HintConfig {
  int dbn = 0;        // 0 none, 1 bar DBN, 2 beat-only DBN
  int median = 1;     // hint = median of the last `median` hops' window tempi (0s skipped)
  int min_beats = 2;  // a window tempo counts only with at least this many inner beats
  int agree =
      0;  // 1: hint only when every counted tempo of the last hops is within 4 % of the median
};
constexpr std::size_t kBandGroups = 2;
struct Config {
  TempoTrackerOptions tracker;
  // Kick and bass onsets added to the beat activation, as the analyzer does (its default).
  analysis::BassOnsetOptions bass;
  bool has_bands() const { return bass.enabled(); }
  HintConfig hint;
  // Song cuts and boundaries (TempoTracker::mark_boundary): the analyzer marks a cut this
  // long after it happens (its novelty needs the new sound in two YAMNet patches), placing it
  // at the start of the newest patch; 0 = no boundaries. false_boundary_every_s > 0 also marks
  // one every that many seconds on every item, to measure what false alarms cost.
  double boundary_delay_s = 1.0;
  double false_boundary_every_s = 0;
  analysis::MeterOptions meter;
};

// Frames the streaming front end has emitted once `samples` samples at 22 050 Hz have arrived.
std::size_t frames_ready(std::size_t samples, std::size_t total_frames) {
  const auto s = static_cast<long>(samples) - analysis::BeatNetFeatures::kLookahead - 1;
  if (s < 0) return 0;
  return std::min(total_frames, static_cast<std::size_t>(s / analysis::BeatNetFeatures::kHop) + 1);
}

fs::path cache_file(const fs::path& dir, std::string id) {
  std::replace(id.begin(), id.end(), '/', '_');
  return dir / (id + ".act");
}

bool load_cache(const fs::path& f, Item& it) {
  std::ifstream in(f, std::ios::binary);
  if (!in) return false;
  std::uint64_t n = 0, s = 0;
  in.read(reinterpret_cast<char*>(&n), sizeof n);
  in.read(reinterpret_cast<char*>(&s), sizeof s);
  if (!in) return false;
  it.beat.resize(n);
  it.downbeat.resize(n);
  in.read(reinterpret_cast<char*>(it.beat.data()), static_cast<std::streamsize>(n * sizeof(float)));
  in.read(reinterpret_cast<char*>(it.downbeat.data()),
          static_cast<std::streamsize>(n * sizeof(float)));
  it.samples22 = s;
  return static_cast<bool>(in);
}

void save_cache(const fs::path& f, const Item& it) {
  std::ofstream out(f, std::ios::binary);
  const std::uint64_t n = it.beat.size(), s = it.samples22;
  out.write(reinterpret_cast<const char*>(&n), sizeof n);
  out.write(reinterpret_cast<const char*>(&s), sizeof s);
  out.write(reinterpret_cast<const char*>(it.beat.data()),
            static_cast<std::streamsize>(n * sizeof(float)));
  out.write(reinterpret_cast<const char*>(it.downbeat.data()),
            static_cast<std::streamsize>(n * sizeof(float)));
}

void compute(Item& it, const analysis::BeatNetModel& net) {
  const auto buf = audio::decode_file(it.meta.path);
  const auto mono = audio::to_mono(buf);
  const std::vector<float> x =
      audio::resample(mono, buf.sample_rate, analysis::BeatNetFeatures::kSampleRate);
  analysis::BeatNetFeatures feat;
  std::vector<float> f, sm;
  feat.compute(x, f);
  analysis::BeatNetState st;
  net.run(f, st, sm);
  const std::size_t n = sm.size() / 3;
  it.beat.resize(n);
  it.downbeat.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    it.beat[i] = sm[3 * i];
    it.downbeat[i] = sm[3 * i + 1];
  }
  it.samples22 = x.size();
}

void compute_bands(Item& it) {
  const auto buf = audio::decode_file(it.meta.path);
  const auto mono = audio::to_mono(buf);
  const std::vector<float> x =
      audio::resample(mono, buf.sample_rate, analysis::BeatNetFeatures::kSampleRate);
  analysis::BeatNetFeatures feat;
  std::vector<float> f;
  feat.compute(x, f);
  constexpr std::size_t kF = analysis::BeatNetFeatures::kFeatures;
  const std::size_t n = f.size() / kF;
  it.bands.assign(n * kBandGroups, 0.f);
  for (std::size_t i = 0; i < n; ++i) {
    const auto fl = analysis::low_band_flux(std::span<const float>(f).subspan(i * kF, kF));
    std::copy(fl.begin(), fl.end(),
              it.bands.begin() + static_cast<std::ptrdiff_t>(i * kBandGroups));
  }
}

// The flux cache starts with the band ranges it was summed over, so a change of
// analysis::kKickBands or kBassBands recomputes it instead of reusing stale sums.
std::array<std::int32_t, 4> band_key() {
  return {analysis::kKickBands[0], analysis::kKickBands[1], analysis::kBassBands[0],
          analysis::kBassBands[1]};
}

bool load_bands(const fs::path& f, Item& it) {
  std::ifstream in(f, std::ios::binary);
  if (!in) return false;
  std::array<std::int32_t, 4> key{};
  in.read(reinterpret_cast<char*>(key.data()), sizeof key);
  std::uint64_t n = 0;
  in.read(reinterpret_cast<char*>(&n), sizeof n);
  if (!in || key != band_key() || n != it.beat.size() * kBandGroups) return false;
  it.bands.resize(n);
  in.read(reinterpret_cast<char*>(it.bands.data()),
          static_cast<std::streamsize>(n * sizeof(float)));
  return static_cast<bool>(in);
}

void save_bands(const fs::path& f, const Item& it) {
  std::ofstream out(f, std::ios::binary);
  const auto key = band_key();
  out.write(reinterpret_cast<const char*>(key.data()), sizeof key);
  const std::uint64_t n = it.bands.size();
  out.write(reinterpret_cast<const char*>(&n), sizeof n);
  out.write(reinterpret_cast<const char*>(it.bands.data()),
            static_cast<std::streamsize>(n * sizeof(float)));
}

// The item's beat activation as the analyzer hands it to the tracker: with cfg's kick and
// bass onsets added (BassOnsets, the analyzer's code).
Item with_bands(const Item& it, const Config& cfg) {
  Item out = it;
  const std::size_t n = std::min(it.beat.size(), it.bands.size() / kBandGroups);
  analysis::BassOnsets bo(cfg.bass);
  for (std::size_t i = 0; i < n; ++i)
    out.beat[i] = bo.boost({it.bands[i * kBandGroups], it.bands[i * kBandGroups + 1]}, it.beat[i]);
  return out;
}

constexpr std::size_t kDbnFrames = 150;

// Hop times and the frames fed by each, as eval_item walks them.
template <class F>
void walk_hops(const Item& it, F&& f) {
  const double rate = analysis::BeatNetFeatures::kSampleRate;
  for (int k = 1;; ++k) {
    const double t = k * kHop;
    const auto samples = static_cast<std::size_t>(std::llround(t * rate));
    if (samples > it.samples22) break;
    f(t, frames_ready(samples, it.beat.size()));
  }
}

void compute_dbn(Item& it) {
  analysis::DbnWorkspace ws;
  analysis::DbnOptions opt;
  std::vector<double> scratch;
  std::vector<float> win;
  win.reserve(2 * kDbnFrames);
  for (int m = 0; m < 2; ++m) {
    it.dbn_bpm[m].clear();
    it.dbn_beats[m].clear();
  }
  walk_hops(it, [&](double, std::size_t fed) {
    const std::size_t have = std::min(fed, kDbnFrames);
    win.resize(2 * have);
    for (std::size_t i = 0; i < have; ++i) {
      win[2 * i] = it.beat[fed - have + i];
      win[2 * i + 1] = it.downbeat[fed - have + i];
    }
    const double t0 = static_cast<double>(fed - have) / analysis::BeatNetFeatures::kFps;
    for (int m = 0; m < 2; ++m) {
      analysis::DbnWindowTempo r;
      if (have > 0) r = analysis::dbn_window_tempo(win, t0, m == 0, opt, ws, scratch);
      it.dbn_bpm[m].push_back(r.bpm);
      it.dbn_beats[m].push_back(r.beats);
    }
  });
}

bool load_dbn(const fs::path& f, Item& it) {
  std::ifstream in(f, std::ios::binary);
  if (!in) return false;
  for (int m = 0; m < 2; ++m) {
    std::uint64_t n = 0;
    in.read(reinterpret_cast<char*>(&n), sizeof n);
    if (!in || n > 10000000) return false;
    it.dbn_bpm[m].resize(n);
    it.dbn_beats[m].resize(n);
    in.read(reinterpret_cast<char*>(it.dbn_bpm[m].data()),
            static_cast<std::streamsize>(n * sizeof(float)));
    in.read(reinterpret_cast<char*>(it.dbn_beats[m].data()),
            static_cast<std::streamsize>(n * sizeof(int)));
  }
  return static_cast<bool>(in);
}

void save_dbn(const fs::path& f, const Item& it) {
  std::ofstream out(f, std::ios::binary);
  for (int m = 0; m < 2; ++m) {
    const std::uint64_t n = it.dbn_bpm[m].size();
    out.write(reinterpret_cast<const char*>(&n), sizeof n);
    out.write(reinterpret_cast<const char*>(it.dbn_bpm[m].data()),
              static_cast<std::streamsize>(n * sizeof(float)));
    out.write(reinterpret_cast<const char*>(it.dbn_beats[m].data()),
              static_cast<std::streamsize>(n * sizeof(int)));
  }
}

struct Score {
  long n = 0, a1 = 0, a2 = 0;
  // Slow (< 100 BPM) or fast read right, as the music type's pace reads it from the tracker.
  long pace = 0;
  // Scored hops that read a metre: [duple, triple].
  std::array<long, 2> meter_votes{};
  std::array<double, 3> meter_contrast{};  // summed over those hops: bars of 2, 3, 4
};

// The item's labelled metre: 0 duple (2/4, 4/4), 1 triple (3/4), -1 not labelled.
int meter_truth(const analysis::CorpusItem& m) {
  if (m.meter.starts_with("3/4")) return 1;
  if (m.meter.starts_with("4/4") || m.meter.starts_with("2/4")) return 0;
  return -1;
}

// Walks the item's 0.3 s hops as the live analyzer sees them: before on_hop(k, t), the
// tracker (and the metre, where given) has been fed every activation frame the streaming front
// end has emitted by t.
template <class F>
void feed_hops(const Item& it, TempoTracker& tr, F&& on_hop,
               analysis::MeterTracker* meter = nullptr) {
  std::size_t fed = 0;
  std::vector<float> kick, bass;
  walk_hops(it, [&](double t, std::size_t ready) {
    if (ready > fed) {
      const auto beat = std::span<const float>(it.beat).subspan(fed, ready - fed);
      const auto down = std::span<const float>(it.downbeat).subspan(fed, ready - fed);
      tr.push(beat, down);
      if (meter) {
        // The kick and bass flux of the same frames, where the item has them (as the analyzer gives
        // them).
        kick.clear();
        bass.clear();
        for (std::size_t f = fed; f < ready && (f + 1) * kBandGroups <= it.bands.size(); ++f) {
          kick.push_back(it.bands[f * kBandGroups]);
          bass.push_back(it.bands[f * kBandGroups + 1]);
        }
        if (kick.size() != beat.size()) kick.clear(), bass.clear();
        meter->push(beat, down, kick, bass);
      }
      fed = ready;
    }
    on_hop(static_cast<int>(std::lround(t / kHop)), t);
  });
}

// Per-window estimates of one item under one configuration.
// One scored window: its end time, the estimate and the truth.
struct LogRow {
  double t, est, truth;
};

Score eval_item(const Item& it, const Config& cfg, std::vector<LogRow>* log) {
  TempoTracker tr(cfg.tracker);
  analysis::MeterTracker meter(cfg.meter);
  const HintConfig& hc = cfg.hint;
  std::vector<float> recent(static_cast<std::size_t>(std::max(1, hc.median)), 0.f), sorted;
  Score sc;
  feed_hops(
      it, tr,
      [&](int k, double t) {
        if (hc.dbn > 0) {
          const auto h = static_cast<std::size_t>(k - 1);
          const int m = hc.dbn - 1;
          const float w = it.dbn_beats[m][h] >= hc.min_beats ? it.dbn_bpm[m][h] : 0.f;
          recent[h % recent.size()] = w;
          sorted.clear();
          for (float v : recent)
            if (v > 0) sorted.push_back(v);
          if (!sorted.empty()) {
            std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(sorted.size() / 2),
                             sorted.end());
            const float med = sorted[sorted.size() / 2];
            bool ok = true;
            if (hc.agree)
              for (float v : recent) ok = ok && v > 0 && std::abs(v - med) <= 0.04f * med;
            if (ok) tr.hint(med);
          }
        }
        if (cfg.false_boundary_every_s > 0 &&
            k % std::max(1L, std::lround(cfg.false_boundary_every_s / kHop)) == 0)
          tr.mark_boundary(t - kPatchSeconds);
        const auto est = tr.update(t);
        const analysis::Meter bar = meter.update(t, est.bpm, est.last_beat_s);
        if (auto truth = analysis::tempo_over(it.meta, t, kWin)) {
          if (bar.beats_per_bar != 0 && bar.confidence > 0) {
            ++sc.meter_votes[bar.beats_per_bar == 3 ? 1 : 0];
            for (std::size_t m = 0; m < 3; ++m) sc.meter_contrast[m] += bar.contrast[m];
          }
          ++sc.n;
          sc.a1 += tempo_acc1(est.bpm, *truth);
          sc.a2 += tempo_acc2(est.bpm, *truth);
          sc.pace += est.bpm > 0 &&
                     (est.bpm >= analysis::kFastTempoBpm) == (*truth >= analysis::kFastTempoBpm);
          if (log) log->push_back({t, est.bpm, *truth});
        }
      },
      &meter);
  return sc;
}

// The item played r times faster: activations resampled by linear interpolation, the tempo
// map's times divided and its tempi multiplied by r. More tempi per groove for the trainer.
Item stretched(const Item& it, double r) {
  Item out;
  out.meta = it.meta;
  const auto n = static_cast<std::size_t>(static_cast<double>(it.beat.size()) / r);
  out.beat.resize(n);
  out.downbeat.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double x = static_cast<double>(i) * r;
    const auto j = std::min(static_cast<std::size_t>(x), it.beat.size() - 1);
    const std::size_t k = std::min(j + 1, it.beat.size() - 1);
    const auto a = static_cast<float>(x - static_cast<double>(j));
    out.beat[i] = (1 - a) * it.beat[j] + a * it.beat[k];
    out.downbeat[i] = (1 - a) * it.downbeat[j] + a * it.downbeat[k];
  }
  out.samples22 = static_cast<std::size_t>(static_cast<double>(it.samples22) / r);
  for (auto& [t, bpm] : out.meta.tempo_map) {
    t /= r;
    bpm *= r;
  }
  out.meta.onset_s /= r;
  out.meta.offset_s /= r;
  out.meta.duration_s /= r;
  return out;
}

// Appends every `every`-th scored hop's feature matrix and labelled bin to `set`.
void collect_features(const Item& it, const TempoTrackerOptions& base, int every,
                      analysis::TempoTrainingSet& set) {
  TempoTrackerOptions o = base;
  o.keep_features = true;
  o.learned = nullptr;
  TempoTracker tr(o);
  set.bins = tr.bins();
  feed_hops(it, tr, [&](int k, double t) {
    const auto est = tr.update(t);
    if (k % every != 0 || est.raw_bpm <= 0) return;  // raw_bpm: this hop saw beats
    const auto truth = analysis::tempo_over(it.meta, t, kWin);
    if (!truth) return;
    const double bin = std::log2(*truth / o.min_bpm) * o.bins_per_octave;
    if (bin < 0 || bin > static_cast<double>(tr.bins() - 1)) return;
    const auto f = tr.features();
    set.features.insert(set.features.end(), f.begin(), f.end());
    set.target_bin.push_back(static_cast<float>(bin));
  });
}

// Items of fold k of n by family (so a style's two tempi stay together): FNV-1a of the family.
bool in_fold(const analysis::CorpusItem& m, int k, int n) {
  if (n <= 1) return true;
  return static_cast<int>(analysis::family_hash(m) % static_cast<std::uint32_t>(n)) == k;
}

// Reaction to sudden tempo steps (consecutive tempo-map entries more than 8 % apart): seconds
// from the step until the estimate is within 8 % of the new tempo (or its x2, x1/2) for three
// hops in a row, counted at the first of them; a step never followed counts the time to the next
// step or the end. Also the tracker's detected changes per minute on items without a step.
struct Reaction {
  std::vector<double> delays;
  long missed = 0;
  double steady_minutes = 0;
  std::size_t steady_changes = 0;
};

void add_reactions(const Item& it, const Config& cfg, Reaction& out, bool trace) {
  const auto& map = it.meta.tempo_map;
  const auto steps = bench::sudden_steps(map);  // (time, new bpm)
  TempoTracker tr(cfg.tracker);
  std::vector<std::pair<double, float>> est;
  feed_hops(it, tr, [&](int, double t) { est.push_back({t, tr.update(t).bpm}); });
  if (steps.empty()) {
    if (map.size() == 1) {
      out.steady_minutes += it.meta.duration_s / 60.0;
      out.steady_changes += tr.changes();
    }
    return;
  }
  for (std::size_t s = 0; s < steps.size(); ++s) {
    const double t0 = steps[s].first;
    const double t1 = s + 1 < steps.size() ? steps[s + 1].first : est.back().first;
    double found = followed_after(est, t0, t1, steps[s].second);
    if (found < 0) {
      ++out.missed;
      found = t1 - t0;
    }
    out.delays.push_back(found);
    if (trace) {  // the estimates from 1 s before the step to 6 s after it
      std::fprintf(stderr, "%s step at %.1f to %.1f: %.2f s |", it.meta.id.c_str(), t0,
                   steps[s].second, found);
      for (const auto& [t, bpm] : est)
        if (t >= t0 - 1 && t < t0 + 6) std::fprintf(stderr, " %.0f", bpm);
      std::fprintf(stderr, "\n");
    }
  }
}

// A song cut: the first 20 s of `a`, then 20 s of `b` from its 5 s on (activations joined; the
// LSTM state is not carried over, a small difference from a real cut). Returns the seconds from
// the cut until the estimate is within 8 % of b's tempo (x1, x2, x1/2) for three hops in a row,
// or the 20 s if never.
double cut_reaction(const Item& a, const Item& b, const Config& cfg) {
  constexpr double kFps = analysis::BeatNetFeatures::kFps;
  Item cut;
  cut.meta = a.meta;
  const auto na = static_cast<std::size_t>(20 * kFps), b0 = static_cast<std::size_t>(5 * kFps);
  cut.beat.assign(a.beat.begin(), a.beat.begin() + static_cast<long>(na));
  cut.downbeat.assign(a.downbeat.begin(), a.downbeat.begin() + static_cast<long>(na));
  cut.beat.insert(cut.beat.end(), b.beat.begin() + static_cast<long>(b0),
                  b.beat.begin() + static_cast<long>(b0 + na));
  cut.downbeat.insert(cut.downbeat.end(), b.downbeat.begin() + static_cast<long>(b0),
                      b.downbeat.begin() + static_cast<long>(b0 + na));
  cut.samples22 = static_cast<std::size_t>(40.0 * analysis::BeatNetFeatures::kSampleRate);
  // The flux too, and the onsets run over the joined stream, so the first song's peaks and
  // gate reach into the second as they do in the analyzer.
  if (cfg.has_bands()) {
    const auto flux = [](const Item& it, std::size_t from, std::size_t n) {
      std::vector<float> f(n * kBandGroups, 0.f);
      for (std::size_t i = 0; i < n * kBandGroups && (from * kBandGroups + i) < it.bands.size();
           ++i)
        f[i] = it.bands[from * kBandGroups + i];
      return f;
    };
    cut.bands = flux(a, 0, na);
    const auto fb = flux(b, b0, na);
    cut.bands.insert(cut.bands.end(), fb.begin(), fb.end());
    cut = with_bands(cut, cfg);
  }
  const double truth = b.meta.tempo_map.front().second;
  TempoTracker tr(cfg.tracker);
  std::vector<std::pair<double, float>> est;
  bool marked = false;
  feed_hops(cut, tr, [&](int, double t) {
    if (cfg.boundary_delay_s > 0 && !marked && t >= 20.0 + cfg.boundary_delay_s) {
      tr.mark_boundary(t - kPatchSeconds);
      marked = true;
    }
    est.push_back({t, tr.update(t).bpm});
  });
  // Hops fall at k * 0.3 s, none at the cut itself.
  const double found = followed_after(est, 20.0, 1e9, truth);
  return found >= 0 ? found : 20.0;
}

// Pairs of one-tempo items at least 30 s long whose tempi differ (not within 8 % at x1, x2, x1/2).
std::vector<std::pair<const Item*, const Item*>> cut_pairs(const std::vector<Item>& items) {
  std::vector<const Item*> ok;
  for (const auto& it : items)
    if (it.meta.tempo_map.size() == 1 &&
        it.beat.size() >= static_cast<std::size_t>(30 * analysis::BeatNetFeatures::kFps))
      ok.push_back(&it);
  std::vector<std::pair<const Item*, const Item*>> pairs;
  for (std::size_t i = 0; i + 1 < ok.size(); ++i) {
    const Item* a = ok[i];
    const Item* b = ok[(i * 7 + 3) % ok.size()];
    if (a != b && !near_octave(b->meta.tempo_map.front().second, a->meta.tempo_map.front().second))
      pairs.push_back({a, b});
  }
  return pairs;
}

// Where the windows that miss ACC1 went: the ratio estimate / truth, by the nearest simple
// ratio (within 4 %), so a tuning run shows which metrical error dominates.
void print_errors(const std::vector<Item>& items, const Config& cfg) {
  const std::pair<const char*, double> ratios[] = {
      {"x2", 2.0},       {"x1/2", 0.5},     {"x3/2", 1.5},  {"x2/3", 2.0 / 3}, {"x3", 3.0},
      {"x1/3", 1.0 / 3}, {"x4/3", 4.0 / 3}, {"x3/4", 0.75}, {"x4", 4.0},       {"x1/4", 0.25}};
  std::map<std::string, long> count;
  long wrong = 0;
  // ACC2 misses by seconds since the item's first scored window, to tell a slow first lock
  // from a wrong steady reading.
  constexpr double kEdges[] = {3.0, 6.0, 10.0};
  // The same over items scored for 20 s or more only, so that short items (most of the
  // mixtures) do not weigh on the early buckets alone.
  long windows[4] = {}, misses2[4] = {}, long_windows[4] = {}, long_misses2[4] = {};
  for (std::size_t i = 0; i < items.size(); ++i) {
    std::vector<LogRow> log;
    eval_item(items[i], cfg, &log);
    const double first = log.empty() ? 0.0 : log.front().t;
    const bool long_item = !log.empty() && log.back().t - first >= 20.0;
    for (const auto& [when, e, t] : log) {
      int b = 0;
      while (b < 3 && when - first >= kEdges[b]) ++b;
      ++windows[b];
      misses2[b] += !tempo_acc2(e, t);
      long_windows[b] += long_item;
      long_misses2[b] += long_item && !tempo_acc2(e, t);
      if (tempo_acc1(e, t)) continue;
      ++wrong;
      std::string name = e <= 0 ? "none" : "other";
      for (auto& [n, r] : ratios)
        if (e > 0 && tempo_acc1(e, t * r)) name = n;
      ++count[name];
    }
  }
  std::printf("  ACC1 misses: %ld\n", wrong);
  for (auto& [n, k] : count)
    std::printf("    %-6s %6ld  %5.1f %%\n", n.c_str(), k, 100.0 * k / std::max(1L, wrong));
  const char* names[] = {"0-3 s", "3-6 s", "6-10 s", ">=10 s"};
  std::printf("  ACC2 misses by time since the first scored window:\n");
  for (int b = 0; b < 4; ++b)
    std::printf(
        "    %-7s windows %6ld  ACC2 misses %5ld (%5.1f %% of them)\n", names[b], windows[b],
        misses2[b],
        100.0 * static_cast<double>(misses2[b]) / static_cast<double>(std::max(1L, windows[b])));
  std::printf("  the same, items scored for 20 s or more:\n");
  for (int b = 0; b < 4; ++b)
    std::printf("    %-7s windows %6ld  ACC2 misses %5ld (%5.1f %% of them)\n", names[b],
                long_windows[b], long_misses2[b],
                100.0 * static_cast<double>(long_misses2[b]) /
                    static_cast<double>(std::max(1L, long_windows[b])));
}

// Every item under one configuration, on two threads: per-item scores in `per`, the total
// returned.
Score score_items(const std::vector<const Item*>& items, const Config& cfg,
                  std::vector<Score>& per) {
  per.assign(items.size(), Score{});
  std::vector<std::thread> th;
  for (unsigned w = 0; w < 2; ++w)
    th.emplace_back([&, w] {
      for (std::size_t i = w; i < items.size(); i += 2) per[i] = eval_item(*items[i], cfg, nullptr);
    });
  for (auto& t : th) t.join();
  Score tot;
  for (const Score& s : per) {
    tot.n += s.n;
    tot.a1 += s.a1;
    tot.a2 += s.a2;
    tot.pace += s.pace;
  }
  return tot;
}

bool set_option(Config& c, const std::string& name, double v) {
  TempoTrackerOptions& o = c.tracker;
  const std::map<std::string, std::function<void(double)>> setters = {
      {"window_s", [&](double x) { o.window_s = x; }},
      {"min_bpm", [&](double x) { o.min_bpm = static_cast<float>(x); }},
      {"max_bpm", [&](double x) { o.max_bpm = static_cast<float>(x); }},
      {"bins_per_octave", [&](double x) { o.bins_per_octave = static_cast<float>(x); }},
      {"drift_bins", [&](double x) { o.drift_bins = static_cast<float>(x); }},
      {"jump_probability", [&](double x) { o.jump_probability = static_cast<float>(x); }},
      {"sharpness", [&](double x) { o.sharpness = static_cast<float>(x); }},
      {"prior_bpm", [&](double x) { o.prior_bpm = static_cast<float>(x); }},
      {"prior_octaves", [&](double x) { o.prior_octaves = static_cast<float>(x); }},
      {"min_activation", [&](double x) { o.min_activation = static_cast<float>(x); }},
      {"comb_exponent", [&](double x) { o.comb_exponent = static_cast<float>(x); }},
      {"downbeat_weight", [&](double x) { o.downbeat_weight = static_cast<float>(x); }},
      {"bar_weight", [&](double x) { o.bar_weight = static_cast<float>(x); }},
      {"bar_window_s", [&](double x) { o.bar_window_s = x; }},
      {"triplet_penalty", [&](double x) { o.triplet_penalty = static_cast<float>(x); }},
      {"double_penalty", [&](double x) { o.double_penalty = static_cast<float>(x); }},
      {"triple_penalty", [&](double x) { o.triple_penalty = static_cast<float>(x); }},
      {"hint_weight", [&](double x) { o.hint_weight = static_cast<float>(x); }},
      {"hint_sigma_bins", [&](double x) { o.hint_sigma_bins = static_cast<float>(x); }},
      {"hint_octave_weight", [&](double x) { o.hint_octave_weight = static_cast<float>(x); }},
      {"change_window_s", [&](double x) { o.change_window_s = x; }},
      {"change_threshold", [&](double x) { o.change_threshold = static_cast<float>(x); }},
      {"boundary_min_s", [&](double x) { o.boundary_min_s = x; }},
      {"change_hops", [&](double x) { o.change_hops = static_cast<int>(x); }},
      {"drift_window_s", [&](double x) { o.drift_window_s = x; }},
      {"drift_min_ratio", [&](double x) { o.drift_min_ratio = static_cast<float>(x); }},
      {"drift_max_ratio", [&](double x) { o.drift_max_ratio = static_cast<float>(x); }},
      {"drift_min_iois", [&](double x) { o.drift_min_iois = static_cast<int>(x); }},
      {"drift_peak_fraction", [&](double x) { o.drift_peak_fraction = static_cast<float>(x); }},
      {"drift_hops", [&](double x) { o.drift_hops = static_cast<int>(x); }},
      {"drift_confirm", [&](double x) { o.drift_confirm = x != 0; }},
      {"fast_window_s", [&](double x) { o.fast_window_s = x; }},
      {"fast_hops", [&](double x) { o.fast_hops = static_cast<int>(x); }},
      {"fast_jump_probability", [&](double x) { o.fast_jump_probability = static_cast<float>(x); }},
      {"fast_threshold", [&](double x) { o.fast_threshold = static_cast<float>(x); }},
      {"fast_family_bins", [&](double x) { o.fast_family_bins = static_cast<int>(x); }},
      {"fast_max_family_bins", [&](double x) { o.fast_max_family_bins = static_cast<int>(x); }},
      {"boundary_delay_s", [&](double x) { c.boundary_delay_s = x; }},
      {"meter_margin", [&](double x) { c.meter.margin = static_cast<float>(x); }},
      {"meter_window_s", [&](double x) { c.meter.window_s = x; }},
      {"meter_smoothing", [&](double x) { c.meter.smoothing = static_cast<float>(x); }},
      {"meter_min_contrast", [&](double x) { c.meter.min_contrast = static_cast<float>(x); }},
      {"meter_min_beats", [&](double x) { c.meter.min_beats = static_cast<int>(x); }},
      {"meter_four_scale", [&](double x) { c.meter.four_scale = static_cast<float>(x); }},
      {"meter_w_down", [&](double x) { c.meter.weights[0] = static_cast<float>(x); }},
      {"meter_w_beat", [&](double x) { c.meter.weights[1] = static_cast<float>(x); }},
      {"meter_w_kick", [&](double x) { c.meter.weights[2] = static_cast<float>(x); }},
      {"meter_w_bass", [&](double x) { c.meter.weights[3] = static_cast<float>(x); }},
      {"false_boundary_every_s", [&](double x) { c.false_boundary_every_s = x; }},
      {"hint_dbn", [&](double x) { c.hint.dbn = static_cast<int>(x); }},
      {"hint_median", [&](double x) { c.hint.median = static_cast<int>(x); }},
      {"hint_agree", [&](double x) { c.hint.agree = static_cast<int>(x); }},
      {"hint_min_beats", [&](double x) { c.hint.min_beats = static_cast<int>(x); }},
      {"kick_weight", [&](double x) { c.bass.kick_weight = static_cast<float>(x); }},
      {"bass_weight", [&](double x) { c.bass.bass_weight = static_cast<float>(x); }},
      {"bass_decay_s", [&](double x) { c.bass.decay_s = x; }},
      {"bass_gate", [&](double x) { c.bass.gate = static_cast<float>(x); }},
  };
  auto f = setters.find(name);
  if (f == setters.end()) return false;
  f->second(v);
  return true;
}

}  // namespace

int main(int argc, char** argv) try {
  std::string split = "train";
  fs::path corpus = fs::path(DANCECRAFT_TUNE_BUILD_DIR) / "cache/audio-corpus";
  fs::path cache = fs::path(DANCECRAFT_TUNE_BUILD_DIR) / "cache/tempo_tune";
  std::optional<std::string> models;
  std::vector<std::pair<std::string, std::vector<double>>> grid;
  bool verbose = false, items_out = false, errors_out = false, meter_items = false;
  std::string model_file, train_out;
  int fold = 0, folds = 1, every = 2, iterations = 300;
  float learning_rate = 0.05f;
  int search_rounds = 0;
  std::vector<double> stretches = {1.0};
  std::vector<int> beatnet_models = {1, 2, 3};  // the analyzer's default (beatnet_ensemble)
  std::string only;  // --only: items whose id holds this text (a look at one kind of item)
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto val = [&]() -> std::string {
      if (i + 1 >= argc) throw Error(a + " needs a value");
      return argv[++i];
    };
    if (a == "--split")
      split = val();
    else if (a == "--corpus")
      corpus = val();
    else if (a == "--cache")
      cache = val();
    else if (a == "--models")
      models = val();
    else if (a == "--verbose")
      verbose = true;
    else if (a == "--items")
      items_out = true;
    else if (a == "--errors")
      errors_out = true;
    else if (a == "--meter-items")
      meter_items = true;
    else if (a == "--only")
      only = val();
    else if (a == "--model")
      model_file = val();
    else if (a == "--train-likelihood")
      train_out = val();
    else if (a == "--beatnet-models") {
      beatnet_models.clear();
      std::stringstream ss(val());
      for (std::string m; std::getline(ss, m, ',');) {
        const int k = std::stoi(m);
        if (k < 1 || k > 3) throw Error("--beatnet-models: 1, 2 or 3");
        beatnet_models.push_back(k);
      }
      if (beatnet_models.empty()) throw Error("--beatnet-models: at least one");
    } else if (a == "--every")
      every = std::max(1, std::stoi(val()));
    else if (a == "--iterations")
      iterations = std::stoi(val());
    else if (a == "--lr")
      learning_rate = std::stof(val());
    else if (a == "--search")
      search_rounds = std::stoi(val());
    else if (a == "--fold") {
      const std::string f = val();
      const auto sl = f.find('/');
      if (sl == std::string::npos) throw Error("--fold k/n");
      fold = std::stoi(f.substr(0, sl));
      folds = std::stoi(f.substr(sl + 1));
      if (folds < 1 || fold < 0 || fold >= folds) throw Error("--fold k/n with 0 <= k < n");
    } else if (a == "--stretch") {
      stretches.clear();
      std::string v = val();
      std::size_t p = 0;
      while (p <= v.size()) {
        const auto c = v.find(',', p);
        stretches.push_back(
            std::stod(v.substr(p, c == std::string::npos ? std::string::npos : c - p)));
        if (c == std::string::npos) break;
        p = c + 1;
      }
    } else if (a == "--set") {
      const std::string s = val();
      const auto eq = s.find('=');
      if (eq == std::string::npos) throw Error("--set name=v1,v2");
      std::vector<double> vs;
      std::size_t p = eq + 1;
      while (p <= s.size()) {
        const auto c = s.find(',', p);
        vs.push_back(std::stod(s.substr(p, c == std::string::npos ? std::string::npos : c - p)));
        if (c == std::string::npos) break;
        p = c + 1;
      }
      grid.push_back({s.substr(0, eq), vs});
    } else
      throw Error("unknown argument " + a);
  }
  if (split != "train" && split != "heldout") throw Error("--split must be train or heldout");

  std::vector<Item> items;
  for (auto& m : analysis::load_corpus(corpus / "manifest.json")) {
    if (m.split != split || (m.kind != "music" && m.kind != "mix") || m.tempo_map.empty()) continue;
    if (!only.empty() && m.id.find(only) == std::string::npos) continue;
    items.push_back({m, {}, {}, 0, {}, {}, {}});
  }
  fs::create_directories(cache);
  {
    // The per-item caches derived from the activations: load each, compute (two threads)
    // and save what is missing.
    const auto fill = [&](const char* ext, const char* what, auto load, auto make, auto save) {
      const auto file = [&](const Item& it) {
        fs::path f = cache_file(cache, it.meta.id);
        f.replace_extension(ext);
        return f;
      };
      std::vector<std::size_t> missing;
      for (std::size_t i = 0; i < items.size(); ++i)
        if (!load(file(items[i]), items[i])) missing.push_back(i);
      if (missing.empty()) return;
      std::cerr << what << " of " << missing.size() << " items\n";
      std::vector<std::thread> th;
      for (unsigned w = 0; w < 2; ++w)
        th.emplace_back([&, w] {
          for (std::size_t j = w; j < missing.size(); j += 2) {
            Item& it = items[missing[j]];
            make(it);
            save(file(it), it);
          }
        });
      for (auto& t : th) t.join();
    };
    // BeatNet's activations, one cache file per model; with --beatnet-models 1,2,3 the models'
    // beat and downbeat probabilities are averaged (an ensemble, as madmom's beat processors).
    // The DBN windows (the hint experiments) are decoded from the first listed model alone, as
    // the analyzer's DBN reads model 1, and cached under that model's number.
    std::vector<Item> sum;
    for (std::size_t mi = 0; mi < beatnet_models.size(); ++mi) {
      const int model = beatnet_models[mi];
      const auto act_file = [&](const Item& it) {
        fs::path f = cache_file(cache, it.meta.id);
        if (model != 1) f.replace_extension(".act" + std::to_string(model));
        return f;
      };
      std::optional<analysis::BeatNetModel> net;
      std::vector<std::size_t> todo;
      for (std::size_t i = 0; i < items.size(); ++i)
        if (!load_cache(act_file(items[i]), items[i]) ||
            (mi > 0 && items[i].beat.size() != sum[i].beat.size()))
          todo.push_back(i);
      if (!todo.empty()) {
        net.emplace(analysis::BeatNetModel::file_in(core::resolve_models_dir(models), model));
        std::cerr << "computing BeatNet model " << model << " activations of " << todo.size()
                  << " items\n";
        std::vector<std::thread> th;
        for (unsigned w = 0; w < 2; ++w)
          th.emplace_back([&, w] {
            for (std::size_t j = w; j < todo.size(); j += 2) {
              Item& it = items[todo[j]];
              compute(it, *net);
              save_cache(act_file(it), it);
            }
          });
        for (auto& t : th) t.join();
      }
      if (mi == 0)
        fill(model == 1 ? ".dbn" : (".dbn" + std::to_string(model)).c_str(), "decoding DBN windows",
             load_dbn, compute_dbn, save_dbn);
      if (beatnet_models.size() == 1) break;
      if (mi == 0)
        sum = items;
      else
        for (std::size_t i = 0; i < items.size(); ++i) {
          if (items[i].beat.size() != sum[i].beat.size())
            throw Error(items[i].meta.id + ": models' frame counts differ");
          for (std::size_t k = 0; k < items[i].beat.size(); ++k) {
            sum[i].beat[k] += items[i].beat[k];
            sum[i].downbeat[k] += items[i].downbeat[k];
          }
        }
    }
    if (beatnet_models.size() > 1) {
      const auto inv = 1.f / static_cast<float>(beatnet_models.size());
      for (auto& it : sum) {
        for (float& v : it.beat) v *= inv;
        for (float& v : it.downbeat) v *= inv;
      }
      items = std::move(sum);
    }
    fill(".low", "computing band flux", load_bands, compute_bands, save_bands);
  }

  std::shared_ptr<const analysis::TempoLikelihoodModel> learned;
  if (!train_out.empty() && search_rounds == 0) {
    // Fit on the items outside the evaluation fold (all of the split when --fold is not given).
    std::vector<const Item*> fit_items;
    for (const auto& it : items)
      if (folds <= 1 || !in_fold(it.meta, fold, folds)) fit_items.push_back(&it);
    std::vector<analysis::TempoTrainingSet> parts(2);
    std::vector<std::thread> th;
    for (unsigned w = 0; w < 2; ++w)
      th.emplace_back([&, w] {
        for (std::size_t j = w; j < fit_items.size(); j += 2)
          for (double r : stretches)
            collect_features(r == 1.0 ? *fit_items[j] : stretched(*fit_items[j], r),
                             TempoTrackerOptions{}, every, parts[w]);
      });
    for (auto& t : th) t.join();
    analysis::TempoTrainingSet set = std::move(parts[0]);
    set.bins = std::max(set.bins, parts[1].bins);
    set.features.insert(set.features.end(), parts[1].features.begin(), parts[1].features.end());
    set.target_bin.insert(set.target_bin.end(), parts[1].target_bin.begin(),
                          parts[1].target_bin.end());
    std::fprintf(stderr, "training on %zu items x %zu stretches: %zu windows\n", fit_items.size(),
                 stretches.size(), set.windows());
    analysis::TempoFitOptions fo;
    fo.iterations = iterations;
    fo.learning_rate = learning_rate;
    auto model = analysis::fit_tempo_likelihood(set, fo, [](int i, double loss) {
      std::fprintf(stderr, "  iteration %4d  loss %.4f\n", i, loss);
    });
    model.trained_on = "bench_tempo_tune --split " + split + " (" +
                       std::to_string(fit_items.size()) + " items, stretches " +
                       std::to_string(stretches.size()) + ", every " + std::to_string(every) +
                       " hops, fold " + std::to_string(fold) + "/" + std::to_string(folds) +
                       " left out)";
    analysis::save_tempo_likelihood(model, train_out);
    std::fprintf(stderr, "wrote %s\n", train_out.c_str());
    for (int k = 0; k < analysis::kTempoFeatures; ++k)
      std::fprintf(stderr, "  %8.3f  %s\n", model.weight[static_cast<std::size_t>(k)],
                   analysis::tempo_feature_names()[static_cast<std::size_t>(k)]);
    learned = std::make_shared<analysis::TempoLikelihoodModel>(model);
  } else if (!model_file.empty()) {
    learned = std::make_shared<analysis::TempoLikelihoodModel>(
        analysis::load_tempo_likelihood(model_file));
  }
  if (search_rounds > 0) {
    // Coordinate search of the learned likelihood's weights on the items outside the fold,
    // scored through the tracker's filter as the benchmark scores it (ACC1 + ACC2), starting
    // from the hand-set rule written as weights.
    std::vector<const Item*> fit_items;
    for (const auto& it : items)
      if (folds <= 1 || !in_fold(it.meta, fold, folds)) fit_items.push_back(&it);
    analysis::TempoLikelihoodModel m;
    if (learned)
      m = *learned;
    else {
      m.weight[0] = 10.f;
      m.weight[2] = 10.f;
      m.weight[3] = -30.f;
      m.weight[14] = 1.f;
    }
    const auto score = [&](const analysis::TempoLikelihoodModel& mm) {
      Config c;
      c.tracker.learned = std::make_shared<analysis::TempoLikelihoodModel>(mm);
      c.bass = {0.f, 0.f};  // the search predates the bass onsets and scores BeatNet alone
      std::vector<Score> per;
      const Score tot = score_items(fit_items, c, per);
      return tot.n ? 50.0 * static_cast<double>(tot.a1 + tot.a2) / static_cast<double>(tot.n) : 0.0;
    };
    double best = score(m);
    std::fprintf(stderr, "search start: %.2f (mean of ACC1 and ACC2 on %zu items)\n", best,
                 fit_items.size());
    std::array<float, analysis::kTempoFeatures> step{};
    for (int k = 0; k < analysis::kTempoFeatures; ++k)
      step[static_cast<std::size_t>(k)] =
          std::max(1.f, 0.5f * std::abs(m.weight[static_cast<std::size_t>(k)]));
    for (int round = 0; round < search_rounds; ++round) {
      for (int k = 0; k < analysis::kTempoFeatures; ++k) {
        const auto kk = static_cast<std::size_t>(k);
        for (float dir : {1.f, -1.f}) {
          analysis::TempoLikelihoodModel t = m;
          t.weight[kk] += dir * step[kk];
          const double v = score(t);
          if (v > best + 0.05) {
            best = v;
            m = t;
            std::fprintf(stderr, "  round %d  w[%d] = %.3f  -> %.2f  (%s)\n", round, k,
                         m.weight[kk], best, analysis::tempo_feature_names()[kk]);
            break;
          }
        }
      }
      for (float& st : step) st *= 0.5f;
    }
    m.trained_on = "bench_tempo_tune --search on split " + split + ", fold " +
                   std::to_string(fold) + "/" + std::to_string(folds) + " left out";
    if (!train_out.empty()) analysis::save_tempo_likelihood(m, train_out);
    learned = std::make_shared<analysis::TempoLikelihoodModel>(m);
  }
  if (folds > 1) {
    std::vector<Item> kept;
    for (auto& it : items)
      if (in_fold(it.meta, fold, folds)) kept.push_back(std::move(it));
    items = std::move(kept);
  }

  std::vector<Config> configs(1);
  configs[0].tracker.learned = learned;
  std::vector<std::string> labels(1, learned ? "learned" : "default");
  for (auto& [name, vs] : grid) {
    std::vector<Config> next;
    std::vector<std::string> nl;
    for (std::size_t c = 0; c < configs.size(); ++c)
      for (double v : vs) {
        Config o = configs[c];
        if (!set_option(o, name, v)) throw Error("unknown option " + name);
        next.push_back(o);
        nl.push_back(
            (labels[c] == "default" || labels[c] == "learned" ? std::string() : labels[c] + " ") +
            name + "=" + std::to_string(v).substr(0, 6));
      }
    configs = std::move(next);
    labels = std::move(nl);
  }
  std::printf("%zu items (%s), %zu configs\n", items.size(), split.c_str(), configs.size());
  const std::vector<Item> plain_items = std::move(items);
  for (std::size_t c = 0; c < configs.size(); ++c) {
    std::vector<Item> modded;
    if (configs[c].has_bands())
      for (const auto& it : plain_items) modded.push_back(with_bands(it, configs[c]));
    const std::vector<Item>& its = configs[c].has_bands() ? modded : plain_items;
    std::vector<const Item*> all_items;
    for (const auto& it : its) all_items.push_back(&it);
    std::vector<Score> per;
    const Score tot = score_items(all_items, configs[c], per);
    std::printf("ACC1 %5.1f  ACC2 %5.1f  (%ld windows)  %s\n", tot.n ? 100.0 * tot.a1 / tot.n : 0.0,
                tot.n ? 100.0 * tot.a2 / tot.n : 0.0, tot.n, labels[c].c_str());
    {
      long paced = 0, paced_items = 0;
      for (const Score& s : per) {
        paced_items += s.n > 0;
        paced += s.n > 0 && 2 * s.pace > s.n;
      }
      std::printf("  pace (slow < %.0f BPM) per window %.1f %%, items by majority %ld of %ld\n",
                  static_cast<double>(analysis::kFastTempoBpm),
                  tot.n ? 100.0 * tot.pace / tot.n : 0.0, paced, paced_items);
    }
    {
      // [truth][heard]: duple, triple; heard -1 = no metre read.
      std::array<std::array<long, 2>, 2> conf{};
      std::array<long, 2> unknown{};
      for (std::size_t i = 0; i < its.size(); ++i) {
        const int truth = meter_truth(its[i].meta);
        if (truth < 0) continue;
        const auto& v = per[i].meter_votes;
        const int heard = v[0] + v[1] == 0 ? -1 : (v[1] > v[0] ? 1 : 0);
        if (heard < 0)
          ++unknown[static_cast<std::size_t>(truth)];
        else
          ++conf[static_cast<std::size_t>(truth)][static_cast<std::size_t>(heard)];
        if (meter_items && (truth == 1 || heard != truth))
          std::printf(
              "  metre %-28s %s  heard duple %4ld triple %4ld hops, mean contrast 2/3/4 %.3f %.3f "
              "%.3f\n",
              its[i].meta.id.c_str(), its[i].meta.meter.c_str(), v[0], v[1],
              per[i].meter_contrast[0] / static_cast<double>(std::max(1L, v[0] + v[1])),
              per[i].meter_contrast[1] / static_cast<double>(std::max(1L, v[0] + v[1])),
              per[i].meter_contrast[2] / static_cast<double>(std::max(1L, v[0] + v[1])));
      }
      const long clips =
          conf[0][0] + conf[0][1] + conf[1][0] + conf[1][1] + unknown[0] + unknown[1];
      if (clips > 0)
        std::printf(
            "  metre per clip %.1f %% of %ld: duple read duple %ld, triple %ld, none %ld; triple "
            "read triple "
            "%ld, duple %ld, none %ld\n",
            100.0 * static_cast<double>(conf[0][0] + conf[1][1]) / static_cast<double>(clips),
            clips, conf[0][0], conf[0][1], unknown[0], conf[1][1], conf[1][0], unknown[1]);
    }
    if (errors_out) print_errors(its, configs[c]);
    {
      Reaction r;
      for (const auto& it : its) add_reactions(it, configs[c], r, verbose);
      if (!r.delays.empty()) {
        std::vector<double> d = r.delays;
        std::sort(d.begin(), d.end());
        double mean = 0;
        for (double x : d) mean += x / static_cast<double>(d.size());
        std::printf(
            "  tempo steps %zu: reaction median %.2f s  mean %.2f s  max %.2f s  (%ld never "
            "followed)\n",
            d.size(), d[d.size() / 2], mean, d.back(), r.missed);
      }
      // Raw activations: cut_reaction adds the onsets over the joined stream.
      const auto pairs = cut_pairs(plain_items);
      if (!pairs.empty()) {
        std::vector<double> d(pairs.size());
        std::vector<std::thread> th;
        for (unsigned w = 0; w < 2; ++w)
          th.emplace_back([&, w] {
            for (std::size_t i = w; i < pairs.size(); i += 2)
              d[i] = cut_reaction(*pairs[i].first, *pairs[i].second, configs[c]);
          });
        for (auto& t : th) t.join();
        std::sort(d.begin(), d.end());
        double mean = 0;
        long never = 0;
        for (double x : d) {
          mean += x / static_cast<double>(d.size());
          never += x >= 20.0;
        }
        std::printf(
            "  song cuts %zu: reaction median %.2f s  mean %.2f s  p90 %.2f s  (%ld never "
            "followed)\n",
            d.size(), d[d.size() / 2], mean, d[d.size() * 9 / 10], never);
      }
      std::printf(
          "  changes detected on items of one tempo: %.2f per minute (%.1f min)\n",
          r.steady_minutes > 0 ? static_cast<double>(r.steady_changes) / r.steady_minutes : 0.0,
          r.steady_minutes);
    }
    if (items_out || verbose)
      for (std::size_t i = 0; i < its.size(); ++i) {
        if (per[i].n == 0) continue;
        if (!verbose && per[i].a1 == per[i].n) continue;
        std::vector<LogRow> log;
        eval_item(its[i], configs[c], &log);
        std::vector<double> est;
        for (const auto& row : log) est.push_back(row.est);
        std::nth_element(est.begin(), est.begin() + static_cast<long>(est.size() / 2), est.end());
        std::printf("  %-28s truth %6.1f  median %6.1f  ACC1 %5.1f  ACC2 %5.1f\n",
                    its[i].meta.id.c_str(), log.front().truth, est[est.size() / 2],
                    100.0 * per[i].a1 / per[i].n, 100.0 * per[i].a2 / per[i].n);
      }
    std::fflush(stdout);
  }
  return 0;
} catch (const std::exception& e) {
  std::cerr << "bench_tempo_tune: " << e.what() << "\n";
  return 1;
}
