#pragma once
// Building the library from the shared data: which files are clips, what each source needs
// to import right (the per-source corrections live in one table), and the retarget onto the
// canonical skeleton with its quality figures.
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "dancecraft/motion/library.hpp"
#include "dancecraft/motion/pose_targets.hpp"

namespace dancecraft::motion {

// One file to import, with the metadata its source and name give.
struct SourceFile {
  std::filesystem::path path;
  std::string source;  // key into the per-source table
  ClipInfo info;
  std::string clip_name;  // glTF: the animation inside the file; else ""
};

// Every clip file under the data folder (motion/*, dance-with-melody), sorted.
std::vector<SourceFile> list_sources(const std::filesystem::path& data_dir);

// The canonical position targets of a source file at its own rate (skeletal sources are
// first SLERP-resampled to 30 fps). glTF files with several clips give the one named.
PoseTargets source_targets(const SourceFile& file);

// Canonical, 30 fps, with its quality figures; throws Error naming the file.
std::vector<LibraryClip> import_source(const SourceFile& file);

// Targets -> canonical clip at 30 fps, with bone-direction error and foot skating.
LibraryClip retarget_targets(const PoseTargets& targets, ClipInfo info);

struct BuildProgress {
  std::size_t done = 0;
  std::size_t total = 0;
  std::string_view current;
};
struct BuildResult {
  Library library;
  std::vector<std::pair<std::filesystem::path, std::string>> rejected;  // file, reason
  double seconds = 0;
};
BuildResult build_library(const std::filesystem::path& data_dir, unsigned threads,
                          const std::function<void(const BuildProgress&)>& progress = {});

// A user's routine: any BVH or glTF/GLB/VRM whose rig a bone map knows.
struct AddOptions {
  std::string style;
  std::string music;
  std::optional<std::string> name;
  std::string licence = "user-supplied";
};
std::vector<LibraryClip> import_user_file(const std::filesystem::path& path,
                                          const AddOptions& options);

}  // namespace dancecraft::motion
