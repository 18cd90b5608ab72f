// The transition network G_T on libtorch: model, features, weights I/O and inference.
#include "dancecraft/inbetween/transition_net.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <deque>
#include <fstream>
#include <mutex>
#include <system_error>

#include "dancecraft/core/error.hpp"
#include "dancecraft/core/safetensors.hpp"
#include "dancecraft/inbetween/baselines.hpp"
#include "dancecraft/inbetween/transition_net_impl.hpp"
#include "dancecraft/inbetween/window.hpp"
#include "dancecraft/motion/canonical.hpp"

namespace dancecraft::inbetween {
namespace detail {

namespace {
constexpr const char* kFormat = "dancecraft-transition-net";
constexpr const char* kFormatVersion = "1";
constexpr float kLeakySlope = 0.2f;
}  // namespace

// --- config ------------------------------------------------------------------------------

int NetConfig::d_model() const { return 6 * c2; }

std::map<std::string, std::string> NetConfig::to_metadata() const {
  return {{"format", kFormat},
          {"format_version", kFormatVersion},
          {"use_transformer", use_transformer ? "true" : "false"},
          {"c1", std::to_string(c1)},
          {"c2", std::to_string(c2)},
          {"layers", std::to_string(layers)},
          {"heads", std::to_string(heads)},
          {"ff", std::to_string(ff)}};
}

NetConfig NetConfig::from_metadata(const std::map<std::string, std::string>& meta,
                                   const std::string& source) {
  auto get = [&](const std::string& key) -> const std::string& {
    auto it = meta.find(key);
    if (it == meta.end())
      fail(source, "not transition-network weights: metadata lacks '" + key + "'");
    return it->second;
  };
  if (get("format") != kFormat)
    fail(source, "not transition-network weights (format '" + get("format") + "')");
  if (get("format_version") != kFormatVersion)
    fail(source, "transition-network weights of format version " + get("format_version") +
                     ", this build reads " + kFormatVersion);
  auto integer = [&](const std::string& key, int lo, int hi) {
    const std::string& s = get(key);
    try {
      std::size_t used = 0;
      const int v = std::stoi(s, &used);
      if (used == s.size() && v >= lo && v <= hi) return v;
    } catch (const std::exception&) {
    }
    fail(source, "bad metadata " + key + " = '" + s + "'");
  };
  NetConfig c;
  const std::string& t = get("use_transformer");
  if (t != "true" && t != "false") fail(source, "bad metadata use_transformer = '" + t + "'");
  c.use_transformer = t == "true";
  c.c1 = integer("c1", 1, 256);
  c.c2 = integer("c2", 1, 256);
  c.layers = integer("layers", 0, 32);
  c.heads = integer("heads", 1, 64);
  c.ff = integer("ff", 1, 8192);
  if (c.d_model() % c.heads != 0) fail(source, "bad metadata: d_model not divisible by heads");
  return c;
}

// --- topology ----------------------------------------------------------------------------

std::vector<std::vector<int>> graph_distances(const std::vector<std::vector<int>>& adjacency) {
  const int n = static_cast<int>(adjacency.size());
  std::vector<std::vector<int>> d(n, std::vector<int>(n, 1 << 20));
  for (int s = 0; s < n; ++s) {
    std::deque<int> q{s};
    d[s][s] = 0;
    while (!q.empty()) {
      const int u = q.front();
      q.pop_front();
      for (int v : adjacency[u])
        if (d[s][v] > d[s][u] + 1) {
          d[s][v] = d[s][u] + 1;
          q.push_back(v);
        }
    }
  }
  return d;
}

namespace {

std::vector<std::vector<int>> coarse_adjacency(const std::vector<std::vector<int>>& fine,
                                               const std::vector<std::vector<int>>& groups) {
  std::vector<int> owner(fine.size(), -1);
  for (std::size_t g = 0; g < groups.size(); ++g)
    for (int m : groups[g]) owner[static_cast<std::size_t>(m)] = static_cast<int>(g);
  std::vector<std::vector<int>> adj(groups.size());
  for (std::size_t u = 0; u < fine.size(); ++u)
    for (int v : fine[u]) {
      const int a = owner[u], b = owner[static_cast<std::size_t>(v)];
      if (a != b && std::find(adj[a].begin(), adj[a].end(), b) == adj[a].end()) adj[a].push_back(b);
    }
  return adj;
}

Topology build_topology() {
  using namespace motion::canonical;
  const auto& sk = skeleton();
  Topology t;
  auto& a0 = t.adjacency[0];
  a0.assign(kNodes, {});
  for (int j = 1; j < kJoints; ++j) {
    const int p = sk.parents[static_cast<std::size_t>(j)];
    a0[j].push_back(p);
    a0[p].push_back(j);
  }
  a0[kJoints].push_back(kHips);  // the root-position node hangs off the hips
  a0[kHips].push_back(kJoints);
  // Pairs of adjacent joints along each chain (Aberman et al.'s skeletal pooling).
  t.groups[0] = {{kHips, kJoints},
                 {kSpine, kChest},
                 {kUpperChest},
                 {kNeck, kHead},
                 {kLeftShoulder, kLeftUpperArm},
                 {kLeftLowerArm, kLeftHand},
                 {kRightShoulder, kRightUpperArm},
                 {kRightLowerArm, kRightHand},
                 {kLeftUpperLeg, kLeftLowerLeg},
                 {kLeftFoot, kLeftToes},
                 {kRightUpperLeg, kRightLowerLeg},
                 {kRightFoot, kRightToes}};
  t.adjacency[1] = coarse_adjacency(a0, t.groups[0]);
  // Level 1 -> 2: torso, neck + head with upper chest, each limb.
  t.groups[1] = {{0, 1}, {2, 3}, {4, 5}, {6, 7}, {8, 9}, {10, 11}};
  t.adjacency[2] = coarse_adjacency(t.adjacency[1], t.groups[1]);
  return t;
}

torch::Tensor pool_matrix(const std::vector<std::vector<int>>& groups, int fine) {
  auto m = torch::zeros({static_cast<long>(groups.size()), fine});
  for (std::size_t g = 0; g < groups.size(); ++g)
    for (int j : groups[g])
      m[static_cast<long>(g)][j] = 1.0f / static_cast<float>(groups[g].size());
  return m;
}

torch::Tensor unpool_matrix(const std::vector<std::vector<int>>& groups, int fine) {
  auto m = torch::zeros({fine, static_cast<long>(groups.size())});
  for (std::size_t g = 0; g < groups.size(); ++g)
    for (int j : groups[g]) m[j][static_cast<long>(g)] = 1.0f;
  return m;
}

torch::Tensor leaky(const torch::Tensor& x) { return torch::leaky_relu(x, kLeakySlope); }

torch::Tensor upsample2(const torch::Tensor& x) {
  namespace F = torch::nn::functional;
  return F::interpolate(x, F::InterpolateFuncOptions()
                               .size(std::vector<int64_t>{2 * x.size(2)})
                               .mode(torch::kLinear)
                               .align_corners(false));
}

torch::Tensor positional_encoding(int64_t frames, int64_t d) {
  auto pos = torch::arange(frames, torch::kFloat).unsqueeze(1);
  auto i = torch::arange(0, d, 2, torch::kFloat);
  auto freq = torch::exp(i * (-std::log(10000.0f) / static_cast<float>(d)));
  auto pe = torch::zeros({frames, d});
  pe.index_put_({torch::indexing::Slice(), torch::indexing::Slice(0, torch::indexing::None, 2)},
                torch::sin(pos * freq));
  pe.index_put_(
      {torch::indexing::Slice(), torch::indexing::Slice(1, torch::indexing::None, 2)},
      torch::cos(pos * freq).index({torch::indexing::Slice(), torch::indexing::Slice(0, d / 2)}));
  return pe;
}

}  // namespace

const Topology& topology() {
  static const Topology t = build_topology();
  return t;
}

// --- modules -----------------------------------------------------------------------------

SkeletalConvImpl::SkeletalConvImpl(const std::vector<std::vector<int>>& adjacency, int in_channels,
                                   int out_channels, int kernel, int stride_, int radius)
    : stride(stride_), padding(kernel / 2) {
  const int n = static_cast<int>(adjacency.size());
  const auto dist = graph_distances(adjacency);
  auto m = torch::zeros({n * out_channels, n * in_channels, kernel});
  auto bound = torch::zeros({n * out_channels, 1, 1});
  const float gain2 = 2.0f / (1.0f + kLeakySlope * kLeakySlope);
  for (int i = 0; i < n; ++i) {
    int neighbours = 0;
    for (int j = 0; j < n; ++j)
      if (dist[i][j] <= radius) {
        ++neighbours;
        m.index_put_({torch::indexing::Slice(i * out_channels, (i + 1) * out_channels),
                      torch::indexing::Slice(j * in_channels, (j + 1) * in_channels)},
                     1.0f);
      }
    const float fan_in = static_cast<float>(neighbours * in_channels * kernel);
    bound.index_put_({torch::indexing::Slice(i * out_channels, (i + 1) * out_channels)},
                     std::sqrt(3.0f * gain2 / fan_in));
  }
  mask = register_buffer("mask", m);
  weight = register_parameter(
      "weight", (torch::rand({n * out_channels, n * in_channels, kernel}) * 2 - 1) * bound * m);
  bias = register_parameter("bias", torch::zeros({n * out_channels}));
}

torch::Tensor SkeletalConvImpl::forward(const torch::Tensor& x) {
  // Weights outside the mask start at zero and get no gradient (and AdamW's decay keeps a
  // zero at zero), so inference can skip the product.
  return torch::conv1d(x, is_training() ? weight * mask : weight, bias, stride, padding);
}

torch::Tensor SkeletalConvImpl::forward_range(const torch::Tensor& x, int64_t lo, int64_t hi) {
  using torch::indexing::Slice;
  if (stride != 1) fail("transition network", "forward_range needs a stride-1 convolution");
  const int64_t t = x.size(2);
  const int64_t a = lo - padding, b = hi + padding;  // input frames seen by [lo, hi)
  auto in = x.index({Slice(), Slice(), Slice(std::max<int64_t>(a, 0), std::min(b, t))});
  if (a < 0 || b > t)
    in = torch::constant_pad_nd(in, {std::max<int64_t>(-a, 0), std::max<int64_t>(b - t, 0)}, 0.0);
  const int unit_stride = 1, no_padding = 0;
  return torch::conv1d(in, is_training() ? weight * mask : weight, bias, unit_stride, no_padding);
}

torch::Tensor skeletal_pool(const torch::Tensor& x, const torch::Tensor& pool, int channels) {
  const auto b = x.size(0), t = x.size(2);
  return torch::matmul(pool, x.reshape({b, pool.size(1), channels * t}))
      .reshape({b, pool.size(0) * channels, t});
}

torch::Tensor skeletal_unpool(const torch::Tensor& x, const torch::Tensor& unpool, int channels) {
  return skeletal_pool(x, unpool, channels);
}

torch::Tensor cat_nodes(const torch::Tensor& a, const torch::Tensor& b, int nodes) {
  const auto n = a.size(0), t = a.size(2);
  auto c = torch::cat({a.reshape({n, nodes, -1, t}), b.reshape({n, nodes, -1, t})}, 2);
  return c.reshape({n, -1, t});
}

AttentionBlockImpl::AttentionBlockImpl(int d, int heads, int ff) {
  norm = register_module("norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({d})));
  attention = register_module(
      "attention", torch::nn::MultiheadAttention(torch::nn::MultiheadAttentionOptions(d, heads)));
  ffn = register_module("ffn", ConvBlock(d, ff));
}

torch::Tensor AttentionBlockImpl::forward(const torch::Tensor& x) {
  auto h = norm(x);
  return ffn(x + std::get<0>(attention->forward(h, h, h, torch::Tensor(), /*need_weights=*/false)));
}

ConvBlockImpl::ConvBlockImpl(int d, int ff) {
  norm = register_module("norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({d})));
  conv1 =
      register_module("conv1", torch::nn::Conv1d(torch::nn::Conv1dOptions(d, ff, 3).padding(1)));
  conv2 = register_module("conv2", torch::nn::Conv1d(torch::nn::Conv1dOptions(ff, d, 1)));
}

torch::Tensor ConvBlockImpl::forward(const torch::Tensor& x) {
  auto h = norm(x).permute({1, 2, 0});  // [B, d, T]
  return x + conv2(torch::gelu(conv1(h))).permute({2, 0, 1});
}

TransitionModelImpl::TransitionModelImpl(const NetConfig& c) : config(c) {
  const auto& topo = topology();
  enc1 = register_module("enc1", SkeletalConv(topo.adjacency[0], kNodeChannels, c.c1, 3, 2));
  enc2 = register_module("enc2", SkeletalConv(topo.adjacency[1], c.c1, c.c2, 3, 2));
  dec1 = register_module("dec1", SkeletalConv(topo.adjacency[1], c.c2 + c.c1, c.c1, 3, 1));
  dec2 = register_module("dec2", SkeletalConv(topo.adjacency[0], c.c1 + kNodeChannels, 6, 3, 1));
  {
    // The residual starts near zero: the untrained network returns the placeholders.
    torch::NoGradGuard g;
    dec2->weight.zero_();
  }
  const int d = c.d_model();
  latent_norm =
      register_module("latent_norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({d})));
  blocks = register_module("blocks", torch::nn::ModuleList());
  for (int i = 0; i < c.layers; ++i) {
    if (c.use_transformer)
      blocks->push_back(AttentionBlock(d, c.heads, c.ff));
    else
      blocks->push_back(ConvBlock(d, c.ff));
  }
  pool01 = register_buffer("pool01", pool_matrix(topo.groups[0], topo.nodes(0)));
  pool12 = register_buffer("pool12", pool_matrix(topo.groups[1], topo.nodes(1)));
  unpool10 = register_buffer("unpool10", unpool_matrix(topo.groups[0], topo.nodes(0)));
  unpool21 = register_buffer("unpool21", unpool_matrix(topo.groups[1], topo.nodes(1)));
}

TransitionModelImpl::Encoded TransitionModelImpl::encode(const torch::Tensor& x) {
  const auto& c = config;
  auto p1 = skeletal_pool(leaky(enc1(x)), pool01, c.c1);   // [B, 12*c1, T/2]
  auto p2 = skeletal_pool(leaky(enc2(p1)), pool12, c.c2);  // [B, 6*c2, T/4]
  auto z = latent_norm(p2.permute({2, 0, 1}));             // [T/4, B, d]
  if (c.use_transformer) z = z + positional_encoding(z.size(0), z.size(2)).unsqueeze(1);
  for (const auto& m : *blocks) {
    if (c.use_transformer)
      z = m->as<AttentionBlock>()->forward(z);
    else
      z = m->as<ConvBlock>()->forward(z);
  }
  z = z.permute({1, 2, 0}).contiguous();  // [B, d, T/4]
  return {std::move(p1), upsample2(skeletal_unpool(z, unpool21, c.c2))};
}

torch::Tensor TransitionModelImpl::forward(const torch::Tensor& x) {
  const auto& c = config;
  const auto [p1, u1] = encode(x);
  auto d1 = leaky(dec1(cat_nodes(u1, p1, topology().nodes(1))));  // [B, 12*c1, T/2]
  auto u2 = upsample2(skeletal_unpool(d1, unpool10, c.c1));       // [B, 23*c1, T]
  return dec2(cat_nodes(u2, x, kNodes));                          // [B, 23*6, T]
}

torch::Tensor TransitionModelImpl::forward_range(const torch::Tensor& x, int64_t lo, int64_t hi) {
  using torch::indexing::Slice;
  const auto& c = config;
  const int64_t t = x.size(2), t2 = t / 2;
  if (lo < 0 || hi > t || lo >= hi) fail("transition network", "bad frame range");
  const auto [p1, u1] = encode(x);
  // dec2 at [lo, hi) reads u2 at [lo - 1, hi + 1); linear x2 upsampling (align_corners
  // false) makes full frame i from half frames floor(i/2 - 1/4) and the next, so d1 is
  // needed on [(lo - 1) / 2 - 1, (hi + 1) / 2 + 1), clamped; the rest of d1 stays zero and
  // is never read by the frames kept.
  const int64_t a = std::max<int64_t>((lo - 1) / 2 - 1, 0),
                b = std::min<int64_t>((hi + 2) / 2 + 1, t2);
  auto d1 = torch::zeros({x.size(0), p1.size(1), t2}, x.options());
  d1.index_put_({Slice(), Slice(), Slice(a, b)},
                leaky(dec1->forward_range(cat_nodes(u1, p1, topology().nodes(1)), a, b)));
  auto u2 = upsample2(skeletal_unpool(d1, unpool10, c.c1));
  return dec2->forward_range(cat_nodes(u2, x, kNodes), lo, hi);
}

// --- features ----------------------------------------------------------------------------

void fill_placeholders(motion::Motion& window, int past, int count) {
  Interpolation{}.fill(window, past, count);
}

namespace {

void rot6_of(const Quat& q, float* out) {
  const Mat3 m = q.normalized().toRotationMatrix();
  out[0] = m(0, 0);
  out[1] = m(1, 0);
  out[2] = m(2, 0);
  out[3] = m(0, 1);
  out[4] = m(1, 1);
  out[5] = m(2, 1);
}

}  // namespace

Batch make_batch(const std::vector<const motion::Motion*>& windows, int past, int count) {
  Batch b;
  const long n = static_cast<long>(windows.size());
  const int t = windows.front()->num_frames;
  const int tpad = (t + kTemporalFactor - 1) / kTemporalFactor * kTemporalFactor;
  b.past = past;
  b.count = count;
  b.frames = t;
  std::vector<float> in(static_cast<std::size_t>(n) * kNodes * kNodeChannels * tpad);
  std::vector<float> r6(static_cast<std::size_t>(n) * t * kJoints * 6);
  std::vector<float> root(static_cast<std::size_t>(n) * t * 3);
  std::vector<float> gap(static_cast<std::size_t>(n) * t);
  auto at = [&](long s, int node, int ch, int f) -> float& {
    return in[((static_cast<std::size_t>(s) * kNodes + node) * kNodeChannels + ch) * tpad + f];
  };
  for (long s = 0; s < n; ++s) {
    const motion::Motion& m = *windows[static_cast<std::size_t>(s)];
    if (m.num_frames != t || m.num_joints != kJoints)
      fail("transition network", "batch windows of different sizes");
    for (int f = 0; f < tpad; ++f) {
      const int src = std::min(f, t - 1);
      const bool known = src < past || src >= past + count;
      float six[6];
      for (int j = 0; j < kJoints; ++j) {
        rot6_of(m.rotation(src, j), six);
        for (int k = 0; k < 6; ++k) at(s, j, k, f) = six[k];
        at(s, j, 6, f) = known ? 1.0f : 0.0f;
        if (f < t)
          std::copy(six, six + 6,
                    r6.begin() + ((static_cast<std::ptrdiff_t>(s) * t + f) * kJoints + j) * 6);
      }
      const Vec3& p = m.root_translation[static_cast<std::size_t>(src)];
      const int a = src > 0 ? src - 1 : 0, c = src > 0 ? src : std::min(1, t - 1);
      const Vec3 v = (m.root_translation[static_cast<std::size_t>(c)] -
                      m.root_translation[static_cast<std::size_t>(a)]) *
                     10.0f;
      for (int k = 0; k < 3; ++k) {
        at(s, kJoints, k, f) = p[k];
        at(s, kJoints, 3 + k, f) = v[k];
      }
      at(s, kJoints, 6, f) = known ? 1.0f : 0.0f;
      if (f < t) {
        for (int k = 0; k < 3; ++k) root[(static_cast<std::size_t>(s) * t + f) * 3 + k] = p[k];
        gap[static_cast<std::size_t>(s) * t + f] = known ? 0.0f : 1.0f;
      }
    }
  }
  b.input = torch::from_blob(in.data(), {n, kNodes * kNodeChannels, tpad}).clone();
  b.place_rot6 = torch::from_blob(r6.data(), {n, t, kJoints, 6}).clone();
  b.place_root = torch::from_blob(root.data(), {n, t, 3}).clone();
  b.gap = torch::from_blob(gap.data(), {n, t}).clone();
  return b;
}

torch::Tensor matrix_from_rot6(const torch::Tensor& r6) {
  using torch::indexing::Slice;
  auto a1 = r6.index({"...", Slice(0, 3)});
  auto a2 = r6.index({"...", Slice(3, 6)});
  auto b1 = a1 / (a1.norm(2, -1, true) + 1e-8f);
  auto b2 = a2 - (b1 * a2).sum(-1, true) * b1;
  b2 = b2 / (b2.norm(2, -1, true) + 1e-8f);
  auto b3 = torch::cross(b1, b2, -1);
  return torch::stack({b1, b2, b3}, -1);
}

torch::Tensor rot6_from_quat_tensor(const torch::Tensor& q) {
  using torch::indexing::Slice;
  auto w = q.index({"...", 0}), x = q.index({"...", 1}), y = q.index({"...", 2}),
       z = q.index({"...", 3});
  // First two columns of the rotation matrix of (w, x, y, z).
  return torch::stack({1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y),
                       2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x)},
                      -1);
}

Quat quat_from_matrix(const float* m) {
  Mat3 r;
  r << m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8];
  Quat q(r);
  q.normalize();
  if (q.w() < 0) q.coeffs() *= -1.0f;
  return q;
}

Prediction predict(TransitionModel& model, const Batch& batch) {
  using torch::indexing::Slice;
  const long n = batch.input.size(0);
  auto res = model->forward(batch.input).index({Slice(), Slice(), Slice(0, batch.frames)});
  res = res.reshape({n, kNodes, 6, batch.frames}).permute({0, 3, 1, 2});  // [B, T, 23, 6]
  auto g = batch.gap.unsqueeze(-1);
  Prediction p;
  auto r6 = batch.place_rot6 + res.index({Slice(), Slice(), Slice(0, kJoints)}) * g.unsqueeze(-1);
  p.rot = matrix_from_rot6(r6);
  p.root = batch.place_root + res.index({Slice(), Slice(), kJoints, Slice(0, 3)}) * g;
  return p;
}

torch::Tensor torch_fk(const torch::Tensor& rot, const torch::Tensor& root) {
  static const torch::Tensor offsets = [] {
    const auto& sk = motion::canonical::skeleton();
    auto o = torch::zeros({kJoints, 3});
    for (int j = 0; j < kJoints; ++j)
      for (int k = 0; k < 3; ++k) o[j][k] = sk.offsets[static_cast<std::size_t>(j)][k];
    return o;
  }();
  const auto& parents = motion::canonical::skeleton().parents;
  std::vector<torch::Tensor> global(kJoints), pos(kJoints);
  for (int j = 0; j < kJoints; ++j) {
    const int p = parents[static_cast<std::size_t>(j)];
    auto r = rot.select(-3, j);
    if (p < 0) {
      global[j] = r;
      pos[j] = root;
    } else {
      global[j] = torch::matmul(global[p], r);
      pos[j] = pos[p] + torch::matmul(global[p], offsets[j]);
    }
  }
  return torch::stack(pos, -2);
}

Truth make_truth(const std::vector<const motion::Motion*>& windows) {
  const long n = static_cast<long>(windows.size());
  const int t = windows.front()->num_frames;
  std::vector<float> rot(static_cast<std::size_t>(n) * t * kJoints * 9),
      root(static_cast<std::size_t>(n) * t * 3);
  for (long s = 0; s < n; ++s) {
    const motion::Motion& m = *windows[static_cast<std::size_t>(s)];
    for (int f = 0; f < t; ++f) {
      for (int j = 0; j < kJoints; ++j) {
        const Mat3 r = m.rotation(f, j).normalized().toRotationMatrix();
        float* o = rot.data() + ((static_cast<std::size_t>(s) * t + f) * kJoints + j) * 9;
        for (int a = 0; a < 3; ++a)
          for (int c = 0; c < 3; ++c) o[a * 3 + c] = r(a, c);
      }
      for (int k = 0; k < 3; ++k)
        root[(static_cast<std::size_t>(s) * t + f) * 3 + k] =
            m.root_translation[static_cast<std::size_t>(f)][k];
    }
  }
  Truth tr;
  tr.rot = torch::from_blob(rot.data(), {n, t, kJoints, 3, 3}).clone();
  auto r = torch::from_blob(root.data(), {n, t, 3}).clone();
  torch::NoGradGuard g;
  tr.positions = torch_fk(tr.rot, r);
  return tr;
}

LossParts transition_loss(const Prediction& pred, const Truth& truth, const Batch& batch) {
  using torch::indexing::Slice;
  constexpr float kEps = 1e-8f;
  auto g = batch.gap;
  const auto gap_frames = g.sum().clamp_min(1.0f);
  LossParts l;
  auto rot_err = ((pred.rot - truth.rot).pow(2).sum({-1, -2}) + kEps).sqrt().mean(-1);  // [B, T]
  l.rotation = (rot_err * g).sum() / gap_frames;
  auto pos = torch_fk(pred.rot, pred.root);
  auto pos_err = ((pos - truth.positions).pow(2).sum(-1) + kEps).sqrt().mean(-1);
  l.position = (pos_err * g).sum() / gap_frames;
  // Per-frame velocities over [past - 1, past + count]: the two seams and the gap.
  const int a = batch.past - 1, b = batch.past + batch.count;
  auto vp = pos.index({Slice(), Slice(a + 1, b + 1)}) - pos.index({Slice(), Slice(a, b)});
  auto vt = truth.positions.index({Slice(), Slice(a + 1, b + 1)}) -
            truth.positions.index({Slice(), Slice(a, b)});
  l.velocity = ((vp - vt).pow(2).sum(-1) + kEps).sqrt().mean();
  l.total = l.rotation + 2.0f * l.position + 3.0f * l.velocity;
  return l;
}

// --- weights -----------------------------------------------------------------------------

namespace {
// The skeletal convolutions' weights by parameter name, with their masks (as bool).
std::map<std::string, torch::Tensor> skeletal_masks(TransitionModel& model) {
  std::map<std::string, torch::Tensor> out;
  for (const auto& b : model->named_buffers(true)) {
    const std::string& k = b.key();
    if (k.size() > 5 && k.compare(k.size() - 5, 5, ".mask") == 0)
      out.emplace(k.substr(0, k.size() - 5) + ".weight", b.value().to(torch::kBool));
  }
  return out;
}
}  // namespace

void save_weights(TransitionModel& model, const std::string& path,
                  const std::map<std::string, std::string>& extra_metadata) {
  nlohmann::json header = nlohmann::json::object();
  auto meta = model->config.to_metadata();
  for (const auto& [k, v] : extra_metadata) meta.emplace(k, v);
  header["__metadata__"] = meta;
  std::vector<torch::Tensor> data;
  std::size_t offset = 0;
  const auto masks = skeletal_masks(model);
  for (const auto& p : model->named_parameters(true)) {
    auto t = p.value().detach().to(torch::kFloat).contiguous();
    // Skeletal convolutions store only the weights their mask keeps.
    if (auto m = masks.find(p.key()); m != masks.end()) t = t.masked_select(m->second).contiguous();
    const std::size_t bytes = static_cast<std::size_t>(t.numel()) * sizeof(float);
    header[p.key()] = {
        {"dtype", "F32"}, {"shape", t.sizes().vec()}, {"data_offsets", {offset, offset + bytes}}};
    offset += bytes;
    data.push_back(t);
  }
  std::string json = header.dump();
  while (json.size() % 8 != 0) json.push_back(' ');
  const std::filesystem::path target(path);
  if (target.has_parent_path()) {
    std::error_code ec;
    std::filesystem::create_directories(target.parent_path(), ec);
  }
  const std::filesystem::path tmp = target.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) fail(tmp.string(), "cannot write");
    const std::uint64_t len = json.size();
    unsigned char le[8];
    for (int i = 0; i < 8; ++i) le[i] = static_cast<unsigned char>((len >> (8 * i)) & 0xffu);
    out.write(reinterpret_cast<const char*>(le), 8);
    out.write(json.data(), static_cast<std::streamsize>(json.size()));
    for (const auto& t : data)
      out.write(reinterpret_cast<const char*>(t.data_ptr<float>()),
                static_cast<std::streamsize>(t.numel() * static_cast<long>(sizeof(float))));
    out.flush();
    if (!out) fail(tmp.string(), "write failed");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, target, ec);
  if (ec) fail(path, "cannot replace: " + ec.message());
}

TransitionModel load_weights(const std::string& path) {
  core::SafeTensors st{std::filesystem::path(path)};
  const NetConfig config = NetConfig::from_metadata(st.metadata(), path);
  TransitionModel model(config);
  torch::NoGradGuard g;
  std::size_t used = 0;
  const auto masks = skeletal_masks(model);
  for (auto& p : model->named_parameters(true)) {
    if (!st.contains(p.key())) fail(path, "missing tensor '" + p.key() + "'");
    const auto m = masks.find(p.key());
    const auto shape = m == masks.end() ? p.value().sizes().vec()
                                        : std::vector<int64_t>{m->second.sum().item<int64_t>()};
    std::vector<float> v = st.floats(p.key(), shape);
    for (float x : v)
      if (!std::isfinite(x)) fail(path, "tensor '" + p.key() + "' holds a non-finite value");
    auto t = torch::from_blob(v.data(), shape);
    if (m == masks.end())
      p.value().copy_(t);
    else
      p.value().zero_().masked_scatter_(m->second, t);
    ++used;
  }
  if (used != st.names().size())
    fail(path, "holds " + std::to_string(st.names().size()) + " tensors, the network has " +
                   std::to_string(used));
  model->eval();
  return model;
}

}  // namespace detail

// --- public API --------------------------------------------------------------------------

namespace {
// Debian's libtorch does its GEMMs through the libblas.so.3 alternative, and the one
// scripts/setup.sh installs, libopenblas0-serial (OpenBLAS 0.3.21, SINGLE_THREADED, built
// without USE_LOCKING), is not safe to call from two threads at once: its buffer allocator
// takes no lock, so two concurrent sgemm_ calls can pack into the same buffer. One forward in
// a few hundred then came out wrong (by up to 60 m of root on 2 threads), and `bench
// inbetween --threads 2` printed a different ablation L2P on every run. Nothing else in a
// forward is shared (the modules are only read in eval mode; every tensor is the call's own),
// so this one process-wide lock, held around the network's forward alone, makes concurrent
// fill() calls on one net, or on two, bit-identical to one thread's. A serial BLAS gives no
// parallelism to lose: the network already runs on one core (set_num_threads(1)), and the
// features, placeholders and write-back around the forward stay outside the lock.
std::mutex& forward_mutex() {
  static std::mutex m;
  return m;
}
}  // namespace

struct TransitionNet::Impl {
  detail::TransitionModel model{nullptr};
  std::string source;
};

TransitionNet::TransitionNet(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
TransitionNet::~TransitionNet() = default;

std::unique_ptr<TransitionNet> TransitionNet::load(const std::filesystem::path& weights) {
  auto impl = std::make_unique<Impl>();
  impl->model = detail::load_weights(weights.string());
  impl->source = weights.string();
  // Inference runs on the caller's thread, one core (the synthesizer's budget).
  torch::set_num_threads(1);
  return std::unique_ptr<TransitionNet>(new TransitionNet(std::move(impl)));
}

std::string TransitionNet::name() const {
  return impl_->model->config.use_transformer ? "transition-net" : "transition-net-no-transformer";
}

void TransitionNet::fill(motion::Motion& window, int past, int count) const {
  if (count <= 0) return;
  if (window.num_joints != detail::kJoints)
    fail("transition network",
         "needs the canonical skeleton's 22 joints, got " + std::to_string(window.num_joints));
  if (past < 1 || past + count >= window.num_frames)
    fail("transition network", "gap [" + std::to_string(past) + ", " +
                                   std::to_string(past + count) +
                                   ") needs a known frame on each side in a window of " +
                                   std::to_string(window.num_frames));
  detail::fill_placeholders(window, past, count);
  c10::InferenceMode guard;
  using torch::indexing::Slice;
  const auto batch = detail::make_batch({&window}, past, count);
  // predict() restricted to the gap frames (the only ones written).
  torch::Tensor res;
  {
    const std::lock_guard lock(forward_mutex());
    res = impl_->model->forward_range(batch.input, past, past + count).index({0});
  }
  res = res.reshape({detail::kNodes, 6, count}).permute({2, 0, 1});  // [n, 23, 6]
  const auto gap = Slice(past, past + count);
  auto rot = detail::matrix_from_rot6(batch.place_rot6.index({0, gap}) +
                                      res.index({Slice(), Slice(0, detail::kJoints)}))
                 .contiguous();
  auto root =
      (batch.place_root.index({0, gap}) + res.index({Slice(), detail::kJoints, Slice(0, 3)}))
          .contiguous();
  const float* r = rot.data_ptr<float>();
  const float* p = root.data_ptr<float>();
  for (int i = 0; i < count; ++i) {
    const int f = past + i;
    for (int j = 0; j < detail::kJoints; ++j) {
      const Quat q =
          detail::quat_from_matrix(r + (static_cast<std::size_t>(i) * detail::kJoints + j) * 9);
      window.rotation(f, j) = same_hemisphere(window.rotation(f - 1, j), q);
    }
    window.root_translation[static_cast<std::size_t>(f)] =
        Vec3(p[i * 3], p[i * 3 + 1], p[i * 3 + 2]);
  }
}

TransitionGenerator::TransitionGenerator(const std::filesystem::path& weights) {
  try {
    net_ = TransitionNet::load(weights);
  } catch (const Error& e) {
    warning_ =
        std::string("transition network unavailable, transitions fall back to SLERP: ") + e.what();
    std::fprintf(stderr, "dancecraft: warning: %s\n", warning_.c_str());
  }
}
TransitionGenerator::~TransitionGenerator() = default;
TransitionGenerator::TransitionGenerator(TransitionGenerator&&) noexcept = default;
TransitionGenerator& TransitionGenerator::operator=(TransitionGenerator&&) noexcept = default;

motion::Motion TransitionGenerator::generate(const motion::Motion& past,
                                             const motion::Motion& target) const {
  if (past.num_frames != kPast || target.num_frames != kFuture)
    fail("transition generator", "needs " + std::to_string(kPast) + " past and " +
                                     std::to_string(kFuture) + " target frames, got " +
                                     std::to_string(past.num_frames) + " and " +
                                     std::to_string(target.num_frames));
  if (past.num_joints != detail::kJoints || target.num_joints != detail::kJoints)
    fail("transition generator", "needs the canonical skeleton's 22 joints");
  constexpr int kTotal = kPast + kGap + kFuture;
  motion::Motion w = motion::Motion::with_size(kTotal, detail::kJoints, past.fps);
  for (int f = 0; f < kPast; ++f) {
    std::copy(past.frame(f).begin(), past.frame(f).end(), w.frame(f).begin());
    w.root_translation[static_cast<std::size_t>(f)] =
        past.root_translation[static_cast<std::size_t>(f)];
  }
  for (int f = 0; f < kFuture; ++f) {
    const int g = kPast + kGap + f;
    std::copy(target.frame(f).begin(), target.frame(f).end(), w.frame(g).begin());
    w.root_translation[static_cast<std::size_t>(g)] =
        target.root_translation[static_cast<std::size_t>(f)];
  }
  Interpolation{}.fill(w, kPast, kGap);  // also the fallback's answer
  if (net_) {
    // Into the frame the network was trained in (centred, facing +X at the last past
    // frame), and back: canonical_window is a yaw about Y plus a shift.
    motion::Motion c = canonical_window(w, 0, kTotal, kPast - 1);
    net_->fill(c, kPast, kGap);
    const std::size_t k = kPast - 1;
    const Quat yaw = (c.rotation(kPast - 1, 0) * w.rotation(kPast - 1, 0).conjugate()).normalized();
    const Quat back = yaw.conjugate();
    const Vec3 centre = w.root_translation[k] - back * c.root_translation[k];
    for (int f = kPast; f < kPast + kGap; ++f) {
      const auto u = static_cast<std::size_t>(f);
      std::copy(c.frame(f).begin(), c.frame(f).end(), w.frame(f).begin());
      w.rotation(f, 0) = (back * c.rotation(f, 0)).normalized();
      w.root_translation[u] = back * c.root_translation[u] + centre;
    }
  }
  return w.slice(kPast, kPast + kGap);
}

std::filesystem::path default_transition_weights() {
  return std::filesystem::path(DANCECRAFT_REPO_MODELS) / "transition_net.safetensors";
}

}  // namespace dancecraft::inbetween
