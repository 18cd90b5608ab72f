// YAMNet network (MobileNet v1) in float32, plus the class map and whole-clip patching.
//
// Speed: ~67 M multiply-adds per patch, nearly all in the 1x1 pointwise convs. Those run as
// [H*W, Cin] x [Cin, Cout] products with a register-blocked kernel on weights packed once at
// load into column panels, instead of Eigen's GEMM: Eigen repacks the right-hand side on every
// call (the whole 12 MB of weights per patch) and heap-allocates its blocking buffers above
// 128 KB, while run() must not allocate. The kernels use Eigen's packet primitives, so they
// are vectorised at -O2 and on any SIMD width Eigen was built for (SSE, AVX2, AVX-512).
#include "dancecraft/analysis/yamnet.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>

#include "dancecraft/core/error.hpp"
#include "dancecraft/core/file_io.hpp"
#include "dancecraft/core/safetensors.hpp"

namespace dancecraft::analysis {

namespace {

using Packet = Eigen::internal::packet_traits<float>::type;
constexpr int kLanes = Eigen::internal::packet_traits<float>::size;
constexpr int kNr = 2 * kLanes;  // columns per packed weight panel (two packets)
constexpr int kMr = 6;           // rows per micro-tile: every H*W here (1536 .. 6) is a multiple
using AlignedVec = detail::AlignedFloats;

// max(x, 0) as a compare-and-mask: GCC 12 warns (-Wmaybe-uninitialized, a false positive in
// its own avx512fintrin.h) wherever _mm512_max_ps is inlined, and the build has no warnings.
inline Packet relu(const Packet& x) {
  return Eigen::internal::pand(Eigen::internal::pcmp_lt(Eigen::internal::pset1<Packet>(0.0f), x),
                               x);
}

int round_up(int n, int m) { return (n + m - 1) / m * m; }

// C[M, ldc] = relu(A[M, K] * B + bias) for the first `n_pad` columns, where B is packed as
// n_pad / kNr panels of [K][kNr] and bias is padded to n_pad.
template <int R>
void gemm_tile(const float* a, int lda, const float* panel, int k_len, const float* bias, float* c,
               int ldc, bool apply_relu) {
  Packet acc0[R], acc1[R];
  const Packet bias0 = Eigen::internal::pload<Packet>(bias);
  const Packet bias1 = Eigen::internal::pload<Packet>(bias + kLanes);
#pragma GCC unroll 8
  for (int r = 0; r < R; ++r) {
    acc0[r] = bias0;
    acc1[r] = bias1;
  }
  for (int k = 0; k < k_len; ++k) {
    const Packet w0 = Eigen::internal::pload<Packet>(panel + k * kNr);
    const Packet w1 = Eigen::internal::pload<Packet>(panel + k * kNr + kLanes);
#pragma GCC unroll 8
    for (int r = 0; r < R; ++r) {
      const Packet x = Eigen::internal::pset1<Packet>(a[r * lda + k]);
      acc0[r] = Eigen::internal::pmadd(x, w0, acc0[r]);
      acc1[r] = Eigen::internal::pmadd(x, w1, acc1[r]);
    }
  }
#pragma GCC unroll 8
  for (int r = 0; r < R; ++r) {
    if (apply_relu) {
      acc0[r] = relu(acc0[r]);
      acc1[r] = relu(acc1[r]);
    }
    Eigen::internal::pstoreu(c + r * ldc, acc0[r]);
    Eigen::internal::pstoreu(c + r * ldc + kLanes, acc1[r]);
  }
}

// One row (the classifier): a tile of one row has only two FMA chains and stalls on their
// latency, so four panels are done side by side (eight chains).
void gemv_packed(const float* a, int k_len, const float* packed, int n_pad, const float* bias,
                 float* c) {
  constexpr int kG = 4;
  const int panels = n_pad / kNr;
  int p = 0;
  for (; p + kG <= panels; p += kG) {
    Packet acc[2 * kG];
    const float* pan[kG];
#pragma GCC unroll 8
    for (int g = 0; g < kG; ++g) {
      pan[g] = packed + std::size_t(p + g) * k_len * kNr;
      acc[2 * g] = Eigen::internal::pload<Packet>(bias + (p + g) * kNr);
      acc[2 * g + 1] = Eigen::internal::pload<Packet>(bias + (p + g) * kNr + kLanes);
    }
    for (int k = 0; k < k_len; ++k) {
      const Packet x = Eigen::internal::pset1<Packet>(a[k]);
#pragma GCC unroll 8
      for (int g = 0; g < kG; ++g) {
        acc[2 * g] =
            Eigen::internal::pmadd(x, Eigen::internal::pload<Packet>(pan[g] + k * kNr), acc[2 * g]);
        acc[2 * g + 1] = Eigen::internal::pmadd(
            x, Eigen::internal::pload<Packet>(pan[g] + k * kNr + kLanes), acc[2 * g + 1]);
      }
    }
#pragma GCC unroll 8
    for (int g = 0; g < 2 * kG; ++g) Eigen::internal::pstoreu(c + p * kNr + g * kLanes, acc[g]);
  }
  for (; p < panels; ++p)
    gemm_tile<1>(a, k_len, packed + std::size_t(p) * k_len * kNr, k_len, bias + p * kNr,
                 c + p * kNr, n_pad, false);
}

void gemm_packed(const float* a, int m, int k_len, const float* packed, int n_pad,
                 const float* bias, float* c, int ldc, bool apply_relu) {
  // Panels outer, rows inner: one panel (K x kNr, at most 128 KB) stays in L2 while every
  // row tile streams past it; the activations (at most 384 KB) are re-read per panel.
  for (int p = 0; p < n_pad / kNr; ++p) {
    const float* panel = packed + std::size_t(p) * k_len * kNr;
    const float* bp = bias + p * kNr;
    float* cp = c + p * kNr;
    int r = 0;
    for (; r + kMr <= m; r += kMr)
      gemm_tile<kMr>(a + std::size_t(r) * k_len, k_len, panel, k_len, bp, cp + std::size_t(r) * ldc,
                     ldc, apply_relu);
    const float* ar = a + std::size_t(r) * k_len;
    float* cr = cp + std::size_t(r) * ldc;
    switch (m - r) {
      case 0:
        break;
      case 1:
        gemm_tile<1>(ar, k_len, panel, k_len, bp, cr, ldc, apply_relu);
        break;
      case 2:
        gemm_tile<2>(ar, k_len, panel, k_len, bp, cr, ldc, apply_relu);
        break;
      case 3:
        gemm_tile<3>(ar, k_len, panel, k_len, bp, cr, ldc, apply_relu);
        break;
      case 4:
        gemm_tile<4>(ar, k_len, panel, k_len, bp, cr, ldc, apply_relu);
        break;
      default:
        gemm_tile<5>(ar, k_len, panel, k_len, bp, cr, ldc, apply_relu);
        break;
    }
  }
}

// Packs W [n][k] (row-major, output-major as stored) into panels [n_pad / kNr][k][kNr],
// zero-filling the columns past n.
AlignedVec pack_panels(const std::vector<float>& w, int n, int k_len) {
  const int n_pad = round_up(n, kNr);
  AlignedVec packed(std::size_t(n_pad) * k_len, 0.0f);
  for (int j = 0; j < n; ++j) {
    const int p = j / kNr, col = j % kNr;
    for (int k = 0; k < k_len; ++k)
      packed[(std::size_t(p) * k_len + k) * kNr + col] = w[std::size_t(j) * k_len + k];
  }
  return packed;
}

AlignedVec padded(const std::vector<float>& v, int n_pad) {
  AlignedVec out(n_pad, 0.0f);
  std::copy(v.begin(), v.end(), out.begin());
  return out;
}

// 3x3 depthwise conv + bias + ReLU, HWC, TensorFlow SAME padding: stride 1 pads 1 on each
// side; stride 2 on an even size pads 0 before and 1 after (out = in / 2).
template <int P>
void depthwise_block(const float* in, int h, int w, int ch, int stride, const float* wt,
                     const float* bias, float* out, int c0) {
  const int ho = (h + stride - 1) / stride, wo = (w + stride - 1) / stride;
  const int pad = stride == 1 ? 1 : 0;
  for (int oh = 0; oh < ho; ++oh) {
    for (int ow = 0; ow < wo; ++ow) {
      Packet acc[P];
#pragma GCC unroll 4
      for (int q = 0; q < P; ++q) acc[q] = Eigen::internal::pload<Packet>(bias + c0 + q * kLanes);
      for (int kh = 0; kh < 3; ++kh) {
        const int ih = oh * stride + kh - pad;
        if (ih < 0 || ih >= h) continue;
        for (int kw = 0; kw < 3; ++kw) {
          const int iw = ow * stride + kw - pad;
          if (iw < 0 || iw >= w) continue;
          const float* x = in + (std::size_t(ih) * w + iw) * ch + c0;
          const float* k = wt + (kh * 3 + kw) * ch + c0;
#pragma GCC unroll 4
          for (int q = 0; q < P; ++q)
            acc[q] = Eigen::internal::pmadd(Eigen::internal::pload<Packet>(x + q * kLanes),
                                            Eigen::internal::pload<Packet>(k + q * kLanes), acc[q]);
        }
      }
      float* o = out + (std::size_t(oh) * wo + ow) * ch + c0;
#pragma GCC unroll 4
      for (int q = 0; q < P; ++q) Eigen::internal::pstore(o + q * kLanes, relu(acc[q]));
    }
  }
}

void depthwise(const float* in, int h, int w, int ch, int stride, const float* wt,
               const float* bias, float* out) {
  // Four packets per pass where the channels allow, so four independent FMA chains hide
  // the FMA latency; channel counts here are all multiples of 32, so every block is whole.
  int c0 = 0;
  for (; c0 + 4 * kLanes <= ch; c0 += 4 * kLanes)
    depthwise_block<4>(in, h, w, ch, stride, wt, bias, out, c0);
  for (; c0 + 2 * kLanes <= ch; c0 += 2 * kLanes)
    depthwise_block<2>(in, h, w, ch, stride, wt, bias, out, c0);
  for (; c0 + kLanes <= ch; c0 += kLanes)
    depthwise_block<1>(in, h, w, ch, stride, wt, bias, out, c0);
}

struct LayerSpec {
  int cin, cout, stride;
};
// layer2 .. layer14 (ARCHITECTURE.md, section 2).
constexpr std::array<LayerSpec, 13> kSeparable{{{32, 64, 1},
                                                {64, 128, 2},
                                                {128, 128, 1},
                                                {128, 256, 2},
                                                {256, 256, 1},
                                                {256, 512, 2},
                                                {512, 512, 1},
                                                {512, 512, 1},
                                                {512, 512, 1},
                                                {512, 512, 1},
                                                {512, 512, 1},
                                                {512, 1024, 2},
                                                {1024, 1024, 1}}};

constexpr int kL1Channels = 32;
constexpr int kL1H = 48, kL1W = 32;
constexpr std::size_t kMaxActivation = std::size_t{48} * 32 * 64;  // layer2's output
constexpr int kClassesPadded = (YamnetOutput::kClasses + kNr - 1) / kNr * kNr;

static_assert(kL1Channels % kNr == 0, "layer1 is computed as whole packed panels");

}  // namespace

struct YamnetModel::Weights {
  struct Separable {
    AlignedVec dw_w, dw_b;  // [9][cin], [cin]
    AlignedVec pw_w, pw_b;  // packed panels [cout/kNr][cin][kNr], [cout]
  };
  AlignedVec l1_w, l1_b;  // [9][32] (tap-major, so a tap's 32 channels are contiguous), [32]
  std::array<Separable, 13> sep;
  AlignedVec cls_w, cls_b;  // packed [kClassesPadded/kNr][1024][kNr], [kClassesPadded]
};

YamnetModel::~YamnetModel() = default;
YamnetModel::YamnetModel(YamnetModel&&) noexcept = default;
YamnetModel& YamnetModel::operator=(YamnetModel&&) noexcept = default;

YamnetModel::YamnetModel(const std::filesystem::path& safetensors_file)
    : w_(std::make_unique<Weights>()) {
  const core::SafeTensors st(safetensors_file);
  const std::string src = safetensors_file.string();
  // A flipped byte in a float or a scale can give NaN or inf, which would silently poison
  // every score; refuse such a file here instead.
  auto check_finite = [&](const std::vector<float>& v, const std::string& name) {
    for (float x : v)
      if (!std::isfinite(x)) fail(src, "tensor '" + name + "' holds a non-finite value");
    return v;
  };
  auto weight = [&](const std::string& prefix, std::vector<std::int64_t> shape) {
    return check_finite(st.dequantized_weight(prefix, shape), prefix + ".weight");
  };
  auto bias = [&](const std::string& prefix, std::int64_t n) {
    return check_finite(st.floats(prefix + ".bias", {n}), prefix + ".bias");
  };

  {
    const std::vector<float> w = weight("layer1.conv", {kL1Channels, 3, 3, 1});  // OHWI
    w_->l1_w.assign(9 * kL1Channels, 0.0f);
    for (int o = 0; o < kL1Channels; ++o)
      for (int t = 0; t < 9; ++t) w_->l1_w[t * kL1Channels + o] = w[o * 9 + t];
    const std::vector<float> b = bias("layer1.conv", kL1Channels);
    w_->l1_b.assign(b.begin(), b.end());
  }
  for (std::size_t i = 0; i < kSeparable.size(); ++i) {
    const LayerSpec& s = kSeparable[i];
    const std::string name = "layer" + std::to_string(i + 2);
    Weights::Separable& l = w_->sep[i];
    const std::vector<float> dw = weight(name + ".depthwise", {1, 3, 3, s.cin});
    l.dw_w.assign(dw.begin(), dw.end());
    const std::vector<float> dwb = bias(name + ".depthwise", s.cin);
    l.dw_b.assign(dwb.begin(), dwb.end());
    l.pw_w = pack_panels(weight(name + ".pointwise", {s.cout, 1, 1, s.cin}), s.cout, s.cin);
    l.pw_b = padded(bias(name + ".pointwise", s.cout), round_up(s.cout, kNr));
  }
  w_->cls_w = pack_panels(weight("classifier", {YamnetOutput::kClasses, YamnetOutput::kEmbedding}),
                          YamnetOutput::kClasses, YamnetOutput::kEmbedding);
  w_->cls_b = padded(bias("classifier", YamnetOutput::kClasses), kClassesPadded);
}

YamnetWorkspace::YamnetWorkspace()
    : a_(kMaxActivation),
      b_(kMaxActivation),
      layer1_(std::size_t{kL1H} * kL1W * kL1Channels),
      layer6_(std::size_t{12} * 8 * 256),
      layer14_(std::size_t{3} * 2 * 1024),
      logits_(kClassesPadded) {}

void YamnetModel::run(std::span<const float> patch, YamnetOutput& out, YamnetWorkspace& ws) const {
  if (patch.size() != std::size_t{kPatchValues})
    fail("YamnetModel::run",
         "patch has " + std::to_string(patch.size()) + " values, expected 96 x 64 = 6144");
  const Weights& w = *w_;

  // layer1: full 3x3 conv, 1 -> 32 channels, stride 2 (pad 0 before, 1 after) on 96 x 64.
  // All 32 channels of a pixel accumulate at once, so the FMA chains are independent.
  {
    constexpr int kP = kL1Channels / kLanes;
    const float* x = patch.data();
    for (int oh = 0; oh < kL1H; ++oh) {
      for (int ow = 0; ow < kL1W; ++ow) {
        Packet acc[kP];
#pragma GCC unroll 8
        for (int q = 0; q < kP; ++q)
          acc[q] = Eigen::internal::pload<Packet>(w.l1_b.data() + q * kLanes);
        for (int kh = 0; kh < 3; ++kh) {
          const int ih = 2 * oh + kh;
          if (ih >= kInputFrames) continue;
          for (int kw = 0; kw < 3; ++kw) {
            const int iw = 2 * ow + kw;
            if (iw >= kInputBands) continue;
            const Packet v = Eigen::internal::pset1<Packet>(x[ih * kInputBands + iw]);
            const float* k = w.l1_w.data() + (kh * 3 + kw) * kL1Channels;
#pragma GCC unroll 8
            for (int q = 0; q < kP; ++q)
              acc[q] =
                  Eigen::internal::pmadd(v, Eigen::internal::pload<Packet>(k + q * kLanes), acc[q]);
          }
        }
        float* o = ws.layer1_.data() + (std::size_t(oh) * kL1W + ow) * kL1Channels;
#pragma GCC unroll 8
        for (int q = 0; q < kP; ++q) Eigen::internal::pstore(o + q * kLanes, relu(acc[q]));
      }
    }
  }

  const float* cur = ws.layer1_.data();
  int h = kL1H, wd = kL1W;
  for (std::size_t i = 0; i < kSeparable.size(); ++i) {
    const LayerSpec& s = kSeparable[i];
    const Weights::Separable& l = w.sep[i];
    depthwise(cur, h, wd, s.cin, s.stride, l.dw_w.data(), l.dw_b.data(), ws.a_.data());
    h = (h + s.stride - 1) / s.stride;
    wd = (wd + s.stride - 1) / s.stride;
    const int layer = static_cast<int>(i) + 2;
    float* dst = layer == 6 ? ws.layer6_.data() : layer == 14 ? ws.layer14_.data() : ws.b_.data();
    gemm_packed(ws.a_.data(), h * wd, s.cin, l.pw_w.data(), round_up(s.cout, kNr), l.pw_b.data(),
                dst, s.cout, true);
    cur = dst;
  }

  // Global average over the 3 x 2 positions, then the dense classifier and a sigmoid.
  const int positions = h * wd;
  for (int c = 0; c < YamnetOutput::kEmbedding; ++c) {
    float sum = 0.0f;
    for (int p = 0; p < positions; ++p) sum += cur[std::size_t(p) * YamnetOutput::kEmbedding + c];
    out.embedding[c] = sum / static_cast<float>(positions);
  }
  gemv_packed(out.embedding.data(), YamnetOutput::kEmbedding, w.cls_w.data(), kClassesPadded,
              w.cls_b.data(), ws.logits_.data());
  for (int j = 0; j < YamnetOutput::kClasses; ++j) {
    out.logits[j] = ws.logits_[j];
    out.scores[j] = 1.0f / (1.0f + std::exp(-ws.logits_[j]));
  }
}

namespace {

// One CSV record of the class map: fields separated by commas, a field in double quotes may
// hold commas, "" inside quotes is a quote. Returns false on an unterminated quote.
bool split_csv(const std::string& line, std::vector<std::string>& fields) {
  fields.assign(1, std::string());
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char ch = line[i];
    if (quoted) {
      if (ch == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        fields.back() += '"';
        ++i;
      } else if (ch == '"') {
        quoted = false;
      } else {
        fields.back() += ch;
      }
    } else if (ch == '"') {
      quoted = true;
    } else if (ch == ',') {
      fields.emplace_back();
    } else {
      fields.back() += ch;
    }
  }
  return !quoted;
}

}  // namespace

std::vector<std::string> load_yamnet_class_names(const std::filesystem::path& csv) {
  const std::string src = csv.string();
  const std::string text = core::read_file(csv, std::size_t{1} << 20);
  std::vector<std::string> names;
  std::vector<std::string> fields;
  std::size_t line_no = 0, pos = 0;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string::npos) end = text.size();
    std::string line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();  // the shipped file is CRLF
    if (line_no == 1) {
      if (line != "index,mid,display_name")
        fail(src, 1, "expected the header index,mid,display_name");
      continue;
    }
    if (line.empty()) {
      if (pos >= text.size()) break;  // trailing newline
      fail(src, line_no, "empty line");
    }
    if (!split_csv(line, fields)) fail(src, line_no, "unterminated quote");
    if (fields.size() != 3)
      fail(src, line_no, "expected 3 fields, got " + std::to_string(fields.size()));
    if (fields[0] != std::to_string(names.size()))
      fail(src, line_no, "index '" + fields[0] + "', expected " + std::to_string(names.size()));
    if (fields[2].empty()) fail(src, line_no, "empty display name");
    names.push_back(fields[2]);
  }
  if (names.size() != std::size_t{YamnetOutput::kClasses})
    fail(src, "has " + std::to_string(names.size()) + " classes, expected 521");
  return names;
}

YamnetClip yamnet_clip(const YamnetModel& model, std::span<const float> wave16k) {
  constexpr std::size_t kMin = YamnetFrontend::kPatchSamples;
  constexpr std::size_t kPatchHop =
      std::size_t{YamnetFrontend::kPatchHopFrames} * YamnetFrontend::kHop;
  std::size_t n = std::max(wave16k.size(), kMin);
  n += (kPatchHop - (n - kMin) % kPatchHop) % kPatchHop;
  std::vector<float> wave(n, 0.0f);
  std::copy(wave16k.begin(), wave16k.end(), wave.begin());

  YamnetClip clip;
  YamnetFrontend frontend;
  frontend.log_mel_frames(wave, clip.log_mel);
  clip.frames = YamnetFrontend::frame_count(n);
  const std::size_t patches =
      1 + (clip.frames - YamnetFrontend::kPatchFrames) / YamnetFrontend::kPatchHopFrames;
  clip.patches.resize(patches);
  YamnetWorkspace ws;
  for (std::size_t p = 0; p < patches; ++p) {
    const std::size_t first = p * YamnetFrontend::kPatchHopFrames * YamnetFrontend::kBands;
    model.run(std::span<const float>(clip.log_mel).subspan(first, YamnetModel::kPatchValues),
              clip.patches[p], ws);
  }
  return clip;
}

}  // namespace dancecraft::analysis
