// Library benchmark: build and load times, and retarget quality per source against two
// baselines in the same run:
//   unscaled  - hips path copied as is (no leg-length scaling), no foot locking
//   retarget  - bone directions + leg-length root scaling
//   +lock     - the same plus foot locking (what the library stores)
// and the head's and hands' roll against the source's, without and with the twist carried.
// Also the reference for the page's facing figure: in each captured dance, the share of frames
// whose chest faces within 60 degrees of the clip's own front (its mean chest heading).
// Usage: bench_library [--data DIR] [--json]
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

#include "common/harness.hpp"
#include "dancecraft/core/data_path.hpp"
#include "dancecraft/core/error.hpp"
#include "dancecraft/core/file_io.hpp"
#include "dancecraft/motion/bvh.hpp"
#include "dancecraft/motion/canonical.hpp"
#include "dancecraft/motion/foot_lock.hpp"
#include "dancecraft/motion/forward_kinematics.hpp"
#include "dancecraft/motion/library_build.hpp"
#include "dancecraft/motion/retarget.hpp"

using namespace dancecraft;
using namespace dancecraft::motion;
using Clock = std::chrono::steady_clock;

namespace {

// Frames of a clip whose chest heading lies within `half_deg` of the clip's mean heading.
int frames_facing_front(const Motion& m, float half_deg) {
  const Skeleton& sk = canonical::skeleton();
  std::vector<Transform> world(sk.size());
  std::vector<float> heading(static_cast<std::size_t>(m.num_frames));
  double sx = 0, sz = 0;
  for (int f = 0; f < m.num_frames; ++f) {
    forward_kinematics(sk, m, f, world);
    const Vec3 fwd = world[canonical::kUpperChest].rotation * Vec3::UnitZ();
    heading[static_cast<std::size_t>(f)] = std::atan2(fwd.x(), fwd.z());
    const double n = std::hypot(fwd.x(), fwd.z());
    if (n > 1e-6) {
      sx += fwd.x() / n;
      sz += fwd.z() / n;
    }
  }
  const float front = static_cast<float>(std::atan2(sx, sz));
  const float half = half_deg * 3.14159265f / 180;
  int in = 0;
  for (const float h : heading) in += std::abs(std::remainder(h - front, 2 * 3.14159265f)) <= half;
  return in;
}

double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

struct Variant {
  double bone = 0, skate = 0, frames = 0;
};
struct Twist {
  std::array<double, kTwistCount> before{}, after{}, frames{};
};
struct SourceRow {
  double src_skate = 0, frames = 0;
  Twist twist;
  std::map<std::string, Variant> v;
};

}  // namespace

int main(int argc, char** argv) {
  bench::Cli cli("bench_library", "Library build and load times, retarget quality, twist, facing");
  std::optional<std::string> data_flag;
  cli.app.add_option("--data", data_flag, "data directory (default: the shared data)");
  if (const auto rc = cli.parse(argc, argv)) return *rc;
  const bool json = cli.json;
  try {
    const auto data = core::resolve_data_dir(data_flag);
    const unsigned threads = std::max(1u, std::thread::hardware_concurrency());
    cli.start(threads);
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
    // Baseline for load: parsing the dance BVH sources again (BVH only) (what a server would do
    // without a library).
    t0 = Clock::now();
    long parsed_frames = 0;
    for (const SourceFile& f : list_sources(data))
      if (f.info.kind == ClipKind::kDance && core::logical_extension(f.path) == ".bvh")
        parsed_frames += import_bvh(f.path).motion.num_frames;
    const double parse_dance_s = seconds_since(t0);
    double dance_frames_lib = 0;
    for (const auto& c : loaded.clips)
      if (c.info.kind == ClipKind::kDance) dance_frames_lib += c.motion.num_frames;

    std::map<std::string, std::pair<double, double>> facing;  // source -> (frames facing, frames)
    for (const auto& c : loaded.clips) {
      if (c.info.kind != ClipKind::kDance) continue;
      auto& [in, all] = facing[c.info.source];
      in += frames_facing_front(c.motion, 60.0f);
      all += c.motion.num_frames;
    }

    // Quality variants on every clip (re-fitting from the targets the build used).
    std::map<std::string, SourceRow> rows;
    for (const SourceFile& f : list_sources(data)) {
      if (f.info.kind == ClipKind::kTransitionCorpus &&
          f.info.name.find("_001") == std::string::npos)
        continue;
      PoseTargets t;
      try {
        t = resample_targets(source_targets(f), 30.0f);
      } catch (const Error&) {
        continue;
      }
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
      FitOptions no_twist;
      no_twist.carry_twist = false;
      const auto before = twist_error_deg(t, canonical::skeleton(), fit_to_targets(t, no_twist));
      m = fit_to_targets(t);
      add("retarget", m);
      const auto after = twist_error_deg(t, canonical::skeleton(), m);
      for (int b = 0; b < kTwistCount; ++b) {
        if (before[b] < 0) continue;
        row.twist.before[b] += w * before[b];
        row.twist.after[b] += w * after[b];
        row.twist.frames[b] += w;
      }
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
      for (int b = 0; b < kTwistCount; ++b) {
        if (row.twist.frames[b] <= 0) continue;
        auto& tj = j["quality"][src]["twist_error_deg"]
                    [std::string(canonical::joint_name(kTwistJoints[b]))];
        tj["without"] = row.twist.before[b] / row.twist.frames[b];
        tj["with"] = row.twist.after[b] / row.twist.frames[b];
        tj["frames"] = row.twist.frames[b];
      }
    }
    double facing_in = 0, facing_all = 0;
    for (auto& [src, f] : facing) {
      j["dance_chest_within_60deg_of_front"][src] = f.first / f.second;
      facing_in += f.first;
      facing_all += f.second;
    }
    j["dance_chest_within_60deg_of_front"]["all"] = facing_in / facing_all;
    if (json) {
      cli.write_json(std::move(j));
      return 0;
    }
    std::printf(
        "library: %zu clips, %.1f MB; build %.2f s (%u threads), save %.3f s, load %.3f s\n",
        loaded.clips.size(), bytes / 1e6, build_s, threads, save_s, load_s);
    std::printf(
        "baseline: parsing the dance sources' BVH again takes %.3f s (%ld source frames)\n\n",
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
    std::printf(
        "\n(skate: cm of sliding per contact frame at 30 fps; bone°: mean world bone-direction "
        "error)\n");
    std::printf(
        "\ntwist error, mean degrees of roll against the source's (without -> with the twist "
        "carried)\n");
    std::printf("%-20s %9s | %-16s | %-16s | %-16s\n", "source", "frames", "head", "leftHand",
                "rightHand");
    for (auto& [src, row] : rows) {
      if (row.twist.frames[0] <= 0 && row.twist.frames[1] <= 0 && row.twist.frames[2] <= 0)
        continue;
      std::printf("%-20s %9.0f", src.c_str(), row.frames);
      for (int b = 0; b < kTwistCount; ++b) {
        if (row.twist.frames[b] <= 0)
          std::printf(" | %16s", "-");
        else
          std::printf(" | %6.2f -> %6.2f", row.twist.before[b] / row.twist.frames[b],
                      row.twist.after[b] / row.twist.frames[b]);
      }
      std::printf("\n");
    }
    std::printf(
        "(rows weigh each clip by its frames; a clip whose arms never bend gives its hands no "
        "twist)\n");
    std::printf(
        "\ncaptured dances, frames whose chest faces within 60 degrees of the clip's front (its "
        "mean heading)\n");
    for (auto& [src, f] : facing)
      std::printf("%-20s %9.0f  %5.1f %%\n", src.c_str(), f.second, 100 * f.first / f.second);
    std::printf("%-20s %9.0f  %5.1f %%\n", "all", facing_all, 100 * facing_in / facing_all);
  } catch (const Error& e) {
    std::fprintf(stderr, "bench_library: %s\n", e.what());
    return 1;
  }
  return 0;
}
