#include "dancecraft/audio/resample.hpp"

#include <soxr.h>

#include <cmath>
#include <string>

#include "dancecraft/core/error.hpp"

namespace dancecraft::audio {
namespace {

void check_rate(double rate, const char* which) {
  if (!std::isfinite(rate) || rate <= 0) {
    fail("resample",
         std::string(which) + " rate " + std::to_string(rate) + " Hz is not a positive number");
  }
}

}  // namespace

struct StreamResampler::Impl {
  soxr_t soxr = nullptr;
  double ratio = 1;
  ~Impl() { soxr_delete(soxr); }

  // Runs soxr until it has taken all of `in` (or, with in == nullptr, until the flush yields
  // nothing more), growing `out` in place so that steady streaming does not allocate.
  void run(const float* in, std::size_t in_len, std::vector<float>& out) {
    std::size_t consumed = 0;
    while (true) {
      const std::size_t left = in_len - consumed;
      // What this much input can yield, plus slack for what the filter released.
      const std::size_t room = static_cast<std::size_t>(std::ceil(left * ratio)) + 64;
      const std::size_t have = out.size();
      out.resize(have + room);
      std::size_t idone = 0;
      std::size_t odone = 0;
      const soxr_error_t err = soxr_process(soxr, in ? in + consumed : nullptr, left, &idone,
                                            out.data() + have, room, &odone);
      out.resize(have + odone);
      if (err) fail("resample", std::string("soxr: ") + err);
      consumed += idone;
      if (in) {
        if (consumed >= in_len && odone < room) return;
      } else if (odone == 0) {
        return;
      }
    }
  }
};

StreamResampler::StreamResampler(double in_rate, double out_rate)
    : in_rate_(in_rate), out_rate_(out_rate) {
  check_rate(in_rate, "input");
  check_rate(out_rate, "output");
  if (in_rate == out_rate) return;
  impl_ = std::make_unique<Impl>();
  impl_->ratio = out_rate / in_rate;
  soxr_error_t err = nullptr;
  const soxr_io_spec_t io = soxr_io_spec(SOXR_FLOAT32_I, SOXR_FLOAT32_I);
  const soxr_quality_spec_t quality = soxr_quality_spec(SOXR_HQ, 0);
  // One thread: the callers already run one stream per thread, and soxr's OpenMP pool would
  // only add start-up cost and non-determinism of timing.
  const soxr_runtime_spec_t runtime = soxr_runtime_spec(1);
  impl_->soxr = soxr_create(in_rate, out_rate, 1, &err, &io, &quality, &runtime);
  if (err || !impl_->soxr) {
    fail("resample", std::string("soxr cannot convert ") + std::to_string(in_rate) + " Hz to " +
                         std::to_string(out_rate) + " Hz: " + (err ? err : "unknown error"));
  }
}

StreamResampler::~StreamResampler() = default;
StreamResampler::StreamResampler(StreamResampler&&) noexcept = default;
StreamResampler& StreamResampler::operator=(StreamResampler&&) noexcept = default;

void StreamResampler::push(std::span<const float> in, std::vector<float>& out) {
  if (!impl_) {
    out.insert(out.end(), in.begin(), in.end());
    return;
  }
  if (in.empty()) return;  // soxr reads an empty input as the end of the stream
  impl_->run(in.data(), in.size(), out);
}

void StreamResampler::flush(std::vector<float>& out) {
  if (!impl_) return;
  impl_->run(nullptr, 0, out);
  // After the end of input soxr only drains; clearing readies it for a new stream.
  soxr_clear(impl_->soxr);
}

double StreamResampler::delay_samples() const { return impl_ ? soxr_delay(impl_->soxr) : 0.0; }

std::vector<float> resample(std::span<const float> mono, double in_rate, double out_rate) {
  StreamResampler r(in_rate, out_rate);
  std::vector<float> out;
  out.reserve(static_cast<std::size_t>(std::ceil(mono.size() * (out_rate / in_rate))) + 64);
  r.push(mono, out);
  r.flush(out);
  return out;
}

}  // namespace dancecraft::audio
