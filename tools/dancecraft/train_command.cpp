// dancecraft train-music-type --corpus DIR [--out models/music_type_head.json] [--cv]
// Trains the paper's 3-class head (none / slow / fast) on YAMNet embeddings plus tempo and
// energy features, on the training split of the corpus that scripts/make_audio_corpus.sh
// renders. The held-out split is never read here. --cv also scores the head by family
// cross-validation on the training split. --levels: each item is also gathered once more at
// one of these integrated loudnesses (picked by its id), so that the head does not learn the
// corpus' own levels (peak-normalised renders) as a sign of music.
#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdio>
#include <optional>
#include <string>

#include "commands.hpp"
#include "corpus_walk.hpp"
#include "dancecraft/analysis/analyzer.hpp"
#include "dancecraft/analysis/music_type.hpp"
#include "dancecraft/analysis_train/corpus.hpp"
#include "dancecraft/analysis_train/training.hpp"
#include "dancecraft/core/data_path.hpp"
#include "dancecraft/core/error.hpp"

namespace dancecraft::cli {

namespace {

struct ItemHops {
  std::vector<float> features;  // hops x kHeadFeatures
  std::vector<int> labels;      // none / slow / fast per hop
  std::vector<float> p_fast;    // the rule's p(fast) from the pace tempo, per hop
};

// `onsets`: also the first second's hops where they are labelled none. The stream's first hops
// read a patch that is mostly the silence before the sound, as after any pause; without them
// the head calls a crowd's, a voice's or a noise's onset music, sure of it (docs/synth.md).
ItemHops gather(const analysis::CorpusItem& it,
                const std::shared_ptr<const analysis::AnalyzerModels>& m, double margin,
                bool onsets, float level_lufs = 0) {
  ItemHops r;
  walk_item(
      it, m, 0.3,
      [&](const analysis::Analyzer& a, const analysis::Descriptor& d) {
        // The first second has too little audio behind it to be a fair example of music.
        if (d.time_s < 1.0 && !onsets) return;
        const auto label = analysis::type_at(it, d.time_s, margin);
        if (!label || (d.time_s < 1.0 && *label != analysis::MusicType::kNone)) return;
        const auto f = a.head_features();
        r.features.insert(r.features.end(), f.begin(), f.end());
        r.labels.push_back(static_cast<int>(*label));
        const float music = d.type_probability[1] + d.type_probability[2];
        r.p_fast.push_back(music > 0 ? d.type_probability[2] / music : 0.5f);
      },
      level_lufs);
  return r;
}

void append(ItemHops& to, const ItemHops& from) {
  to.features.insert(to.features.end(), from.features.begin(), from.features.end());
  to.labels.insert(to.labels.end(), from.labels.begin(), from.labels.end());
  to.p_fast.insert(to.p_fast.end(), from.p_fast.begin(), from.p_fast.end());
}

// One decision per hop, and each clip's majority, voted as bench_musictype votes
// (analysis::votes_for_clip, has_clip_label).
struct Tally {
  std::size_t hops = 0, hops_ok = 0, clips = 0, clips_ok = 0;
};

void add_item(Tally& t, const analysis::CorpusItem& it, const ItemHops& g,
              const std::vector<int>& pred) {
  std::array<long, 3> votes{};
  for (std::size_t i = 0; i < pred.size(); ++i) {
    ++t.hops;
    t.hops_ok += pred[i] == g.labels[i];
    if (analysis::votes_for_clip(it, static_cast<analysis::MusicType>(g.labels[i])))
      ++votes[static_cast<std::size_t>(pred[i])];
  }
  if (votes[0] + votes[1] + votes[2] == 0 || !analysis::has_clip_label(it)) return;
  ++t.clips;
  t.clips_ok +=
      std::max_element(votes.begin(), votes.end()) - votes.begin() == static_cast<long>(it.type);
}

// Family 4-fold cross-validation: each quarter of the style families is scored by a head fitted
// on the other three, as the head (the paper's) and as the hybrid (its presence, the tempo's
// pace). The shipped head is fitted on every family, so bench_musictype on the training split
// flatters it; this says what it does on families it has not seen.
void cross_validate(const std::vector<analysis::CorpusItem>& items, const std::vector<ItemHops>& g,
                    const analysis::TrainOptions& topt) {
  constexpr auto kF = static_cast<std::size_t>(analysis::kHeadFeatures);
  Tally head, hybrid, tempo_only;
  for (std::uint32_t q = 0; q < 4; ++q) {
    std::vector<float> x;
    std::vector<int> y;
    for (std::size_t k = 0; k < items.size(); ++k) {
      if (analysis::family_hash(items[k]) % 4 == q) continue;
      x.insert(x.end(), g[k].features.begin(), g[k].features.end());
      y.insert(y.end(), g[k].labels.begin(), g[k].labels.end());
    }
    if (y.empty()) continue;  // every family in this quarter: nothing to fit, its items go unscored
    const analysis::MusicTypeHead h = analysis::train_music_type_head(x, y, topt);
    for (std::size_t k = 0; k < items.size(); ++k) {
      if (analysis::family_hash(items[k]) % 4 != q) continue;
      std::vector<int> ph, py, pt;
      for (std::size_t i = 0; i < g[k].labels.size(); ++i) {
        const auto p = h.predict(std::span<const float>(g[k].features).subspan(i * kF, kF));
        const float music = 1 - p[0], pf = g[k].p_fast[i];
        const auto arg = [](const std::array<float, 3>& v) {
          return static_cast<int>(std::max_element(v.begin(), v.end()) - v.begin());
        };
        ph.push_back(arg(p));
        py.push_back(arg({p[0], music * (1 - pf), music * pf}));
        // The truth's presence with the tempo's pace: what pace alone costs.
        pt.push_back(g[k].labels[i] == 0 ? 0 : (pf >= 0.5f ? 2 : 1));
      }
      add_item(head, items[k], g[k], ph);
      add_item(hybrid, items[k], g[k], py);
      add_item(tempo_only, items[k], g[k], pt);
    }
  }
  const auto pc = [](std::size_t a, std::size_t b) {
    return 100.0 * static_cast<double>(a) / static_cast<double>(std::max<std::size_t>(1, b));
  };
  std::printf("family 4-fold cross-validation on the training split (%zu clips):\n", head.clips);
  for (const auto& [name, t] : {std::pair<const char*, const Tally&>{"head (the paper's)", head},
                                {"hybrid (head presence, tempo pace)", hybrid},
                                {"true presence, tempo pace", tempo_only}})
    std::printf("  %-36s hop %6.2f %%  clip %6.2f %% (%zu wrong)\n", name, pc(t.hops_ok, t.hops),
                pc(t.clips_ok, t.clips), t.clips - t.clips_ok);
}

}  // namespace

void add_train_music_type_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("train-music-type",
                                 "Train the music-type head on the corpus' training split");
  static std::string corpus = "build/cache/audio-corpus", out = "models/music_type_head.json";
  static std::optional<std::string> models;
  static analysis::TrainOptions topt;
  static double margin = 1.0;
  cmd->add_option("--corpus", corpus,
                  "Corpus folder holding manifest.json (scripts/make_audio_corpus.sh)");
  cmd->add_option("-o,--out", out, "Head weights to write (JSON)");
  cmd->add_option("--models", models, "Pretrained weights folder (YAMNet, BeatNet)");
  cmd->add_option("--iterations", topt.iterations, "Gradient steps");
  cmd->add_option("--l2", topt.l2, "L2 weight");
  cmd->add_option("--margin", margin, "Seconds around a music start/stop left unlabelled");
  static std::vector<float> levels{-45, -35, -25, -15};
  cmd->add_option("--levels", levels,
                  "Integrated loudnesses (LUFS) to gather each item at once more, one per item; "
                  "none: as rendered only")
      ->delimiter(',');
  static int jobs = 2;
  static bool cv = false, onsets = false;
  cmd->add_option("--jobs", jobs, "Items analysed in parallel");
  cmd->add_flag("--onsets", onsets,
                "Also train on the first second of sound without music (labelled none)");
  cmd->add_flag("--cv", cv, "Also score the head and the hybrid by family 4-fold cross-validation");
  cmd->callback([] {
    const auto all = analysis::load_corpus(std::filesystem::path(corpus) / "manifest.json");
    std::vector<analysis::CorpusItem> items;
    for (const auto& it : all)
      if (it.split == "train") items.push_back(it);
    // The rule decides while features are gathered; the head's own output plays no part.
    const auto m = analysis::load_analyzer_models(core::resolve_models_dir(models), "none");
    std::vector<ItemHops> gathered(items.size());
    for_each_item(items.size(), jobs, [&](std::size_t k) {
      gathered[k] = gather(items[k], m, margin, onsets);
      if (!levels.empty())
        append(gathered[k], gather(items[k], m, margin, onsets, extra_level(items[k], levels)));
    });
    const std::size_t train_items = items.size();
    std::vector<float> features;
    std::vector<int> labels;
    std::array<int, 3> per_class{};
    for (const auto& g : gathered) {
      features.insert(features.end(), g.features.begin(), g.features.end());
      for (int l : g.labels) {
        labels.push_back(l);
        ++per_class[static_cast<std::size_t>(l)];
      }
    }
    if (labels.empty()) fail(corpus, "no training examples (is the training split empty?)");
    std::printf("examples: none %d, slow %d, fast %d\n", per_class[0], per_class[1], per_class[2]);
    if (cv) cross_validate(items, gathered, topt);
    analysis::MusicTypeHead head = analysis::train_music_type_head(features, labels, topt);
    int correct = 0;
    for (std::size_t r = 0; r < labels.size(); ++r) {
      const auto p = head.predict(std::span<const float>(features).subspan(
          r * analysis::kHeadFeatures, analysis::kHeadFeatures));
      correct += (std::max_element(p.begin(), p.end()) - p.begin()) == labels[r];
    }
    head.trained_on =
        "dancecraft train-music-type on " + std::to_string(train_items) + " training items (" +
        std::to_string(labels.size()) +
        " hops) of the corpus made by scripts/make_audio_corpus.sh; " +
        std::to_string(topt.iterations) + " iterations, l2 " + std::to_string(topt.l2) +
        (levels.empty()
             ? ""
             : ", each item also at one of " + std::to_string(levels.size()) + " levels (LUFS)");
    analysis::save_music_type_head(head, out);
    std::printf("training accuracy %.2f %% over %zu hops; wrote %s\n",
                100.0 * correct / static_cast<double>(labels.size()), labels.size(), out.c_str());
  });
}

}  // namespace dancecraft::cli
