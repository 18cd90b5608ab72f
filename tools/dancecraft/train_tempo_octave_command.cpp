// dancecraft train-tempo-octave --corpus DIR [--out models/tempo_octave.json]
// Trains the tempo-octave corrector (tempo_octave.hpp) on the training split of the corpus:
// runs the Analyzer hop by hop, labels each hop with the multiplier that puts the tracker's
// tempo within 4 % of the truth over the last 3 s, and fits a softmax regression. The
// held-out split is never read here.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <optional>
#include <string>

#include "commands.hpp"
#include "corpus_walk.hpp"
#include "dancecraft/analysis/analyzer.hpp"
#include "dancecraft/analysis/tempo_octave.hpp"
#include "dancecraft/analysis_train/corpus.hpp"
#include "dancecraft/analysis_train/training.hpp"
#include "dancecraft/core/data_path.hpp"
#include "dancecraft/core/error.hpp"

namespace dancecraft::cli {
namespace {

struct ItemHops {
  std::vector<float> features;  // hops x kOctaveFeatures
  std::vector<float> bpm;       // the tracker's tempo per hop
  std::vector<float> truth;     // the truth over the last 3 s, 0 = none
};

constexpr std::size_t kF = static_cast<std::size_t>(analysis::kOctaveFeatures);

ItemHops collect(const analysis::CorpusItem& it,
                 const std::shared_ptr<const analysis::AnalyzerModels>& m, float level_lufs = 0) {
  ItemHops r;
  walk_item(
      it, m, 0.02,
      [&](const analysis::Analyzer& a, const analysis::Descriptor& d) {
        const double t = d.time_s;
        const auto f = a.tempo_octave_features();
        r.features.insert(r.features.end(), f.begin(), f.end());
        r.bpm.push_back(a.tracker_bpm());
        const auto truth = analysis::tempo_over(it, t, 3.0);
        r.truth.push_back(truth && t >= 1.0 ? static_cast<float>(*truth) : 0.f);
      },
      level_lufs);
  return r;
}

constexpr auto near = analysis::tempo_acc1;
constexpr auto near2 = analysis::tempo_acc2;

struct Score {
  std::size_t n = 0, raw1 = 0, raw2 = 0, cor1 = 0, cor2 = 0;
  // The corrector's 3:2 classes alone applied (its octave choices ignored), as the reported
  // tempo could take them without the octave flips' per-window cost.
  std::size_t tri1 = 0, tri2 = 0;
  // Slow (< 100 BPM) or fast, per hop and by each item's majority, from the tracker's tempo
  // and from the corrected one (the music type's pace).
  std::size_t raw_pace = 0, cor_pace = 0, items = 0, raw_items = 0, cor_items = 0;
};

// Replays the items through the corrector with the analyzer's smoothing.
Score evaluate(const std::vector<ItemHops>& items, const std::vector<std::size_t>& which,
               const analysis::TempoOctaveCorrector& c) {
  Score s;
  std::vector<float> p(static_cast<std::size_t>(analysis::kOctaveClasses));
  for (std::size_t k : which) {
    const ItemHops& h = items[k];
    analysis::TempoOctaveSmoother sm;
    long raw_votes = 0, cor_votes = 0, votes = 0;  // right minus wrong pace
    for (std::size_t i = 0; i < h.bpm.size(); ++i) {
      float bpm = h.bpm[i], tri = h.bpm[i];
      if (bpm <= 0) {
        sm.reset();
      } else {
        c.model.predict(std::span<const float>(h.features).subspan(i * kF, kF), p);
        const float m = sm.update(p, c.smoothing);
        bpm *= m;
        if (m == 1.5f || m == 2.f / 3) tri *= m;
      }
      if (h.truth[i] <= 0) continue;
      ++s.n;
      s.raw1 += near(h.bpm[i], h.truth[i]);
      s.raw2 += near2(h.bpm[i], h.truth[i]);
      s.cor1 += near(bpm, h.truth[i]);
      s.cor2 += near2(bpm, h.truth[i]);
      s.tri1 += near(tri, h.truth[i]);
      s.tri2 += near2(tri, h.truth[i]);
      const bool fast = h.truth[i] >= 100;
      const bool raw_ok = h.bpm[i] > 0 && (h.bpm[i] >= 100) == fast,
                 cor_ok = bpm > 0 && (bpm >= 100) == fast;
      s.raw_pace += raw_ok;
      s.cor_pace += cor_ok;
      raw_votes += raw_ok ? 1 : -1;
      cor_votes += cor_ok ? 1 : -1;
      ++votes;
    }
    if (votes > 0) {
      ++s.items;
      s.raw_items += raw_votes > 0;
      s.cor_items += cor_votes > 0;
    }
  }
  return s;
}

analysis::TempoOctaveCorrector fit(const std::vector<ItemHops>& items,
                                   const std::vector<std::size_t>& which, int stride,
                                   const analysis::SoftmaxTrainOptions& o, std::size_t* rows_out) {
  std::vector<float> x;
  std::vector<int> y;
  for (std::size_t k : which) {
    const ItemHops& h = items[k];
    for (std::size_t i = 0; i < h.bpm.size(); i += static_cast<std::size_t>(stride)) {
      const int l = analysis::octave_label(h.bpm[i], h.truth[i]);
      if (l < 0) continue;
      x.insert(x.end(), h.features.begin() + static_cast<std::ptrdiff_t>(i * kF),
               h.features.begin() + static_cast<std::ptrdiff_t>((i + 1) * kF));
      y.push_back(l);
    }
  }
  if (y.empty()) fail("train-tempo-octave", "no labelled hops");
  if (rows_out) *rows_out = y.size();
  analysis::TempoOctaveCorrector c;
  c.model = analysis::train_softmax_regression(
      x, y, kF, static_cast<std::size_t>(analysis::kOctaveClasses), o);
  return c;
}

void print(const char* what, const Score& s) {
  const auto pc = [&](std::size_t v) {
    return 100.0 * static_cast<double>(v) / static_cast<double>(std::max<std::size_t>(1, s.n));
  };
  std::printf(
      "%s: %zu hops; tracker ACC1 %.1f ACC2 %.1f; corrected ACC1 %.1f ACC2 %.1f; 3:2 only ACC1 "
      "%.1f ACC2 %.1f\n",
      what, s.n, pc(s.raw1), pc(s.raw2), pc(s.cor1), pc(s.cor2), pc(s.tri1), pc(s.tri2));
  std::printf(
      "  pace (slow < 100 BPM) per hop: tracker %.1f %%, corrected %.1f %%; by item majority "
      "(%zu): tracker %zu, "
      "corrected %zu\n",
      pc(s.raw_pace), pc(s.cor_pace), s.items, s.raw_items, s.cor_items);
}

// What the gathered hops depend on besides the corpus: the analyzer's tempo front end. A cache
// made with other settings is not reused.
int levels_in_key = 0;  // how many --levels the cached hops were gathered at

std::string cache_key() {
  const analysis::AnalyzerOptions o;
  char key[160];
  std::snprintf(
      key, sizeof key,
      "tempo-octave hops v3: features %d, ensemble %d, model %d, kick %.3f, bass %.3f, levels %d",
      analysis::kOctaveFeatures, o.beatnet_ensemble ? 1 : 0, o.beatnet_model,
      o.bass_onsets.kick_weight, o.bass_onsets.bass_weight, levels_in_key);
  return key;
}

void save_cache(const std::vector<ItemHops>& items, const std::string& file) {
  std::ofstream o(file, std::ios::binary);
  const std::string key = cache_key();
  const std::uint64_t key_size = key.size();
  o.write(reinterpret_cast<const char*>(&key_size), sizeof key_size);
  o.write(key.data(), static_cast<std::streamsize>(key.size()));
  const auto put = [&](const auto& v) {
    const std::uint64_t n = v.size();
    o.write(reinterpret_cast<const char*>(&n), sizeof n);
    o.write(reinterpret_cast<const char*>(v.data()),
            static_cast<std::streamsize>(n * sizeof(v[0])));
  };
  const std::uint64_t n = items.size();
  o.write(reinterpret_cast<const char*>(&n), sizeof n);
  for (const auto& h : items) {
    put(h.features);
    put(h.bpm);
    put(h.truth);
  }
}

std::optional<std::vector<ItemHops>> load_cache(const std::string& file, std::size_t expect) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return std::nullopt;
  std::uint64_t key_size = 0;
  in.read(reinterpret_cast<char*>(&key_size), sizeof key_size);
  const std::string want = cache_key();
  if (!in || key_size != want.size()) return std::nullopt;
  std::string key(key_size, '\0');
  in.read(key.data(), static_cast<std::streamsize>(key_size));
  if (!in || key != want) return std::nullopt;
  const auto get = [&](std::vector<float>& v) {
    std::uint64_t n = 0;
    in.read(reinterpret_cast<char*>(&n), sizeof n);
    v.resize(n);
    in.read(reinterpret_cast<char*>(v.data()), static_cast<std::streamsize>(n * sizeof(float)));
  };
  std::uint64_t n = 0;
  in.read(reinterpret_cast<char*>(&n), sizeof n);
  if (n != expect) return std::nullopt;
  std::vector<ItemHops> items(n);
  for (auto& h : items) {
    get(h.features);
    get(h.bpm);
    get(h.truth);
  }
  if (!in) return std::nullopt;
  return items;
}

}  // namespace

void add_train_tempo_octave_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("train-tempo-octave",
                                 "Train the tempo-octave corrector on the corpus' training split");
  static std::string corpus = "build/cache/audio-corpus", out = "models/tempo_octave.json", cache;
  static std::optional<std::string> models;
  static analysis::SoftmaxTrainOptions topt{1e-2f, 300, 0.5f, false};
  static int stride = 3, jobs = 2;
  static bool use_embedding = true;
  static float smoothing = 0.3f;
  static std::vector<float> levels{-45, -35, -25, -15};
  cmd->add_option("--levels", levels,
                  "Integrated loudnesses (LUFS) to gather each item at once more, one per item "
                  "(as train-music-type); none: as rendered only")
      ->delimiter(',');
  cmd->add_option("--corpus", corpus,
                  "Corpus folder holding manifest.json (scripts/make_audio_corpus.sh)");
  cmd->add_option("-o,--out", out, "Corrector weights to write (JSON)");
  cmd->add_option("--models", models, "Pretrained weights folder (YAMNet, BeatNet)");
  cmd->add_option("--iterations", topt.iterations, "Gradient steps");
  cmd->add_option("--l2", topt.l2, "L2 weight");
  cmd->add_option("--stride", stride, "Train on every n-th hop (neighbours are near copies)");
  cmd->add_option("--smoothing", smoothing, "EMA weight of the newest hop's probabilities");
  cmd->add_option("--jobs", jobs, "Items analysed in parallel");
  cmd->add_option("--embedding", use_embedding,
                  "Use the YAMNet embedding (off: its weights stay 0)");
  cmd->add_option("--cache", cache, "Keep the gathered hops in this file and reuse them");
  cmd->callback([] {
    const auto all = analysis::load_corpus(std::filesystem::path(corpus) / "manifest.json");
    std::vector<analysis::CorpusItem> train;
    for (const auto& it : all)
      if (it.split == "train" && it.is_music) train.push_back(it);
    std::vector<ItemHops> items;
    levels_in_key = static_cast<int>(levels.size());
    if (auto c = cache.empty() ? std::nullopt : load_cache(cache, train.size())) {
      items = std::move(*c);
    } else {
      const auto m = analysis::load_analyzer_models(core::resolve_models_dir(models));
      items.resize(train.size());
      for_each_item(train.size(), jobs, [&](std::size_t k) {
        items[k] = collect(train[k], m);
        if (levels.empty()) return;
        const ItemHops more = collect(train[k], m, extra_level(train[k], levels));
        items[k].features.insert(items[k].features.end(), more.features.begin(),
                                 more.features.end());
        items[k].bpm.insert(items[k].bpm.end(), more.bpm.begin(), more.bpm.end());
        items[k].truth.insert(items[k].truth.end(), more.truth.begin(), more.truth.end());
      });
      if (!cache.empty()) save_cache(items, cache);
    }
    if (!use_embedding)
      for (auto& h : items)
        for (std::size_t i = 0; i < h.bpm.size(); ++i)
          std::fill_n(h.features.begin() +
                          static_cast<std::ptrdiff_t>(i * kF + analysis::kOctaveExtraFeatures),
                      kF - analysis::kOctaveExtraFeatures, 0.f);
    std::vector<std::size_t> fit_part, check_part, every;
    // The check part is a quarter of the style families, so a style's other tempo never sits
    // in the fit: the embedding could otherwise recognise the style.
    for (std::size_t k = 0; k < items.size(); ++k) {
      (analysis::family_hash(train[k]) % 4 == 0 ? check_part : fit_part).push_back(k);
      every.push_back(k);
    }
    std::size_t rows = 0;
    auto c = fit(items, fit_part, stride, topt, &rows);
    c.smoothing = smoothing;
    print("train families held out of the fit (a quarter)", evaluate(items, check_part, c));
    // All four quarters in turn, each scored by a fit on the other three: every training
    // item is scored once by a corrector that never saw its family.
    Score cv;
    for (std::uint32_t q = 0; q < 4; ++q) {
      std::vector<std::size_t> in, out_part;
      for (std::size_t k = 0; k < items.size(); ++k)
        (analysis::family_hash(train[k]) % 4 == q ? out_part : in).push_back(k);
      auto cq = fit(items, in, stride, topt, nullptr);
      cq.smoothing = smoothing;
      const Score sq = evaluate(items, out_part, cq);
      for (auto [a, b] : {std::pair{&cv.n, sq.n},
                          {&cv.raw1, sq.raw1},
                          {&cv.raw2, sq.raw2},
                          {&cv.cor1, sq.cor1},
                          {&cv.cor2, sq.cor2},
                          {&cv.tri1, sq.tri1},
                          {&cv.tri2, sq.tri2},
                          {&cv.raw_pace, sq.raw_pace},
                          {&cv.cor_pace, sq.cor_pace},
                          {&cv.items, sq.items},
                          {&cv.raw_items, sq.raw_items},
                          {&cv.cor_items, sq.cor_items}})
        *a += b;
    }
    print("every train item, by a fit without its quarter of the families (4 folds)", cv);
    c = fit(items, every, stride, topt, &rows);
    c.smoothing = smoothing;
    const Score s = evaluate(items, every, c);
    print("all train items (fit on them)", s);
    c.trained_on = "dancecraft train-tempo-octave on " + std::to_string(items.size()) +
                   " training music items (" + std::to_string(rows) + " labelled hops, stride " +
                   std::to_string(stride) +
                   ") of the corpus made by scripts/make_audio_corpus.sh; " +
                   std::to_string(topt.iterations) + " iterations, l2 " + std::to_string(topt.l2) +
                   (use_embedding ? "" : "; the YAMNet embedding not used (its weights are 0)");
    analysis::save_tempo_octave(c, out);
    std::printf("wrote %s\n", out.c_str());
  });
}

}  // namespace dancecraft::cli
