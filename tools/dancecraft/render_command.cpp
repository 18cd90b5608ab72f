// dancecraft render LIBRARY --clip NAME --frames A:B -o out.png
#include <cstdio>
#include <string>

#include "commands.hpp"
#include "dancecraft/core/error.hpp"
#include "dancecraft/motion/canonical.hpp"
#include "dancecraft/motion/library.hpp"
#include "dancecraft/preview/contact_sheet.hpp"

namespace dancecraft::cli {

namespace {

// "A:B" (inclusive), "A:" (to the end) or ":B".
void parse_frames(const std::string& s, preview::ContactSheetOptions& o) {
  const auto colon = s.find(':');
  if (colon == std::string::npos) fail("--frames", "expected A:B, got '" + s + "'");
  try {
    if (colon > 0) o.first_frame = std::stoi(s.substr(0, colon));
    if (colon + 1 < s.size()) o.last_frame = std::stoi(s.substr(colon + 1));
  } catch (const std::exception&) {
    fail("--frames", "expected whole numbers in A:B, got '" + s + "'");
  }
}

}  // namespace

void add_render_command(CLI::App& app) {
  auto* cmd =
      app.add_subcommand("render", "Draw a library clip as a stick-figure contact sheet (PNG)");
  static std::string file, clip, frames = "0:", out = "contact-sheet.png";
  static preview::ContactSheetOptions opt;
  static bool side = false;
  cmd->add_option("library", file, "Library file")->required();
  cmd->add_option("--clip", clip, "Clip name (see `library info`)")->required();
  cmd->add_option("--frames", frames, "Frame range A:B, inclusive (default: the whole clip)");
  cmd->add_option("--count", opt.count, "Number of frames to draw, evenly spaced");
  cmd->add_option("--columns", opt.columns, "Cells per row");
  cmd->add_option("--cell", opt.cell_px, "Cell size in pixels");
  cmd->add_flag("--side", side, "Add a side view under the front view");
  cmd->add_option("-o,--out", out, "PNG to write");
  cmd->callback([] {
    parse_frames(frames, opt);
    opt.front_and_side = side;
    const motion::Library lib = motion::load_library(file);
    const motion::LibraryClip* c = lib.find(clip);
    if (c == nullptr) fail(file, "has no clip named '" + clip + "'");
    opt.title = c->info.name + "  (" + c->info.style + ", " + c->info.source + ")";
    preview::render_contact_sheet(motion::canonical::skeleton(), c->motion, opt, out);
    std::printf("wrote %s\n", out.c_str());
  });
}

}  // namespace dancecraft::cli
