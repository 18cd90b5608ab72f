#include "dancecraft/synth/routine.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>

#include "dancecraft/core/error.hpp"
#include "dancecraft/core/file_io.hpp"
#include "dancecraft/motion/library_build.hpp"

namespace dancecraft::synth {

namespace fs = std::filesystem;

namespace {

// Absolute; else beside the JSON; else under the data folder (how the committed routines
// name the shared songs without copying them).
fs::path resolve(const fs::path& json, const fs::path& data_dir, const std::string& field,
                 const std::string& value) {
  const fs::path p(value);
  std::error_code ec;
  if (p.is_absolute()) {
    if (!fs::is_regular_file(p, ec))
      fail(json.string(), "\"" + field + "\": " + value + " not found");
    return p;
  }
  const fs::path beside = (json.parent_path() / p).lexically_normal();
  if (fs::is_regular_file(beside, ec)) return beside;
  const fs::path shared = (data_dir / p).lexically_normal();
  if (!data_dir.empty() && fs::is_regular_file(shared, ec)) return shared;
  fail(json.string(), "\"" + field + "\": " + value + " not found (looked in " + beside.string() +
                          (data_dir.empty() ? "" : " and " + shared.string()) + ")");
}

double number(const fs::path& json, const nlohmann::json& j, const char* key,
              std::optional<double> fallback) {
  if (!j.contains(key)) {
    if (fallback) return *fallback;
    fail(json.string(), std::string("missing \"") + key + "\"");
  }
  if (!j[key].is_number()) fail(json.string(), std::string("\"") + key + "\" is not a number");
  const double v = j[key].get<double>();
  if (!std::isfinite(v) || v < 0)
    fail(json.string(), std::string("\"") + key + "\" must be a time >= 0 s");
  return v;
}

std::string text(const fs::path& json, const nlohmann::json& j, const char* key) {
  if (!j[key].is_string() || j[key].get<std::string>().empty())
    fail(json.string(), std::string("\"") + key + "\" is not a non-empty string");
  return j[key].get<std::string>();
}

}  // namespace

Routine load_routine(const fs::path& json, const fs::path& data_dir) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(core::read_file(json));
  } catch (const nlohmann::json::exception& e) {
    fail(json.string(), std::string("not valid JSON: ") + e.what());
  }
  if (!j.is_object()) fail(json.string(), "a routine is a JSON object");
  static const char* const kKeys[] = {"name", "audio",  "start_s",     "end_s",
                                      "clip", "motion", "clip_start_s"};
  for (const auto& [key, value] : j.items())
    if (std::find_if(std::begin(kKeys), std::end(kKeys), [&](const char* k) { return key == k; }) ==
        std::end(kKeys))
      fail(json.string(), "unknown field \"" + key + "\"");
  Routine r;
  r.file = json;
  r.name = j.contains("name") ? text(json, j, "name") : core::logical_stem(json);
  if (!j.contains("audio"))
    fail(json.string(), "missing \"audio\" (the song the routine is bound to)");
  r.audio = resolve(json, data_dir, "audio", text(json, j, "audio"));
  r.start_s = number(json, j, "start_s", std::nullopt);
  r.end_s = number(json, j, "end_s", std::nullopt);
  if (r.end_s - r.start_s < kMinRoutineSeconds)
    fail(json.string(), "the range " + std::to_string(r.start_s) + " .. " +
                            std::to_string(r.end_s) + " s is shorter than " +
                            std::to_string(kMinRoutineSeconds) + " s");
  const bool clip = j.contains("clip"), motion = j.contains("motion");
  if (clip == motion)
    fail(json.string(),
         "give exactly one of \"clip\" (a library clip) and \"motion\" (a BVH/GLB file)");
  if (clip) r.clip = text(json, j, "clip");
  if (motion) r.motion = resolve(json, data_dir, "motion", text(json, j, "motion"));
  r.clip_start_s = number(json, j, "clip_start_s", 0.0);
  return r;
}

std::vector<Routine> load_routines(const fs::path& dir, const fs::path& data_dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) fail(dir.string(), "routines folder not found");
  std::vector<fs::path> files;
  for (const fs::directory_entry& e : fs::directory_iterator(dir, ec))
    if (e.is_regular_file() && e.path().extension() == ".json") files.push_back(e.path());
  if (ec) fail(dir.string(), "cannot list: " + ec.message());
  std::sort(files.begin(), files.end());
  std::vector<Routine> out;
  for (const fs::path& f : files) out.push_back(load_routine(f, data_dir));
  return out;
}

RoutineSet bind_routines(const std::vector<Routine>& routines, motion::Library& library) {
  RoutineSet set;
  std::map<fs::path, int> track_of;
  std::vector<fs::path> audio_of;  // per bound routine, for the overlap check
  for (const Routine& r : routines) {
    BoundRoutine b;
    b.name = r.name;
    b.start_s = r.start_s, b.end_s = r.end_s, b.clip_start_s = r.clip_start_s;
    // The cheap checks first: a routine file with a typo fails before any song is decoded.
    const fs::path key = fs::weakly_canonical(r.audio);
    for (const BoundRoutine& o : set.routines)
      if (o.name == r.name)
        fail(r.file.string(), "another routine is already named \"" + r.name + "\"");
    for (std::size_t i = 0; i < set.routines.size(); ++i)
      if (audio_of[i] == key && r.start_s < set.routines[i].end_s &&
          set.routines[i].start_s < r.end_s)
        fail(r.file.string(),
             "its range overlaps routine \"" + set.routines[i].name + "\" on the same song");
    if (!r.clip.empty()) {
      const motion::LibraryClip* c = library.find(r.clip);
      if (!c) fail(r.file.string(), "no clip named \"" + r.clip + "\" in the library");
      b.clip = static_cast<int>(c - library.clips.data());
    } else {
      std::vector<motion::LibraryClip> clips;
      try {
        motion::AddOptions add;
        add.style = "routine";
        add.name = "routine/" + r.name;
        clips = motion::import_user_file(r.motion, add);
      } catch (const Error& e) {
        fail(r.file.string(), std::string("motion: ") + e.what());
      }
      // A glTF file with several animations: its first.
      library.clips.push_back(std::move(clips.front()));
      b.clip = static_cast<int>(library.clips.size()) - 1;
    }
    const motion::LibraryClip& c = library.clips[static_cast<std::size_t>(b.clip)];
    const double have = c.duration_s() - r.clip_start_s, need = r.end_s - r.start_s;
    if (have + 1e-6 < need)
      fail(r.file.string(), "clip \"" + c.info.name + "\" has " +
                                std::to_string(std::max(0.0, have)) + " s from clip_start_s " +
                                std::to_string(r.clip_start_s) + "; the range needs " +
                                std::to_string(need) + " s");
    // Each song is fingerprinted once, however many routines it carries.
    auto it = track_of.find(key);
    if (it == track_of.end()) {
      try {
        set.tracks.push_back(analysis::load_reference_track(r.audio));
      } catch (const Error& e) {
        fail(r.file.string(), std::string("reference audio: ") + e.what());
      }
      it = track_of.emplace(key, static_cast<int>(set.tracks.size()) - 1).first;
    }
    b.track = it->second;
    const analysis::ReferenceTrack& track = set.tracks[static_cast<std::size_t>(b.track)];
    if (r.end_s > track.duration_s + 1e-6)
      fail(r.file.string(), "the range ends at " + std::to_string(r.end_s) +
                                " s, past the end of " + r.audio.string() + " (" +
                                std::to_string(track.duration_s) + " s)");
    set.routines.push_back(std::move(b));
    audio_of.push_back(key);
  }
  return set;
}

}  // namespace dancecraft::synth
