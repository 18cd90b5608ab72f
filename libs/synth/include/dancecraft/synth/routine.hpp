#pragma once
// Authored routines: an artist binds a stretch of a song to a choreographed clip. A routine
// file (routines/*.json) names the reference audio, the time range in it, and a library clip
// or a BVH/glTF file:
//
//   {"name": "tango-intro", "audio": "audio-examples/latin_tango_....ogg",
//    "start_s": 20.0, "end_s": 38.0, "clip": "dwm/tango_01", "clip_start_s": 4.0}
//
// ("motion": "steps.bvh" instead of "clip"). Paths are absolute, relative to the JSON file's
// folder, or relative to the shared data folder, tried in that order. When the song locator
// (analysis/fingerprint.hpp) says the bound range plays, the synthesizer enters the clip
// through a transition, plays it in step with the song and leaves through a transition.
#include <filesystem>
#include <string>
#include <vector>

#include "dancecraft/analysis/fingerprint.hpp"
#include "dancecraft/motion/library.hpp"

namespace dancecraft::synth {

struct Routine {
  std::string name;
  std::filesystem::path file;   // the JSON it was read from
  std::filesystem::path audio;  // the reference audio, resolved
  double start_s = 0;           // the bound range of the audio
  double end_s = 0;
  std::string clip;              // a library clip, or ...
  std::filesystem::path motion;  // ... a motion file (resolved), imported when bound
  double clip_start_s = 0;       // the clip's time at start_s
};

// The shortest range: an entry and an exit transition need a second each around it.
inline constexpr double kMinRoutineSeconds = 2.0;

// Reads and checks one routine file: fields, types, a range of at least kMinRoutineSeconds,
// files that exist. Errors name the JSON file.
Routine load_routine(const std::filesystem::path& json, const std::filesystem::path& data_dir);
// Every *.json in `dir`, by file name; errors name the file (or the folder when missing).
std::vector<Routine> load_routines(const std::filesystem::path& dir,
                                   const std::filesystem::path& data_dir);

// A routine ready to play: its reference track and library clip by index.
struct BoundRoutine {
  std::string name;
  int track = -1;  // into RoutineSet::tracks (the locator's track index)
  double start_s = 0, end_s = 0;
  int clip = -1;  // into the library
  double clip_start_s = 0;
};

struct RoutineSet {
  std::vector<analysis::ReferenceTrack> tracks;  // one per distinct audio file
  std::vector<BoundRoutine> routines;
};

// Fingerprints each distinct audio file, finds each clip in `library` (motion files are
// imported and appended to it, named "routine/<name>"), and checks what only then can be:
// the range lies inside the song, the clip covers it from clip_start_s, no two routines on
// one song overlap, and no two share a name. Errors name the routine's JSON file.
RoutineSet bind_routines(const std::vector<Routine>& routines, motion::Library& library);

}  // namespace dancecraft::synth
