#pragma once
// Dance-with-Melody (Tang et al., ACM MM 2018): 48 ballroom sequences of 23 tracked joint
// positions at 25 fps, in centimetres, without their music (shared/data/dance-with-melody,
// SOURCE.md). The importer turns a sequence into canonical PoseTargets; the per-clip skeleton
// of median bone lengths is what the rotation fit (retarget.hpp) should use, because the
// tracked points do not keep constant distances.
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "dancecraft/motion/pose_targets.hpp"
#include "dancecraft/motion/skeleton.hpp"

namespace dancecraft::motion {

inline constexpr float kDwmFps = 25.0f;
inline constexpr int kDwmPointCount = 23;

// One sequence folder, DANCE_<S>_<n>. Positions are in 25 fps audio frames of the (absent)
// mp3: motion frame i plays at (start_position + i) / 25 s, and has_onset says whether
// music_onset_25fps.csv (indexed the same way) is there.
struct DwmClipInfo {
  std::string name;   // "DANCE_W_12"
  std::string style;  // "cha-cha", "rumba", "tango" or "waltz"
  int start_position = 0, end_position = 0;
  bool has_onset = false;
};

// The metadata of one sequence folder: style from its name, positions from config.json.
// Throws Error naming the folder or file when the name or config.json is malformed.
DwmClipInfo read_dwm_clip_info(const std::filesystem::path& clip_folder);

// Every DANCE_* folder under `dataset_folder` that holds a skeletons.json(.gz), sorted by
// style letter, then number. Folders without motion (missing in this release) are left out.
std::vector<DwmClipInfo> list_dwm_clips(const std::filesystem::path& dataset_folder);

// skeletons.json(.gz) of a sequence folder, or the folder itself if it is a file.
std::filesystem::path dwm_skeletons_path(const std::filesystem::path& clip_folder);

// Canonical targets of one skeletons.json text: metres, right-handed, Y up, feet on the
// floor at y = 0 frame by frame, completed with complete_targets(). Measured: hips (above
// the hip points), neck (between the shoulder points), head (between the two head points),
// upper arms, elbows, hands, upper legs, knees, ankles, balls of the feet and toe tips.
// Filled in: spine, chest, upperChest, shoulders, head top and hand tips. Throws Error
// naming `source` on malformed JSON, wrong shapes, non-numeric or absurd values.
PoseTargets parse_dwm_targets(std::string_view json_text, std::string_view source);

// Reads `path` (a sequence folder or its skeletons file, gzip or plain) and parses it.
PoseTargets load_dwm_targets(const std::filesystem::path& path);

// The canonical skeleton (same joints, order and rest directions) with every bone and tip
// length replaced by the clip's median over its frames, and the root at the height that
// puts the rest pose's lowest foot point on the floor.
Skeleton dwm_clip_skeleton(const PoseTargets& targets);

}  // namespace dancecraft::motion
