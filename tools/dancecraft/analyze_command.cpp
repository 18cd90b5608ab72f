// dancecraft analyze FILE [--json | --csv] [--plot out.png]: the analyzer's per-hop timeline.
#include <cstdio>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "commands.hpp"
#include "dancecraft/analysis/analyzer.hpp"
#include "dancecraft/audio/decode.hpp"
#include "dancecraft/core/data_path.hpp"
#include "dancecraft/core/error.hpp"
#include "dancecraft/preview/analysis_plot.hpp"

namespace dancecraft::cli {
namespace {

nlohmann::json to_json(const analysis::Descriptor& d) {
  nlohmann::json j;
  j["time_s"] = d.time_s;
  j["intensity"] = d.intensity;
  j["energy"] = d.energy;
  j["loudness_lufs"] = d.loudness_lufs;
  j["tempo_bpm"] = d.tempo_bpm;
  j["tempo_confidence"] = d.tempo_confidence;
  j["beat_phase"] = d.beat_phase;
  j["next_beat_s"] = d.next_beat_s;
  j["last_beat_s"] = d.last_beat_s;
  j["beats_per_bar"] = d.beats_per_bar;
  j["meter_confidence"] = d.meter_confidence;
  j["type"] = analysis::to_string(d.type);
  j["reason"] = analysis::to_string(d.reason);
  j["type_probability"] = {{"none", d.type_probability[0]},
                           {"slow", d.type_probability[1]},
                           {"fast", d.type_probability[2]}};
  j["music_score"] = d.music_score;
  j["speech_score"] = d.speech_score;
  for (std::size_t g = 0; g < d.genre.size(); ++g)
    j["genre"][std::string(analysis::kGenreNames[g])] = d.genre[g];
  for (std::size_t m = 0; m < d.mood.size(); ++m)
    j["mood"][std::string(analysis::kMoodNames[m])] = d.mood[m];
  j["bad_samples"] = d.bad_samples;
  j["clipped_fraction"] = d.clipped_fraction;
  j["cost_us"] = d.cost_us;
  j["novelty"] = d.novelty;
  j["cut_score"] = d.cut_score;
  j["cut"] = d.cut;
  return j;
}

std::string top_genre(const analysis::Descriptor& d) {
  std::size_t best = 0;
  for (std::size_t g = 1; g < d.genre.size(); ++g)
    if (d.genre[g] > d.genre[best]) best = g;
  return d.genre[best] > 0.05f ? std::string(analysis::kGenreNames[best]) : "-";
}

}  // namespace

void add_analyze_command(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "analyze", "Analyse an audio file hop by hop (energy, tempo, beats, music type)");
  static std::string file, plot, head;
  static std::optional<std::string> models;
  static bool json = false, csv = false;
  static analysis::AnalyzerOptions opt;
  cmd->add_option("file", file, "Audio file (WAV, FLAC, OGG, MP3, any rate and channel count)")
      ->required();
  cmd->add_flag("--json", json, "One JSON object with every hop");
  cmd->add_flag("--csv", csv, "One CSV row per hop");
  cmd->add_option("--plot", plot, "Write a PNG of the timeline");
  cmd->add_option("--models", models,
                  "Pretrained weights folder (default: ../shared/models or $DANCECRAFT_MODELS)");
  cmd->add_option("--head", head,
                  "Music-type head JSON (default: models/music_type_head.json in the repository)");
  cmd->add_option("--beatnet", opt.beatnet_model,
                  "BeatNet model 1, 2 or 3 (beat strength, DBN; and the tempo with --no-ensemble)")
      ->check(CLI::Range(1, 3));
  cmd->add_flag(
      "--ensemble,!--no-ensemble", opt.beatnet_ensemble,
      "Track the tempo on the mean of BeatNet's three models (default) or on --beatnet alone");
  cmd->add_flag("--tempo-octave,!--no-tempo-octave", opt.tempo_octave,
                "Apply the tempo-octave corrector (models/tempo_octave.json; off by default)");
  static bool no_bass_onsets = false;
  cmd->add_flag(
      "--no-bass-onsets", no_bass_onsets,
      "Comb BeatNet's beat activation alone, without the kick and bass onsets (for comparison)");
  static const std::map<std::string, analysis::TempoMethod> methods{
      {"comb", analysis::TempoMethod::kComb}, {"dbn", analysis::TempoMethod::kDbnWindow}};
  cmd->add_option("--tempo", opt.tempo_method,
                  "Tempo method: comb (ours, default) or dbn (the paper's)")
      ->transform(CLI::CheckedTransformer(methods, CLI::ignore_case));
  static const std::map<std::string, analysis::MusicTypeMethod> types{
      {"hybrid", analysis::MusicTypeMethod::kHybrid},
      {"head", analysis::MusicTypeMethod::kHead},
      {"rule", analysis::MusicTypeMethod::kRule}};
  cmd->add_option("--music-type", opt.music_type_method,
                  "Music-type method: hybrid (default: head for presence, tempo for pace), head "
                  "(the paper's) or rule")
      ->transform(CLI::CheckedTransformer(types, CLI::ignore_case));
  cmd->callback([] {
    if (json && csv) fail("analyze", "choose one of --json and --csv");
    if (no_bass_onsets) opt.bass_onsets.kick_weight = opt.bass_onsets.bass_weight = 0.f;
    const auto m = analysis::load_analyzer_models(core::resolve_models_dir(models), head);
    const audio::AudioBuffer buffer = audio::decode_file(file);
    const std::vector<float> mono = audio::to_mono(buffer);
    const std::vector<analysis::Descriptor> hops =
        analysis::analyze_samples(mono, buffer.sample_rate, m, opt);

    if (json) {
      nlohmann::json j;
      j["file"] = file;
      j["sample_rate"] = buffer.sample_rate;
      j["channels"] = buffer.channels;
      j["duration_s"] = buffer.duration_s();
      j["music_type_head"] = analysis::has_music_type_head(*m) ? "trained" : "rule";
      j["hops"] = nlohmann::json::array();
      for (const auto& d : hops) j["hops"].push_back(to_json(d));
      std::cout << j.dump(1) << "\n";
    } else if (csv) {
      std::printf(
          "time_s,energy,loudness_lufs,tempo_bpm,tempo_confidence,beat_phase,next_beat_s,type,"
          "reason,p_none,p_slow,p_fast,music_score,speech_score,top_genre,cost_us,novelty,cut_"
          "score,cut,beats_per_bar,meter_confidence\n");
      for (const auto& d : hops)
        std::printf(
            "%.2f,%.4f,%.2f,%.2f,%.3f,%.3f,%.3f,%s,%s,%.3f,%.3f,%.3f,%.3f,%.3f,%s,%.0f,%.3f,%.3f,%"
            "d,%d,%.3f\n",
            d.time_s, d.energy, d.loudness_lufs, d.tempo_bpm, d.tempo_confidence, d.beat_phase,
            d.next_beat_s, std::string(analysis::to_string(d.type)).c_str(),
            std::string(analysis::to_string(d.reason)).c_str(), d.type_probability[0],
            d.type_probability[1], d.type_probability[2], d.music_score, d.speech_score,
            top_genre(d).c_str(), d.cost_us, d.novelty, d.cut_score, d.cut ? 1 : 0, d.beats_per_bar,
            d.meter_confidence);
    } else {
      std::printf("%s: %.1f s, %d Hz, %d channel(s), music type by %s\n", file.c_str(),
                  buffer.duration_s(), buffer.sample_rate, buffer.channels,
                  analysis::has_music_type_head(*m) ? "trained head" : "rule");
      std::printf("%8s %7s %7s %7s %5s %-5s %-9s %-10s %7s\n", "time_s", "energy", "LUFS", "BPM",
                  "conf", "type", "reason", "genre", "cost_us");
      for (const auto& d : hops)
        std::printf("%8.2f %7.3f %7.1f %7.1f %5.2f %-5s %-9s %-10s %7.0f\n", d.time_s, d.energy,
                    d.loudness_lufs, d.tempo_bpm, d.tempo_confidence,
                    std::string(analysis::to_string(d.type)).c_str(),
                    std::string(analysis::to_string(d.reason)).c_str(), top_genre(d).c_str(),
                    d.cost_us);
    }
    if (!plot.empty()) {
      preview::AnalysisPlotOptions po;
      po.title = std::filesystem::path(file).filename().string();
      preview::render_analysis_plot(mono, buffer.sample_rate, hops, po, plot);
      std::fprintf(stderr, "wrote %s\n", plot.c_str());
    }
  });
}

}  // namespace dancecraft::cli
