// bench_tempo_tune: tunes TempoTracker options on cached BeatNet activations of the audio corpus.
//
//   bench_tempo_tune [--split train|heldout] [--corpus DIR] [--models DIR] [--cache DIR]
//                    [--set name=v1,v2,...]... [--verbose] [--items] [--errors] [--meter-items]
//                    [--beatnet-models 1,2,3] [--fold k/n] [--only TEXT] [--list-options]
//                    [--json]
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
// --set values over the default TempoTrackerOptions; --list-options names what --set takes) is
// then scored as bench_tempo scores the analyzer: the tracker is fed the frames the streaming
// front end has emitted by each 0.3 s hop, and its estimate at hop time t = k * 0.3 s is
// compared with tempo_over(item, t, 3). ACC1: within 4 %; ACC2: also at x2, x1/2, x3, x1/3.
// Tune on train (--fold k/n scores one family fold of it); look at heldout once.
//
// The metre (meter.hpp) rides along on the tracker's grid as the analyzer runs it: each item with a
// 2/4, 3/4 or 4/4 label gets the majority of its scored hops' beats per bar (2 and 4 count as
// duple), and --meter-items lists each triple item and each miss (the meter_* options set its
// MeterOptions). --json prints each configuration's figures (no per-item lists).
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

#include "common/harness.hpp"
#include "dancecraft/analysis/bass_onsets.hpp"
#include "dancecraft/analysis/beatnet.hpp"
#include "dancecraft/analysis/meter.hpp"
#include "dancecraft/analysis/music_type.hpp"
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
};

constexpr std::size_t kBandGroups = 2;
struct Config {
  TempoTrackerOptions tracker;
  // Kick and bass onsets added to the beat activation, as the analyzer does (its default).
  analysis::BassOnsetOptions bass;
  bool has_bands() const { return bass.enabled(); }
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
  Score sc;
  feed_hops(
      it, tr,
      [&](int k, double t) {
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

// work(i) for i in [0, n) on two threads, each taking every other i: every result has its own
// slot, so the figures do not depend on the threads.
template <class Work>
void in_parallel(std::size_t n, Work&& work) {
  std::vector<std::thread> th;
  for (unsigned w = 0; w < 2; ++w)
    th.emplace_back([&, w] {
      for (std::size_t i = w; i < n; i += 2) work(i);
    });
  for (auto& t : th) t.join();
}

// Every item under one configuration, on two threads: per-item scores in `per`, the total
// returned.
Score score_items(const std::vector<const Item*>& items, const Config& cfg,
                  std::vector<Score>& per) {
  per.assign(items.size(), Score{});
  in_parallel(items.size(), [&](std::size_t i) { per[i] = eval_item(*items[i], cfg, nullptr); });
  Score tot;
  for (const Score& s : per) {
    tot.n += s.n;
    tot.a1 += s.a1;
    tot.a2 += s.a2;
    tot.pace += s.pace;
  }
  return tot;
}

// What --set may change: a name and the field it writes, in the tracker's, the onsets', the
// metre's options or the bench's own.
struct Knob {
  const char* name;
  std::function<void(Config&, double)> set;
};

template <class Part, class T>
Knob knob(const char* name, Part Config::*part, T Part::*field) {
  return {name, [part, field](Config& c, double v) { c.*part.*field = static_cast<T>(v); }};
}

template <class T>
Knob knob(const char* name, T Config::*field) {
  return {name, [field](Config& c, double v) { c.*field = static_cast<T>(v); }};
}

Knob meter_weight(const char* name, std::size_t view) {
  return {name, [view](Config& c, double v) { c.meter.weights[view] = static_cast<float>(v); }};
}

const std::vector<Knob>& knobs() {
  using O = TempoTrackerOptions;
  using M = analysis::MeterOptions;
  using B = analysis::BassOnsetOptions;
  constexpr auto t = &Config::tracker;
  constexpr auto m = &Config::meter;
  constexpr auto b = &Config::bass;
  static const std::vector<Knob> all = {
      knob("window_s", t, &O::window_s),
      knob("min_bpm", t, &O::min_bpm),
      knob("max_bpm", t, &O::max_bpm),
      knob("bins_per_octave", t, &O::bins_per_octave),
      knob("drift_bins", t, &O::drift_bins),
      knob("jump_probability", t, &O::jump_probability),
      knob("sharpness", t, &O::sharpness),
      knob("prior_bpm", t, &O::prior_bpm),
      knob("prior_octaves", t, &O::prior_octaves),
      knob("min_activation", t, &O::min_activation),
      knob("comb_exponent", t, &O::comb_exponent),
      knob("downbeat_weight", t, &O::downbeat_weight),
      knob("bar_weight", t, &O::bar_weight),
      knob("bar_window_s", t, &O::bar_window_s),
      knob("triplet_penalty", t, &O::triplet_penalty),
      knob("change_window_s", t, &O::change_window_s),
      knob("change_threshold", t, &O::change_threshold),
      knob("boundary_min_s", t, &O::boundary_min_s),
      knob("change_hops", t, &O::change_hops),
      knob("fast_window_s", t, &O::fast_window_s),
      knob("fast_hops", t, &O::fast_hops),
      knob("fast_jump_probability", t, &O::fast_jump_probability),
      knob("fast_threshold", t, &O::fast_threshold),
      knob("fast_family_bins", t, &O::fast_family_bins),
      knob("fast_max_family_bins", t, &O::fast_max_family_bins),
      knob("boundary_delay_s", &Config::boundary_delay_s),
      knob("false_boundary_every_s", &Config::false_boundary_every_s),
      knob("meter_margin", m, &M::margin),
      knob("meter_window_s", m, &M::window_s),
      knob("meter_smoothing", m, &M::smoothing),
      knob("meter_min_contrast", m, &M::min_contrast),
      knob("meter_min_beats", m, &M::min_beats),
      knob("meter_four_scale", m, &M::four_scale),
      meter_weight("meter_w_down", 0),
      meter_weight("meter_w_beat", 1),
      meter_weight("meter_w_kick", 2),
      meter_weight("meter_w_bass", 3),
      knob("kick_weight", b, &B::kick_weight),
      knob("bass_weight", b, &B::bass_weight),
      knob("bass_decay_s", b, &B::decay_s),
      knob("bass_gate", b, &B::gate),
  };
  return all;
}

const Knob& find_knob(const std::string& name) {
  for (const Knob& k : knobs())
    if (name == k.name) return k;
  throw Error("--set: unknown option " + name + " (--list-options names them)");
}

struct Args {
  std::string split = "train";
  fs::path corpus = fs::path(DANCECRAFT_TUNE_BUILD_DIR) / "cache/audio-corpus";
  fs::path cache = fs::path(DANCECRAFT_TUNE_BUILD_DIR) / "cache/tempo_tune";
  std::optional<std::string> models;
  std::vector<std::pair<std::string, std::vector<double>>> grid;  // --set, in order
  bool verbose = false, items = false, errors = false, meter_items = false;
  int fold = 0, folds = 1;
  std::vector<int> beatnet_models = {1, 2, 3};  // the analyzer's default (beatnet_ensemble)
  std::string only;                             // items whose id holds this text
};

// "name=v1,v2,..." of --set.
std::pair<std::string, std::vector<double>> parse_set(const std::string& s) {
  const auto eq = s.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == s.size())
    throw Error("--set " + s + ": expected name=v1,v2");
  const std::string name = s.substr(0, eq);
  (void)find_knob(name);
  std::vector<double> vs;
  std::stringstream ss(s.substr(eq + 1));
  for (std::string v; std::getline(ss, v, ',');) {
    std::size_t used = 0;
    double x = 0;
    try {
      x = std::stod(v, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != v.size()) throw Error("--set " + s + ": " + v + " is not a number");
    vs.push_back(x);
  }
  return {name, vs};
}

// Returns nullopt when the command line has been answered (--help, --list-options or an
// error): main returns `code`.
std::optional<Args> parse_args(bench::Cli& cli, int argc, char** argv, int& code) {
  Args a;
  CLI::App& app = cli.app;
  app.add_option("--split", a.split, "corpus split to score")
      ->check(CLI::IsMember({"train", "heldout"}));
  app.add_option("--corpus", a.corpus, "the audio corpus (its manifest.json)");
  app.add_option("--cache", a.cache, "where the activations are cached");
  app.add_option("--models", a.models, "BeatNet's weights (default: the shared models)");
  std::vector<std::string> sets;
  app.add_option("--set", sets, "name=v1,v2,...: one axis of the grid (repeatable)")
      ->allow_extra_args(false);
  app.add_flag("--verbose", a.verbose, "each item's score and each tempo step's trace");
  app.add_flag("--items", a.items, "the items that miss ACC1 somewhere");
  app.add_flag("--errors", a.errors, "where the ACC1 misses went, by ratio and by time");
  app.add_flag("--meter-items", a.meter_items, "each triple item and each metre miss");
  app.add_option("--only", a.only, "only items whose id holds this text");
  app.add_option("--beatnet-models", a.beatnet_models, "BeatNet models averaged (1, 2, 3)")
      ->delimiter(',')
      ->check(CLI::Range(1, 3));
  std::string fold;
  app.add_option("--fold", fold, "k/n: score family fold k of n alone");
  bool list = false;
  app.add_flag("--list-options", list, "name what --set takes");
  if (const auto rc = cli.parse(argc, argv)) {
    code = *rc;
    return std::nullopt;
  }
  if (list) {
    for (const Knob& k : knobs()) std::printf("%s\n", k.name);
    code = 0;
    return std::nullopt;
  }
  if (a.beatnet_models.empty()) throw Error("--beatnet-models: at least one");
  for (const std::string& s : sets) a.grid.push_back(parse_set(s));
  if (!fold.empty()) {
    const auto sl = fold.find('/');
    if (sl == std::string::npos) throw Error("--fold k/n");
    a.fold = std::stoi(fold.substr(0, sl));
    a.folds = std::stoi(fold.substr(sl + 1));
    if (a.folds < 1 || a.fold < 0 || a.fold >= a.folds) throw Error("--fold k/n with 0 <= k < n");
  }
  return a;
}

// The split's tempo-labelled music and mix items with their activations (the mean of the
// BeatNet models) and band flux, from the cache or computed (two threads) and cached.
std::vector<Item> load_items(const Args& args) {
  std::vector<Item> items;
  for (auto& m : analysis::load_corpus(args.corpus / "manifest.json")) {
    if (m.split != args.split || (m.kind != "music" && m.kind != "mix") || m.tempo_map.empty())
      continue;
    if (!args.only.empty() && m.id.find(args.only) == std::string::npos) continue;
    items.push_back({m, {}, {}, 0, {}});
  }
  fs::create_directories(args.cache);
  // BeatNet's activations, one cache file per model; the models' beat and downbeat
  // probabilities are averaged (an ensemble, as madmom's beat processors).
  std::vector<Item> sum;
  const auto& models = args.beatnet_models;
  for (std::size_t mi = 0; mi < models.size(); ++mi) {
    const int model = models[mi];
    const auto act_file = [&](const Item& it) {
      fs::path f = cache_file(args.cache, it.meta.id);
      if (model != 1) f.replace_extension(".act" + std::to_string(model));
      return f;
    };
    std::vector<std::size_t> todo;
    for (std::size_t i = 0; i < items.size(); ++i)
      if (!load_cache(act_file(items[i]), items[i]) ||
          (mi > 0 && items[i].beat.size() != sum[i].beat.size()))
        todo.push_back(i);
    if (!todo.empty()) {
      const analysis::BeatNetModel net(
          analysis::BeatNetModel::file_in(core::resolve_models_dir(args.models), model));
      std::cerr << "computing BeatNet model " << model << " activations of " << todo.size()
                << " items\n";
      in_parallel(todo.size(), [&](std::size_t t) {
        const std::size_t i = todo[t];
        compute(items[i], net);
        save_cache(act_file(items[i]), items[i]);
      });
    }
    if (models.size() == 1) break;
    if (mi == 0) {
      sum = items;
      continue;
    }
    for (std::size_t i = 0; i < items.size(); ++i) {
      if (items[i].beat.size() != sum[i].beat.size())
        throw Error(items[i].meta.id + ": models' frame counts differ");
      for (std::size_t k = 0; k < items[i].beat.size(); ++k) {
        sum[i].beat[k] += items[i].beat[k];
        sum[i].downbeat[k] += items[i].downbeat[k];
      }
    }
  }
  if (models.size() > 1) {
    const auto inv = 1.f / static_cast<float>(models.size());
    for (auto& it : sum) {
      for (float& v : it.beat) v *= inv;
      for (float& v : it.downbeat) v *= inv;
    }
    items = std::move(sum);
  }
  // The band flux, cached beside the activations.
  const auto band_file = [&](const Item& it) {
    fs::path f = cache_file(args.cache, it.meta.id);
    f.replace_extension(".low");
    return f;
  };
  std::vector<std::size_t> missing;
  for (std::size_t i = 0; i < items.size(); ++i)
    if (!load_bands(band_file(items[i]), items[i])) missing.push_back(i);
  if (!missing.empty()) {
    std::cerr << "computing band flux of " << missing.size() << " items\n";
    in_parallel(missing.size(), [&](std::size_t t) {
      const std::size_t i = missing[t];
      compute_bands(items[i]);
      save_bands(band_file(items[i]), items[i]);
    });
  }
  if (args.folds > 1) {
    std::vector<Item> kept;
    for (auto& it : items)
      if (in_fold(it.meta, args.fold, args.folds)) kept.push_back(std::move(it));
    items = std::move(kept);
  }
  return items;
}

// The cartesian product of the --set axes over the defaults, each with its label.
std::vector<std::pair<Config, std::string>> expand_grid(const Args& args) {
  std::vector<std::pair<Config, std::string>> configs = {{Config{}, "default"}};
  for (const auto& [name, vs] : args.grid) {
    const Knob& k = find_knob(name);
    std::vector<std::pair<Config, std::string>> next;
    for (const auto& [config, label] : configs)
      for (double v : vs) {
        Config c = config;
        k.set(c, v);
        next.push_back({c, (label == "default" ? std::string() : label + " ") + name + "=" +
                               std::to_string(v).substr(0, 6)});
      }
    configs = std::move(next);
  }
  return configs;
}

// Each report_* prints its lines when `text` and adds its figures to `out`.
void report_pace(const Score& tot, const std::vector<Score>& per, bool text, nlohmann::json& out) {
  long paced = 0, paced_items = 0;
  for (const Score& s : per) {
    paced_items += s.n > 0;
    paced += s.n > 0 && 2 * s.pace > s.n;
  }
  out["pace"] = {{"per_window_pct", tot.n ? 100.0 * tot.pace / tot.n : 0.0},
                 {"items_right", paced},
                 {"items", paced_items}};
  if (text)
    std::printf("  pace (slow < %.0f BPM) per window %.1f %%, items by majority %ld of %ld\n",
                static_cast<double>(analysis::kFastTempoBpm),
                tot.n ? 100.0 * tot.pace / tot.n : 0.0, paced, paced_items);
}

void report_meter(const std::vector<Item>& its, const std::vector<Score>& per, bool text,
                  bool list_items, nlohmann::json& out) {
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
    if (text && list_items && (truth == 1 || heard != truth))
      std::printf(
          "  metre %-28s %s  heard duple %4ld triple %4ld hops, mean contrast 2/3/4 %.3f %.3f "
          "%.3f\n",
          its[i].meta.id.c_str(), its[i].meta.meter.c_str(), v[0], v[1],
          per[i].meter_contrast[0] / static_cast<double>(std::max(1L, v[0] + v[1])),
          per[i].meter_contrast[1] / static_cast<double>(std::max(1L, v[0] + v[1])),
          per[i].meter_contrast[2] / static_cast<double>(std::max(1L, v[0] + v[1])));
  }
  const long clips = conf[0][0] + conf[0][1] + conf[1][0] + conf[1][1] + unknown[0] + unknown[1];
  if (clips > 0)
    out["metre"] = {
        {"per_clip_pct",
         100.0 * static_cast<double>(conf[0][0] + conf[1][1]) / static_cast<double>(clips)},
        {"clips", clips},
        {"duple", {{"duple", conf[0][0]}, {"triple", conf[0][1]}, {"none", unknown[0]}}},
        {"triple", {{"triple", conf[1][1]}, {"duple", conf[1][0]}, {"none", unknown[1]}}}};
  if (text && clips > 0)
    std::printf(
        "  metre per clip %.1f %% of %ld: duple read duple %ld, triple %ld, none %ld; triple "
        "read triple "
        "%ld, duple %ld, none %ld\n",
        100.0 * static_cast<double>(conf[0][0] + conf[1][1]) / static_cast<double>(clips), clips,
        conf[0][0], conf[0][1], unknown[0], conf[1][1], conf[1][0], unknown[1]);
}

// Tempo steps inside items, song cuts between them (raw activations: cut_reaction adds the
// onsets over the joined stream) and false changes on items of one tempo.
void report_reactions(const std::vector<Item>& its, const std::vector<Item>& plain_items,
                      const Config& cfg, bool text, bool verbose, nlohmann::json& out) {
  Reaction r;
  for (const auto& it : its) add_reactions(it, cfg, r, text && verbose);
  if (!r.delays.empty()) {
    std::vector<double> d = r.delays;
    std::sort(d.begin(), d.end());
    double mean = 0;
    for (double x : d) mean += x / static_cast<double>(d.size());
    out["tempo_steps"] = {{"steps", d.size()},
                          {"median_s", d[d.size() / 2]},
                          {"mean_s", mean},
                          {"max_s", d.back()},
                          {"never_followed", r.missed}};
    if (text)
      std::printf(
          "  tempo steps %zu: reaction median %.2f s  mean %.2f s  max %.2f s  (%ld never "
          "followed)\n",
          d.size(), d[d.size() / 2], mean, d.back(), r.missed);
  }
  const auto pairs = cut_pairs(plain_items);
  if (!pairs.empty()) {
    std::vector<double> d(pairs.size());
    in_parallel(pairs.size(), [&](std::size_t i) {
      d[i] = cut_reaction(*pairs[i].first, *pairs[i].second, cfg);
    });
    std::sort(d.begin(), d.end());
    double mean = 0;
    long never = 0;
    for (double x : d) {
      mean += x / static_cast<double>(d.size());
      never += x >= 20.0;
    }
    out["song_cuts"] = {{"cuts", d.size()},
                        {"median_s", d[d.size() / 2]},
                        {"mean_s", mean},
                        {"p90_s", d[d.size() * 9 / 10]},
                        {"never_followed", never}};
    if (text)
      std::printf(
          "  song cuts %zu: reaction median %.2f s  mean %.2f s  p90 %.2f s  (%ld never "
          "followed)\n",
          d.size(), d[d.size() / 2], mean, d[d.size() * 9 / 10], never);
  }
  const double per_minute =
      r.steady_minutes > 0 ? static_cast<double>(r.steady_changes) / r.steady_minutes : 0.0;
  out["false_changes"] = {{"per_minute", per_minute}, {"minutes", r.steady_minutes}};
  if (text)
    std::printf("  changes detected on items of one tempo: %.2f per minute (%.1f min)\n",
                per_minute, r.steady_minutes);
}

// Each item's truth, median estimate and accuracy (--verbose: every item; --items: the misses).
void print_items(const std::vector<Item>& its, const std::vector<Score>& per, const Config& cfg,
                 bool verbose) {
  for (std::size_t i = 0; i < its.size(); ++i) {
    if (per[i].n == 0) continue;
    if (!verbose && per[i].a1 == per[i].n) continue;
    std::vector<LogRow> log;
    eval_item(its[i], cfg, &log);
    std::vector<double> est;
    for (const auto& row : log) est.push_back(row.est);
    std::nth_element(est.begin(), est.begin() + static_cast<long>(est.size() / 2), est.end());
    std::printf("  %-28s truth %6.1f  median %6.1f  ACC1 %5.1f  ACC2 %5.1f\n",
                its[i].meta.id.c_str(), log.front().truth, est[est.size() / 2],
                100.0 * per[i].a1 / per[i].n, 100.0 * per[i].a2 / per[i].n);
  }
}

// One configuration's report over the items: its lines, or (--json) its figures.
nlohmann::json report(const std::vector<Item>& plain_items, const Config& cfg,
                      const std::string& label, const Args& args, bool text) {
  std::vector<Item> modded;
  if (cfg.has_bands())
    for (const auto& it : plain_items) modded.push_back(with_bands(it, cfg));
  const std::vector<Item>& its = cfg.has_bands() ? modded : plain_items;
  std::vector<const Item*> all_items;
  for (const auto& it : its) all_items.push_back(&it);
  std::vector<Score> per;
  const Score tot = score_items(all_items, cfg, per);
  nlohmann::json out = {{"config", label},
                        {"windows", tot.n},
                        {"acc1_pct", tot.n ? 100.0 * tot.a1 / tot.n : 0.0},
                        {"acc2_pct", tot.n ? 100.0 * tot.a2 / tot.n : 0.0}};
  if (text)
    std::printf("ACC1 %5.1f  ACC2 %5.1f  (%ld windows)  %s\n", tot.n ? 100.0 * tot.a1 / tot.n : 0.0,
                tot.n ? 100.0 * tot.a2 / tot.n : 0.0, tot.n, label.c_str());
  report_pace(tot, per, text, out);
  report_meter(its, per, text, args.meter_items, out);
  if (text && args.errors) print_errors(its, cfg);
  report_reactions(its, plain_items, cfg, text, args.verbose, out);
  if (text && (args.items || args.verbose)) print_items(its, per, cfg, args.verbose);
  std::fflush(stdout);
  return out;
}

}  // namespace

int main(int argc, char** argv) try {
  bench::Cli cli("bench_tempo_tune",
                 "Tunes TempoTracker options on cached BeatNet activations of the audio corpus.");
  int code = 0;
  const std::optional<Args> args = parse_args(cli, argc, argv, code);
  if (!args) return code;
  cli.start(2);  // items scored on two threads
  const std::vector<Item> items = load_items(*args);
  const auto configs = expand_grid(*args);
  const bool text = !cli.json;
  if (text)
    std::printf("%zu items (%s), %zu configs\n", items.size(), args->split.c_str(), configs.size());
  nlohmann::json results = nlohmann::json::array();
  for (const auto& [config, label] : configs)
    results.push_back(report(items, config, label, *args, text));
  if (cli.json)
    cli.write_json({{"split", args->split}, {"items", items.size()}, {"configs", results}});
  return 0;
} catch (const std::exception& e) {
  std::cerr << "bench_tempo_tune: " << e.what() << "\n";
  return 1;
}
