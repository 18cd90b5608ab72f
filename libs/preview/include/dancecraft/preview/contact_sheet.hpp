#pragma once
// Stick-figure contact sheets: a grid of orthographic views of a clip at evenly spaced
// frames, for eyeballing an import or a retarget without a 3D viewer.
//
// Conventions (world is Y up, metres or whatever unit the clip uses):
//  - Front view: the camera sits on +Z looking towards -Z, so image right is world +X.
//    A character facing +Z (the canonical rig) faces the viewer and its left (+X) is drawn
//    on the image's right, as when you face a person.
//  - Side view (optional second set of rows): the camera sits on -X (the character's right)
//    looking towards +X, so image right is world +Z: a +Z-facing character faces right.
//  - Colours: the character's left side blue, right side red, midline grey; a floor line
//    at y = 0. Nearer bones are drawn over farther ones.
//  - Scale: one scale for every cell and view, and the floor on the same row in every cell,
//    so heights compare across the sheet. Each cell is centred horizontally on that frame's
//    body root (see body_root), so a travelling dancer stays in view.
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "dancecraft/motion/motion.hpp"
#include "dancecraft/motion/skeleton.hpp"

namespace dancecraft::preview {

struct ContactSheetOptions {
  int columns = 6;              // cells per row (fewer when there are fewer frames)
  int cell_px = 220;            // each cell is cell_px x cell_px pixels
  int first_frame = 0;          // first frame considered
  int last_frame = -1;          // last frame considered, inclusive; -1 means the clip's last frame
  int count = 12;               // number of evenly spaced frames from first to last, both included
  int stride = 0;               // > 0: every stride-th frame from first_frame instead of `count`
  std::string title;            // printed in the header band with the view legend
  bool front_and_side = false;  // add a second set of rows showing the same frames from the side
};

// An 8-bit ARGB image, row-major without padding; pixel (x, y) is 0xAARRGGBB.
struct Image {
  int width = 0;
  int height = 0;
  std::vector<std::uint32_t> pixels;

  std::uint32_t at(int x, int y) const {
    return pixels[static_cast<std::size_t>(y) * static_cast<std::size_t>(width) +
                  static_cast<std::size_t>(x)];
  }
};

// Height of the header band above the cells, in pixels.
inline constexpr int kHeaderPx = 28;

enum class Side { kLeft, kRight, kMid };

// The character's side a joint belongs to, from its name alone: "left"/"right" anywhere
// (any case), an "L"/"R" token between separators (_ . - : space, as in "UpperArm_L",
// "upper_arm.L.001", "CC_Base_L_Thigh"), or DAZ's lower-case prefix ("lShldr", "rThigh").
Side side_of(std::string_view joint_name);

// The joint the figure hangs from: the first joint with two or more children, found by
// walking down from the root through joints with a single child. Joints above it (Bandai's
// static joint_Root) are carriers, not bones, and are not drawn. 0 if nothing branches,
// -1 for an empty skeleton.
int body_root(const motion::Skeleton& skeleton);

// The frames a sheet shows for these options. Throws Error on an invalid range or count.
std::vector<int> sheet_frames(const motion::Motion& motion, const ContactSheetOptions& options);

// Draws the sheet into memory. Width is columns_used * cell_px; height is kHeaderPx plus
// cell_px per row (twice as many rows with front_and_side). Throws Error when the options
// are invalid or the motion does not match the skeleton.
Image render_contact_sheet_image(const motion::Skeleton& skeleton, const motion::Motion& motion,
                                 const ContactSheetOptions& options);

// Draws the sheet and writes it as PNG (atomically: a failed write leaves no partial file).
void render_contact_sheet(const motion::Skeleton& skeleton, const motion::Motion& motion,
                          const ContactSheetOptions& options, const std::filesystem::path& png_out);

// Images one above the other, left-aligned, on the sheets' background (for comparing sheets of
// the same frames, e.g. the truth and two in-betweeners). Throws Error when given none.
Image stack_vertically(const std::vector<Image>& images);

// Writes an image as PNG (atomically). Throws Error naming the file.
void write_png(const Image& image, const std::filesystem::path& png_out);

}  // namespace dancecraft::preview
