#pragma once
// The dance library: every clip on the canonical skeleton at 30 fps, with its metadata, in
// one versioned binary file. Dance clips are what the synthesizer improvises from; the
// transition corpus trains the in-between network; idle clips are rest states.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "dancecraft/motion/motion.hpp"

namespace dancecraft::motion {

enum class ClipKind : std::uint8_t { kDance = 0, kTransitionCorpus = 1, kIdle = 2 };
std::string_view clip_kind_name(ClipKind kind);

struct ClipInfo {
  std::string name;    // unique in the library, e.g. "cmu/60_01"
  std::string source;  // dataset: "cmu-salsa", "bandai-2", "dance-with-melody", "user", ...
  std::string licence;
  std::string style;     // dance style ("salsa", "waltz") or the source's style label
  std::string content;   // what is done ("dance", "walk", "bow"), where the source says
  std::string music;     // paired audio file (relative to the data folder or absolute), or ""
  std::string original;  // the file it came from (relative to the data folder)
  std::string partner;   // the other dancer's clip for partnered dances, or ""
  ClipKind kind = ClipKind::kDance;
  bool robot_derived = false;
  // Retarget quality, measured at import (negative: not measured).
  float bone_direction_error_deg = -1;
  float source_skate_cm = -1;    // foot sliding per contact frame, source at 30 fps
  float skate_unlocked_cm = -1;  // the same on the canonical skeleton, before foot locking
  float skate_cm = -1;           // ... and after (what the library stores)
  float fit_error_cm = -1;       // position sources: mean joint-position error of the fit
};

struct LibraryClip {
  ClipInfo info;
  Motion motion;  // canonical skeleton, 30 fps
  float duration_s() const { return motion.duration_s(); }
};

struct Library {
  // 1: float blocks. 2: quantised, predicted over time, zstd per clip (docs/motion.md).
  static constexpr std::uint32_t kVersion = 2;
  std::vector<LibraryClip> clips;
  // The version of the file it was read from (kVersion for one built in memory): an old file
  // is converted only when it is next saved.
  std::uint32_t file_version = kVersion;

  const LibraryClip* find(std::string_view name) const;
};

// How a library is written. Version 1 stays writable for comparisons and tests; it drops
// per-joint translations, as it always did. The rest applies to version 2.
struct LibraryFormat {
  std::uint32_t version = Library::kVersion;
  int rotation_bits = 12;            // per smallest-three component, 8 to 16
  float translation_step_m = 1e-4f;  // root and per-joint translations, 1e-6 to 1e-2
  int predictor = 2;                 // 1: the previous frame, 2: linear from the last two
  int zstd_level = 9;
};

// Writes through a temporary file of its own beside `path` (a unique name, so two saves at
// once never share one), flushed to disk (fsync), renamed over `path`, and the folder flushed:
// readers, and a crash or power cut at any moment, see the old library or the new one,
// never part of one. The file ends in a CRC-32. Errors name the file.
void save_library(const Library& library, const std::filesystem::path& path,
                  const LibraryFormat& format = {});

// An exclusive lock (flock) on "<library>.lock" beside a library, held while the object
// lives; the constructor waits for it. Every read-modify-write of one library under it
// lands: two `library add` runs at once both keep their clips. The lock file is left in
// place (removing it would let a third process lock a file the second has just unlinked).
class LibraryLock {
 public:
  explicit LibraryLock(const std::filesystem::path& library);
  ~LibraryLock();
  LibraryLock(const LibraryLock&) = delete;
  LibraryLock& operator=(const LibraryLock&) = delete;

 private:
  int fd_ = -1;
};

// Under the library's LibraryLock: loads it, lets `change` edit it and saves it. When
// `change` throws, the file is left as it was. Returns the library as saved.
Library update_library(const std::filesystem::path& path,
                       const std::function<void(Library&)>& change);
// Reads versions 1 and 2; checks magic, version, every header field, every size against the
// file, the CRC and every value; errors name the file.
Library load_library(const std::filesystem::path& path);
// The same from bytes, for tests and fuzzing.
Library parse_library(std::string_view bytes, std::string_view source);
std::string serialize_library(const Library& library, const LibraryFormat& format = {});

}  // namespace dancecraft::motion
