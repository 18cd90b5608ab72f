// Library file formats side by side on one library: version 1 (float blocks) against version
// 2 (quantised, predicted over time, zstd) at the default and at other choices. Per format:
// file size, save time (serialise, write, fsync), load time (map, check, decode), and what
// version 2 changes: joint position error on the canonical skeleton by forward kinematics
// over every frame and joint (max and mean, cm), rotation error (max, degrees) and root path
// error (max, mm).
// Usage: bench_library_format [--library build/library.dclib] [--bits 15,13] [--levels 3,19]
//                             [--steps-um 50,500] [--json]
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "common/harness.hpp"
#include "dancecraft/core/error.hpp"
#include "dancecraft/motion/canonical.hpp"
#include "dancecraft/motion/forward_kinematics.hpp"
#include "dancecraft/motion/library.hpp"

using namespace dancecraft;
using namespace dancecraft::motion;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

struct Errors {
  double max_cm = 0, mean_cm = 0, max_deg = 0, max_root_mm = 0;
};

Errors compare(const Library& a, const Library& b) {
  Errors e;
  double sum = 0;
  std::size_t n = 0;
  for (std::size_t c = 0; c < a.clips.size(); ++c) {
    const Motion& ma = a.clips[c].motion;
    const Motion& mb = b.clips[c].motion;
    const auto pa = joint_positions(canonical::skeleton(), ma);
    const auto pb = joint_positions(canonical::skeleton(), mb);
    for (std::size_t i = 0; i < pa.size(); ++i) {
      const double d = 100.0 * static_cast<double>((pa[i] - pb[i]).norm());
      e.max_cm = std::max(e.max_cm, d);
      sum += d;
    }
    n += pa.size();
    for (std::size_t i = 0; i < ma.rotations.size(); ++i)
      e.max_deg = std::max(
          e.max_deg,
          static_cast<double>(ma.rotations[i].angularDistance(mb.rotations[i])) * 180 / M_PI);
    for (std::size_t i = 0; i < ma.root_translation.size(); ++i)
      e.max_root_mm = std::max(
          e.max_root_mm,
          1000.0 * static_cast<double>((ma.root_translation[i] - mb.root_translation[i]).norm()));
  }
  e.mean_cm = n > 0 ? sum / static_cast<double>(n) : 0;
  return e;
}

std::vector<int> parse_list(const std::string& s) {
  std::vector<int> out;
  std::size_t pos = 0;
  while (pos < s.size()) {
    const std::size_t comma = std::min(s.find(',', pos), s.size());
    out.push_back(std::stoi(s.substr(pos, comma - pos)));
    pos = comma + 1;
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  bench::Cli cli("bench_library_format",
                 "Library file versions 1 and 2: size, save and load time, error added");
  std::string library = "build/library.dclib", bits_list, levels_list, steps_list;
  cli.app.add_option("--library", library, "the library to compare on (any version)");
  cli.app.add_option("--bits", bits_list, "rotation bits of extra version-2 rows, e.g. 13,12");
  cli.app.add_option("--levels", levels_list, "zstd levels of extra version-2 rows, e.g. 3,19");
  cli.app.add_option("--steps-um", steps_list,
                     "translation steps (micrometres) of extra version-2 rows, e.g. 50,500");
  if (const auto rc = cli.parse(argc, argv)) return *rc;
  try {
    cli.start(1);
    const Library lib = load_library(library);
    double frames = 0;
    for (const LibraryClip& c : lib.clips) frames += c.motion.num_frames;

    struct Row {
      std::string name;
      LibraryFormat format;
    };
    std::vector<Row> rows;
    LibraryFormat v1;
    v1.version = 1;
    rows.push_back({"v1", v1});
    const LibraryFormat def;
    rows.push_back({"v2 (default)", def});
    for (int b : parse_list(bits_list)) {
      LibraryFormat f = def;
      f.rotation_bits = b;
      rows.push_back({"v2 bits " + std::to_string(b), f});
    }
    for (int l : parse_list(levels_list)) {
      LibraryFormat f = def;
      f.zstd_level = l;
      rows.push_back({"v2 zstd " + std::to_string(l), f});
    }
    for (int um : parse_list(steps_list)) {
      LibraryFormat f = def;
      f.translation_step_m = static_cast<float>(um) * 1e-6f;
      rows.push_back({"v2 step " + std::to_string(um) + " um", f});
    }
    {
      LibraryFormat f = def;
      f.predictor = 3 - def.predictor;
      rows.push_back({"v2 predictor " + std::to_string(f.predictor), f});
    }

    const auto path = std::filesystem::temp_directory_path() /
                      ("bench_library_format." + std::to_string(::getpid()) + ".dclib");
    bench::Table table;
    table.text("format")
        .number("MB", 2)
        .number("ratio", 2)
        .number("save s", 2)
        .number("load s", 2)
        .bar()
        .number("max cm", 3)
        .number("mean cm", 4)
        .number("max deg", 3)
        .number("root mm", 3);
    nlohmann::json out = {{"library", library},
                          {"clips", lib.clips.size()},
                          {"minutes", frames / 30 / 60},
                          {"formats", nlohmann::json::array()}};
    double v1_bytes = 0;
    for (const Row& row : rows) {
      auto t0 = Clock::now();
      save_library(lib, path, row.format);
      const double save_s = seconds_since(t0);
      const auto bytes = static_cast<double>(std::filesystem::file_size(path));
      t0 = Clock::now();
      const Library loaded = load_library(path);
      const double load_s = seconds_since(t0);
      if (row.format.version == 1) v1_bytes = bytes;
      const Errors e = compare(lib, loaded);
      table.row({row.name, bytes / 1e6, v1_bytes / bytes, save_s, load_s, e.max_cm, e.mean_cm,
                 e.max_deg, e.max_root_mm});
      out["formats"].push_back({{"name", row.name},
                                {"version", row.format.version},
                                {"rotation_bits", row.format.rotation_bits},
                                {"translation_step_m", row.format.translation_step_m},
                                {"predictor", row.format.predictor},
                                {"zstd_level", row.format.zstd_level},
                                {"bytes", bytes},
                                {"save_s", save_s},
                                {"load_s", load_s},
                                {"max_cm", e.max_cm},
                                {"mean_cm", e.mean_cm},
                                {"max_rotation_deg", e.max_deg},
                                {"max_root_mm", e.max_root_mm}});
    }
    std::filesystem::remove(path);
    if (cli.json) {
      cli.write_json(out);
    } else {
      std::printf("%s: %zu clips, %.1f min; errors against the library as loaded\n\n",
                  library.c_str(), lib.clips.size(), frames / 30 / 60);
      table.print();
    }
  } catch (const Error& e) {
    std::fprintf(stderr, "bench_library_format: %s\n", e.what());
    return 1;
  }
  return 0;
}
