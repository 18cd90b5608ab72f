// dancecraft library build | info | add
#include <cstdio>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "commands.hpp"
#include "dancecraft/core/data_path.hpp"
#include "dancecraft/core/error.hpp"
#include "dancecraft/motion/library_build.hpp"

namespace dancecraft::cli {

namespace {

using motion::ClipKind;
using motion::Library;

void progress_bar(const motion::BuildProgress& p) {
  // One line on stderr, redrawn; a log file (not a terminal) gets every tenth.
  static const bool tty = isatty(fileno(stderr));
  if (!tty && p.done % 100 != 0 && p.done != p.total) return;
  const int width = 40;
  const int filled = static_cast<int>(width * p.done / std::max<std::size_t>(p.total, 1));
  std::fprintf(stderr, "%s[%s%s] %zu/%zu %.*s%s", tty ? "\r" : "", std::string(filled, '#').c_str(),
               std::string(width - filled, '.').c_str(), p.done, p.total,
               static_cast<int>(std::min<std::size_t>(p.current.size(), 40)), p.current.data(),
               tty ? "\x1b[K" : "\n");
  if (tty && p.done == p.total) std::fputc('\n', stderr);
}

struct SourceFigures {
  int clips = 0;
  double minutes = 0, bone_err = 0, src_skate = 0, unlocked = 0, skate = 0, fit_err = 0;
  int fit_clips = 0;
};

// Per-source retarget figures, weighted by frames.
std::map<std::string, SourceFigures> figures_by_source(const Library& lib) {
  std::map<std::string, SourceFigures> out;
  std::map<std::string, double> frames;
  for (const auto& c : lib.clips) {
    auto& s = out[c.info.source];
    const double w = c.motion.num_frames;
    ++s.clips;
    s.minutes += c.duration_s() / 60.0;
    s.bone_err += w * c.info.bone_direction_error_deg;
    s.src_skate += w * c.info.source_skate_cm;
    s.unlocked += w * c.info.skate_unlocked_cm;
    s.skate += w * c.info.skate_cm;
    if (c.info.fit_error_cm >= 0) {
      s.fit_err += w * c.info.fit_error_cm;
      ++s.fit_clips;
    }
    frames[c.info.source] += w;
  }
  for (auto& [k, s] : out) {
    const double w = std::max(frames[k], 1.0);
    s.bone_err /= w;
    s.src_skate /= w;
    s.unlocked /= w;
    s.skate /= w;
    s.fit_err = s.fit_clips > 0 ? s.fit_err / w : -1;
  }
  return out;
}

nlohmann::json info_json(const Library& lib) {
  nlohmann::json clips = nlohmann::json::array();
  std::map<std::string, double> minutes_by_style, minutes_by_kind;
  double total_min = 0;
  for (const auto& c : lib.clips) {
    const auto& i = c.info;
    clips.push_back({{"name", i.name},
                     {"source", i.source},
                     {"licence", i.licence},
                     {"style", i.style},
                     {"content", i.content},
                     {"kind", motion::clip_kind_name(i.kind)},
                     {"frames", c.motion.num_frames},
                     {"fps", c.motion.fps},
                     {"duration_s", c.duration_s()},
                     {"music", i.music},
                     {"partner", i.partner},
                     {"robot_derived", i.robot_derived},
                     {"original", i.original},
                     {"bone_direction_error_deg", i.bone_direction_error_deg},
                     {"source_skate_cm", i.source_skate_cm},
                     {"skate_unlocked_cm", i.skate_unlocked_cm},
                     {"skate_cm", i.skate_cm},
                     {"fit_error_cm", i.fit_error_cm}});
    const double m = c.duration_s() / 60.0;
    if (i.kind == ClipKind::kDance) minutes_by_style[i.style] += m;
    minutes_by_kind[std::string(motion::clip_kind_name(i.kind))] += m;
    total_min += m;
  }
  nlohmann::json sources = nlohmann::json::object();
  for (const auto& [k, s] : figures_by_source(lib))
    sources[k] = {{"clips", s.clips},
                  {"minutes", s.minutes},
                  {"bone_direction_error_deg", s.bone_err},
                  {"source_skate_cm", s.src_skate},
                  {"skate_unlocked_cm", s.unlocked},
                  {"skate_cm", s.skate},
                  {"fit_error_cm", s.fit_err}};
  return {{"version", lib.file_version},
          {"clips", clips},
          {"totals",
           {{"clips", lib.clips.size()},
            {"minutes", total_min},
            {"minutes_by_kind", minutes_by_kind},
            {"dance_minutes_by_style", minutes_by_style}}},
          {"sources", sources}};
}

void print_summary(const Library& lib) {
  const auto j = info_json(lib);
  const auto& t = j["totals"];
  std::printf("%zu clips, %.1f min in all\n", lib.clips.size(), t["minutes"].get<double>());
  for (const auto& [kind, m] : t["minutes_by_kind"].items())
    std::printf("  %-18s %7.1f min\n", kind.c_str(), m.get<double>());
  std::printf("dance by style:\n");
  for (const auto& [style, m] : t["dance_minutes_by_style"].items())
    std::printf("  %-18s %7.1f min\n", style.c_str(), m.get<double>());
  std::printf(
      "\nretarget onto the canonical skeleton, per source (frame-weighted means;\n"
      "skating in cm of sliding per contact frame at 30 fps):\n");
  std::printf("  %-20s %6s %8s %12s %10s %10s %10s %9s\n", "source", "clips", "minutes",
              "bone dir °", "skate src", "retarget", "+lock", "fit cm");
  for (const auto& [k, s] : figures_by_source(lib)) {
    char fit[32] = "-";
    if (s.fit_err >= 0) std::snprintf(fit, sizeof fit, "%.2f", s.fit_err);
    std::printf("  %-20s %6d %8.1f %12.2f %10.3f %10.3f %10.3f %9s\n", k.c_str(), s.clips,
                s.minutes, s.bone_err, s.src_skate, s.unlocked, s.skate, fit);
  }
}

}  // namespace

void add_library_commands(CLI::App& app) {
  auto* lib = app.add_subcommand("library", "Build, inspect and extend the dance library");
  lib->require_subcommand(1);

  auto* build = lib->add_subcommand(
      "build", "Import every clip in the data folder onto the canonical skeleton");
  static std::optional<std::string> data;
  static std::string out = "build/library.dclib";
  static unsigned threads = std::max(1u, std::thread::hardware_concurrency());
  static bool json = false;
  build->add_option("--data", data,
                    "Shared data folder (default: $DANCECRAFT_DATA or ../shared/data)");
  build->add_option("--out,-o", out, "Library file to write");
  build->add_option("--threads,-j", threads, "Import threads");
  build->add_flag("--json", json, "Print the summary as JSON");
  build->callback([] {
    const auto dir = core::resolve_data_dir(data);
    std::fprintf(stderr, "building the dance library from %s\n", dir.c_str());
    auto result = motion::build_library(dir, threads, progress_bar);
    motion::save_library(result.library, out);
    if (json) {
      auto j = info_json(result.library);
      j["build_seconds"] = result.seconds;
      j["rejected"] = nlohmann::json::array();
      for (const auto& [p, why] : result.rejected)
        j["rejected"].push_back({{"file", p.string()}, {"reason", why}});
      std::cout << j.dump(2) << "\n";
      return;
    }
    std::printf("wrote %s in %.1f s\n", out.c_str(), result.seconds);
    print_summary(result.library);
    std::printf("\n%zu files rejected%s\n", result.rejected.size(),
                result.rejected.empty() ? "" : ":");
    for (const auto& [p, why] : result.rejected) std::printf("  %s\n", why.c_str());
  });

  auto* info = lib->add_subcommand("info", "Print a library's clips and totals");
  static std::string info_file;
  static bool info_json_flag = false;
  info->add_option("file", info_file, "Library file")->required();
  info->add_flag("--json", info_json_flag, "Print every clip and the totals as JSON");
  info->callback([] {
    const auto t0 = std::chrono::steady_clock::now();
    const Library l = motion::load_library(info_file);
    const double load_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (info_json_flag) {
      auto j = info_json(l);
      j["load_seconds"] = load_s;
      std::cout << j.dump(2) << "\n";
      return;
    }
    std::printf("%s (version %u, loaded in %.3f s)\n", info_file.c_str(), l.file_version, load_s);
    print_summary(l);
  });

  auto* add = lib->add_subcommand(
      "add", "Add a routine (BVH, GLB) to an existing library without rebuilding it");
  static std::string add_lib = "build/library.dclib", add_file;
  static motion::AddOptions add_opt;
  static std::string add_name;
  add->add_option("file", add_file, "Routine: .bvh(.gz), .glb, .gltf or .vrm")->required();
  add->add_option("--library,-l", add_lib, "Library file to extend (default build/library.dclib)");
  add->add_option("--style", add_opt.style, "Dance style of the routine")->required();
  add->add_option("--music", add_opt.music, "Paired music file");
  add->add_option("--name", add_name, "Clip name (default user/<file stem>)");
  add->callback([] {
    if (!add_name.empty()) add_opt.name = add_name;
    // The import (seconds for a long routine) runs before the library is locked; only the
    // read, the name check and the save hold the lock, so a concurrent add waits briefly and
    // neither loses its clip.
    auto clips = motion::import_user_file(add_file, add_opt);
    std::vector<std::string> lines;
    motion::update_library(add_lib, [&](Library& l) {
      for (auto& c : clips) {
        if (l.find(c.info.name) != nullptr)
          fail(add_lib,
               "already has a clip named " + c.info.name + " (choose another with --name)");
        char line[512];
        std::snprintf(line, sizeof line, "added %s: %d frames, %.1f s, bone-direction error %.2f°",
                      c.info.name.c_str(), c.motion.num_frames, c.duration_s(),
                      c.info.bone_direction_error_deg);
        lines.emplace_back(line);
        l.clips.push_back(std::move(c));
      }
    });
    for (const auto& line : lines) std::printf("%s\n", line.c_str());
  });
}

}  // namespace dancecraft::cli
