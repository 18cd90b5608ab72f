#pragma once
// The songs of ../shared/data/audio-examples whose tempo.csv row has an exact chart tempo and
// a first beat: the benches' ground truth for beats and tempo.
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "dancecraft/core/error.hpp"

namespace dancecraft::bench {

namespace fs = std::filesystem;

struct Charted {
  std::string file;
  double bpm = 0, first_beat = 0, duration = 0;
};

// Songs whose tempo.csv row has a chart tempo and a first beat (quoted fields may hold commas).
inline std::vector<Charted> charted_songs(const fs::path& csv) {
  std::ifstream in(csv);
  if (!in) fail(csv.string(), "cannot open");
  std::string line;
  std::getline(in, line);
  std::vector<Charted> out;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::string cur;
    bool quoted = false;
    for (char c : line) {
      if (c == '"')
        quoted = !quoted;
      else if (c == ',' && !quoted)
        f.push_back(cur), cur.clear();
      else
        cur += c;
    }
    f.push_back(cur);
    // file,genre,tempo_bpm,tempo_source,tempo_est_bpm,tempo_est_alt_bpm,first_beat_s,meter,duration_s
    if (f.size() < 9 || f[2].empty() || f[6].empty()) continue;
    out.push_back({f[0], std::stod(f[2]), std::stod(f[6]), std::stod(f[8])});
  }
  return out;
}

}  // namespace dancecraft::bench
