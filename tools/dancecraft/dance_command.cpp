// dancecraft dance SONG -o out.bvh|out.glb [--avatar FILE]: a whole song danced offline, as the
// live system would dance it (the analyzer's hops drive the synthesizer), exported as BVH on
// the canonical skeleton and/or as GLB on the user's avatar (or a mannequin), with a report.
// With --routines DIR the song locator listens as well, hop by hop, and the authored routines
// bound to the song play when their range does.
#include <chrono>
#include <cmath>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>

#include "commands.hpp"
#include "dancecraft/analysis/analyzer.hpp"
#include "dancecraft/analysis/fingerprint.hpp"
#include "dancecraft/audio/audio_buffer.hpp"
#include "dancecraft/audio/decode.hpp"
#include "dancecraft/core/data_path.hpp"
#include "dancecraft/core/error.hpp"
#include "dancecraft/core/file_io.hpp"
#include "dancecraft/inbetween/transition_net.hpp"
#include "dancecraft/motion/bvh.hpp"
#include "dancecraft/motion/canonical.hpp"
#include "dancecraft/motion/gltf_export.hpp"
#include "dancecraft/motion/library.hpp"
#include "dancecraft/synth/routine.hpp"
#include "dancecraft/synth/synthesizer.hpp"

namespace dancecraft::cli {

namespace {

struct DanceOptions {
  std::string song;
  std::vector<std::string> out;  // .bvh or .glb, by extension
  std::string avatar;            // "" = the mannequin
  std::string report;
  std::string library = "build/library.dclib";
  std::string weights;  // "" = the repository's
  std::optional<std::string> models;
  std::optional<std::string> data;
  std::string routines;  // "" = none
  std::uint64_t seed = 1;
};

// The locator's answer at every hop's time, fed the song as the live input would arrive.
struct Located {
  std::vector<std::optional<analysis::SongMatch>> songs;
  int matches = 0;
  double seconds = 0;  // time spent in push() and locate()
};

Located locate_hops(const std::vector<analysis::ReferenceTrack>& tracks,
                    std::span<const float> mono, int rate,
                    std::span<const analysis::Descriptor> hops) {
  Located out;
  analysis::SongLocator locator(tracks);
  std::size_t pushed = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (const analysis::Descriptor& d : hops) {
    const auto until =
        std::min(mono.size(), static_cast<std::size_t>(std::max(0.0, d.time_s) * rate));
    if (until > pushed) locator.push(mono.subspan(pushed, until - pushed), rate);
    pushed = std::max(pushed, until);
    out.songs.push_back(locator.locate());
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  out.matches = locator.matches();
  return out;
}

bool is_glb(const std::string& path) {
  const std::string ext = core::logical_extension(path);
  return ext == ".glb" || ext == ".vrm";
}

// Refuses an output it cannot write, and an avatar it cannot dance on, before the song is
// analysed and danced, so a long song's work is not lost at the end. Returns the avatar's
// bytes (read once, exported onto at the end), or "" for the mannequin.
std::string check_outputs(const DanceOptions& o) {
  bool glb = false;
  for (const std::string& out : o.out) {
    const std::string ext = core::logical_extension(out);
    if (ext != ".bvh" && !is_glb(out)) fail(out, "an output must end in .bvh, .glb or .vrm");
    if (is_glb(out) && std::filesystem::path(out).extension() == ".gz")
      fail(out, "a GLB output is not compressed: leave out the .gz");
    glb = glb || is_glb(out);
  }
  if (o.avatar.empty()) return {};
  if (!glb) fail(o.avatar, "--avatar needs a .glb output (-o dance.glb)");
  motion::Motion rest = motion::Motion::with_size(1, motion::canonical::kJointCount, 30.0f);
  rest.root_translation[0] = motion::canonical::skeleton().offsets[0];
  std::string bytes = core::read_file(o.avatar, std::size_t{256} << 20);
  motion::export_glb(rest, std::as_bytes(std::span(bytes.data(), bytes.size())), o.avatar);
  return bytes;
}

// The face channel for the GLB: the VRM presets (for VRM expressions) and their ARKit blend
// shapes (for avatars with those morph targets), frame by frame.
motion::FaceTrack face_track(const std::vector<synth::FaceWeights>& faces) {
  motion::FaceTrack t;
  for (const std::string_view n : synth::kExpressionNames) t.names.emplace_back(n);
  for (const std::string_view n : synth::kArkitNames) t.names.emplace_back(n);
  t.weights.reserve(faces.size() * t.names.size());
  for (const synth::FaceWeights& w : faces) {
    t.weights.insert(t.weights.end(), w.begin(), w.end());
    const auto arkit = synth::to_arkit(w);
    t.weights.insert(t.weights.end(), arkit.begin(), arkit.end());
  }
  return t;
}

void run(const DanceOptions& o) {
  const std::string avatar = check_outputs(o);
  motion::Library library = motion::load_library(o.library);
  // Segments first: a routine's own motion file is appended to the library below and plays
  // only as that routine, never as improvisation material.
  const std::vector<synth::Segment> segments = synth::cut_segments(library);
  synth::RoutineSet routines;
  if (!o.routines.empty())
    routines = synth::bind_routines(
        synth::load_routines(o.routines, core::resolve_data_dir(o.data)), library);
  const auto transitions = std::make_shared<inbetween::TransitionGenerator>(
      o.weights.empty() ? inbetween::default_transition_weights()
                        : std::filesystem::path(o.weights));
  const auto models = analysis::load_analyzer_models(core::resolve_models_dir(o.models));
  const audio::AudioBuffer buffer = audio::decode_file(o.song);
  const std::vector<float> mono = audio::to_mono(buffer);
  const std::vector<analysis::Descriptor> hops =
      analysis::analyze_samples(mono, buffer.sample_rate, models);
  Located located;
  if (!routines.routines.empty())
    located = locate_hops(routines.tracks, mono, buffer.sample_rate, hops);

  synth::SynthOptions options;
  options.seed = o.seed;
  synth::Synthesizer dancer(library, segments, transitions, options);
  dancer.set_routines(routines.routines);
  const double fps = 30.0;
  const int frames = static_cast<int>(buffer.duration_s() * fps);
  nlohmann::json timeline = nlohmann::json::array();
  synth::Activity last = dancer.activity();
  int last_segment = -1, last_routine = -1;
  // Per routine: the frames that showed its clip, and how far each was from the song position
  // the locator gave (its last answer, carried on to the frame's time).
  struct Played {
    int first = -1, last = -1;
    double first_song_s = 0, last_song_s = 0;
    double error_sum = 0, error_max = 0;
    int frames = 0;
  };
  std::vector<Played> played(routines.routines.size());
  std::size_t next_hop = 0;
  std::optional<analysis::SongMatch> song;
  std::vector<synth::FaceWeights> faces;
  const motion::Motion out = synth::dance_offline(
      dancer, hops, frames,
      [&](int f) {
        // The routine from its entry transition's first frame on (routine() is >= 0 from the
        // planning, while the old segment still plays its lead frames).
        const int r = dancer.current_segment() < 0 ? dancer.routine() : -1;
        if (dancer.activity() != last || dancer.current_segment() != last_segment ||
            r != last_routine) {
          last = dancer.activity();
          last_segment = dancer.current_segment();
          last_routine = r;
          nlohmann::json e = {{"frame", f},
                              {"time_s", f / fps},
                              {"activity", synth::to_string(last)},
                              {"rate", dancer.rate()}};
          if (r >= 0 && last != synth::Activity::kTransition) {
            const synth::BoundRoutine& b = routines.routines[static_cast<std::size_t>(r)];
            e["activity"] = "routine:" + b.name;
            e["clip"] = library.clips[static_cast<std::size_t>(b.clip)].info.name;
          } else if (last_segment >= 0) {
            const synth::Segment& s = segments[static_cast<std::size_t>(last_segment)];
            e["clip"] = library.clips[static_cast<std::size_t>(s.clip)].info.name;
            e["clip_frames"] = {s.begin, s.end};
            e["style"] = s.style;
            e["pulse_bpm"] = s.pulse_bpm;
          }
          timeline.push_back(std::move(e));
        }
        while (next_hop < located.songs.size() && hops[next_hop].time_s <= f / fps)
          song = located.songs[next_hop++];
        if (r >= 0 && song &&
            dancer.shown_clip() == routines.routines[static_cast<std::size_t>(r)].clip) {
          const synth::BoundRoutine& b = routines.routines[static_cast<std::size_t>(r)];
          Played& p = played[static_cast<std::size_t>(r)];
          const double at = song->position_s + (f / fps - song->time_s);  // song time of frame f
          if (p.first < 0) p.first = f, p.first_song_s = at;
          p.last = f, p.last_song_s = at;
          const double want = (b.clip_start_s + at - b.start_s) * fps;
          const double err = std::abs(dancer.shown_frame() - want) / fps;
          p.error_sum += err, p.error_max = std::max(p.error_max, err), ++p.frames;
        }
      },
      located.songs, &faces);
  std::string written;
  const motion::GlbExportOptions glb_options = {.face = face_track(faces)};
  std::optional<motion::GlbExport> glb;  // one export for every .glb output
  for (const std::string& path : o.out) {
    if (is_glb(path)) {
      if (!glb)
        glb = avatar.empty()
                  ? motion::export_glb(out, glb_options)
                  : motion::export_glb(out, std::as_bytes(std::span(avatar.data(), avatar.size())),
                                       o.avatar, glb_options);
      core::write_file_atomic(path, glb->bytes);
      const motion::GlbExport& e = *glb;
      written += " " + path + " (" + (o.avatar.empty() ? std::string("mannequin") : o.avatar) +
                 ", " + std::to_string(e.animated_bones) + " bones, " +
                 std::to_string(e.face_targets) + " face morphs)";
    } else {
      motion::export_bvh(path, motion::canonical::skeleton(), out);
      written += " " + path;
    }
  }
  std::cerr << "dance: " << frames << " frames (" << buffer.duration_s() << " s), "
            << dancer.transitions().size() << " transitions"
            << (transitions->learned() ? "" : " (SLERP fallback)") << " ->" << written << "\n";
  nlohmann::json routine_report = nlohmann::json::array();
  for (std::size_t i = 0; i < played.size(); ++i) {
    const synth::BoundRoutine& b = routines.routines[i];
    const Played& p = played[i];
    nlohmann::json j = {{"name", b.name},
                        {"audio", routines.tracks[static_cast<std::size_t>(b.track)].path.string()},
                        {"start_s", b.start_s},
                        {"end_s", b.end_s},
                        {"clip", library.clips[static_cast<std::size_t>(b.clip)].info.name},
                        {"played", p.first >= 0}};
    if (p.first >= 0) {
      j["first_frame_s"] = p.first / fps;
      j["last_frame_s"] = p.last / fps;
      // In song time: how far into the range the routine's first frame came, and how far
      // from its end the frame after its last one.
      j["entry_delay_s"] = p.first_song_s - b.start_s;
      j["exit_delay_s"] = p.last_song_s + 1 / fps - b.end_s;
      j["sync_error_mean_s"] = p.error_sum / p.frames;
      j["sync_error_max_s"] = p.error_max;
      std::cerr << "dance: routine " << b.name << " played " << p.first / fps << " .. "
                << (p.last + 1) / fps << " s, song time " << p.first_song_s << " .. "
                << p.last_song_s + 1 / fps << " s (range " << b.start_s << " .. " << b.end_s
                << " s)\n";
    } else {
      std::cerr << "dance: routine " << b.name << " did not play\n";
    }
    routine_report.push_back(std::move(j));
  }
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
    j["transitions"].push_back({{"frame", e.frame},
                                {"time_s", e.frame / fps},
                                {"reason", synth::reason_text(e)},
                                {"from_segment", e.from_segment},
                                {"to_segment", e.to_segment},
                                {"learned", e.learned}});
  j["music"] = nlohmann::json::array();
  for (std::size_t i = 0; i < hops.size(); ++i) {
    const analysis::Descriptor& d = hops[i];
    nlohmann::json h = {{"time_s", d.time_s},
                        {"type", analysis::to_string(d.type)},
                        {"tempo_bpm", d.tempo_bpm},
                        {"energy", d.energy},
                        {"cut", d.cut}};
    if (i < located.songs.size() && located.songs[i]) {
      const analysis::SongMatch& m = *located.songs[i];
      h["song"] = {{"track", routines.tracks[static_cast<std::size_t>(m.track)].name},
                   {"position_s", m.position_s + (d.time_s - m.time_s)},
                   {"bit_error_rate", m.bit_error_rate}};
    }
    j["music"].push_back(std::move(h));
  }
  if (!o.routines.empty()) {
    j["routines"] = routine_report;
    j["locator"] = {
        {"hops", hops.size()},
        {"matches", located.matches},
        {"ms_per_match", located.matches ? 1000 * located.seconds / located.matches : 0.0}};
  }
  const std::string text = j.dump(1);
  core::write_file_atomic(o.report, std::as_bytes(std::span<const char>(text)));
}

}  // namespace

void add_dance_command(CLI::App& app) {
  auto o = std::make_shared<DanceOptions>();
  auto* cmd =
      app.add_subcommand("dance", "Dance a whole audio file offline and export it as BVH or GLB");
  cmd->add_option("song", o->song, "Audio file (WAV, FLAC, OGG, MP3)")->required();
  cmd->add_option("-o,--out", o->out,
                  "File to write: .bvh (canonical skeleton) or .glb (the --avatar, or a "
                  "mannequin); may repeat")
      ->required()
      ->allow_extra_args(false);  // one file per -o, so the song may follow it
  cmd->add_option("--avatar", o->avatar,
                  "GLB or VRM avatar the .glb output dances on (default: a mannequin)");
  cmd->add_option("--report", o->report, "JSON timeline of segments, transitions and music");
  cmd->add_option("--seed", o->seed, "Random seed: the same seed dances the same dance");
  cmd->add_option("--library", o->library, "Library file (dancecraft library build)");
  cmd->add_option("--transition-weights", o->weights,
                  "Transition network weights (default: the repository's)");
  cmd->add_option("--models", o->models,
                  "Pretrained analyzer weights folder (default: ../shared/models)");
  cmd->add_option(
      "--routines", o->routines,
      "Folder of authored routines (*.json, e.g. the repository's routines/); default: none");
  cmd->add_option("--data", o->data, "Shared data folder the routines' paths may be relative to");
  cmd->callback([o] { run(*o); });
}

}  // namespace dancecraft::cli
