#include "dancecraft/preview/analysis_plot.hpp"

#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <set>

#include "dancecraft/core/error.hpp"

namespace dancecraft::preview {
namespace {

struct Panel {
  double top, height;
};

constexpr double kLeft = 70, kRight = 20, kTitle = 34, kPanelGap = 26;

void text(cairo_t* cr, double x, double y, double size, const std::string& s) {
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, size);
  cairo_move_to(cr, x, y);
  cairo_show_text(cr, s.c_str());
}

void frame(cairo_t* cr, const Panel& p, double w, const std::string& label) {
  cairo_set_source_rgb(cr, 0.97, 0.97, 0.97);
  cairo_rectangle(cr, kLeft, p.top, w - kLeft - kRight, p.height);
  cairo_fill(cr);
  cairo_set_source_rgb(cr, 0.2, 0.2, 0.2);
  text(cr, 8, p.top + 14, 12, label);
}

}  // namespace

void render_analysis_plot(std::span<const float> mono, double rate,
                          std::span<const analysis::Descriptor> hops,
                          const AnalysisPlotOptions& options, const std::filesystem::path& out) {
  const double w = std::max(400, options.width_px);
  const Panel wave{kTitle, 90}, energy{wave.top + wave.height + kPanelGap, 90},
      tempo{energy.top + energy.height + kPanelGap, 140},
      type{tempo.top + tempo.height + kPanelGap, 70};
  const double h = type.top + type.height + 40;
  std::unique_ptr<cairo_surface_t, decltype(&cairo_surface_destroy)> surface(
      cairo_image_surface_create(CAIRO_FORMAT_RGB24, static_cast<int>(w), static_cast<int>(h)),
      cairo_surface_destroy);
  std::unique_ptr<cairo_t, decltype(&cairo_destroy)> ctx(cairo_create(surface.get()),
                                                         cairo_destroy);
  cairo_t* cr = ctx.get();
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);

  const double duration = std::max(rate > 0 ? static_cast<double>(mono.size()) / rate : 0.0,
                                   hops.empty() ? 0.0 : hops.back().time_s);
  const double span_s = std::max(duration, 1e-3);
  const double plot_w = w - kLeft - kRight;
  auto x_of = [&](double t) { return kLeft + plot_w * t / span_s; };

  cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
  text(cr, kLeft, 22, 15, options.title.empty() ? "analysis" : options.title);

  // Waveform: min/max per pixel column.
  frame(cr, wave, w, "wave");
  cairo_set_source_rgb(cr, 0.25, 0.35, 0.55);
  cairo_set_line_width(cr, 1);
  const auto cols = static_cast<std::size_t>(plot_w);
  for (std::size_t c = 0; c < cols && !mono.empty(); ++c) {
    const std::size_t a = static_cast<std::size_t>(static_cast<double>(c) /
                                                   static_cast<double>(cols) * span_s * rate);
    const std::size_t b =
        std::min(mono.size(), static_cast<std::size_t>(static_cast<double>(c + 1) /
                                                       static_cast<double>(cols) * span_s * rate));
    if (a >= b) continue;
    const auto [lo, hi] = std::minmax_element(mono.begin() + static_cast<std::ptrdiff_t>(a),
                                              mono.begin() + static_cast<std::ptrdiff_t>(b));
    const double mid = wave.top + wave.height / 2;
    cairo_move_to(cr, kLeft + static_cast<double>(c) + 0.5,
                  mid - std::clamp(*hi, -1.f, 1.f) * wave.height / 2);
    cairo_line_to(cr, kLeft + static_cast<double>(c) + 0.5,
                  mid - std::clamp(*lo, -1.f, 1.f) * wave.height / 2);
  }
  cairo_stroke(cr);

  // Energy (Stevens) in orange, short-term loudness (-70..0 LUFS) in green.
  frame(cr, energy, w, "energy");
  cairo_set_source_rgb(cr, 0.2, 0.2, 0.2);
  text(cr, 8, energy.top + 30, 10, "orange: I^0.67");
  text(cr, 8, energy.top + 44, 10, "green: LUFS");
  auto series = [&](const Panel& p, auto value, double r, double g, double b) {
    cairo_set_source_rgb(cr, r, g, b);
    cairo_set_line_width(cr, 1.6);
    bool first = true;
    for (const auto& d : hops) {
      const double v = std::clamp(value(d), 0.0, 1.0);
      const double x = x_of(d.time_s), y = p.top + p.height * (1 - v);
      first ? cairo_move_to(cr, x, y) : cairo_line_to(cr, x, y);
      first = false;
    }
    cairo_stroke(cr);
  };
  series(
      energy, [](const analysis::Descriptor& d) { return static_cast<double>(d.energy); }, 0.9, 0.5,
      0.1);
  series(
      energy, [](const analysis::Descriptor& d) { return (d.loudness_lufs + 70.0) / 70.0; }, 0.2,
      0.6, 0.3);

  // Tempo 40..220 BPM; dot darkness = confidence; beats as ticks along the bottom.
  frame(cr, tempo, w, "tempo");
  cairo_set_source_rgb(cr, 0.5, 0.5, 0.5);
  for (int bpm = 60; bpm <= 200; bpm += 20) {
    const double y = tempo.top + tempo.height * (1 - (bpm - 40) / 180.0);
    text(cr, kLeft - 30, y + 4, 10, std::to_string(bpm));
    cairo_set_line_width(cr, 0.5);
    cairo_move_to(cr, kLeft, y);
    cairo_line_to(cr, w - kRight, y);
    cairo_stroke(cr);
  }
  for (const auto& d : hops) {
    if (d.tempo_bpm <= 0) continue;
    const double c = std::clamp(static_cast<double>(d.tempo_confidence), 0.0, 1.0);
    cairo_set_source_rgb(cr, 0.8 - 0.7 * c, 0.1, 0.9 - 0.5 * c);
    cairo_arc(cr, x_of(d.time_s), tempo.top + tempo.height * (1 - (d.tempo_bpm - 40) / 180.0), 2.2,
              0, 2 * M_PI);
    cairo_fill(cr);
  }
  std::set<long> beats;  // the same beat is reported by several hops: draw it once (10 ms grid)
  for (const auto& d : hops)
    if (d.last_beat_s >= 0) beats.insert(std::lround(d.last_beat_s * 100));
  cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
  cairo_set_line_width(cr, 1);
  for (long b : beats) {
    const double x = x_of(static_cast<double>(b) / 100.0);
    cairo_move_to(cr, x, tempo.top + tempo.height - 10);
    cairo_line_to(cr, x, tempo.top + tempo.height);
  }
  cairo_stroke(cr);

  // Music type: stacked probabilities none (grey) / slow (blue) / fast (red).
  frame(cr, type, w, "type");
  cairo_set_source_rgb(cr, 0.2, 0.2, 0.2);
  text(cr, 8, type.top + 30, 10, "grey none");
  text(cr, 8, type.top + 44, 10, "blue slow");
  text(cr, 8, type.top + 58, 10, "red fast");
  const double step = hops.size() > 1 ? x_of(hops[1].time_s) - x_of(hops[0].time_s) : plot_w;
  for (const auto& d : hops) {
    const double x = x_of(d.time_s) - step;
    double y = type.top + type.height;
    const double colours[3][3] = {{0.7, 0.7, 0.7}, {0.2, 0.4, 0.85}, {0.85, 0.2, 0.2}};
    for (int k = 0; k < 3; ++k) {
      const double hk =
          type.height *
          std::clamp(static_cast<double>(d.type_probability[static_cast<std::size_t>(k)]), 0.0,
                     1.0);
      cairo_set_source_rgb(cr, colours[k][0], colours[k][1], colours[k][2]);
      cairo_rectangle(cr, x, y - hk, step + 0.5, hk);
      cairo_fill(cr);
      y -= hk;
    }
  }

  // Time axis.
  cairo_set_source_rgb(cr, 0.3, 0.3, 0.3);
  const double tick = span_s > 120 ? 20 : span_s > 40 ? 5 : span_s > 10 ? 2 : 0.5;
  for (double t = 0; t <= span_s + 1e-9; t += tick)
    text(cr, x_of(t) - 8, h - 16, 10,
         (tick < 1 ? std::to_string(t).substr(0, 3) : std::to_string(static_cast<int>(t))) + "s");

  cairo_surface_flush(surface.get());
  if (cairo_surface_write_to_png(surface.get(), out.c_str()) != CAIRO_STATUS_SUCCESS)
    fail(out.string(), "cannot write the PNG");
}

}  // namespace dancecraft::preview
