// Beat-align score (BAS, AIST++/Bailando) of our dances against the music, next to the BAS of
// the real Dance-with-Melody dances to their own music.
//  - Real dances: music beats from each sequence's onset envelope (Ellis' DP beat tracker at
//    the envelope's tempo), motion beats = kinematic beats of the library clip, placed at
//    audio time (start_position + i) / 25 s. The same with the music beats moved half a beat
//    later gives the chance level of the measure.
//  - Ours: `dancecraft dance` on the songs of ../shared/data/audio-examples whose tempo and
//    first beat come from an exact chart (tempo.csv), scored against that beat grid, with and
//    without beat sync, over seeds.
// Usage: bench_beat_align [--library build/library.dclib] [--data DIR] [--seeds N] [--json]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "common/harness.hpp"
#include "dancecraft/analysis/analyzer.hpp"
#include "dancecraft/analysis/envelope_beats.hpp"
#include "dancecraft/analysis/envelope_tempo.hpp"
#include "dancecraft/audio/audio_buffer.hpp"
#include "dancecraft/audio/decode.hpp"
#include "dancecraft/core/data_path.hpp"
#include "dancecraft/core/error.hpp"
#include "dancecraft/motion/dance_with_melody.hpp"
#include "dancecraft/synth/beat_align.hpp"
#include "dancecraft/synth/kinematic_beats.hpp"
#include "dancecraft/synth/synthesizer.hpp"
#include "synth/charted_songs.hpp"

using namespace dancecraft;
using bench::Charted;
using bench::charted_songs;
namespace fs = std::filesystem;

namespace {

std::vector<double> motion_beat_times(const motion::Motion& m, double offset_s) {
  std::vector<double> t;
  for (int b : synth::kinematic_beats(m)) t.push_back(offset_s + b / static_cast<double>(m.fps));
  return t;
}

struct Row {
  std::string what;
  int items = 0;
  double bas = 0;      // mean over items
  double chance = -1;  // the same with the music beats half a beat off
};

}  // namespace

int main(int argc, char** argv) {
  bench::Cli cli("bench_beat_align", "Beat-align score of our dances next to the real dances");
  std::string library_path = "build/library.dclib";
  std::optional<std::string> data_flag;
  int seeds = 3;
  cli.app.add_option("--library", library_path, "motion library");
  cli.app.add_option("--data", data_flag, "data directory (default: the shared data)");
  cli.app.add_option("--seeds", seeds, "dances per song (at least 1)");
  if (const auto rc = cli.parse(argc, argv)) return *rc;
  const bool json = cli.json;
  seeds = std::max(1, seeds);
  cli.start(1);
  try {
    const fs::path data = core::resolve_data_dir(data_flag);
    const motion::Library library = motion::load_library(library_path);
    std::vector<Row> rows;

    // --- the real dances to their own music ------------------------------------------------
    Row real{"Dance-with-Melody, real dances to their music"};
    real.chance = 0;
    nlohmann::json per_real = nlohmann::json::array();
    for (const motion::DwmClipInfo& c : motion::list_dwm_clips(data / "dance-with-melody")) {
      if (!c.has_onset) continue;
      const motion::LibraryClip* clip = library.find("dance-with-melody/" + c.name);
      if (!clip) continue;
      const std::vector<float> env =
          analysis::read_onset_csv(data / "dance-with-melody" / c.name / "music_onset_25fps.csv");
      const analysis::EnvelopeTempo tempo = analysis::envelope_tempo(env, 25.0);
      if (tempo.bpm <= 0) continue;
      const double start = c.start_position / 25.0, end = start + clip->duration_s();
      std::vector<double> music, shifted;
      const double half = 30.0 / tempo.bpm;
      for (int b : analysis::envelope_beats(env, 25.0, tempo.bpm)) {
        const double t = b / 25.0;
        if (t >= start && t <= end) music.push_back(t);
        if (t + half >= start && t + half <= end) shifted.push_back(t + half);
      }
      const std::vector<double> moves = motion_beat_times(clip->motion, start);
      const double bas = synth::beat_align_score(music, moves);
      const double chance = synth::beat_align_score(shifted, moves);
      real.bas += bas;
      real.chance += chance;
      real.items += 1;
      per_real.push_back(
          {{"sequence", c.name}, {"bpm", tempo.bpm}, {"bas", bas}, {"half_beat_off", chance}});
    }
    if (real.items > 0) real.bas /= real.items, real.chance /= real.items;
    rows.push_back(real);

    // --- ours, on charted songs ------------------------------------------------------------
    const std::vector<synth::Segment> segments = synth::cut_segments(library);
    const auto models = analysis::load_analyzer_models(core::resolve_models_dir(std::nullopt));
    const auto transitions =
        std::make_shared<inbetween::TransitionGenerator>(inbetween::default_transition_weights());
    nlohmann::json per_song = nlohmann::json::array();
    // Beat sync as shipped, its first version (segments entered with their first frame on a
    // beat, half the phase error out by the next kinematic beat, no cap), and off. Steadiness: the
    // mean change of the rate from one hop to the next while one segment plays, and the share of
    // dancing frames at a rate limit (±15 %).
    struct Variant {
      std::string name;
      bool sync;
      float horizon, cap;
      bool align;
      double bas = 0, rate_step = 0, at_limit = 0;
      int items = 0;
    };
    const synth::SynthOptions shipped;
    std::vector<Variant> variants{
        {"ours, beat sync on", true, shipped.phase_horizon_s, shipped.max_phase_correction,
         shipped.align_entry},
        {"ours, beat sync, first version", true, 0.0f, 1.0f, false},
        {"ours, first version's lock, entry aligned", true, 0.0f, 1.0f, true},
        {"ours, beat sync off", false, 0.0f, 1.0f, false}};
    for (const Charted& song : charted_songs(data / "audio-examples/tempo.csv")) {
      const audio::AudioBuffer buffer = audio::decode_file(data / "audio-examples" / song.file);
      const std::vector<analysis::Descriptor> hops =
          analysis::analyze_samples(audio::to_mono(buffer), buffer.sample_rate, models);
      const int frames = static_cast<int>(buffer.duration_s() * 30.0);
      // Score from 2 s on (the dancer leaves idle first) to the end.
      std::vector<double> grid;
      const double period = 60.0 / song.bpm;
      for (double t = song.first_beat; t < buffer.duration_s(); t += period)
        if (t >= 2.0) grid.push_back(t);
      for (Variant& v : variants) {
        double sum = 0, step_sum = 0, limit_sum = 0;
        for (int seed = 1; seed <= seeds; ++seed) {
          synth::SynthOptions o;
          o.seed = static_cast<std::uint64_t>(seed);
          o.beat_sync = v.sync;
          o.phase_horizon_s = v.horizon;
          o.max_phase_correction = v.cap;
          o.align_entry = v.align;
          synth::Synthesizer dancer(library, segments, transitions, o);
          std::vector<float> rate;
          std::vector<int> segment;
          std::vector<char> dancing;
          const motion::Motion m = synth::dance_offline(dancer, hops, frames, [&](int) {
            rate.push_back(dancer.rate());
            segment.push_back(dancer.current_segment());
            dancing.push_back(dancer.activity() == synth::Activity::kDance);
          });
          sum += synth::beat_align_score(grid, motion_beat_times(m, 0.0));
          double steps = 0, limits = 0;
          int n_steps = 0, n_dance = 0;
          for (std::size_t f = 9; f < rate.size(); f += 9)  // one hop apart
            if (dancing[f] && dancing[f - 9] && segment[f] == segment[f - 9])
              steps += std::abs(rate[f] - rate[f - 9]), ++n_steps;
          for (std::size_t f = 0; f < rate.size(); ++f)
            if (dancing[f])
              ++n_dance, limits += std::abs(rate[f] - 1.0f) >= shipped.max_rate_change - 1e-3f;
          step_sum += n_steps ? steps / n_steps : 0;
          limit_sum += n_dance ? limits / n_dance : 0;
        }
        v.bas += sum / seeds;
        v.rate_step += step_sum / seeds;
        v.at_limit += limit_sum / seeds;
        v.items += 1;
        per_song.push_back({{"song", song.file},
                            {"bpm", song.bpm},
                            {"variant", v.name},
                            {"bas", sum / seeds},
                            {"rate_step", step_sum / seeds},
                            {"at_rate_limit", limit_sum / seeds}});
      }
    }
    nlohmann::json steadiness = nlohmann::json::array();
    for (Variant& v : variants) {
      if (v.items > 0) v.bas /= v.items, v.rate_step /= v.items, v.at_limit /= v.items;
      rows.push_back({v.name, v.items, v.bas, -1});
      steadiness.push_back(
          {{"what", v.name}, {"rate_step_per_hop", v.rate_step}, {"at_rate_limit", v.at_limit}});
    }

    if (json) {
      nlohmann::json out{
          {"rows", nlohmann::json::array()},
          {"real", per_real},
          {"songs", per_song},
          {"rate_steadiness", steadiness},
          {"transition_network", transitions->learned() ? "learned" : "slerp-fallback"}};
      for (const Row& r : rows)
        out["rows"].push_back(
            {{"what", r.what}, {"items", r.items}, {"bas", r.bas}, {"half_beat_off", r.chance}});
      cli.write_json(std::move(out));
    } else {
      std::printf("%-46s %6s %8s %14s\n", "BAS (sigma 50 ms)", "items", "BAS", "half beat off");
      for (const Row& r : rows)
        std::printf("%-46s %6d %8.3f %14s\n", r.what.c_str(), r.items, r.bas,
                    r.chance >= 0 ? std::to_string(r.chance).substr(0, 5).c_str() : "");
      std::printf("\n%-46s %14s %14s\n", "rate steadiness", "step per hop", "at a limit");
      for (const Variant& v : variants)
        std::printf("%-46s %14.3f %13.1f%%\n", v.name.c_str(), v.rate_step, 100 * v.at_limit);
      for (const auto& s : per_song)
        std::printf("  %-44s %6.1f BPM  %-32s BAS %.3f  step %.3f  at limit %4.1f%%\n",
                    s["song"].get<std::string>().c_str(), s["bpm"].get<double>(),
                    s["variant"].get<std::string>().c_str(), s["bas"].get<double>(),
                    s["rate_step"].get<double>(), 100 * s["at_rate_limit"].get<double>());
    }
  } catch (const Error& e) {
    std::cerr << "bench_beat_align: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
