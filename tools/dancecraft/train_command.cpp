// dancecraft train-music-type --corpus DIR [--out models/music_type_head.json]
// Trains the paper's 3-class head (none / slow / fast) on YAMNet embeddings plus tempo and
// energy features, on the training split of the corpus that scripts/make_audio_corpus.sh
// renders. The held-out split is never read here.
#include <chrono>
#include <cstdio>
#include <optional>
#include <string>

#include "commands.hpp"
#include "dancecraft/analysis/analyzer.hpp"
#include "dancecraft/analysis/corpus.hpp"
#include "dancecraft/analysis/music_type.hpp"
#include "dancecraft/audio/decode.hpp"
#include "dancecraft/core/data_path.hpp"
#include "dancecraft/core/error.hpp"

namespace dancecraft::cli {

void add_train_music_type_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("train-music-type", "Train the music-type head on the corpus' training split");
  static std::string corpus = "build/cache/audio-corpus", out = "models/music_type_head.json";
  static std::optional<std::string> models;
  static analysis::TrainOptions topt;
  static double margin = 1.0;
  cmd->add_option("--corpus", corpus, "Corpus folder holding manifest.json (scripts/make_audio_corpus.sh)");
  cmd->add_option("-o,--out", out, "Head weights to write (JSON)");
  cmd->add_option("--models", models, "Pretrained weights folder (YAMNet, BeatNet)");
  cmd->add_option("--iterations", topt.iterations, "Gradient steps");
  cmd->add_option("--l2", topt.l2, "L2 weight");
  cmd->add_option("--margin", margin, "Seconds around a music start/stop left unlabelled");
  cmd->callback([] {
    const auto items = analysis::load_corpus(std::filesystem::path(corpus) / "manifest.json");
    // The rule decides while features are gathered; the head's own output plays no part.
    const auto m = analysis::load_analyzer_models(core::resolve_models_dir(models), "none");
    std::vector<float> features;
    std::vector<int> labels;
    std::array<int, 3> per_class{};
    std::size_t done = 0, train_items = 0;
    for (const auto& it : items) train_items += it.split == "train";
    const auto t0 = std::chrono::steady_clock::now();
    for (const auto& it : items) {
      if (it.split != "train") continue;
      ++done;
      audio::AudioBuffer b;
      try {
        b = audio::decode_file(it.path);
      } catch (const Error& e) {
        std::fprintf(stderr, "skipping %s\n", e.what());
        continue;
      }
      const auto mono = audio::to_mono(b);
      analysis::Analyzer a(m, b.sample_rate);
      std::vector<analysis::Descriptor> hops;
      const std::size_t block = static_cast<std::size_t>(b.sample_rate) * 3 / 10;
      for (std::size_t i = 0; i < mono.size(); i += block) {
        hops.clear();
        if (a.push(std::span<const float>(mono).subspan(i, std::min(block, mono.size() - i)), hops) == 0) continue;
        const double t = hops.back().time_s;
        // The first second has too little audio behind it to be a fair example.
        if (t < 1.0) continue;
        const auto label = analysis::type_at(it, t, margin);
        if (!label) continue;
        const auto f = a.head_features();
        features.insert(features.end(), f.begin(), f.end());
        labels.push_back(static_cast<int>(*label));
        ++per_class[static_cast<std::size_t>(*label)];
      }
      const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::fprintf(stderr, "\r[%zu/%zu] %zu examples, %.0f s", done, train_items, labels.size(), el);
    }
    std::fprintf(stderr, "\n");
    if (labels.empty()) fail(corpus, "no training examples (is the training split empty?)");
    std::printf("examples: none %d, slow %d, fast %d\n", per_class[0], per_class[1], per_class[2]);
    analysis::MusicTypeHead head = analysis::train_music_type_head(features, labels, topt);
    int correct = 0;
    for (std::size_t r = 0; r < labels.size(); ++r) {
      const auto p = head.predict(std::span<const float>(features).subspan(r * analysis::kHeadFeatures, analysis::kHeadFeatures));
      correct += (std::max_element(p.begin(), p.end()) - p.begin()) == labels[r];
    }
    head.trained_on = "dancecraft train-music-type on " + std::to_string(train_items) + " training items (" +
                      std::to_string(labels.size()) + " hops) of the corpus made by scripts/make_audio_corpus.sh; " +
                      std::to_string(topt.iterations) + " iterations, l2 " + std::to_string(topt.l2);
    analysis::save_music_type_head(head, out);
    std::printf("training accuracy %.2f %% over %zu hops; wrote %s\n", 100.0 * correct / static_cast<double>(labels.size()),
                labels.size(), out.c_str());
  });
}

}  // namespace dancecraft::cli
