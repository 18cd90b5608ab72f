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
#include "charted_songs.hpp"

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
  std::string library_path = "build/library.dclib";
  std::optional<std::string> data_flag;
  int seeds = 3;
  bool json = false;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--library") && i + 1 < argc) library_path = argv[++i];
    else if (!std::strcmp(argv[i], "--data") && i + 1 < argc) data_flag = argv[++i];
    else if (!std::strcmp(argv[i], "--seeds") && i + 1 < argc) seeds = std::max(1, std::atoi(argv[++i]));
    else if (!std::strcmp(argv[i], "--json")) json = true;
    else {
      std::cerr << "usage: bench_beat_align [--library FILE] [--data DIR] [--seeds N] [--json]\n";
      return 2;
    }
  }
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
      per_real.push_back({{"sequence", c.name}, {"bpm", tempo.bpm}, {"bas", bas}, {"half_beat_off", chance}});
    }
    if (real.items > 0) real.bas /= real.items, real.chance /= real.items;
    rows.push_back(real);

    // --- ours, on charted songs ------------------------------------------------------------
    const std::vector<synth::Segment> segments = synth::cut_segments(library);
    const auto models = analysis::load_analyzer_models(core::resolve_models_dir(std::nullopt));
    const auto transitions =
        std::make_shared<inbetween::TransitionGenerator>(inbetween::default_transition_weights());
    nlohmann::json per_song = nlohmann::json::array();
    Row with{"ours, beat sync on"}, without{"ours, beat sync off"};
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
      for (int sync = 1; sync >= 0; --sync) {
        double sum = 0;
        for (int seed = 1; seed <= seeds; ++seed) {
          synth::SynthOptions o;
          o.seed = static_cast<std::uint64_t>(seed);
          o.beat_sync = sync != 0;
          synth::Synthesizer dancer(library, segments, transitions, o);
          const motion::Motion m = synth::dance_offline(dancer, hops, frames);
          sum += synth::beat_align_score(grid, motion_beat_times(m, 0.0));
        }
        Row& r = sync ? with : without;
        r.bas += sum / seeds;
        r.items += 1;
        per_song.push_back({{"song", song.file}, {"bpm", song.bpm}, {"beat_sync", sync != 0}, {"bas", sum / seeds}});
      }
    }
    for (Row* r : {&with, &without}) {
      if (r->items > 0) r->bas /= r->items;
      rows.push_back(*r);
    }

    if (json) {
      nlohmann::json out{{"rows", nlohmann::json::array()}, {"real", per_real}, {"songs", per_song},
                         {"transition_network", transitions->learned() ? "learned" : "slerp-fallback"}};
      for (const Row& r : rows)
        out["rows"].push_back({{"what", r.what}, {"items", r.items}, {"bas", r.bas}, {"half_beat_off", r.chance}});
      std::cout << out.dump(2) << "\n";
    } else {
      std::printf("%-46s %6s %8s %14s\n", "BAS (sigma 50 ms)", "items", "BAS", "half beat off");
      for (const Row& r : rows)
        std::printf("%-46s %6d %8.3f %14s\n", r.what.c_str(), r.items, r.bas,
                    r.chance >= 0 ? std::to_string(r.chance).substr(0, 5).c_str() : "");
      for (const auto& s : per_song)
        std::printf("  %-44s %6.1f BPM  sync %-3s  BAS %.3f\n", s["song"].get<std::string>().c_str(),
                    s["bpm"].get<double>(), s["beat_sync"].get<bool>() ? "on" : "off", s["bas"].get<double>());
    }
  } catch (const Error& e) {
    std::cerr << "bench_beat_align: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
