// How fast the dancer reacts to the music, and how different two seeds dance the same song.
//  - Start/stop: 6 s of silence, 20 s of a charted song, 6 s of silence, streamed through the
//    live analyzer and the synthesizer as `dancecraft dance` does. Delays from the music's
//    start to the analyzer's first music hop and to the dancer leaving idle; from its end to
//    the analyzer's first "none" hop and to the dancer's "silence" transition.
//  - Tempo change: 20 s of one charted song cut straight into 20 s of another of a different
//    tempo. Delays to the analyzer's tempo reaching the new one (within 8 %, at x1, x2 or x1/2),
//    to its Descriptor::cut, to the dancer's first transition for the change ("cut" or
//    "tempo"), to its first transition of any reason, and to its first "tempo" transition
//    with the reaction to cuts off (as before it existed). The cut falls on the analyzer's
//    0.3 s hop grid; the dancer's reaction is also given for the cut 0.1 s and 0.2 s later.
//  - Pause: the same pairs with 1-3 s of silence between them; delay to the analyzer reading
//    the second song's tempo, and its ACC1 over that song's first 10 s, against a fresh start.
//  - Cuts in songs: the first 60 s of every song; the share of the analyzer's cut flags the
//    dancer answers within 0.2 s and 1 s, its jumps a minute, and the jumps that come less
//    than 1 s after the previous transition ended; shipped options next to variants.
//  - Diversity: two seeds on the same song; mean distance between their root-relative joint
//    positions frame by frame, next to the same seed twice (0: deterministic) and, as a scale,
//    the distance between one dance and itself 4 s later.
// Usage: bench_reaction [--library build/library.dclib] [--data DIR] [--json]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "common/harness.hpp"
#include "dancecraft/analysis/analyzer.hpp"
#include "dancecraft/audio/audio_buffer.hpp"
#include "dancecraft/audio/decode.hpp"
#include "dancecraft/audio/resample.hpp"
#include "dancecraft/core/data_path.hpp"
#include "dancecraft/core/error.hpp"
#include "dancecraft/motion/canonical.hpp"
#include "dancecraft/motion/forward_kinematics.hpp"
#include "dancecraft/synth/synthesizer.hpp"
#include "synth/charted_songs.hpp"

using namespace dancecraft;
namespace fs = std::filesystem;

namespace {

constexpr double kRate = 44100;

std::vector<float> excerpt(const fs::path& file, double start_s, double seconds) {
  const audio::AudioBuffer b = audio::decode_file(file);
  std::vector<float> mono = audio::resample(audio::to_mono(b), b.sample_rate, kRate);
  const auto first = std::min(mono.size(), static_cast<std::size_t>(start_s * kRate));
  const auto n = std::min(mono.size() - first, static_cast<std::size_t>(seconds * kRate));
  return {mono.begin() + static_cast<std::ptrdiff_t>(first),
          mono.begin() + static_cast<std::ptrdiff_t>(first + n)};
}

struct Run {
  std::vector<analysis::Descriptor> hops;
  std::vector<synth::TransitionEvent> events;
  motion::Motion dance;
};

struct World {
  const motion::Library& library;
  const std::vector<synth::Segment>& segments;
  std::shared_ptr<const inbetween::TransitionGenerator> transitions;
  std::shared_ptr<const analysis::AnalyzerModels> models;

  Run dance(const std::vector<float>& audio, std::uint64_t seed, bool react_to_cuts = true) const {
    synth::SynthOptions o;
    o.seed = seed;
    o.react_to_cuts = react_to_cuts;
    const int frames = static_cast<int>(static_cast<double>(audio.size()) / kRate * 30.0);
    return dance(analysis::analyze_samples(audio, kRate, models), frames, o);
  }
  Run dance(std::vector<analysis::Descriptor> hops, int frames,
            const synth::SynthOptions& o) const {
    Run r;
    r.hops = std::move(hops);
    synth::Synthesizer dancer(library, segments, transitions, o);
    r.dance = synth::dance_offline(dancer, r.hops, frames);
    r.events = dancer.transitions();
    return r;
  }
};

bool near_tempo(double got, double want) {
  for (double k : {1.0, 2.0, 0.5})
    if (std::abs(got * k - want) <= 0.08 * want) return true;
  return false;
}

// Mean distance (m) between root-relative joint positions of two dances over frames [a, b).
double pose_distance(const motion::Motion& x, int x0, const motion::Motion& y, int y0, int frames) {
  const auto& sk = motion::canonical::skeleton();
  std::vector<Transform> wx(static_cast<std::size_t>(sk.size())),
      wy(static_cast<std::size_t>(sk.size()));
  double sum = 0;
  int n = 0;
  for (int f = 0; f < frames; ++f) {
    if (x0 + f >= x.num_frames || y0 + f >= y.num_frames) break;
    motion::forward_kinematics(sk, x, x0 + f, wx);
    motion::forward_kinematics(sk, y, y0 + f, wy);
    for (std::size_t j = 1; j < wx.size(); ++j) {
      // Root-relative and yaw-free would be stricter; root-relative already ignores where on
      // the floor each dancer stands.
      const Vec3 a = wx[j].translation - wx[0].translation,
                 b = wy[j].translation - wy[0].translation;
      sum += (a - b).norm();
      ++n;
    }
  }
  return n > 0 ? sum / n : 0;
}

}  // namespace

int main(int argc, char** argv) {
  bench::Cli cli("bench_reaction", "Reaction to music start, stop and tempo change; diversity");
  std::string library_path = "build/library.dclib";
  std::optional<std::string> data_flag;
  cli.app.add_option("--library", library_path, "motion library");
  cli.app.add_option("--data", data_flag, "data directory (default: the shared data)");
  if (const auto rc = cli.parse(argc, argv)) return *rc;
  const bool json = cli.json;
  cli.start(1);
  try {
    const fs::path data = core::resolve_data_dir(data_flag);
    const motion::Library library = motion::load_library(library_path);
    const std::vector<synth::Segment> segments = synth::cut_segments(library);
    const World w{
        library, segments,
        std::make_shared<inbetween::TransitionGenerator>(inbetween::default_transition_weights()),
        analysis::load_analyzer_models(core::resolve_models_dir(std::nullopt))};
    std::vector<bench::Charted> songs;
    for (const bench::Charted& s : bench::charted_songs(data / "audio-examples/tempo.csv"))
      if (s.duration >= 45) songs.push_back(s);
    if (songs.size() < 2) fail("bench_reaction", "needs two charted songs of 45 s or more");

    nlohmann::json out;
    // --- start and stop ---
    nlohmann::json starts = nlohmann::json::array();
    if (!json)
      std::printf("%-44s %12s %12s %12s %12s\n", "start/stop (delays in s)", "heard start",
                  "danced", "heard stop", "to idle");
    std::vector<double> danced_all, idle_all;
    for (const bench::Charted& s : songs) {
      std::vector<float> audio(static_cast<std::size_t>(6 * kRate), 0.0f);
      const std::vector<float> music = excerpt(data / "audio-examples" / s.file, 20, 20);
      audio.insert(audio.end(), music.begin(), music.end());
      audio.resize(audio.size() + static_cast<std::size_t>(6 * kRate), 0.0f);
      const Run r = w.dance(audio, 1);
      const double t_on = 6, t_off = 6 + static_cast<double>(music.size()) / kRate;
      double heard = -1, heard_stop = -1, danced = -1, idle = -1;
      for (const auto& d : r.hops) {
        if (heard < 0 && d.time_s >= t_on && d.type != analysis::MusicType::kNone)
          heard = d.time_s - t_on;
        if (heard_stop < 0 && d.time_s >= t_off && d.type == analysis::MusicType::kNone)
          heard_stop = d.time_s - t_off;
      }
      // The dancer reacts when its transition out of idle (or back to it) starts showing;
      // idle-to-idle transitions at a segment's end are not reactions.
      for (const auto& e : r.events) {
        const double t = static_cast<double>(e.frame) / 30.0;
        if (danced < 0 && t >= t_on && e.reason == synth::SwitchReason::kMusicStarted)
          danced = t - t_on;
        if (idle < 0 && t >= t_off && e.reason == synth::SwitchReason::kSilence) idle = t - t_off;
      }
      if (danced >= 0) danced_all.push_back(danced);
      if (idle >= 0) idle_all.push_back(idle);
      starts.push_back({{"song", s.file},
                        {"heard_start_s", heard},
                        {"danced_s", danced},
                        {"heard_stop_s", heard_stop},
                        {"to_idle_s", idle}});
      if (!json)
        std::printf("%-44s %12.2f %12.2f %12.2f %12.2f\n", s.file.c_str(), heard, danced,
                    heard_stop, idle);
    }
    out["start_stop"] = starts;
    // --- tempo changes ---
    nlohmann::json changes = nlohmann::json::array();
    if (!json)
      std::printf("%-44s %12s %12s %12s %12s %12s %12s %12s %12s\n", "tempo change (delays in s)",
                  "BPM", "heard", "cut heard", "reacted", "any jump", "no cut rule", "reacted +0.1",
                  "reacted +0.2");
    for (std::size_t i = 0; i < songs.size(); ++i) {
      const bench::Charted& a = songs[i];
      const bench::Charted& b = songs[(i + 2) % songs.size()];
      if (near_tempo(a.bpm, b.bpm)) continue;  // not a change the dancer must react to
      std::vector<float> audio = excerpt(data / "audio-examples" / a.file, 20, 20);
      const double cut = static_cast<double>(audio.size()) / kRate;
      const std::vector<float> second = excerpt(data / "audio-examples" / b.file, 20, 20);
      audio.insert(audio.end(), second.begin(), second.end());
      const Run r = w.dance(audio, 1);
      // The same without the dancer's reaction to cuts (before 2026-12-22), side by side.
      double reacted_without = -1;
      for (const auto& e : w.dance(audio, 1, false).events) {
        const double t = static_cast<double>(e.frame) / 30.0;
        if (reacted_without < 0 && t >= cut && e.reason == synth::SwitchReason::kTempo)
          reacted_without = t - cut;
      }
      // heard: the analyzer's tempo reaches the new song's; cut heard: its Descriptor::cut;
      // reacted: the dancer's first jump for the change itself ("cut" or "tempo"); any jump:
      // its first jump of any reason (a random one may come first).
      // The first Descriptor::cut and the first jump for the change after `at`, in a run.
      const auto cut_reaction = [](const Run& run, double at) {
        std::pair<double, double> found{-1, -1};  // (cut heard, reacted)
        for (const auto& d : run.hops)
          if (found.first < 0 && d.time_s >= at && d.cut) found.first = d.time_s - at;
        for (const auto& e : run.events) {
          const double t = static_cast<double>(e.frame) / 30.0;
          const bool answer =
              e.reason == synth::SwitchReason::kCut || e.reason == synth::SwitchReason::kTempo;
          if (found.second < 0 && t >= at && answer) found.second = t - at;
        }
        return found;
      };
      const auto [cut_heard, reacted] = cut_reaction(r, cut);
      double heard = -1, jumped = -1;
      for (const auto& d : r.hops)
        if (heard < 0 && d.time_s >= cut && d.tempo_bpm > 0 && near_tempo(d.tempo_bpm, b.bpm))
          heard = d.time_s - cut;
      for (const auto& e : r.events) {
        const double t = static_cast<double>(e.frame) / 30.0;
        if (jumped < 0 && t >= cut) jumped = t - cut;
      }
      // The analyzer hops every 0.3 s, and the cut above falls on a hop's grid point. Live, it
      // falls anywhere: the same cut 0.1 s and 0.2 s later (more of the first song before it).
      nlohmann::json by_phase = nlohmann::json::array(
          {{{"phase_s", 0.0}, {"cut_heard_s", cut_heard}, {"reacted_s", reacted}}});
      std::vector<double> phase_reacted = {reacted};
      for (double phase : {0.1, 0.2}) {
        std::vector<float> shifted =
            excerpt(data / "audio-examples" / a.file, 20 - phase, 20 + phase);
        const double cut_p = static_cast<double>(shifted.size()) / kRate;
        shifted.insert(shifted.end(), second.begin(), second.end());
        const auto [heard_p, reacted_p] = cut_reaction(w.dance(shifted, 1), cut_p);
        by_phase.push_back(
            {{"phase_s", phase}, {"cut_heard_s", heard_p}, {"reacted_s", reacted_p}});
        phase_reacted.push_back(reacted_p);
      }
      const std::string name = a.file.substr(0, 20) + " -> " + b.file.substr(0, 20);
      char bpm[32];
      std::snprintf(bpm, sizeof bpm, "%.0f->%.0f", a.bpm, b.bpm);
      changes.push_back({{"from", a.file},
                         {"to", b.file},
                         {"from_bpm", a.bpm},
                         {"to_bpm", b.bpm},
                         {"heard_s", heard},
                         {"cut_heard_s", cut_heard},
                         {"reacted_s", reacted},
                         {"jumped_s", jumped},
                         {"reacted_without_cuts_s", reacted_without},
                         {"by_hop_phase", by_phase}});
      if (!json)
        std::printf("%-44s %12s %12.2f %12.2f %12.2f %12.2f %12.2f %12.2f %12.2f\n", name.c_str(),
                    bpm, heard, cut_heard, reacted, jumped, reacted_without, phase_reacted[1],
                    phase_reacted[2]);
    }
    out["tempo_change"] = changes;
    // --- a pause between two songs ---
    // The same pairs with a short silence between them, as a player leaves between tracks:
    // how long until the analyzer reads the second song's tempo (three hops in a row), and
    // its ACC1 over the second song's first 10 s, against the same song after 26 s of silence
    // and no first song (a fresh start). The comb looks back 5 s, so a pause shorter than that must
    // not let the first song's beats into the second's tempo.
    nlohmann::json pauses = nlohmann::json::array();
    if (!json)
      std::printf("%-44s %12s %12s %12s\n", "pause between songs", "pause s", "tempo after",
                  "ACC1 10 s");
    for (std::size_t i = 0; i < songs.size(); ++i) {
      const bench::Charted& a = songs[i];
      const bench::Charted& b = songs[(i + 2) % songs.size()];
      if (near_tempo(a.bpm, b.bpm)) continue;
      const std::vector<float> first = excerpt(data / "audio-examples" / a.file, 20, 20);
      const std::vector<float> second = excerpt(data / "audio-examples" / b.file, 20, 20);
      for (double pause : {1.0, 2.0, 3.0, 6.0}) {
        std::vector<float> audio = first;
        if (pause >= 6.0)
          audio.assign(static_cast<std::size_t>(20 * kRate), 0.0f);  // fresh: no first song
        audio.resize(audio.size() + static_cast<std::size_t>(pause * kRate), 0.0f);
        const double start = static_cast<double>(audio.size()) / kRate;
        audio.insert(audio.end(), second.begin(), second.end());
        const std::vector<analysis::Descriptor> hops =
            analysis::analyze_samples(audio, kRate, w.models);
        double followed = -1;
        int run = 0, hits = 0, scored = 0;
        for (const auto& d : hops) {
          if (d.time_s < start) continue;
          run = d.tempo_bpm > 0 && near_tempo(d.tempo_bpm, b.bpm) ? run + 1 : 0;
          if (followed < 0 && run == 3) followed = d.time_s - 0.6 - start;
          if (d.time_s < start + 10) {
            ++scored;
            hits += d.tempo_bpm > 0 && std::abs(d.tempo_bpm - b.bpm) <= 0.04 * b.bpm;
          }
        }
        const double acc1 = scored > 0 ? 100.0 * hits / scored : 0;
        const std::string name = (pause >= 6.0 ? std::string("(fresh)") : a.file.substr(0, 20)) +
                                 " -> " + b.file.substr(0, 20);
        pauses.push_back({{"from", pause >= 6.0 ? "" : a.file},
                          {"to", b.file},
                          {"pause_s", pause},
                          {"tempo_after_s", followed},
                          {"acc1_first_10s", acc1}});
        if (!json) std::printf("%-44s %12.1f %12.2f %12.1f\n", name.c_str(), pause, followed, acc1);
      }
    }
    out["pause"] = pauses;
    // --- cuts inside whole songs ---
    // Every song of audio-examples, its first 60 s: how many of the analyzer's cut flags the
    // dancer answers with a jump within 0.2 s (at the lead) and within 1 s, how often it jumps,
    // and how many jumps come less than 1 s after the previous transition ended (a segment
    // barely seen). The shipped options, side by side with a wait after a jump
    // (min_cut_segment_s), with no interrupt of a jump picked for the old music, and with
    // cuts ignored.
    struct Variant {
      const char* name;
      bool react;
      float min_segment_s;
      bool interrupt;
    };
    const synth::SynthOptions shipped;
    const Variant variants[] = {
        {"shipped", shipped.react_to_cuts, shipped.min_cut_segment_s, shipped.cut_interrupts_jumps},
        {"wait 0.5 s after a jump", true, 0.5f, true},
        {"wait 1 s after a jump", true, 1.0f, true},
        {"no interrupt", true, 0.0f, false},
        {"wait 1 s, no interrupt", true, 1.0f, false},
        {"cuts ignored", false, 0.0f, false}};
    std::vector<std::pair<std::vector<analysis::Descriptor>, int>> whole;
    for (const auto& entry : fs::directory_iterator(data / "audio-examples")) {
      const std::string ext = entry.path().extension().string();
      if (ext != ".ogg" && ext != ".mp3" && ext != ".flac" && ext != ".wav") continue;
      const std::vector<float> audio = excerpt(entry.path(), 0, 60);
      whole.emplace_back(analysis::analyze_samples(audio, kRate, w.models),
                         static_cast<int>(static_cast<double>(audio.size()) / kRate * 30.0));
    }
    nlohmann::json answers = nlohmann::json::array();
    if (!json)
      std::printf("%-28s %8s %10s %10s %10s %12s\n", "cuts in songs (first 60 s)", "flags",
                  "<=0.2 s %", "<=1 s %", "jumps/min", "<1 s apart %");
    for (const Variant& v : variants) {
      int flags = 0, fast = 0, within = 0, jumps = 0, close = 0;
      double minutes = 0;
      for (const auto& [hops, frames] : whole) {
        synth::SynthOptions o;
        o.react_to_cuts = v.react;
        o.min_cut_segment_s = v.min_segment_s;
        o.cut_interrupts_jumps = v.interrupt;
        const Run r = w.dance(hops, frames, o);
        minutes += frames / 1800.0;
        jumps += static_cast<int>(r.events.size());
        for (std::size_t i = 1; i < r.events.size(); ++i)
          close += r.events[i].frame - r.events[i - 1].frame < 30 + 30;
        for (const auto& d : r.hops) {
          if (!d.cut) continue;
          ++flags;
          for (const auto& e : r.events) {
            const double delay = static_cast<double>(e.frame) / 30.0 - d.time_s;
            if (delay < 0) continue;
            fast += delay <= 0.2 + 1e-6;
            within += delay <= 1.0 + 1e-6;
            break;
          }
        }
      }
      const double pf = flags ? 100.0 * fast / flags : 0, pw = flags ? 100.0 * within / flags : 0;
      const double rate = minutes > 0 ? jumps / minutes : 0, pc = jumps ? 100.0 * close / jumps : 0;
      answers.push_back({{"variant", v.name},
                         {"flags", flags},
                         {"answered_0_2s_pct", pf},
                         {"answered_1s_pct", pw},
                         {"jumps_per_min", rate},
                         {"jumps_under_1s_apart_pct", pc}});
      if (!json)
        std::printf("%-28s %8d %10.1f %10.1f %10.2f %12.1f\n", v.name, flags, pf, pw, rate, pc);
    }
    out["cuts_in_songs"] = answers;
    // --- diversity ---
    nlohmann::json diversity = nlohmann::json::array();
    if (!json)
      std::printf("%-44s %12s %12s %12s\n", "diversity (mean joint distance, m)", "seed 1 v 2",
                  "seed 1 v 1", "self +4 s");
    for (const bench::Charted& s : songs) {
      std::vector<float> audio = excerpt(data / "audio-examples" / s.file, 0, 40);
      const Run r1 = w.dance(audio, 1), r1b = w.dance(audio, 1), r2 = w.dance(audio, 2);
      const int from = 8 * 30, frames = r1.dance.num_frames - from;  // past the first idle seconds
      const double d12 = pose_distance(r1.dance, from, r2.dance, from, frames);
      const double d11 = pose_distance(r1.dance, from, r1b.dance, from, frames);
      const double self = pose_distance(r1.dance, from, r1.dance, from + 120, frames - 120);
      diversity.push_back({{"song", s.file},
                           {"seed1_vs_seed2_m", d12},
                           {"seed1_vs_seed1_m", d11},
                           {"self_4s_later_m", self}});
      if (!json) std::printf("%-44s %12.3f %12.3f %12.3f\n", s.file.c_str(), d12, d11, self);
    }
    out["diversity"] = diversity;
    if (json) cli.write_json(std::move(out));
  } catch (const Error& e) {
    std::cerr << "bench_reaction: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
