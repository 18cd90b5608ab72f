#pragma once
// The analyzer's timeline as a picture: waveform, energy and loudness, tempo with its
// confidence and the beats, and the music type with its probabilities, on one time axis.
#include <filesystem>
#include <span>
#include <string>

#include "dancecraft/analysis/descriptor.hpp"

namespace dancecraft::preview {

struct AnalysisPlotOptions {
  int width_px = 1400;
  std::string title;
};

// `mono` at `rate` is the analysed audio (for the waveform panel). Writes a PNG; throws Error
// naming `out` if it cannot be written.
void render_analysis_plot(std::span<const float> mono, double rate,
                          std::span<const analysis::Descriptor> hops,
                          const AnalysisPlotOptions& options, const std::filesystem::path& out);

}  // namespace dancecraft::preview
