// dancecraft dance SONG -o out.bvh: a whole song danced offline, as the live system would
// dance it (the analyzer's hops drive the synthesizer), exported as BVH with a JSON report.
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>

#include "commands.hpp"
#include "dancecraft/analysis/analyzer.hpp"
#include "dancecraft/audio/audio_buffer.hpp"
#include "dancecraft/audio/decode.hpp"
#include "dancecraft/core/data_path.hpp"
#include "dancecraft/core/error.hpp"
#include "dancecraft/core/file_io.hpp"
#include "dancecraft/inbetween/transition_net.hpp"
#include "dancecraft/motion/bvh.hpp"
#include "dancecraft/motion/canonical.hpp"
#include "dancecraft/motion/library.hpp"
#include "dancecraft/synth/synthesizer.hpp"

namespace dancecraft::cli {

namespace {

struct DanceOptions {
  std::string song;
  std::string out;
  std::string report;
  std::string library = "build/library.dclib";
  std::string weights;  // "" = the repository's
  std::optional<std::string> models;
  std::uint64_t seed = 1;
};

void run(const DanceOptions& o) {
  const motion::Library library = motion::load_library(o.library);
  const std::vector<synth::Segment> segments = synth::cut_segments(library);
  const auto transitions = std::make_shared<inbetween::TransitionGenerator>(
      o.weights.empty() ? inbetween::default_transition_weights() : std::filesystem::path(o.weights));
  const auto models = analysis::load_analyzer_models(core::resolve_models_dir(o.models));
  const audio::AudioBuffer buffer = audio::decode_file(o.song);
  const std::vector<analysis::Descriptor> hops =
      analysis::analyze_samples(audio::to_mono(buffer), buffer.sample_rate, models);

  synth::SynthOptions options;
  options.seed = o.seed;
  synth::Synthesizer dancer(library, segments, transitions, options);
  const double fps = 30.0;
  const int frames = static_cast<int>(buffer.duration_s() * fps);
  nlohmann::json timeline = nlohmann::json::array();
  synth::Activity last = dancer.activity();
  int last_segment = -1;
  const motion::Motion out = synth::dance_offline(dancer, hops, frames, [&](int f) {
    if (dancer.activity() != last || dancer.current_segment() != last_segment) {
      last = dancer.activity();
      last_segment = dancer.current_segment();
      const synth::Segment& s = segments[static_cast<std::size_t>(last_segment)];
      timeline.push_back({{"frame", f}, {"time_s", f / fps}, {"activity", synth::to_string(last)},
                          {"clip", library.clips[static_cast<std::size_t>(s.clip)].info.name},
                          {"clip_frames", {s.begin, s.end}}, {"style", s.style},
                          {"pulse_bpm", s.pulse_bpm}, {"rate", dancer.rate()}});
    }
  });
  motion::export_bvh(o.out, motion::canonical::skeleton(), out);
  std::cerr << "dance: " << frames << " frames (" << buffer.duration_s() << " s), "
            << dancer.transitions().size() << " transitions"
            << (transitions->learned() ? "" : " (SLERP fallback)") << " -> " << o.out << "\n";
  if (o.report.empty()) return;
  nlohmann::json j;
  j["song"] = o.song;
  j["seed"] = o.seed;
  j["fps"] = fps;
  j["frames"] = frames;
  j["transition_network"] = transitions->learned() ? "learned" : "slerp-fallback";
  j["timeline"] = timeline;
  j["transitions"] = nlohmann::json::array();
  for (const synth::TransitionEvent& e : dancer.transitions())
    j["transitions"].push_back({{"frame", e.frame}, {"time_s", e.frame / fps}, {"reason", e.reason},
                                {"from_segment", e.from_segment}, {"to_segment", e.to_segment},
                                {"learned", e.learned}});
  j["music"] = nlohmann::json::array();
  for (const analysis::Descriptor& d : hops)
    j["music"].push_back({{"time_s", d.time_s}, {"type", analysis::to_string(d.type)},
                          {"tempo_bpm", d.tempo_bpm}, {"energy", d.energy}});
  const std::string text = j.dump(1);
  core::write_file_atomic(o.report, std::as_bytes(std::span<const char>(text)));
}

}  // namespace

void add_dance_command(CLI::App& app) {
  auto o = std::make_shared<DanceOptions>();
  auto* cmd = app.add_subcommand("dance", "Dance a whole audio file offline and export it as BVH");
  cmd->add_option("song", o->song, "Audio file (WAV, FLAC, OGG, MP3)")->required();
  cmd->add_option("-o,--out", o->out, "BVH file to write")->required();
  cmd->add_option("--report", o->report, "JSON timeline of segments, transitions and music");
  cmd->add_option("--seed", o->seed, "Random seed: the same seed dances the same dance");
  cmd->add_option("--library", o->library, "Library file (dancecraft library build)");
  cmd->add_option("--transition-weights", o->weights, "Transition network weights (default: the repository's)");
  cmd->add_option("--models", o->models, "Pretrained analyzer weights folder (default: ../shared/models)");
  cmd->callback([o] { run(*o); });
}

}  // namespace dancecraft::cli
