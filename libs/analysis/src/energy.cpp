#include "dancecraft/analysis/energy.hpp"

#include <ebur128.h>

#include <algorithm>
#include <cmath>

#include "dancecraft/core/error.hpp"

namespace dancecraft::analysis {

// The window's sum of squares is kept as a ring of per-block sums (blocks of `block_` samples),
// so pushing costs O(samples) and reading O(1) with no drift from adding and subtracting floats.
struct EnergyMeter::Impl {
  ebur128_state* r128 = nullptr;
  std::size_t block = 0;     // samples per ring block
  std::vector<double> ring;  // sums of squares of complete blocks
  std::size_t head = 0;      // next ring slot to overwrite
  std::size_t filled = 0;    // complete blocks in the ring
  double current = 0;        // sum of squares of the block being filled
  std::size_t current_n = 0;
  double ring_sum = 0;

  ~Impl() {
    if (r128) ebur128_destroy(&r128);
  }
};

EnergyMeter::EnergyMeter(double rate, double window_s) : impl_(std::make_unique<Impl>()) {
  if (!(rate >= 1000 && rate <= 768000)) fail("EnergyMeter", "sample rate out of range");
  impl_->r128 = ebur128_init(1, static_cast<unsigned long>(std::lround(rate)), EBUR128_MODE_S);
  if (impl_->r128 == nullptr) fail("libebur128", "cannot create a loudness meter");
  // 30 blocks of 0.1 s make the 3 s window; the reading lags a block at most.
  impl_->block =
      std::max<std::size_t>(1, static_cast<std::size_t>(std::lround(rate * window_s / 30)));
  impl_->ring.assign(30, 0.0);
}

EnergyMeter::~EnergyMeter() = default;

void EnergyMeter::push(std::span<const float> samples) {
  Impl& m = *impl_;
  if (!samples.empty()) ebur128_add_frames_float(m.r128, samples.data(), samples.size());
  for (float s : samples) {
    m.current += static_cast<double>(s) * s;
    if (++m.current_n == m.block) {
      m.ring_sum += m.current - m.ring[m.head];
      m.ring[m.head] = m.current;
      m.head = (m.head + 1) % m.ring.size();
      m.filled = std::min(m.filled + 1, m.ring.size());
      m.current = 0;
      m.current_n = 0;
      // Re-sum once per lap so rounding cannot accumulate.
      if (m.head == 0) {
        m.ring_sum = 0;
        for (double v : m.ring) m.ring_sum += v;
      }
    }
  }
}

float EnergyMeter::intensity() const {
  const Impl& m = *impl_;
  const double n = static_cast<double>(m.filled * m.block + m.current_n);
  if (n <= 0) return 0;
  // The partial block is counted too, so a steady signal reads steadily between blocks,
  // at the price of a window up to one block longer than 3 s.
  return static_cast<float>(2.0 * (m.ring_sum + m.current) / n);
}

float EnergyMeter::energy() const { return std::pow(intensity(), kStevensExponent); }

float EnergyMeter::loudness_lufs() const {
  double lufs = -HUGE_VAL;
  if (ebur128_loudness_shortterm(impl_->r128, &lufs) != EBUR128_SUCCESS) return -70.f;
  if (!std::isfinite(lufs)) return -70.f;
  return static_cast<float>(std::max(lufs, -70.0));
}

float integrated_loudness_lufs(std::span<const float> mono, double rate) {
  if (!(rate >= 1000 && rate <= 768000))
    fail("integrated_loudness_lufs", "sample rate out of range");
  ebur128_state* r128 =
      ebur128_init(1, static_cast<unsigned long>(std::lround(rate)), EBUR128_MODE_I);
  if (r128 == nullptr) fail("libebur128", "cannot create a loudness meter");
  if (!mono.empty()) ebur128_add_frames_float(r128, mono.data(), mono.size());
  double lufs = -HUGE_VAL;
  const bool ok = ebur128_loudness_global(r128, &lufs) == EBUR128_SUCCESS;
  ebur128_destroy(&r128);
  if (!ok || !std::isfinite(lufs)) return -70.f;
  return static_cast<float>(std::max(lufs, -70.0));
}

std::vector<float> at_loudness(std::span<const float> mono, double rate, float lufs) {
  const float now = integrated_loudness_lufs(mono, rate);
  std::vector<float> out(mono.begin(), mono.end());
  if (now <= -60) return out;
  const auto gain = static_cast<float>(std::pow(10.0, (lufs - now) / 20.0));
  for (float& x : out) x = std::clamp(x * gain, -1.0f, 1.0f);
  return out;
}

}  // namespace dancecraft::analysis
