#include "dancecraft/preview/contact_sheet.hpp"

#include <cairo.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <span>
#include <string>

#include "dancecraft/core/error.hpp"
#include "dancecraft/core/file_io.hpp"
#include "dancecraft/motion/forward_kinematics.hpp"

namespace dancecraft::preview {
namespace {

constexpr std::string_view kSource = "contact sheet";
// Cairo refuses surfaces past 32767 pixels a side; staying well below keeps memory sane.
constexpr int kMaxSidePx = 16384;

// ---- names ----------------------------------------------------------------------------

bool contains_word(std::string_view name, std::string_view lower_word) {
  std::string lower(name);
  std::transform(lower.begin(), lower.end(), lower.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return lower.find(lower_word) != std::string::npos;
}

bool is_separator(char c) { return c == '_' || c == '.' || c == '-' || c == ':' || c == ' '; }

// The first single-letter token between separators that is L or R (either case), or 0.
char side_token(std::string_view name) {
  std::size_t start = 0;
  while (start < name.size()) {
    std::size_t end = start;
    while (end < name.size() && !is_separator(name[end])) ++end;
    if (end - start == 1) {
      const char c = static_cast<char>(std::toupper(static_cast<unsigned char>(name[start])));
      if (c == 'L' || c == 'R') return c;
    }
    start = end + 1;
  }
  return 0;
}

// ---- poses and geometry ---------------------------------------------------------------

// A view maps a world point to (horizontal, vertical) image axes and a depth that grows
// towards the camera, so sorting by depth gives the painter's order.
struct View {
  int horizontal_axis;       // world axis drawn to the image's right
  int depth_axis;            // world axis along the line of sight
  float toward_camera_sign;  // depth = sign * world[depth_axis]
  const char* tag;
};
constexpr View kFront{0, 2, 1.0f, "front"};  // camera on +Z: right = +X, nearer = larger z
constexpr View kSide{2, 0, -1.0f, "side"};   // camera on -X: right = +Z, nearer = smaller x

// World positions of the drawn points of one frame: joints, then sites.
struct Pose {
  std::vector<Vec3> points;
  Vec3 root = Vec3::Zero();  // the body root, where the cell is centred
};

struct Segment {
  int from;
  int to;
  Side side;
};

// Which joints are part of the figure: the body root and everything below it.
std::vector<bool> figure_joints(const motion::Skeleton& skeleton, int root) {
  std::vector<bool> in(static_cast<std::size_t>(skeleton.size()), false);
  in[static_cast<std::size_t>(root)] = true;
  for (int j = root + 1; j < skeleton.size(); ++j) {  // parents come first
    const int p = skeleton.parents[static_cast<std::size_t>(j)];
    if (p >= 0 && in[static_cast<std::size_t>(p)]) in[static_cast<std::size_t>(j)] = true;
  }
  return in;
}

// Bones as point-index pairs (joints are points 0..J-1, site s is point J + s). A bone takes
// its child's side, so a shoulder bone from the midline chest is drawn as left or right.
std::vector<Segment> figure_segments(const motion::Skeleton& skeleton, int root) {
  const std::vector<bool> in = figure_joints(skeleton, root);
  std::vector<Segment> out;
  for (int j = root + 1; j < skeleton.size(); ++j) {
    const int p = skeleton.parents[static_cast<std::size_t>(j)];
    if (in[static_cast<std::size_t>(j)])
      out.push_back({p, j, side_of(skeleton.names[static_cast<std::size_t>(j)])});
  }
  for (std::size_t s = 0; s < skeleton.sites.size(); ++s) {
    const int p = skeleton.sites[s].parent;
    if (in[static_cast<std::size_t>(p)])
      out.push_back({p, skeleton.size() + static_cast<int>(s),
                     side_of(skeleton.names[static_cast<std::size_t>(p)])});
  }
  return out;
}

Pose pose_at(const motion::Skeleton& skeleton, const motion::Motion& motion, int frame, int root) {
  std::vector<Transform> world(static_cast<std::size_t>(skeleton.size()));
  motion::forward_kinematics(skeleton, motion, frame, world);
  Pose pose;
  pose.points.resize(world.size() + skeleton.sites.size());
  for (std::size_t j = 0; j < world.size(); ++j) pose.points[j] = world[j].translation;
  motion::site_positions(skeleton, world, std::span<Vec3>(pose.points).subspan(world.size()));
  pose.root = pose.points[static_cast<std::size_t>(root)];
  return pose;
}

// How far the figure reaches, over all frames and views: sideways from the body root, and
// vertically (the floor always included, so it is always in the picture).
struct Extent {
  float half_width = 0.0f;
  float low = 0.0f;
  float high = 0.0f;
};

void grow_extent(Extent& e, const Pose& pose, const std::vector<Segment>& segments,
                 const View& view) {
  for (const Segment& seg : segments) {
    for (const int i : {seg.from, seg.to}) {
      const Vec3& p = pose.points[static_cast<std::size_t>(i)];
      e.half_width = std::max(e.half_width,
                              std::abs(p[view.horizontal_axis] - pose.root[view.horizontal_axis]));
      e.low = std::min(e.low, p.y());
      e.high = std::max(e.high, p.y());
    }
  }
}

// ---- layout ---------------------------------------------------------------------------

struct Layout {
  int cell_px = 0;
  int columns = 0;
  int rows_per_view = 0;
  int views = 1;
  float label_px = 0.0f;  // room for the frame label at the top of each cell
  float margin_px = 0.0f;
  float scale = 1.0f;      // pixels per world unit, the same in every cell
  float floor_row = 0.0f;  // cell-relative row of y = 0
  float line_px = 1.0f;

  int width() const { return columns * cell_px; }
  int height() const { return kHeaderPx + views * rows_per_view * cell_px; }
};

// Grid geometry for `cells` frames; the scale and floor come later, from the poses.
Layout make_layout(const ContactSheetOptions& opt, int cells) {
  Layout l;
  l.cell_px = opt.cell_px;
  l.columns = std::min(opt.columns, cells);
  l.rows_per_view = (cells + l.columns - 1) / l.columns;
  l.views = opt.front_and_side ? 2 : 1;
  l.label_px = std::max(12.0f, static_cast<float>(opt.cell_px) * 0.08f);
  l.margin_px = static_cast<float>(opt.cell_px) * 0.05f;
  l.line_px = std::max(1.5f, static_cast<float>(opt.cell_px) / 80.0f);
  return l;
}

// The largest scale at which every pose fits its cell, and the floor row that goes with it.
void fit_to(Layout& l, const Extent& extent) {
  const auto cell = static_cast<float>(l.cell_px);
  const float room_w = cell - 2.0f * l.margin_px;
  const float room_h = cell - l.label_px - 2.0f * l.margin_px;
  const float span = extent.high - extent.low;
  constexpr float kUnbounded = std::numeric_limits<float>::max();
  const float by_w = extent.half_width > 0.0f ? room_w / (2.0f * extent.half_width) : kUnbounded;
  const float by_h = span > 0.0f ? room_h / span : kUnbounded;
  // A degenerate figure (all points on the floor at one spot) still gets a finite scale.
  l.scale = std::min(by_w, by_h) == kUnbounded ? 1.0f : std::min(by_w, by_h);
  l.floor_row = cell - l.margin_px + extent.low * l.scale;
}

// ---- validation -----------------------------------------------------------------------

void check_options(const ContactSheetOptions& opt) {
  if (opt.columns < 1) fail(kSource, "columns must be at least 1");
  if (opt.cell_px < 48 || opt.cell_px > 4096)
    fail(kSource, "cell_px " + std::to_string(opt.cell_px) + " is outside 48..4096");
  if (opt.count < 1) fail(kSource, "count must be at least 1");
  if (opt.stride < 0) fail(kSource, "stride must not be negative");
}

void check_inputs(const motion::Skeleton& skeleton, const motion::Motion& motion) {
  skeleton.validate(kSource);
  motion.validate(kSource);
  if (motion.num_joints != skeleton.size())
    fail(kSource, "motion has " + std::to_string(motion.num_joints) + " joints, skeleton has " +
                      std::to_string(skeleton.size()));
}

void check_size(const Layout& l) {
  if (l.width() > kMaxSidePx || l.height() > kMaxSidePx)
    fail(kSource, "sheet would be " + std::to_string(l.width()) + "x" + std::to_string(l.height()) +
                      " pixels; use fewer frames or smaller cells");
}

// ---- drawing --------------------------------------------------------------------------

using SurfacePtr = std::unique_ptr<cairo_surface_t, decltype(&cairo_surface_destroy)>;
using ContextPtr = std::unique_ptr<cairo_t, decltype(&cairo_destroy)>;

struct Rgb {
  double r, g, b;
};
constexpr Rgb kBackground{1.0, 1.0, 1.0};
constexpr Rgb kLeft{0.10, 0.30, 0.90};
constexpr Rgb kRight{0.88, 0.12, 0.10};
constexpr Rgb kMid{0.45, 0.45, 0.45};
constexpr Rgb kFloor{0.62, 0.55, 0.42};
constexpr Rgb kBorder{0.85, 0.85, 0.85};
constexpr Rgb kText{0.15, 0.15, 0.15};

void set_colour(cairo_t* cr, const Rgb& c) { cairo_set_source_rgb(cr, c.r, c.g, c.b); }

const Rgb& side_colour(Side s) {
  return s == Side::kLeft ? kLeft : s == Side::kRight ? kRight : kMid;
}

void draw_text(cairo_t* cr, double x, double y, double size, const std::string& text) {
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, size);
  set_colour(cr, kText);
  cairo_move_to(cr, x, y);
  cairo_show_text(cr, text.c_str());
}

void draw_header(cairo_t* cr, const ContactSheetOptions& opt, const Layout& l) {
  std::string legend = "front: seen from +Z, character's left (blue) on the right; red right";
  if (opt.front_and_side) legend += "; side: seen from -X, +Z to the right";
  const std::string line = opt.title.empty() ? legend : opt.title + "  |  " + legend;
  draw_text(cr, 6.0, kHeaderPx * 0.68, std::min(13.0, l.width() / 60.0 + 6.0), line);
}

std::string frame_label(int frame, float fps) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "#%d  %.2f s", frame, static_cast<double>(frame / fps));
  return buf;
}

// The cell's border and its floor line at y = 0.
void draw_frame_box(cairo_t* cr, const Layout& l, double x0, double y0) {
  const double cell = l.cell_px;
  set_colour(cr, kBorder);
  cairo_set_line_width(cr, 1.0);
  cairo_rectangle(cr, x0 + 0.5, y0 + 0.5, cell - 1.0, cell - 1.0);
  cairo_stroke(cr);
  set_colour(cr, kFloor);
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_BUTT);  // draw_bones leaves round caps set
  cairo_set_line_width(cr, std::max(1.0, l.line_px * 0.5));
  cairo_move_to(cr, x0 + l.margin_px * 0.5, y0 + l.floor_row);
  cairo_line_to(cr, x0 + cell - l.margin_px * 0.5, y0 + l.floor_row);
  cairo_stroke(cr);
}

// The figure, farthest bones first so nearer ones cover them. Takes the segments by value
// because that order depends on this pose and view.
void draw_bones(cairo_t* cr, const Layout& l, double x0, double y0, const Pose& pose,
                std::vector<Segment> segments, const View& view) {
  auto depth = [&](const Segment& s) {
    const auto& a = pose.points[static_cast<std::size_t>(s.from)];
    const auto& b = pose.points[static_cast<std::size_t>(s.to)];
    return view.toward_camera_sign * (a[view.depth_axis] + b[view.depth_axis]);
  };
  std::stable_sort(segments.begin(), segments.end(),
                   [&](const Segment& a, const Segment& b) { return depth(a) < depth(b); });
  auto move_or_line = [&](int i, bool move) {
    const Vec3& p = pose.points[static_cast<std::size_t>(i)];
    const double x = x0 + l.cell_px / 2.0 +
                     (p[view.horizontal_axis] - pose.root[view.horizontal_axis]) * l.scale;
    const double y = y0 + l.floor_row - p.y() * l.scale;
    move ? cairo_move_to(cr, x, y) : cairo_line_to(cr, x, y);
  };
  cairo_set_line_width(cr, l.line_px);
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);  // also draws zero-length bones as dots
  for (const Segment& s : segments) {
    set_colour(cr, side_colour(s.side));
    move_or_line(s.from, true);
    move_or_line(s.to, false);
    cairo_stroke(cr);
  }
}

// One cell: box, figure, then the labels on top so bones never hide them.
void draw_cell(cairo_t* cr, const Layout& l, double x0, double y0, const Pose& pose,
               const std::vector<Segment>& segments, const View& view, const std::string& label) {
  draw_frame_box(cr, l, x0, y0);
  draw_bones(cr, l, x0, y0, pose, segments, view);
  const double text = l.label_px * 0.8;
  draw_text(cr, x0 + 4, y0 + l.label_px, text, label);
  if (l.views > 1) draw_text(cr, x0 + l.cell_px - 4 - text * 2.2, y0 + l.label_px, text, view.tag);
}

struct Sheet {
  std::vector<int> frames;
  std::vector<Pose> poses;
  std::vector<Segment> segments;
  Layout layout;
};

Sheet plan_sheet(const motion::Skeleton& skeleton, const motion::Motion& motion,
                 const ContactSheetOptions& opt) {
  check_options(opt);
  check_inputs(skeleton, motion);
  Sheet sheet;
  sheet.frames = sheet_frames(motion, opt);
  sheet.layout = make_layout(opt, static_cast<int>(sheet.frames.size()));
  check_size(sheet.layout);  // before any work that scales with the number of frames
  const int root = body_root(skeleton);
  sheet.segments = figure_segments(skeleton, root);
  Extent extent;
  for (const int f : sheet.frames) {
    sheet.poses.push_back(pose_at(skeleton, motion, f, root));
    grow_extent(extent, sheet.poses.back(), sheet.segments, kFront);
    if (opt.front_and_side) grow_extent(extent, sheet.poses.back(), sheet.segments, kSide);
  }
  fit_to(sheet.layout, extent);
  return sheet;
}

SurfacePtr draw_sheet(const Sheet& sheet, const ContactSheetOptions& opt, float fps) {
  const Layout& l = sheet.layout;
  SurfacePtr surface(cairo_image_surface_create(CAIRO_FORMAT_ARGB32, l.width(), l.height()),
                     &cairo_surface_destroy);
  if (cairo_surface_status(surface.get()) != CAIRO_STATUS_SUCCESS)
    fail(kSource, std::string("cannot create the image: ") +
                      cairo_status_to_string(cairo_surface_status(surface.get())));
  ContextPtr cr(cairo_create(surface.get()), &cairo_destroy);
  set_colour(cr.get(), kBackground);
  cairo_paint(cr.get());
  draw_header(cr.get(), opt, l);
  const View* views[] = {&kFront, &kSide};
  for (int v = 0; v < l.views; ++v) {
    for (std::size_t i = 0; i < sheet.frames.size(); ++i) {
      const int col = static_cast<int>(i) % l.columns;
      const int row = v * l.rows_per_view + static_cast<int>(i) / l.columns;
      draw_cell(cr.get(), l, col * l.cell_px, kHeaderPx + row * l.cell_px, sheet.poses[i],
                sheet.segments, *views[v], frame_label(sheet.frames[i], fps));
    }
  }
  cairo_surface_flush(surface.get());
  return surface;
}

cairo_status_t append_png_bytes(void* closure, const unsigned char* data, unsigned int length) {
  static_cast<std::string*>(closure)->append(reinterpret_cast<const char*>(data), length);
  return CAIRO_STATUS_SUCCESS;
}

}  // namespace

Side side_of(std::string_view name) {
  if (contains_word(name, "left")) return Side::kLeft;
  if (contains_word(name, "right")) return Side::kRight;
  if (const char t = side_token(name)) return t == 'L' ? Side::kLeft : Side::kRight;
  // DAZ/Poser: "lShldr", "rThigh". Only a lower-case prefix counts, so that all-caps names
  // such as "LOWERBACK" stay on the midline.
  if (name.size() >= 2 && (name[0] == 'l' || name[0] == 'r') &&
      std::isupper(static_cast<unsigned char>(name[1])))
    return name[0] == 'l' ? Side::kLeft : Side::kRight;
  return Side::kMid;
}

int body_root(const motion::Skeleton& skeleton) {
  const int n = skeleton.size();
  if (n == 0) return -1;
  std::vector<int> children(static_cast<std::size_t>(n), 0);
  std::vector<int> only_child(static_cast<std::size_t>(n), -1);
  for (int j = 1; j < n; ++j) {
    const auto p = static_cast<std::size_t>(skeleton.parents[static_cast<std::size_t>(j)]);
    ++children[p];
    only_child[p] = j;
  }
  std::vector<bool> has_site(static_cast<std::size_t>(n), false);
  for (const motion::Site& s : skeleton.sites) has_site[static_cast<std::size_t>(s.parent)] = true;
  int j = 0;
  while (children[static_cast<std::size_t>(j)] == 1 && !has_site[static_cast<std::size_t>(j)])
    j = only_child[static_cast<std::size_t>(j)];
  // A plain chain never branches: then the whole chain is the figure.
  return children[static_cast<std::size_t>(j)] >= 2 ? j : 0;
}

std::vector<int> sheet_frames(const motion::Motion& motion, const ContactSheetOptions& opt) {
  check_options(opt);
  if (motion.num_frames < 1) fail(kSource, "the clip has no frames");
  const int last = opt.last_frame < 0 ? motion.num_frames - 1 : opt.last_frame;
  if (opt.first_frame < 0 || opt.first_frame > last || last >= motion.num_frames)
    fail(kSource, "frame range " + std::to_string(opt.first_frame) + ".." + std::to_string(last) +
                      " does not fit a clip of " + std::to_string(motion.num_frames) + " frames");
  std::vector<int> frames;
  if (opt.stride > 0) {
    for (int f = opt.first_frame; f <= last; f += opt.stride) frames.push_back(f);
    return frames;
  }
  const int span = last - opt.first_frame;
  // Never more cells than frames: with spacing >= 1 the rounded frames are all distinct.
  const int k = std::min(opt.count, span + 1);
  for (int i = 0; i < k; ++i)
    frames.push_back(k == 1 ? opt.first_frame
                            : opt.first_frame + static_cast<int>(std::lround(
                                                    static_cast<double>(i) * span / (k - 1))));
  return frames;
}

Image render_contact_sheet_image(const motion::Skeleton& skeleton, const motion::Motion& motion,
                                 const ContactSheetOptions& options) {
  const Sheet sheet = plan_sheet(skeleton, motion, options);
  const SurfacePtr surface = draw_sheet(sheet, options, motion.fps);
  Image image;
  image.width = cairo_image_surface_get_width(surface.get());
  image.height = cairo_image_surface_get_height(surface.get());
  image.pixels.resize(static_cast<std::size_t>(image.width) *
                      static_cast<std::size_t>(image.height));
  // Cairo rows may be padded (stride); Image rows are not. The background is opaque, so
  // cairo's premultiplied ARGB equals plain ARGB here.
  const int stride = cairo_image_surface_get_stride(surface.get());
  const unsigned char* data = cairo_image_surface_get_data(surface.get());
  for (int y = 0; y < image.height; ++y)
    std::memcpy(
        image.pixels.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(image.width),
        data + static_cast<std::size_t>(y) * static_cast<std::size_t>(stride),
        static_cast<std::size_t>(image.width) * sizeof(std::uint32_t));
  return image;
}

void render_contact_sheet(const motion::Skeleton& skeleton, const motion::Motion& motion,
                          const ContactSheetOptions& options,
                          const std::filesystem::path& png_out) {
  const Sheet sheet = plan_sheet(skeleton, motion, options);
  const SurfacePtr surface = draw_sheet(sheet, options, motion.fps);
  std::string png;
  const cairo_status_t status =
      cairo_surface_write_to_png_stream(surface.get(), append_png_bytes, &png);
  if (status != CAIRO_STATUS_SUCCESS)
    fail(png_out.string(), std::string("cannot encode PNG: ") + cairo_status_to_string(status));
  core::write_file_atomic(png_out, std::as_bytes(std::span<const char>(png)));
}

Image stack_vertically(const std::vector<Image>& images) {
  if (images.empty()) fail(kSource, "no images to stack");
  Image out;
  for (const Image& i : images) {
    out.width = std::max(out.width, i.width);
    out.height += i.height;
  }
  const std::uint32_t bg = 0xff000000u | (static_cast<std::uint32_t>(kBackground.r * 255) << 16) |
                           (static_cast<std::uint32_t>(kBackground.g * 255) << 8) |
                           static_cast<std::uint32_t>(kBackground.b * 255);
  out.pixels.assign(static_cast<std::size_t>(out.width) * static_cast<std::size_t>(out.height), bg);
  int y0 = 0;
  for (const Image& i : images) {
    for (int y = 0; y < i.height; ++y)
      std::memcpy(out.pixels.data() +
                      static_cast<std::size_t>(y0 + y) * static_cast<std::size_t>(out.width),
                  i.pixels.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(i.width),
                  static_cast<std::size_t>(i.width) * sizeof(std::uint32_t));
    y0 += i.height;
  }
  return out;
}

void write_png(const Image& image, const std::filesystem::path& png_out) {
  if (image.width <= 0 || image.height <= 0 ||
      image.pixels.size() !=
          static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height))
    fail(png_out.string(), "the image has no pixels or the wrong size");
  SurfacePtr surface(cairo_image_surface_create(CAIRO_FORMAT_ARGB32, image.width, image.height),
                     &cairo_surface_destroy);
  if (cairo_surface_status(surface.get()) != CAIRO_STATUS_SUCCESS)
    fail(png_out.string(), "cannot create the image");
  cairo_surface_flush(surface.get());
  const int stride = cairo_image_surface_get_stride(surface.get());
  unsigned char* data = cairo_image_surface_get_data(surface.get());
  for (int y = 0; y < image.height; ++y)
    std::memcpy(
        data + static_cast<std::size_t>(y) * static_cast<std::size_t>(stride),
        image.pixels.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(image.width),
        static_cast<std::size_t>(image.width) * sizeof(std::uint32_t));
  cairo_surface_mark_dirty(surface.get());
  std::string png;
  const cairo_status_t status =
      cairo_surface_write_to_png_stream(surface.get(), append_png_bytes, &png);
  if (status != CAIRO_STATUS_SUCCESS)
    fail(png_out.string(), std::string("cannot encode PNG: ") + cairo_status_to_string(status));
  core::write_file_atomic(png_out, std::as_bytes(std::span<const char>(png)));
}

}  // namespace dancecraft::preview
