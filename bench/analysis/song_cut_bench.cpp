// bench_song_cut [--corpus DIR] [--split train|heldout] [--json] [--dump FILE]
//
// How soon the analyzer notices that one song was cut into another, and how often it cries
// "cut" inside one song. Pairs of the corpus' music items (the first 20 s of one, then 15 s of
// another from its 5 s on) and every pair of the shared charted songs (20 s each, from their
// 20 s mark) are analysed as one stream; each item alone gives the false alarms. For each
// change score of the Descriptor and each threshold: the share of cuts detected within 1 s
// and 2 s (the first hop at or after the cut where the score rises through the threshold), the
// median delay, and the rises per minute inside single items (after the first 6 s, where the
// scores have their history), over all of them and over the steady ones (CorpusItem::steady:
// one tempo, one style, one level, so every cut there is false). The last row is
// Descriptor::cut itself. --dump writes each stream's hop times, flags and
// Analyzer::cut_terms() as JSON, for tuning the evidence offline. Two worker threads; each
// stream has its own analyzer, so the figures do not depend on the order they finish in.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "common/harness.hpp"
#include "dancecraft/analysis/analyzer.hpp"
#include "dancecraft/analysis_train/corpus.hpp"
#include "dancecraft/audio/decode.hpp"
#include "dancecraft/core/data_path.hpp"
#include "dancecraft/core/error.hpp"
#include "synth/charted_songs.hpp"

namespace fs = std::filesystem;
using namespace dancecraft;

namespace {

constexpr int kScores = 3;
const char* const kScoreNames[kScores] = {"novelty (2 patches vs 10)", "cut score (two views)",
                                          "cut evidence, 2 hops (Descriptor::cut)"};
constexpr float kUndefined = std::numeric_limits<float>::quiet_NaN();

struct Run {
  std::vector<double> t;
  std::vector<std::array<float, kScores>> s;
  double cut = -1;              // stream time of the cut; -1 for a single item
  std::vector<double> flagged;  // hops with Descriptor::cut set
  // The rule Descriptor::cut followed until 2026-12-25: cut_score rising through 1 while the
  // music type is not none, at most once a second (its near-silence guard is not replayed; on
  // the training split it changed nothing).
  std::vector<double> flagged_before;
  std::vector<std::vector<float>> terms;  // Analyzer::cut_terms() per hop (--dump)
};

Run analyze(const std::vector<float>& mono, double rate,
            const std::shared_ptr<const analysis::AnalyzerModels>& m, double cut) {
  Run r;
  r.cut = cut;
  analysis::Analyzer analyzer(m, rate);
  std::vector<analysis::Descriptor> hops;
  const auto block = static_cast<std::size_t>(rate / 50);  // 20 ms, as analyze_samples
  for (std::size_t i = 0; i < mono.size(); i += block) {
    const std::size_t before = hops.size();
    analyzer.push(std::span<const float>(mono).subspan(i, std::min(block, mono.size() - i)), hops);
    if (hops.size() > before) {
      const auto f = analyzer.cut_terms();
      r.terms.emplace_back(f.begin(), f.end());
    }
  }
  for (std::size_t i = 0; i < hops.size(); ++i) {
    const analysis::Descriptor& d = hops[i];
    r.t.push_back(d.time_s);
    // The evidence as Descriptor::cut reads it with the default options: the lower of this
    // hop's and the last one's (undefined while cut_score is).
    const auto evidence = [&](std::size_t h) {
      return hops[h].cut_score >= 0 ? r.terms[h][0] : kUndefined;
    };
    const float held = i > 0 ? std::min(evidence(i), evidence(i - 1)) : kUndefined;
    r.s.push_back(
        {d.novelty >= 0 ? d.novelty : kUndefined, d.cut_score >= 0 ? d.cut_score : kUndefined,
         std::isnan(evidence(i)) || (i > 0 && std::isnan(evidence(i - 1))) ? kUndefined : held});
    if (d.cut) r.flagged.push_back(d.time_s);
    if (i > 0 && d.cut_score >= 1.f && hops[i - 1].cut_score >= 0 && hops[i - 1].cut_score < 1.f &&
        d.type != analysis::MusicType::kNone &&
        (r.flagged_before.empty() || d.time_s - r.flagged_before.back() >= 1.0))
      r.flagged_before.push_back(d.time_s);
  }
  return r;
}

// The first rise through `th` at or after `from` (a hop at or above it after one below), or -1.
double first_rise(const Run& r, int k, float th, double from, double until) {
  for (std::size_t i = 1; i < r.t.size(); ++i) {
    if (r.t[i] < from || r.t[i] > until) continue;
    const float a = r.s[i - 1][static_cast<std::size_t>(k)],
                b = r.s[i][static_cast<std::size_t>(k)];
    if (!std::isnan(a) && a < th && b >= th) return r.t[i];
  }
  return -1;
}

std::vector<float> slice(const std::vector<float>& v, double rate, double from_s, double len_s) {
  const auto a = std::min(v.size(), static_cast<std::size_t>(from_s * rate));
  const auto b = std::min(v.size(), a + static_cast<std::size_t>(len_s * rate));
  return {v.begin() + static_cast<long>(a), v.begin() + static_cast<long>(b)};
}

}  // namespace

int main(int argc, char** argv) try {
  bench::Cli cli("bench_song_cut", "How soon the change scores notice a song cut, and false rises");
  std::string corpus = "build/cache/audio-corpus", split = "train", dump;
  cli.app.add_option("--corpus", corpus, "audio corpus directory");
  cli.app.add_option("--split", split, "train or heldout");
  cli.app.add_option("--dump", dump, "write each stream's hop times, flags and terms here");
  if (const auto rc = cli.parse(argc, argv)) return *rc;
  const bool json_out = cli.json;
  cli.start(2);  // two worker threads
  const auto models = analysis::load_analyzer_models(core::resolve_models_dir(std::nullopt));
  struct Clip {
    std::vector<float> mono;
    double rate;
    std::string id, category;
    bool steady;
  };
  std::vector<Clip> clips;
  for (const auto& it : analysis::load_corpus(fs::path(corpus) / "manifest.json")) {
    if (it.split != split || it.kind != "music" || it.duration_s < 25) continue;
    const audio::AudioBuffer b = audio::decode_file(it.path);
    clips.push_back(
        {audio::to_mono(b), static_cast<double>(b.sample_rate), it.id, it.category, it.steady});
  }
  if (clips.size() < 2) fail("bench_song_cut", "fewer than two music items of 25 s in " + corpus);
  // The tasks: every item alone, then each item cut into another (a fixed stride through the
  // list, so style families mix), then the shared charted songs cut into each other.
  // An item alone reads its clip's audio in place; a cut owns its joined copy.
  struct Task {
    std::vector<float> joined;
    const Clip* alone;
    double rate, cut;
    const std::vector<float>& mono() const { return alone ? alone->mono : joined; }
  };
  std::vector<Task> tasks;
  for (const auto& c : clips) tasks.push_back({{}, &c, c.rate, -1});
  for (std::size_t i = 0; i < clips.size(); ++i) {
    const Clip& a = clips[i];
    const Clip& b = clips[(i * 7 + 3) % clips.size()];
    if (&a == &b || a.rate != b.rate) continue;
    std::vector<float> m = slice(a.mono, a.rate, 0, 20);
    const double cut = static_cast<double>(m.size()) / a.rate;
    const auto second = slice(b.mono, b.rate, 5, 15);
    m.insert(m.end(), second.begin(), second.end());
    tasks.push_back({std::move(m), nullptr, a.rate, cut});
  }
  const fs::path data = core::resolve_data_dir(std::nullopt);
  std::vector<bench::Charted> songs;
  for (const bench::Charted& s : bench::charted_songs(data / "audio-examples/tempo.csv"))
    if (s.duration >= 45) songs.push_back(s);
  constexpr double kRate = 44100;
  std::vector<std::vector<float>> song_audio;
  for (const auto& s : songs) {
    const audio::AudioBuffer b = audio::decode_file(data / "audio-examples" / s.file);
    if (b.sample_rate != kRate) fail(s.file, "expected 44.1 kHz");
    song_audio.push_back(slice(audio::to_mono(b), kRate, 20, 20));
  }
  const std::size_t corpus_tasks = tasks.size();
  for (std::size_t i = 0; i < songs.size(); ++i)
    for (std::size_t j = 0; j < songs.size(); ++j) {
      if (i == j) continue;
      std::vector<float> m = song_audio[i];
      const double cut = static_cast<double>(m.size()) / kRate;
      m.insert(m.end(), song_audio[j].begin(), song_audio[j].end());
      tasks.push_back({std::move(m), nullptr, kRate, cut});
    }

  std::vector<Run> runs(tasks.size());
  std::atomic<std::size_t> next{0}, done{0};
  std::mutex io;
  std::vector<std::thread> pool;
  for (int w = 0; w < 2; ++w)
    pool.emplace_back([&] {
      for (std::size_t k; (k = next++) < tasks.size();) {
        runs[k] = analyze(tasks[k].mono(), tasks[k].rate, models, tasks[k].cut);
        const std::lock_guard<std::mutex> lock(io);
        std::fprintf(stderr, "\r[%zu/%zu]", ++done, tasks.size());
      }
    });
  for (auto& th : pool) th.join();
  std::fprintf(stderr, "\n");

  nlohmann::json out = nlohmann::json::array();
  std::printf(
      "song cuts on the %s split: %zu items alone, %zu corpus cuts, %zu charted-song cuts\n\n",
      split.c_str(), clips.size(), corpus_tasks - clips.size(), tasks.size() - corpus_tasks);
  std::printf("%-36s %6s | %9s %9s %9s | %9s %9s | %10s %10s %10s\n", "score", "thresh",
              "corpus<1s", "corpus<2s", "median", "songs<1s", "songs<2s", "false/min", "steady/min",
              "after/min");
  // The novelty's 0.35 is the tempo tracker's boundary; the cut score's 1.0 was Descriptor::cut
  // until 2026-12-25; the evidence's 1.0 is AnalyzerOptions::cut_threshold.
  const std::vector<std::vector<float>> thresholds = {{0.25f, 0.3f, 0.35f, 0.4f, 0.45f},
                                                      {0.8f, 0.9f, 1.0f, 1.1f, 1.2f, 1.4f},
                                                      {0.0f, 0.5f, 1.0f, 1.5f, 2.0f, 2.5f, 3.0f}};
  for (int k = 0; k < kScores; ++k)
    for (float th : thresholds[static_cast<std::size_t>(k)]) {
      long false_rises = 0, steady_rises = 0;
      double minutes = 0, steady_minutes = 0;
      std::vector<double> delays;
      int c1 = 0, c2 = 0, cn = 0, s1 = 0, s2 = 0, sn = 0;
      for (std::size_t r = 0; r < runs.size(); ++r) {
        const Run& run = runs[r];
        if (run.cut < 0) {
          double last =
              -1e9;  // rises within 3 s of the last one counted are one (the dancer's view)
          for (std::size_t i = 1; i < run.t.size(); ++i) {
            if (run.t[i] < 6) continue;
            const float a = run.s[i - 1][static_cast<std::size_t>(k)],
                        b = run.s[i][static_cast<std::size_t>(k)];
            if (!std::isnan(a) && a < th && b >= th && run.t[i] - last >= 3.0) {
              ++false_rises;
              steady_rises += tasks[r].alone->steady;
              last = run.t[i];
            }
          }
          const double m = run.t.empty() ? 0 : std::max(0.0, run.t.back() - 6) / 60;
          minutes += m;
          if (tasks[r].alone->steady) steady_minutes += m;
          continue;
        }
        const double at = first_rise(run, k, th, run.cut, run.cut + 3);
        const double d = at < 0 ? 99 : at - run.cut;
        if (r < corpus_tasks) {
          ++cn;
          c1 += d <= 1.0;
          c2 += d <= 2.0;
          delays.push_back(d);
        } else {
          ++sn;
          s1 += d <= 1.0;
          s2 += d <= 2.0;
        }
      }
      std::sort(delays.begin(), delays.end());
      const double median = delays.empty() ? -1 : delays[delays.size() / 2];
      const auto pc = [](int a, int n) { return n > 0 ? 100.0 * a / n : 0.0; };
      const double fpm = minutes > 0 ? static_cast<double>(false_rises) / minutes : 0;
      const double spm =
          steady_minutes > 0 ? static_cast<double>(steady_rises) / steady_minutes : 0;
      std::printf("%-36s %6.2f | %8.1f%% %8.1f%% %8.2fs | %8.1f%% %8.1f%% | %10.2f %10.2f\n",
                  kScoreNames[k], th, pc(c1, cn), pc(c2, cn), median, pc(s1, sn), pc(s2, sn), fpm,
                  spm);
      out.push_back({{"score", kScoreNames[k]},
                     {"threshold", th},
                     {"corpus_within_1s", pc(c1, cn)},
                     {"corpus_within_2s", pc(c2, cn)},
                     {"corpus_median_s", median},
                     {"songs_within_1s", pc(s1, sn)},
                     {"songs_within_2s", pc(s2, sn)},
                     {"false_per_minute", fpm},
                     {"steady_false_per_minute", spm}});
    }
  for (const bool before : {true, false}) {
    // Descriptor::cut itself, as the dancer sees it (and the rule it followed before). Every flag
    // inside an item after its first 6 s counts (no 3 s merge); "steady" counts those on steady
    // items only (CorpusItem::steady: one tempo, one style, one level), where every cut is a false
    // one.
    long flagged = 0, steady_flagged = 0, after_flagged = 0;
    double minutes = 0, steady_minutes = 0, after_minutes = 0;
    std::vector<double> delays;
    int c1 = 0, c2 = 0, cn = 0, s1 = 0, s2 = 0, sn = 0;
    for (std::size_t r = 0; r < runs.size(); ++r) {
      const Run& run = runs[r];
      if (run.cut < 0) {
        long n = 0;
        for (double t : before ? run.flagged_before : run.flagged) n += t >= 6;
        const double m = run.t.empty() ? 0 : std::max(0.0, run.t.back() - 6) / 60;
        flagged += n;
        minutes += m;
        if (tasks[r].alone->steady) {
          steady_flagged += n;
          steady_minutes += m;
        }
        continue;
      }
      double d = 99;
      for (double t : before ? run.flagged_before : run.flagged)
        if (t >= run.cut && t <= run.cut + 3) {
          d = t - run.cut;
          break;
        }
      // The new song's own false cuts: flags more than 3 s after the cut.
      for (double t : before ? run.flagged_before : run.flagged) after_flagged += t > run.cut + 3;
      if (!run.t.empty()) after_minutes += std::max(0.0, run.t.back() - run.cut - 3) / 60;
      const bool corpus_cut = r < corpus_tasks;
      (corpus_cut ? cn : sn) += 1;
      (corpus_cut ? c1 : s1) += d <= 1.0;
      (corpus_cut ? c2 : s2) += d <= 2.0;
      if (corpus_cut) delays.push_back(d);
    }
    std::sort(delays.begin(), delays.end());
    const double median = delays.empty() ? -1 : delays[delays.size() / 2];
    const double fpm = minutes > 0 ? static_cast<double>(flagged) / minutes : 0;
    const double spm =
        steady_minutes > 0 ? static_cast<double>(steady_flagged) / steady_minutes : 0;
    const auto pc = [](int a, int n) { return n > 0 ? 100.0 * a / n : 0.0; };
    // The new song's own false cuts (more than 3 s after the cut) a minute, last column.
    const double apm = after_minutes > 0 ? static_cast<double>(after_flagged) / after_minutes : 0;
    std::printf("%-36s %6s | %8.1f%% %8.1f%% %8.2fs | %8.1f%% %8.1f%% | %10.2f %10.2f %10.2f\n",
                before ? "Descriptor::cut before 2026-12-25" : "Descriptor::cut", "", pc(c1, cn),
                pc(c2, cn), median, pc(s1, sn), pc(s2, sn), fpm, spm, apm);
    if (!before)
      std::printf(
          "\n%.1f min inside items after their first 6 s, %.1f min of them steady; %.1f min of the "
          "new songs more than 3 s after their cuts (after/min)\n",
          minutes, steady_minutes, after_minutes);
    out.push_back({{"score", before ? "Descriptor::cut before 2026-12-25" : "Descriptor::cut"},
                   {"corpus_within_1s", pc(c1, cn)},
                   {"corpus_within_2s", pc(c2, cn)},
                   {"corpus_median_s", median},
                   {"songs_within_1s", pc(s1, sn)},
                   {"songs_within_2s", pc(s2, sn)},
                   {"false_per_minute", fpm},
                   {"steady_false_per_minute", spm},
                   {"after_cut_false_per_minute", apm}});
  }
  if (json_out) cli.write_json(std::move(out), 1);
  if (!dump.empty()) {
    nlohmann::json d = nlohmann::json::array();
    for (std::size_t r = 0; r < runs.size(); ++r) {
      const Task& tk = tasks[r];
      d.push_back({{"cut", runs[r].cut},
                   {"id", tk.alone ? tk.alone->id : ""},
                   {"category",
                    tk.alone ? tk.alone->category : (r < corpus_tasks ? "corpus-cut" : "song-cut")},
                   {"steady", tk.alone ? tk.alone->steady : false},
                   {"t", runs[r].t},
                   {"flagged", runs[r].flagged},
                   {"terms", runs[r].terms}});
    }
    std::ofstream(dump) << d.dump();
  }
  return 0;
} catch (const std::exception& e) {
  std::cerr << "bench_song_cut: " << e.what() << "\n";
  return 1;
}
