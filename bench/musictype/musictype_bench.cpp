// bench_musictype: music type (none / slow / fast) on the audio corpus' held-out split
// (scripts/make_audio_corpus.sh, docs/audio-corpus.md), for three methods in the same run:
//   hybrid - ours: the trained head says whether music plays, the tracked tempo says slow/fast
//   head   - the paper's: the trained softmax head on YAMNet embeddings decides all three
//   rule   - YAMNet's "Music" score for presence, slow/fast by the tracked tempo (no training)
//   beats  - no YAMNet at all: presence from BeatNet's beat strength, pace by tempo (a floor)
// Prints per-hop and per-clip accuracy, the per-hop confusion matrix, music start/stop
// detection delays (items with a music onset/offset inside them), and cost per hop.
//
//   bench_musictype [--corpus DIR] [--split heldout|train|all] [--json] [--models DIR] [--head FILE]
//                   [--only hybrid|hybrid-raw|head|rule|beats]
#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "dancecraft/analysis/analyzer.hpp"
#include "dancecraft/analysis/corpus.hpp"
#include "dancecraft/audio/decode.hpp"
#include "dancecraft/core/data_path.hpp"
#include "dancecraft/core/error.hpp"

namespace fs = std::filesystem;
using namespace dancecraft;
using analysis::MusicType;

namespace {

constexpr double kMargin = 0.5;  // hops this close to a start/stop are not scored

struct Method {
  Method(std::string n, std::shared_ptr<const analysis::AnalyzerModels> m, analysis::AnalyzerOptions o)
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
};

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return -1;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(std::min<double>(v.size() - 1, p * (v.size() - 1) + 0.5))];
}

void evaluate(Method& m, const analysis::CorpusItem& item, const std::vector<float>& mono, int rate) {
  const std::vector<analysis::Descriptor> hops = analysis::analyze_samples(mono, rate, m.models, m.options);
  std::array<long, 3> votes{};
  double started = -1, stopped = -1;
  for (const auto& d : hops) {
    m.cost_us.push_back(d.cost_us);
    if (d.time_s < 1.0) continue;  // the first second has too little audio behind it
    const auto pred = static_cast<std::size_t>(d.type);
    if (const auto music = analysis::music_at(item, d.time_s, kMargin)) {
      ++m.presence_hops;
      m.presence_ok += *music == (d.type != MusicType::kNone);
    }
    if (const auto truth = analysis::type_at(item, d.time_s, kMargin)) {
      const auto t = static_cast<std::size_t>(*truth);
      ++m.confusion[t][pred];
      ++m.hops;
      m.hops_ok += t == pred;
      auto& k = m.by_kind[item.kind];
      k[0] += t == pred;
      ++k[1];
      auto& i = m.by_item[item.id];
      i[0] += t == pred;
      ++i[1];
      if (analysis::votes_for_clip(item, *truth)) ++votes[pred];
    }
    if (item.is_music && item.onset_s > 0.5 && started < 0 && d.time_s >= item.onset_s && d.type != MusicType::kNone)
      started = d.time_s;
    if (item.is_music && item.offset_s < item.duration_s - 1.5 && stopped < 0 && d.time_s >= item.offset_s &&
        d.type == MusicType::kNone)
      stopped = d.time_s;
  }
  if (analysis::has_clip_label(item)) {
    const long total = votes[0] + votes[1] + votes[2];
    if (total > 0) {
      ++m.clips;
      const auto best = static_cast<std::size_t>(std::max_element(votes.begin(), votes.end()) - votes.begin());
      m.clips_ok += best == static_cast<std::size_t>(item.type);
      if (best != static_cast<std::size_t>(item.type)) {
        char line[256];
        std::snprintf(line, sizeof line, "%-44s %-8s truth %s  votes none/slow/fast %ld/%ld/%ld  tempo %.0f",
                      item.id.substr(0, 44).c_str(), item.kind.c_str(), std::string(to_string(item.type)).c_str(),
                      votes[0], votes[1], votes[2], item.tempo_map.empty() ? 0.0 : item.tempo_map.front().second);
        m.wrong_clips.push_back(line);
      }
    }
  }
  if (item.is_music && item.onset_s > 0.5) started >= 0 ? m.start_delay.push_back(started - item.onset_s) : void(++m.missed_starts);
  if (item.is_music && item.offset_s < item.duration_s - 1.5)
    stopped >= 0 ? m.stop_delay.push_back(stopped - item.offset_s) : void(++m.missed_stops);
}

}  // namespace

int main(int argc, char** argv) {
  try {
    std::string corpus = "build/cache/audio-corpus", split = "heldout", head;
    std::optional<std::string> models;
    bool json_out = false, misses = false;
    std::string only;  // one method, by the first word of its name
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      auto val = [&]() -> std::string {
        if (i + 1 >= argc) throw Error(a + " needs a value");
        return argv[++i];
      };
      if (a == "--corpus") corpus = val();
      else if (a == "--split") split = val();
      else if (a == "--json") json_out = true;
      else if (a == "--models") models = val();
      else if (a == "--head") head = val();
      else if (a == "--only") only = val();
      else if (a == "--misses") misses = true;
      else {
        std::cerr << "usage: bench_musictype [--corpus DIR] [--split heldout|train|all] [--json] [--models DIR] [--head FILE]"
                     " [--only hybrid|hybrid-raw|head|rule|beats] [--misses]\n";
        return 2;
      }
    }
    const auto items = analysis::load_corpus(fs::path(corpus) / "manifest.json");
    const fs::path mdir = core::resolve_models_dir(models);
    std::vector<Method> methods;
    const auto with_head = analysis::load_analyzer_models(mdir, head);
    if (!analysis::has_music_type_head(*with_head)) throw Error("no trained head (models/music_type_head.json or --head)");
    auto options = [](analysis::MusicTypeMethod m, bool yamnet) {
      analysis::AnalyzerOptions o;
      o.music_type_method = m;
      o.run_yamnet = yamnet;
      return o;
    };
    methods.emplace_back("hybrid (ours)", with_head, options(analysis::MusicTypeMethod::kHybrid, true));
    {
      // The same without the tempo-octave corrector's say in slow/fast (before 2026-12-18).
      analysis::AnalyzerOptions o = options(analysis::MusicTypeMethod::kHybrid, true);
      o.pace_from_octave = false;
      methods.emplace_back("hybrid-raw (no octave)", with_head, o);
    }
    methods.emplace_back("head (paper's)", with_head, options(analysis::MusicTypeMethod::kHead, true));
    methods.emplace_back("rule (YAMNet + tempo)", with_head, options(analysis::MusicTypeMethod::kRule, true));
    methods.emplace_back("beats only (no YAMNet)", with_head, options(analysis::MusicTypeMethod::kRule, false));
    if (!only.empty()) {
      std::erase_if(methods, [&](const Method& m) { return m.name.rfind(only + " ", 0) != 0; });
      if (methods.empty()) throw Error("--only " + only + ": no such method (hybrid, hybrid-raw, head, rule, beats)");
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
    std::printf("music type on the %s split of %s (%zu items)\n\n", split.c_str(), corpus.c_str(), n);
    std::printf("%-24s %9s %9s %9s %9s %9s %9s %9s %9s\n", "method", "hop acc", "clip acc", "presence", "start p50",
                "start max", "stop p50", "stop max", "cost p50");
    for (auto& m : methods) {
      const double hop_acc = m.hops ? 100.0 * m.hops_ok / m.hops : 0;
      const double clip_acc = m.clips ? 100.0 * m.clips_ok / m.clips : 0;
      const double pres = m.presence_hops ? 100.0 * m.presence_ok / m.presence_hops : 0;
      std::printf("%-24s %8.2f%% %8.2f%% %8.2f%% %8.2fs %8.2fs %8.2fs %8.2fs %7.0fus\n", m.name.c_str(), hop_acc,
                  clip_acc, pres, percentile(m.start_delay, 0.5), percentile(m.start_delay, 1.0),
                  percentile(m.stop_delay, 0.5), percentile(m.stop_delay, 1.0), percentile(m.cost_us, 0.5));
      nlohmann::json r;
      r["hop_accuracy"] = hop_acc;
      r["clip_accuracy"] = clip_acc;
      r["presence_accuracy"] = pres;
      r["hops"] = m.hops;
      r["clips"] = m.clips;
      r["confusion_truth_by_predicted"] = m.confusion;
      r["start_delay_s"] = {{"p50", percentile(m.start_delay, 0.5)}, {"p90", percentile(m.start_delay, 0.9)},
                            {"max", percentile(m.start_delay, 1.0)}, {"n", m.start_delay.size()}, {"missed", m.missed_starts}};
      r["stop_delay_s"] = {{"p50", percentile(m.stop_delay, 0.5)}, {"p90", percentile(m.stop_delay, 0.9)},
                           {"max", percentile(m.stop_delay, 1.0)}, {"n", m.stop_delay.size()}, {"missed", m.missed_stops}};
      r["cost_us_per_hop"] = {{"p50", percentile(m.cost_us, 0.5)}, {"p95", percentile(m.cost_us, 0.95)}};
      for (const auto& [k, v] : m.by_kind) r["hop_accuracy_by_kind"][k] = v[1] ? 100.0 * v[0] / v[1] : 0;
      for (const auto& [k, v] : m.by_item) r["hops_by_item"][k] = {v[0], v[1]};  // (right, scored)
      j["methods"][m.name] = r;
    }
    for (auto& m : methods) {
      std::printf("\n%s: per-hop confusion (rows truth, columns predicted)\n%8s %8s %8s %8s\n", m.name.c_str(), "",
                  "none", "slow", "fast");
      const char* names[3] = {"none", "slow", "fast"};
      for (int t = 0; t < 3; ++t)
        std::printf("%8s %8ld %8ld %8ld\n", names[t], m.confusion[t][0], m.confusion[t][1], m.confusion[t][2]);
      std::printf("by kind:");
      for (const auto& [k, v] : m.by_kind) std::printf("  %s %.1f%%", k.c_str(), v[1] ? 100.0 * v[0] / v[1] : 0);
      std::printf("   starts %zu (missed %ld), stops %zu (missed %ld)\n", m.start_delay.size(), m.missed_starts,
                  m.stop_delay.size(), m.missed_stops);
      if (misses)
        for (const auto& line : m.wrong_clips) std::printf("  wrong clip: %s\n", line.c_str());
    }
    if (json_out) std::cout << j.dump(1) << "\n";
  } catch (const std::exception& e) {
    std::cerr << "bench_musictype: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
