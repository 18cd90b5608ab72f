#include "dancecraft/synth/kinematic_beats.hpp"

#include <algorithm>
#include <cmath>

#include "dancecraft/motion/canonical.hpp"
#include "dancecraft/motion/forward_kinematics.hpp"

namespace dancecraft::synth {

std::vector<float> kinetic_speed(const motion::Motion& m, SpeedFrame frame) {
  std::vector<float> speed(static_cast<std::size_t>(std::max(0, m.num_frames)), 0.0f);
  if (m.num_frames < 2) return speed;
  const motion::Skeleton& skeleton = motion::canonical::skeleton();
  const auto J = static_cast<std::size_t>(skeleton.size());
  std::vector<Transform> a(J), b(J);
  motion::forward_kinematics(skeleton, m, 0, a);
  for (int f = 1; f < m.num_frames; ++f) {
    motion::forward_kinematics(skeleton, m, f, b);
    double sum = 0;
    // Body frame: positions relative to the hips' position (travel across the floor removed).
    const Vec3 shift =
        frame == SpeedFrame::kBody ? Vec3(b[0].translation - a[0].translation) : Vec3(Vec3::Zero());
    for (std::size_t j = 0; j < J; ++j) sum += (b[j].translation - a[j].translation - shift).norm();
    speed[static_cast<std::size_t>(f)] = static_cast<float>(sum / static_cast<double>(J)) * m.fps;
    std::swap(a, b);
  }
  speed[0] = speed[1];
  return speed;
}

std::vector<float> gaussian_smooth(std::span<const float> x, float sigma) {
  const int n = static_cast<int>(x.size());
  std::vector<float> out(x.begin(), x.end());
  if (n == 0 || !(sigma > 0.0f)) return out;
  const int radius = static_cast<int>(4.0f * sigma + 0.5f);  // scipy: int(truncate * sd + 0.5)
  std::vector<double> kernel(static_cast<std::size_t>(2 * radius + 1));
  double total = 0;
  for (int k = -radius; k <= radius; ++k) {
    const double w = std::exp(-0.5 * (k * k) / (static_cast<double>(sigma) * sigma));
    kernel[static_cast<std::size_t>(k + radius)] = w;
    total += w;
  }
  // 'reflect': index -1 is x[0], -2 is x[1]; n is x[n - 1]. Repeated for kernels wider than x.
  const auto reflect = [n](int i) {
    const int period = 2 * n;
    i %= period;
    if (i < 0) i += period;
    return i < n ? i : period - 1 - i;
  };
  for (int i = 0; i < n; ++i) {
    double acc = 0;
    for (int k = -radius; k <= radius; ++k)
      acc += kernel[static_cast<std::size_t>(k + radius)] *
             x[static_cast<std::size_t>(reflect(i + k))];
    out[static_cast<std::size_t>(i)] = static_cast<float>(acc / total);
  }
  return out;
}

std::vector<int> local_minima(std::span<const float> x) {
  std::vector<int> out;
  for (std::size_t i = 1; i + 1 < x.size(); ++i)
    if (x[i] < x[i - 1] && x[i] < x[i + 1]) out.push_back(static_cast<int>(i));
  return out;
}

std::vector<int> kinematic_beats(const motion::Motion& m) {
  const std::vector<float> speed = kinetic_speed(m);
  return local_minima(gaussian_smooth(speed, kBeatSmoothingSeconds * m.fps));
}

MotionTempo motion_tempo(std::span<const float> speed, float fps, float min_bpm, float max_bpm) {
  MotionTempo best;
  const int n = static_cast<int>(speed.size());
  const int lag_lo = std::max(1, static_cast<int>(std::floor(60.0f * fps / max_bpm)));
  const int lag_hi = static_cast<int>(std::ceil(60.0f * fps / min_bpm));
  if (n < 2 * lag_hi) return best;
  // Detrend: the speed minus its own slow drift (a Gaussian of one slowest period), so that
  // the autocorrelation sees the beat-rate pulsing, not the phrase-long swells.
  const std::vector<float> drift = gaussian_smooth(speed, static_cast<float>(lag_hi));
  std::vector<double> c(static_cast<std::size_t>(n));
  double var = 0;
  for (int i = 0; i < n; ++i) {
    c[static_cast<std::size_t>(i)] =
        speed[static_cast<std::size_t>(i)] - drift[static_cast<std::size_t>(i)];
    var += c[static_cast<std::size_t>(i)] * c[static_cast<std::size_t>(i)];
  }
  if (var <= 1e-12) return best;
  std::vector<double> r(static_cast<std::size_t>(lag_hi + 2), 0.0);
  for (int lag = std::max(1, lag_lo - 1); lag <= lag_hi + 1; ++lag) {
    double acc = 0;
    for (int i = 0; i + lag < n; ++i)
      acc += c[static_cast<std::size_t>(i)] * c[static_cast<std::size_t>(i + lag)];
    // Unbiased by the overlap so long lags are not penalised, then normalised by the variance.
    r[static_cast<std::size_t>(lag)] = (acc / (n - lag)) / (var / n);
  }
  // Peaks of the autocorrelation, not the slope down from lag 0 at the short end of the range.
  std::vector<int> peaks;
  double top = -1e9;
  for (int lag = lag_lo; lag <= lag_hi; ++lag) {
    const double v = r[static_cast<std::size_t>(lag)];
    if (v >= r[static_cast<std::size_t>(lag - 1)] && v >= r[static_cast<std::size_t>(lag + 1)]) {
      peaks.push_back(lag);
      top = std::max(top, v);
    }
  }
  // A periodic curve peaks again at every multiple of its period, about as high: the shortest
  // lag within 15 % of the highest peak is the beat, its multiples are bars.
  int best_lag = -1;
  for (int lag : peaks)
    if (r[static_cast<std::size_t>(lag)] >= top - 0.15 * std::abs(top)) {
      best_lag = lag;
      break;
    }
  if (best_lag < 0) return best;
  // Parabolic interpolation of the peak for a period finer than one frame.
  const double y0 = r[static_cast<std::size_t>(best_lag - 1)],
               y1 = r[static_cast<std::size_t>(best_lag)],
               y2 = r[static_cast<std::size_t>(best_lag + 1)];
  const double denom = y0 - 2 * y1 + y2;
  const double shift =
      std::abs(denom) > 1e-12 ? std::clamp(0.5 * (y0 - y2) / denom, -0.5, 0.5) : 0.0;
  best.bpm = static_cast<float>(60.0 * fps / (best_lag + shift));
  best.strength = static_cast<float>(y1);
  return best;
}

}  // namespace dancecraft::synth
