// Library benchmark: build and load times, and retarget quality per source against two
// baselines in the same run:
//   unscaled  - hips path copied as is (no leg-length scaling), no foot locking
//   retarget  - bone directions + leg-length root scaling
//   +lock     - the same plus foot locking (what the library stores)
// Usage: bench_library [--data DIR] [--json]
#include <chrono>
#include <cstdio>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

#include "dancecraft/core/data_path.hpp"
#include "dancecraft/core/error.hpp"
#include "dancecraft/core/file_io.hpp"
#include "dancecraft/motion/bvh.hpp"
#include "dancecraft/motion/canonical.hpp"
#include "dancecraft/motion/foot_lock.hpp"
#include "dancecraft/motion/library_build.hpp"
#include "dancecraft/motion/retarget.hpp"

using namespace dancecraft;
using namespace dancecraft::motion;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

struct Variant {
  double bone = 0, skate = 0, frames = 0;
};
struct SourceRow {
  double src_skate = 0, frames = 0;
  std::map<std::string, Variant> v;
};

}  // namespace

int main(int argc, char** argv) {
  std::optional<std::string> data_flag;
  bool json = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--json") json = true;
    else if (a == "--data" && i + 1 < argc) data_flag = argv[++i];
    else { std::fprintf(stderr, "usage: bench_library [--data DIR] [--json]\n"); return 2; }
  }
  try {
    const auto data = core::resolve_data_dir(data_flag);
    const unsigned threads = std::max(1u, std::thread::hardware_concurrency());
    auto t0 = Clock::now();
    BuildResult built = build_library(data, threads);
    const double build_s = seconds_since(t0);
    const auto path = std::filesystem::temp_directory_path() / "bench_library.dclib";
    t0 = Clock::now();
    save_library(built.library, path);
    const double save_s = seconds_since(t0);
    t0 = Clock::now();
    const Library loaded = load_library(path);
    const double load_s = seconds_since(t0);
    const auto bytes = std::filesystem::file_size(path);
    // Baseline for load: parsing the dance BVH sources again (BVH only) (what a server would do without a library).
    t0 = Clock::now();
    long parsed_frames = 0;
    for (const SourceFile& f : list_sources(data))
      if (f.info.kind == ClipKind::kDance && core::logical_extension(f.path) == ".bvh")
        parsed_frames += import_bvh(f.path).motion.num_frames;
    const double parse_dance_s = seconds_since(t0);
    double dance_frames_lib = 0;
    for (const auto& c : loaded.clips) if (c.info.kind == ClipKind::kDance) dance_frames_lib += c.motion.num_frames;

    // Quality variants on every clip (re-fitting from the targets the build used).
    std::map<std::string, SourceRow> rows;
    for (const SourceFile& f : list_sources(data)) {
      if (f.info.kind == ClipKind::kTransitionCorpus && f.info.name.find("_001") == std::string::npos) continue;
      PoseTargets t;
      try {
        t = resample_targets(source_targets(f), 30.0f);
      } catch (const Error&) { continue; }
      SourceRow& row = rows[f.source];
      const double w = t.num_frames;
      row.frames += w;
      row.src_skate += w * foot_skate(t).mean_slide_cm;
      FitOptions unscaled;
      unscaled.scale_root_by_leg_length = false;
      Motion m = fit_to_targets(t, unscaled);
      auto add = [&](const char* name, const Motion& mm) {
        Variant& v = row.v[name];
        v.frames += w;
        v.bone += w * bone_direction_error_deg(t, canonical::skeleton(), mm);
        v.skate += w * foot_skate(canonical::skeleton(), mm).mean_slide_cm;
      };
      add("unscaled", m);
      m = fit_to_targets(t);
      add("retarget", m);
      lock_feet(canonical::skeleton(), m, detect_contacts(t));
      add("+lock", m);
    }
    nlohmann::json j;
    j["build_seconds"] = build_s;
    j["threads"] = threads;
    j["save_seconds"] = save_s;
    j["load_seconds"] = load_s;
    j["library_bytes"] = bytes;
    j["clips"] = loaded.clips.size();
    j["rejected"] = built.rejected.size();
    j["baseline_parse_dance_sources_seconds"] = parse_dance_s;
    j["dance_frames_in_library"] = dance_frames_lib;
    for (auto& [src, row] : rows) {
      j["quality"][src]["frames_30fps"] = row.frames;
      j["quality"][src]["source_skate_cm"] = row.src_skate / row.frames;
      for (auto& [name, v] : row.v) {
        j["quality"][src][name]["bone_direction_error_deg"] = v.bone / v.frames;
        j["quality"][src][name]["skate_cm"] = v.skate / v.frames;
      }
    }
    if (json) {
      std::cout << j.dump(2) << "\n";
      return 0;
    }
    std::printf("library: %zu clips, %.1f MB; build %.2f s (%u threads), save %.3f s, load %.3f s\n",
                loaded.clips.size(), bytes / 1e6, build_s, threads, save_s, load_s);
    std::printf("baseline: parsing the dance sources' BVH again takes %.3f s (%ld source frames)\n\n",
                parse_dance_s, parsed_frames);
    std::printf("%-20s %9s %10s | %-22s | %-22s | %-22s\n", "source", "frames", "src skate",
                "unscaled: bone° skate", "retarget: bone° skate", "+lock: bone° skate");
    for (auto& [src, row] : rows) {
      std::printf("%-20s %9.0f %10.3f", src.c_str(), row.frames, row.src_skate / row.frames);
      for (const char* name : {"unscaled", "retarget", "+lock"}) {
        const Variant& v = row.v[name];
        std::printf(" | %10.2f %10.3f", v.bone / v.frames, v.skate / v.frames);
      }
      std::printf("\n");
    }
    std::printf("\n(skate: cm of sliding per contact frame at 30 fps; bone°: mean world bone-direction error)\n");
  } catch (const Error& e) {
    std::fprintf(stderr, "bench_library: %s\n", e.what());
    return 1;
  }
  return 0;
}
