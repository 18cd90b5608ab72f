#pragma once
// BVH import and export. Import reads any channel order per joint (3 rotation channels plus
// 0 or 3 position channels), gzip or plain, and checks every count and value; errors name
// the file and the line. Export writes a file that imports back to the same joint positions.
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "dancecraft/motion/motion.hpp"
#include "dancecraft/motion/skeleton.hpp"

namespace dancecraft::motion {

// How a joint's position channels combine with its OFFSET. The BVH format leaves this open
// and the sources here differ (shared/README.md): Bandai replaces, CC3 adds.
enum class PositionChannels { kAuto, kReplaceOffset, kAddToOffset };

struct BvhImportOptions {
  std::optional<float> fps;  // overrides the header's Frame Time (CMU salsa is 60, not 120)
  float scale = 1.0f;        // multiplies every length (to bring a source to metres)
  PositionChannels positions = PositionChannels::kAuto;
  int max_frames = 10'000'000;
};

struct BvhClip {
  Skeleton skeleton;
  Motion motion;
  std::vector<EulerOrder> rotation_orders;  // as each joint's CHANNELS listed them
  float header_fps = 0.0f;                  // what Frame Time said
};

// Parses BVH text. `source` names the input in errors ("file.bvh:12: ...").
BvhClip parse_bvh(std::string_view text, std::string_view source, const BvhImportOptions& = {});
// Reads a .bvh or .bvh.gz file.
BvhClip import_bvh(const std::filesystem::path& path, const BvhImportOptions& = {});

struct BvhExportOptions {
  EulerOrder order = {2, 0, 1};  // ZXY, the most common order
  int precision = 6;             // digits after the point
};
std::string write_bvh(const Skeleton& skeleton, const Motion& motion, const BvhExportOptions& = {});
void export_bvh(const std::filesystem::path& path, const Skeleton& skeleton, const Motion& motion,
                const BvhExportOptions& = {});

}  // namespace dancecraft::motion
