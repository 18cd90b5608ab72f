// bench_musictype: music type (none / slow / fast) on the audio corpus' held-out split
// (scripts/make_audio_corpus.sh, docs/audio-corpus.md), for three methods in the same run:
//   hybrid - ours: the trained head says whether music plays, the tracked tempo says slow/fast
//   head   - the paper's: the trained softmax head on YAMNet embeddings decides all three
//   rule   - YAMNet's "Music" score for presence, slow/fast by the tracked tempo (no training)
//   beats  - no YAMNet at all: presence from BeatNet's beat strength, pace by tempo (a floor)
// Prints per-hop and per-clip accuracy, the per-hop confusion matrix, music start/stop
// detection delays (items with a music onset/offset inside them), and cost per hop.
//
// Per category of material (percussion, solo, voice, crowd...: docs/audio-corpus.md) it prints
// clip, hop and presence accuracy and tempo ACC2 per 3 s window (within 4 % of the label at
// x1, x2, x1/2, x3 or x1/3). --levels adds, for the first method, the same run with every item
// set to each integrated loudness (EBU R128, libebur128; louder than full scale clips, as a
// line input into a limiter would; silence stays silence).
//
//   bench_musictype [--corpus DIR] [--split heldout|train|all] [--json] [--models DIR] [--head
//   FILE]
//                   [--only hybrid|hybrid-raw|head|rule|beats] [--levels -45,-35,-25,-10]
#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "common/harness.hpp"
#include "dancecraft/analysis/analyzer.hpp"
#include "dancecraft/analysis/energy.hpp"
#include "dancecraft/analysis_train/corpus.hpp"
#include "dancecraft/audio/decode.hpp"
#include "dancecraft/core/data_path.hpp"
#include "dancecraft/core/error.hpp"

namespace fs = std::filesystem;
using namespace dancecraft;
using analysis::MusicType;

namespace {

constexpr double kMargin = 0.5;  // hops this close to a start/stop are not scored

struct Method {
  Method(std::string n, std::shared_ptr<const analysis::AnalyzerModels> m,
         analysis::AnalyzerOptions o)
      : name(std::move(n)), models(std::move(m)), options(o) {}
  std::string name;
  std::shared_ptr<const analysis::AnalyzerModels> models;
  analysis::AnalyzerOptions options;
  // results
  std::array<std::array<long, 3>, 3> confusion{};  // [truth][predicted]
  long hops = 0, hops_ok = 0, presence_hops = 0, presence_ok = 0;
  long clips = 0, clips_ok = 0;
  std::vector<double> start_delay, stop_delay, cost_us;
  long missed_starts = 0, missed_stops = 0;
  std::map<std::string, std::array<long, 2>> by_kind;  // kind -> (ok, total) per hop
  std::map<std::string, std::array<long, 2>> by_item;  // item id -> (ok, total) per hop
  std::vector<std::string> wrong_clips;  // one line per clip whose vote missed (--misses)
  float level_lufs = 0;  // 0: each item as rendered; else set to this integrated loudness
  // Per category: clips (right, scored), hops (right, scored), presence hops (right, scored),
  // tempo windows (right at ACC2, scored).
  std::map<std::string, std::array<long, 8>> by_category;
  long tempo_windows = 0, tempo_ok2 = 0;
  // The metre per clip (items with a "meter" label): [truth triple?][heard triple?], by the
  // majority of the hops that read one in the music; clips that never read one apart.
  std::array<std::array<long, 2>, 2> meter{};
  long meter_unknown = 0;
};

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return -1;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(std::min<double>(v.size() - 1, p * (v.size() - 1) + 0.5))];
}

void evaluate(Method& m, const analysis::CorpusItem& item, const std::vector<float>& rendered,
              int rate) {
  const std::vector<float> mono =
      m.level_lufs == 0 ? rendered : analysis::at_loudness(rendered, rate, m.level_lufs);
  const std::vector<analysis::Descriptor> hops =
      analysis::analyze_samples(mono, rate, m.models, m.options);
  auto& cat = m.by_category[item.category];
  std::array<long, 3> votes{};
  std::array<long, 2> meter_votes{};  // duple, triple
  double started = -1, stopped = -1;
  for (const auto& d : hops) {
    m.cost_us.push_back(d.cost_us);
    if (d.time_s < 1.0) continue;  // the first second has too little audio behind it
    const auto pred = static_cast<std::size_t>(d.type);
    if (const auto music = analysis::music_at(item, d.time_s, kMargin)) {
      ++m.presence_hops;
      m.presence_ok += *music == (d.type != MusicType::kNone);
      cat[4] += *music == (d.type != MusicType::kNone);
      ++cat[5];
    }
    if (analysis::music_at(item, d.time_s, kMargin).value_or(false) && d.beats_per_bar != 0 &&
        d.meter_confidence > 0)
      ++meter_votes[d.beats_per_bar == 3 ? 1 : 0];
    if (const auto bpm = analysis::tempo_over(item, d.time_s, analysis::kWindowSeconds)) {
      const bool ok = analysis::tempo_acc2(d.tempo_bpm, *bpm);
      ++m.tempo_windows, ++cat[7];
      m.tempo_ok2 += ok, cat[6] += ok;
    }
    if (const auto truth = analysis::type_at(item, d.time_s, kMargin)) {
      const auto t = static_cast<std::size_t>(*truth);
      ++m.confusion[t][pred];
      ++m.hops;
      m.hops_ok += t == pred;
      auto& k = m.by_kind[item.kind];
      k[0] += t == pred;
      ++k[1];
      cat[2] += t == pred;
      ++cat[3];
      auto& i = m.by_item[item.id];
      i[0] += t == pred;
      ++i[1];
      if (analysis::votes_for_clip(item, *truth)) ++votes[pred];
    }
    if (item.is_music && item.onset_s > 0.5 && started < 0 && d.time_s >= item.onset_s &&
        d.type != MusicType::kNone)
      started = d.time_s;
    if (item.is_music && item.offset_s < item.duration_s - 1.5 && stopped < 0 &&
        d.time_s >= item.offset_s && d.type == MusicType::kNone)
      stopped = d.time_s;
  }
  if (item.meter.starts_with("3/4") || item.meter.starts_with("4/4") ||
      item.meter.starts_with("2/4")) {
    if (meter_votes[0] + meter_votes[1] == 0)
      ++m.meter_unknown;
    else
      ++m.meter[item.meter.starts_with("3/4") ? 1 : 0][meter_votes[1] > meter_votes[0] ? 1 : 0];
  }
  if (analysis::has_clip_label(item)) {
    const long total = votes[0] + votes[1] + votes[2];
    if (total > 0) {
      ++m.clips;
      const auto best =
          static_cast<std::size_t>(std::max_element(votes.begin(), votes.end()) - votes.begin());
      m.clips_ok += best == static_cast<std::size_t>(item.type);
      cat[0] += best == static_cast<std::size_t>(item.type);
      ++cat[1];
      if (best != static_cast<std::size_t>(item.type)) {
        char line[256];
        std::snprintf(line, sizeof line,
                      "%-44s %-8s truth %s  votes none/slow/fast %ld/%ld/%ld  tempo %.0f",
                      item.id.substr(0, 44).c_str(), item.kind.c_str(),
                      std::string(to_string(item.type)).c_str(), votes[0], votes[1], votes[2],
                      item.tempo_map.empty() ? 0.0 : item.tempo_map.front().second);
        m.wrong_clips.push_back(line);
      }
    }
  }
  if (item.is_music && item.onset_s > 0.5)
    started >= 0 ? m.start_delay.push_back(started - item.onset_s) : void(++m.missed_starts);
  if (item.is_music && item.offset_s < item.duration_s - 1.5)
    stopped >= 0 ? m.stop_delay.push_back(stopped - item.offset_s) : void(++m.missed_stops);
}

}  // namespace

int main(int argc, char** argv) {
  bench::Cli cli("bench_musictype",
                 "Music type (none / slow / fast) on the corpus: head, rule, beats");
  std::string corpus = "build/cache/audio-corpus", split = "heldout", head;
  std::optional<std::string> models;
  bool misses = false;
  std::string only;  // one method, by the first word of its name
  std::string levels_list;
  cli.app.add_option("--corpus", corpus, "audio corpus directory");
  cli.app.add_option("--split", split, "heldout, train or all");
  cli.app.add_option("--models", models, "models directory");
  cli.app.add_option("--head", head, "trained music-type head (JSON)");
  cli.app.add_option("--only", only, "one method: hybrid, hybrid-raw, head, rule or beats");
  cli.app.add_flag("--misses", misses, "list the clips whose vote missed");
  cli.app.add_option("--levels", levels_list,
                     "L,L,...: the first method again with every item at these LUFS levels");
  if (const auto rc = cli.parse(argc, argv)) return *rc;
  const bool json_out = cli.json;
  try {
    std::vector<float> levels;
    if (!levels_list.empty()) {
      const std::string& v = levels_list;
      for (std::size_t at = 0; at <= v.size();) {
        const std::size_t comma = std::min(v.find(',', at), v.size());
        const float l = std::stof(v.substr(at, comma - at));
        if (!(l < 0 && l > -70))
          throw Error("--levels: " + v.substr(at, comma - at) + " is not a level in LUFS (-70..0)");
        levels.push_back(l);
        at = comma + 1;
      }
    }
    cli.start(1);
    const auto items = analysis::load_corpus(fs::path(corpus) / "manifest.json");
    const fs::path mdir = core::resolve_models_dir(models);
    std::vector<Method> methods;
    const auto with_head = analysis::load_analyzer_models(mdir, head);
    if (!analysis::has_music_type_head(*with_head))
      throw Error("no trained head (models/music_type_head.json or --head)");
    auto options = [](analysis::MusicTypeMethod m, bool yamnet) {
      analysis::AnalyzerOptions o;
      o.music_type_method = m;
      o.run_yamnet = yamnet;
      return o;
    };
    methods.emplace_back("hybrid (ours)", with_head,
                         options(analysis::MusicTypeMethod::kHybrid, true));
    {
      // The same without the tempo-octave corrector's say in slow/fast (before 2026-12-18).
      analysis::AnalyzerOptions o = options(analysis::MusicTypeMethod::kHybrid, true);
      o.pace_from_octave = false;
      methods.emplace_back("hybrid-raw (no octave)", with_head, o);
    }
    methods.emplace_back("head (paper's)", with_head,
                         options(analysis::MusicTypeMethod::kHead, true));
    methods.emplace_back("rule (YAMNet + tempo)", with_head,
                         options(analysis::MusicTypeMethod::kRule, true));
    methods.emplace_back("beats only (no YAMNet)", with_head,
                         options(analysis::MusicTypeMethod::kRule, false));
    if (!only.empty()) {
      std::erase_if(methods, [&](const Method& m) { return m.name.rfind(only + " ", 0) != 0; });
      if (methods.empty())
        throw Error("--only " + only + ": no such method (hybrid, hybrid-raw, head, rule, beats)");
    }
    {
      const Method first = methods.front();
      for (float l : levels) {
        Method m(first.name.substr(0, first.name.find(' ')) + " @ " +
                     std::to_string(static_cast<int>(l)) + " LUFS",
                 first.models, first.options);
        m.level_lufs = l;
        methods.push_back(std::move(m));
      }
    }

    std::size_t n = 0, total = 0;
    for (const auto& it : items) total += split == "all" || it.split == split;
    for (const auto& it : items) {
      if (split != "all" && it.split != split) continue;
      ++n;
      std::fprintf(stderr, "\r[%zu/%zu] %-50s", n, total, it.id.substr(0, 50).c_str());
      audio::AudioBuffer b;
      try {
        b = audio::decode_file(it.path);
      } catch (const Error& e) {
        std::fprintf(stderr, "\nskipping: %s\n", e.what());
        continue;
      }
      const auto mono = audio::to_mono(b);
      for (auto& m : methods) evaluate(m, it, mono, b.sample_rate);
    }
    std::fprintf(stderr, "\n");

    nlohmann::json j;
    j["corpus"] = corpus;
    j["split"] = split;
    j["items"] = n;
    std::printf("music type on the %s split of %s (%zu items)\n\n", split.c_str(), corpus.c_str(),
                n);
    std::printf("%-24s %9s %9s %9s %9s %9s %9s %9s %9s %9s\n", "method", "hop acc", "clip acc",
                "presence", "ACC2", "start p50", "start max", "stop p50", "stop max", "cost p50");
    for (auto& m : methods) {
      const double hop_acc = m.hops ? 100.0 * m.hops_ok / m.hops : 0;
      const double clip_acc = m.clips ? 100.0 * m.clips_ok / m.clips : 0;
      const double pres = m.presence_hops ? 100.0 * m.presence_ok / m.presence_hops : 0;
      const double tempo2 = m.tempo_windows ? 100.0 * m.tempo_ok2 / m.tempo_windows : 0;
      std::printf("%-24s %8.2f%% %8.2f%% %8.2f%% %8.2f%% %8.2fs %8.2fs %8.2fs %8.2fs %7.0fus\n",
                  m.name.c_str(), hop_acc, clip_acc, pres, tempo2, percentile(m.start_delay, 0.5),
                  percentile(m.start_delay, 1.0), percentile(m.stop_delay, 0.5),
                  percentile(m.stop_delay, 1.0), percentile(m.cost_us, 0.5));
      nlohmann::json r;
      r["hop_accuracy"] = hop_acc;
      r["clip_accuracy"] = clip_acc;
      r["presence_accuracy"] = pres;
      r["tempo_acc2_per_window"] = tempo2;
      r["level_lufs"] = m.level_lufs;
      const long metered = m.meter[0][0] + m.meter[0][1] + m.meter[1][0] + m.meter[1][1];
      r["meter"] = {{"clips", metered + m.meter_unknown},
                    {"accuracy", metered + m.meter_unknown
                                     ? 100.0 * static_cast<double>(m.meter[0][0] + m.meter[1][1]) /
                                           static_cast<double>(metered + m.meter_unknown)
                                     : -1.0},
                    {"truth_by_heard", m.meter},  // [duple, triple][duple, triple]
                    {"unknown", m.meter_unknown}};
      for (const auto& [k, v] : m.by_category) {
        const auto pc = [](long a, long b) {
          return b ? 100.0 * static_cast<double>(a) / static_cast<double>(b) : -1.0;
        };
        r["by_category"][k] = {{"clips", v[1]},
                               {"clip_accuracy", pc(v[0], v[1])},
                               {"hop_accuracy", pc(v[2], v[3])},
                               {"presence", pc(v[4], v[5])},
                               {"tempo_acc2", pc(v[6], v[7])}};
      }
      r["hops"] = m.hops;
      r["clips"] = m.clips;
      r["confusion_truth_by_predicted"] = m.confusion;
      r["start_delay_s"] = {{"p50", percentile(m.start_delay, 0.5)},
                            {"p90", percentile(m.start_delay, 0.9)},
                            {"max", percentile(m.start_delay, 1.0)},
                            {"n", m.start_delay.size()},
                            {"missed", m.missed_starts}};
      r["stop_delay_s"] = {{"p50", percentile(m.stop_delay, 0.5)},
                           {"p90", percentile(m.stop_delay, 0.9)},
                           {"max", percentile(m.stop_delay, 1.0)},
                           {"n", m.stop_delay.size()},
                           {"missed", m.missed_stops}};
      r["cost_us_per_hop"] = {{"p50", percentile(m.cost_us, 0.5)},
                              {"p95", percentile(m.cost_us, 0.95)}};
      for (const auto& [k, v] : m.by_kind)
        r["hop_accuracy_by_kind"][k] = v[1] ? 100.0 * v[0] / v[1] : 0;
      for (const auto& [k, v] : m.by_item) r["hops_by_item"][k] = {v[0], v[1]};  // (right, scored)
      j["methods"][m.name] = r;
    }
    for (auto& m : methods) {
      std::printf("\n%s: per-hop confusion (rows truth, columns predicted)\n%8s %8s %8s %8s\n",
                  m.name.c_str(), "", "none", "slow", "fast");
      const char* names[3] = {"none", "slow", "fast"};
      for (int t = 0; t < 3; ++t)
        std::printf("%8s %8ld %8ld %8ld\n", names[t], m.confusion[t][0], m.confusion[t][1],
                    m.confusion[t][2]);
      std::printf("by kind:");
      for (const auto& [k, v] : m.by_kind)
        std::printf("  %s %.1f%%", k.c_str(), v[1] ? 100.0 * v[0] / v[1] : 0);
      std::printf("   starts %zu (missed %ld), stops %zu (missed %ld)\n", m.start_delay.size(),
                  m.missed_starts, m.stop_delay.size(), m.missed_stops);
      std::printf(
          "  metre per clip (triple vs duple): duple read duple %ld, triple %ld; triple read "
          "triple %ld, duple %ld; "
          "never read %ld\n",
          m.meter[0][0], m.meter[0][1], m.meter[1][1], m.meter[1][0], m.meter_unknown);
      std::printf("  %-26s %6s %9s %9s %9s %9s\n", "category", "clips", "clip acc", "hop acc",
                  "presence", "ACC2");
      const auto pc = [](long a, long b) {
        return b ? 100.0 * static_cast<double>(a) / static_cast<double>(b) : -1.0;
      };
      for (const auto& [k, v] : m.by_category)
        std::printf("  %-26s %6ld %8.1f%% %8.1f%% %8.1f%% %8.1f%%\n", k.c_str(), v[1],
                    pc(v[0], v[1]), pc(v[2], v[3]), pc(v[4], v[5]), pc(v[6], v[7]));
      if (misses)
        for (const auto& line : m.wrong_clips) std::printf("  wrong clip: %s\n", line.c_str());
    }
    if (json_out) cli.write_json(std::move(j), 1);
  } catch (const std::exception& e) {
    std::cerr << "bench_musictype: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
