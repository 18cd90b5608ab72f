// Coverage, as the paper's Fig. 5: for music tempos 80-160 BPM in steps of 5, the synthesizer
// dances until it has made N transitions (default 1000); per dance clip, the fraction of its
// dance frames shown at least once (frames of idle stretches inside dance clips are idle
// material and counted apart), per tempo and over all tempos, and a PNG of every clip's frame
// histogram (red: never shown). The music's energy sweeps 0.1-0.9 over the hops (the lookup matches
// energy rank too) and no genre is heard, so every style is in play. Usage: bench_coverage
// [--library build/library.dclib] [--transitions N] [--png out.png] [--json]
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "common/harness.hpp"
#include "dancecraft/core/error.hpp"
#include "dancecraft/preview/contact_sheet.hpp"
#include "dancecraft/synth/synthesizer.hpp"

using namespace dancecraft;

int main(int argc, char** argv) {
  bench::Cli cli("bench_coverage", "Coverage of the dance clips over tempos 80-160 BPM");
  std::string library_path = "build/library.dclib", png;
  int transitions = 1000;
  cli.app.add_option("--library", library_path, "motion library");
  cli.app.add_option("--transitions", transitions, "transitions per tempo (at least 1)");
  cli.app.add_option("--png", png, "write the coverage picture here");
  if (const auto rc = cli.parse(argc, argv)) return *rc;
  const bool json = cli.json;
  transitions = std::max(1, transitions);
  cli.start(1);
  try {
    const motion::Library lib = motion::load_library(library_path);
    const std::vector<synth::Segment> segments = synth::cut_segments(lib);
    const auto g =
        std::make_shared<inbetween::TransitionGenerator>(inbetween::default_transition_weights());
    std::vector<int> dance_clips;
    for (std::size_t c = 0; c < lib.clips.size(); ++c)
      if (lib.clips[c].info.kind == motion::ClipKind::kDance)
        dance_clips.push_back(static_cast<int>(c));
    // The frames that are dance at all: inside some segment that is dance and not an idle
    // stretch (a robot standing before it starts is idle material, shown when there is no music).
    std::vector<std::vector<char>> dance_frame(lib.clips.size());
    for (int c : dance_clips)
      dance_frame[static_cast<std::size_t>(c)].assign(
          static_cast<std::size_t>(lib.clips[static_cast<std::size_t>(c)].motion.num_frames), 0);
    for (const synth::Segment& seg : segments)
      if (seg.dance && !seg.idle)
        for (int f = seg.begin; f < seg.end; ++f)
          dance_frame[static_cast<std::size_t>(seg.clip)][static_cast<std::size_t>(f)] = 1;
    const auto coverage = [&](int c, auto shown) {
      const auto& mask = dance_frame[static_cast<std::size_t>(c)];
      std::size_t n = 0, hit = 0;
      for (std::size_t f = 0; f < mask.size(); ++f)
        if (mask[f]) ++n, hit += shown(f) ? 1 : 0;
      return n > 0 ? static_cast<double>(hit) / static_cast<double>(n) : 1.0;
    };
    // counts[clip][frame] over all tempos; seen per tempo for the per-tempo figures.
    std::vector<std::vector<int>> counts(lib.clips.size());
    for (int c : dance_clips)
      counts[static_cast<std::size_t>(c)].assign(
          static_cast<std::size_t>(lib.clips[static_cast<std::size_t>(c)].motion.num_frames), 0);
    nlohmann::json per_tempo = nlohmann::json::array();
    if (!json)
      std::printf("%5s %12s %9s %14s %14s %10s\n", "BPM", "transitions", "frames", "mean coverage",
                  "min coverage", "clips > 0");
    for (int bpm = 80; bpm <= 160; bpm += 5) {
      synth::SynthOptions o;
      o.seed = static_cast<std::uint64_t>(bpm);
      synth::Synthesizer s(lib, segments, g, o);
      std::vector<std::vector<char>> seen(lib.clips.size());
      for (int c : dance_clips)
        seen[static_cast<std::size_t>(c)].assign(counts[static_cast<std::size_t>(c)].size(), 0);
      long frames = 0;
      for (long hop = 0; static_cast<int>(s.transitions().size()) < transitions + 1; ++hop) {
        analysis::Descriptor d;
        d.type = analysis::MusicType::kFast;
        d.tempo_bpm = static_cast<float>(bpm);
        d.energy = 0.1f + 0.8f * static_cast<float>((hop * 7) % 41) / 40.0f;
        s.update(d);
        for (int f = 0; f < 9; ++f, ++frames) {
          (void)s.next_frame();
          const int c = s.shown_clip();
          if (c >= 0 && !seen[static_cast<std::size_t>(c)].empty()) {
            seen[static_cast<std::size_t>(c)][static_cast<std::size_t>(s.shown_frame())] = 1;
            counts[static_cast<std::size_t>(c)][static_cast<std::size_t>(s.shown_frame())] += 1;
          }
        }
      }
      double mean = 0, lo = 1;
      int touched = 0;
      for (int c : dance_clips) {
        const auto& v = seen[static_cast<std::size_t>(c)];
        const double cov = coverage(c, [&](std::size_t f) { return v[f] != 0; });
        mean += cov;
        lo = std::min(lo, cov);
        touched += cov > 0;
      }
      mean /= static_cast<double>(dance_clips.size());
      per_tempo.push_back({{"bpm", bpm},
                           {"transitions", s.transitions().size() - 1},
                           {"frames", frames},
                           {"mean_coverage", mean},
                           {"min_coverage", lo},
                           {"clips_touched", touched}});
      if (!json)
        std::printf("%5d %12zu %9ld %13.1f%% %13.1f%% %6d/%zu\n", bpm, s.transitions().size() - 1,
                    frames, 100 * mean, 100 * lo, touched, dance_clips.size());
    }
    // Over all tempos together.
    double lo = 1, mean = 0, lo_all = 1, mean_all = 0;
    std::string worst;
    nlohmann::json per_clip = nlohmann::json::array();
    for (int c : dance_clips) {
      const auto& v = counts[static_cast<std::size_t>(c)];
      const double cov = coverage(c, [&](std::size_t f) { return v[f] > 0; });
      const double all_frames =
          static_cast<double>(std::count_if(v.begin(), v.end(), [](int k) { return k > 0; })) /
          static_cast<double>(v.size());
      mean += cov;
      mean_all += all_frames;
      lo_all = std::min(lo_all, all_frames);
      if (cov < lo) lo = cov, worst = lib.clips[static_cast<std::size_t>(c)].info.name;
      // The dance frames never shown, as [begin, end) runs: where a clip's coverage is lost.
      nlohmann::json never = nlohmann::json::array();
      const auto& mask = dance_frame[static_cast<std::size_t>(c)];
      for (std::size_t f = 0; f < v.size();) {
        if (!mask[f] || v[f] > 0) {
          ++f;
          continue;
        }
        std::size_t e = f;
        while (e < v.size() && mask[e] && v[e] == 0) ++e;
        never.push_back({f, e});
        f = e;
      }
      per_clip.push_back({{"clip", lib.clips[static_cast<std::size_t>(c)].info.name},
                          {"coverage", cov},
                          {"coverage_all_frames", all_frames},
                          {"frames", v.size()},
                          {"never_shown", never}});
    }
    mean /= static_cast<double>(dance_clips.size());
    mean_all /= static_cast<double>(dance_clips.size());
    if (!json)
      std::printf(
          "all tempos, dance frames: mean coverage %.1f%%, minimum %.1f%% (%s)\n"
          "all tempos, every frame (idle stretches too): mean %.1f%%, minimum %.1f%%; %s "
          "transitions\n",
          100 * mean, 100 * lo, worst.c_str(), 100 * mean_all, 100 * lo_all,
          g->learned() ? "network" : "SLERP-fallback");
    if (!png.empty()) {
      // One row of 4 px per dance clip, 600 px of normalised clip time; darker = shown more.
      const int W = 600, row = 4;
      preview::Image img;
      img.width = W;
      img.height = row * static_cast<int>(dance_clips.size());
      img.pixels.assign(static_cast<std::size_t>(img.width) * static_cast<std::size_t>(img.height),
                        0xffffffffu);
      for (std::size_t r = 0; r < dance_clips.size(); ++r) {
        const auto& v = counts[static_cast<std::size_t>(dance_clips[r])];
        const int peak = std::max(1, *std::max_element(v.begin(), v.end()));
        for (int x = 0; x < W; ++x) {
          const std::size_t f = std::min(v.size() - 1, static_cast<std::size_t>(x) * v.size() / W);
          const float t = static_cast<float>(v[f]) / static_cast<float>(peak);
          // Never shown: red; shown: white to dark blue by count.
          const std::uint32_t px =
              v[f] == 0 ? 0xffd03030u
                        : (0xff000000u | (static_cast<std::uint32_t>(230 * (1 - t)) << 16) |
                           (static_cast<std::uint32_t>(230 * (1 - t) + 10) << 8) | 200u);
          for (int y = 0; y < row - 1; ++y)
            img.pixels[(r * row + static_cast<std::size_t>(y)) * W + static_cast<std::size_t>(x)] =
                px;
        }
      }
      preview::write_png(img, png);
    }
    if (json)
      cli.write_json(
          nlohmann::json{{"per_tempo", per_tempo},
                         {"per_clip", per_clip},
                         {"mean_coverage", mean},
                         {"min_coverage", lo},
                         {"worst_clip", worst},
                         {"mean_coverage_all_frames", mean_all},
                         {"min_coverage_all_frames", lo_all},
                         {"transition_network", g->learned() ? "learned" : "slerp-fallback"}});
  } catch (const Error& e) {
    std::cerr << "bench_coverage: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
