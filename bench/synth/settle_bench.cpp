// Whether the dancer settles into the music (issue 26): every item of a corpus split is
// streamed through the live analyzer once, and its descriptors are danced by the shipped
// synthesizer and by the one before the presence gate (no hysteresis, tempo jumps at any
// time), side by side. Per category of material (docs/audio-corpus.md):
//  - dancing: the share of music time spent dancing (dancing, or in a transition into a dance);
//    on items without music, the share of their time (false dancing);
//  - transitions a minute and activity changes (idle <-> dance) a minute, over music time, not
//    counting each item's first start;
//  - segment lengths: seconds between one transition's end and the next one's start while
//    dancing, median and 10th percentile;
//  - false cuts: on steady items (one tempo, one style, docs/audio-corpus.md), the analyzer's
//    Descriptor::cut flags and the dancer's "cut" transitions, a minute;
//  - style fit: the share of dance time whose segment fits the item's labelled metre, and the
//    share whose style the genre table names for a genre heard at the time.
// Variants: shipped; without the metre rule; before issue 26 (no presence gate, tempo jumps
// at any time, no metre rule).
// Next to them, as a scale, the real dances' own phrase: 8 counts of each Dance-with-Melody and
// CMU salsa clip's motion pulse (segments.hpp, folded into 80-160 BPM), median and 10th
// percentile over the clips.
//
//   bench_settle [--corpus DIR] [--split heldout|train|all] [--library FILE] [--limit N]
//                [--jobs N] [--json] [--sure P] [--start-hops N] [--start-window N] [--dwell-hops
//                N]
// The gate flags change the shipped variant's presence gate, to tune it on the train split.
// Items are independent and are summed in manifest order, so --jobs changes nothing but time.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "common/harness.hpp"
#include "dancecraft/analysis/analyzer.hpp"
#include "dancecraft/analysis_train/corpus.hpp"
#include "dancecraft/audio/audio_buffer.hpp"
#include "dancecraft/audio/decode.hpp"
#include "dancecraft/core/data_path.hpp"
#include "dancecraft/core/error.hpp"
#include "dancecraft/synth/synthesizer.hpp"

using namespace dancecraft;
namespace fs = std::filesystem;

namespace {

constexpr int kVariants = 3;
constexpr const char* kVariantNames[kVariants] = {"shipped", "no metre rule", "before issue 26"};

synth::PresenceGateOptions
    shipped_gate;  // --sure, --start-hops, --start-window (train-split tuning)

synth::SynthOptions variant_options(int v) {
  synth::SynthOptions o;
  o.seed = 1;
  o.presence = shipped_gate;
  if (v >= 1) o.lookup.min_meter_confidence = 2;  // never sure enough
  if (v == 2) {
    o.presence.enabled = false;
    o.min_segment_s = 0;
  }
  return o;
}

// One item danced by one variant.
struct Tally {
  double music_s = 0, dancing_s = 0;  // music time (or the whole item without music), danced
  int transitions = 0, changes = 0, dancer_cuts = 0, heard_cuts = 0;
  // Dance time on items with a metre label, and the part of it whose segment fits that metre
  // (triple with a waltz, duple with anything else; a free-form segment fits both) and the
  // genres heard at the time (a style the genre table names for one of them, or any style
  // when none is heard).
  double metred_s = 0, meter_fit_s = 0, segment_s = 0, genre_fit_s = 0;
  std::vector<double> segments_s;
};

struct ItemResult {
  std::string category;
  bool music = false, steady = false;
  std::array<Tally, kVariants> v;
};

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return -1;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(std::min<double>(static_cast<double>(v.size() - 1),
                                                     p * static_cast<double>(v.size() - 1) + 0.5))];
}

struct Context {
  const motion::Library& library;
  const std::vector<synth::Segment>& segments;
  std::shared_ptr<const inbetween::TransitionGenerator> transitions;
  std::shared_ptr<const analysis::AnalyzerModels> models;
};

bool dance_side(const synth::Synthesizer& s, const std::vector<synth::Segment>& segments) {
  if (s.activity() == synth::Activity::kDance) return true;
  if (s.activity() == synth::Activity::kIdle || s.transitions().empty()) return false;
  const int to = s.transitions().back().to_segment;
  return to >= 0 && static_cast<std::size_t>(to) < segments.size() &&
         !segments[static_cast<std::size_t>(to)].idle;
}

ItemResult run_item(const Context& c, const analysis::CorpusItem& item) {
  const audio::AudioBuffer b = audio::decode_file(item.path);
  const std::vector<float> mono = audio::to_mono(b);
  const std::vector<analysis::Descriptor> hops =
      analysis::analyze_samples(mono, b.sample_rate, c.models);
  const double seconds = static_cast<double>(mono.size()) / b.sample_rate;
  const int frames = static_cast<int>(seconds * 30.0);
  ItemResult r;
  // Songs are split by where they come from: MIDI renders, produced tracks, recordings.
  r.category = item.category != "song"              ? item.category
               : item.source == "openmsx"           ? "song (MIDI, openmsx)"
               : item.source.starts_with("wesnoth") ? "song (produced, wesnoth)"
                                                    : "song (recording)";
  r.music = item.is_music;
  r.steady = item.steady;
  // Music time: the labelled span, less the first 0.3 s (one hop: nothing can answer sooner).
  const double on = item.is_music ? std::max(0.0, item.onset_s) : 0.0;
  const double off = item.is_music ? std::min(seconds, item.offset_s) : seconds;
  for (int v = 0; v < kVariants; ++v) {
    Tally& t = r.v[static_cast<std::size_t>(v)];
    synth::Synthesizer dancer(c.library, c.segments, c.transitions, variant_options(v));
    std::vector<char> side(static_cast<std::size_t>(frames), 0);
    const int label = item.meter.starts_with("3/4")                                    ? 3
                      : item.meter.starts_with("4/4") || item.meter.starts_with("2/4") ? 4
                                                                                       : 0;
    (void)synth::dance_offline(dancer, hops, frames, [&](int f) {
      side[static_cast<std::size_t>(f)] = dance_side(dancer, c.segments) ? 1 : 0;
      const int seg = dancer.current_segment();
      if (dancer.activity() != synth::Activity::kDance || seg < 0 || f / 30.0 < on ||
          f / 30.0 >= off)
        return;
      const synth::Segment& s = c.segments[static_cast<std::size_t>(seg)];
      t.segment_s += 1.0 / 30.0;
      if (label != 0) {
        t.metred_s += 1.0 / 30.0;
        if (s.beats_per_bar == 0 || (s.beats_per_bar == 3) == (label == 3))
          t.meter_fit_s += 1.0 / 30.0;
      }
      // The descriptor the dancer last had: hop k ends at (k + 1) * 0.3 s.
      const auto k = static_cast<std::size_t>(
          std::clamp(static_cast<int>(f / 9) - 1, 0, static_cast<int>(hops.size()) - 1));
      bool heard = false, fits = false;
      for (std::size_t g = 0; g < analysis::kGenreNames.size() && !hops.empty(); ++g) {
        if (hops[k].genre[g] < synth::LookupOptions{}.genre_threshold) continue;
        heard = true;
        for (const synth::StyleWeight& w : synth::styles_for_genre(analysis::kGenreNames[g]))
          fits = fits || w.style == s.style;
      }
      if (!heard || fits) t.genre_fit_s += 1.0 / 30.0;
    });
    const auto in_span = [&](double time) { return time >= on && time < off; };
    for (int f = 0; f < frames; ++f) {
      const double time = f / 30.0;
      if (!in_span(time)) continue;
      t.music_s += 1.0 / 30.0;
      if (side[static_cast<std::size_t>(f)]) t.dancing_s += 1.0 / 30.0;
      if (f > 0 && side[static_cast<std::size_t>(f)] != side[static_cast<std::size_t>(f - 1)])
        ++t.changes;
    }
    // The first start of a dance is the one change every music item needs.
    const auto first = std::find(side.begin(), side.end(), 1);
    if (item.is_music && first != side.end() && in_span((first - side.begin()) / 30.0) &&
        t.changes > 0)
      --t.changes;
    const auto& ev = dancer.transitions();
    for (std::size_t i = 0; i < ev.size(); ++i) {
      const double start = static_cast<double>(ev[i].frame) / 30.0;
      if (!in_span(start)) continue;
      ++t.transitions;
      if (ev[i].reason == synth::SwitchReason::kCut) ++t.dancer_cuts;
      // The segment this transition led into, while dancing, up to the next transition.
      const bool into_dance = ev[i].to_segment >= 0 &&
                              static_cast<std::size_t>(ev[i].to_segment) < c.segments.size() &&
                              !c.segments[static_cast<std::size_t>(ev[i].to_segment)].idle;
      if (into_dance && i + 1 < ev.size()) {
        const double end = start + 1.0;  // a transition shows 30 frames
        const double next = static_cast<double>(ev[i + 1].frame) / 30.0;
        if (in_span(next)) t.segments_s.push_back(std::max(0.0, next - end));
      }
    }
    for (const analysis::Descriptor& d : hops)
      if (d.cut && in_span(d.time_s)) ++t.heard_cuts;
  }
  return r;
}

struct Row {
  std::string name;
  int items = 0;
  std::array<Tally, kVariants> v;
  std::array<double, kVariants> steady_s{};
  std::array<int, kVariants> steady_heard{}, steady_dancer{};
  void add(const ItemResult& r) {
    ++items;
    for (std::size_t k = 0; k < kVariants; ++k) {
      const Tally& t = r.v[k];
      v[k].metred_s += t.metred_s;
      v[k].meter_fit_s += t.meter_fit_s;
      v[k].genre_fit_s += t.genre_fit_s;
      v[k].segment_s += t.segment_s;
      v[k].music_s += t.music_s;
      v[k].dancing_s += t.dancing_s;
      v[k].transitions += t.transitions;
      v[k].changes += t.changes;
      v[k].segments_s.insert(v[k].segments_s.end(), t.segments_s.begin(), t.segments_s.end());
      if (r.steady)
        steady_s[k] += t.music_s, steady_heard[k] += t.heard_cuts,
            steady_dancer[k] += t.dancer_cuts;
    }
  }
  nlohmann::json json(std::size_t k) const {
    const Tally& t = v[k];
    const double minutes = t.music_s / 60.0, steady_min = steady_s[k] / 60.0;
    return {{"items", items},
            {"music_s", t.music_s},
            {"dancing", t.music_s > 0 ? t.dancing_s / t.music_s : 0},
            {"transitions_per_min", minutes > 0 ? t.transitions / minutes : 0},
            {"changes_per_min", minutes > 0 ? t.changes / minutes : 0},
            {"segment_median_s", percentile(t.segments_s, 0.5)},
            {"segment_p10_s", percentile(t.segments_s, 0.1)},
            {"steady_min", steady_min},
            {"false_cuts_heard_per_min", steady_min > 0 ? steady_heard[k] / steady_min : 0},
            {"false_cuts_danced_per_min", steady_min > 0 ? steady_dancer[k] / steady_min : 0},
            {"meter_fit", t.metred_s > 0 ? t.meter_fit_s / t.metred_s : -1},
            {"genre_fit", t.segment_s > 0 ? t.genre_fit_s / t.segment_s : -1}};
  }
};

}  // namespace

int main(int argc, char** argv) {
  bench::Cli cli("bench_settle",
                 "Whether the dancer settles: dancing share, jumps, segments, cuts");
  std::string corpus_dir = "build/cache/audio-corpus", split = "heldout",
              library_path = "build/library.dclib";
  int limit = 0, jobs = 1;
  auto& app = cli.app;
  app.add_option("--corpus", corpus_dir, "audio corpus directory");
  app.add_option("--split", split, "heldout, train or all");
  app.add_option("--library", library_path, "motion library");
  app.add_option("--limit", limit, "the first N items only");
  app.add_option("--jobs", jobs, "worker threads (changes nothing but time)");
  // The shipped presence gate's fields, to try others.
  app.add_option("--sure", shipped_gate.sure_music, "sure_music");
  app.add_option("--start-hops", shipped_gate.start_hops, "start_hops");
  app.add_option("--start-window", shipped_gate.start_window, "start_window");
  app.add_option("--dwell-hops", shipped_gate.dwell_hops, "dwell_hops");
  if (const auto rc = cli.parse(argc, argv)) return *rc;
  const bool json = cli.json;
  jobs = std::max(1, jobs);
  cli.start(static_cast<unsigned>(jobs));
  try {
    std::vector<analysis::CorpusItem> items;
    for (analysis::CorpusItem& it : analysis::load_corpus(fs::path(corpus_dir) / "manifest.json"))
      if (split == "all" || it.split == split) items.push_back(std::move(it));
    if (limit > 0 && static_cast<int>(items.size()) > limit)
      items.resize(static_cast<std::size_t>(limit));
    if (items.empty()) fail("bench_settle", "no items of split " + split + " in " + corpus_dir);
    const motion::Library library = motion::load_library(library_path);
    const std::vector<synth::Segment> segments = synth::cut_segments(library);
    const Context c{
        library, segments,
        std::make_shared<inbetween::TransitionGenerator>(inbetween::default_transition_weights()),
        analysis::load_analyzer_models(core::resolve_models_dir(std::nullopt))};

    std::vector<ItemResult> results(items.size());
    std::atomic<std::size_t> next{0}, done{0};
    std::mutex progress;
    const auto work = [&] {
      for (std::size_t i; (i = next++) < items.size();) {
        results[i] = run_item(c, items[i]);
        const std::lock_guard lock(progress);
        std::fprintf(stderr, "\r[%zu/%zu] %-50s", ++done, items.size(), items[i].id.c_str());
      }
    };
    std::vector<std::thread> pool;
    for (int j = 0; j < jobs; ++j) pool.emplace_back(work);
    for (auto& t : pool) t.join();
    std::fprintf(stderr, "\n");

    std::map<std::string, Row> by_category;
    Row music, none;
    music.name = "all music";
    none.name = "no music (false dancing)";
    for (const ItemResult& r : results) {
      Row& row = by_category[(r.music ? "" : "none: ") + r.category];
      row.name = (r.music ? "" : "none: ") + r.category;
      row.add(r);
      (r.music ? music : none).add(r);
    }

    // The real dances' phrase: 8 counts of each clip's median segment pulse, the pulse folded
    // by octaves into 80-160 BPM (a pulse may be a step, a bar or half a step).
    std::map<int, std::vector<double>> pulses;  // clip -> segment pulses
    for (const synth::Segment& s : segments) {
      const auto& info = library.clips[static_cast<std::size_t>(s.clip)].info;
      if (s.dance && s.pulse_bpm > 0 &&
          (info.source == "dance-with-melody" || info.source == "cmu-salsa"))
        pulses[s.clip].push_back(s.pulse_bpm);
    }
    std::vector<double> phrase;
    for (const auto& [clip, p] : pulses) {
      double bpm = percentile(p, 0.5);
      while (bpm < 80) bpm *= 2;
      while (bpm >= 160) bpm /= 2;
      phrase.push_back(8 * 60.0 / bpm);
    }

    nlohmann::json out;
    out["split"] = split;
    out["variants"] = nlohmann::json::array();
    std::vector<const Row*> rows{&music};
    for (const auto& [name, row] : by_category)
      if (!name.starts_with("none: ")) rows.push_back(&row);
    rows.push_back(&none);
    for (const auto& [name, row] : by_category)
      if (name.starts_with("none: ")) rows.push_back(&row);
    for (std::size_t k = 0; k < kVariants; ++k) {
      nlohmann::json v{{"name", kVariantNames[k]}, {"rows", nlohmann::json::object()}};
      for (const Row* row : rows) v["rows"][row->name] = row->json(k);
      out["variants"].push_back(v);
    }
    out["real_phrase"] = {{"clips", phrase.size()},
                          {"median_s", percentile(phrase, 0.5)},
                          {"p10_s", percentile(phrase, 0.1)}};
    if (json) {
      cli.write_json(std::move(out), 1);
      return 0;
    }
    std::printf("bench_settle, split %s, %zu items\n", split.c_str(), items.size());
    std::printf("%-28s %-17s %5s %7s %8s %7s %7s %10s %7s %7s %7s %7s %7s\n", "category", "dancer",
                "items", "music m", "dancing", "jumps/m", "flips/m", "seg median", "seg p10",
                "cuts/m", "danced", "metre", "genre");
    for (const Row* row : rows)
      for (std::size_t k = 0; k < kVariants; ++k) {
        const nlohmann::json j = row->json(k);
        std::printf(
            "%-28s %-17s %5d %7.1f %7.1f%% %7.1f %7.1f %9.2fs %6.2fs %7.2f %7.2f %6.1f%% %6.1f%%\n",
            k == 0 ? row->name.c_str() : "", kVariantNames[k], row->items,
            j["music_s"].get<double>() / 60, 100 * j["dancing"].get<double>(),
            j["transitions_per_min"].get<double>(), j["changes_per_min"].get<double>(),
            j["segment_median_s"].get<double>(), j["segment_p10_s"].get<double>(),
            j["false_cuts_heard_per_min"].get<double>(),
            j["false_cuts_danced_per_min"].get<double>(), 100 * j["meter_fit"].get<double>(),
            100 * j["genre_fit"].get<double>());
      }
    std::printf(
        "real dances' phrase (8 counts of the motion pulse at 80-160 BPM, %zu DWM and CMU salsa "
        "clips): median %.2f s, p10 %.2f s\n",
        phrase.size(), percentile(phrase, 0.5), percentile(phrase, 0.1));
    std::printf(
        "cuts/m: the analyzer's cut flags a minute on steady items; danced: the dancer's \"cut\" "
        "jumps a minute there\n"
        "metre: dance time on items with a metre label whose segment fits it; genre: dance time "
        "whose style the\n"
        "genre table names for a genre heard then (or any style when none is heard)\n");
  } catch (const std::exception& e) {
    std::cerr << "bench_settle: " << e.what() << "\n";
    return 1;
  }
}
