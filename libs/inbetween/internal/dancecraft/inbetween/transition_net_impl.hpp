#pragma once
// Private to the inbetween library (and its tests): the torch side of the transition network
// G_T. Nothing here may be included from a public header.
//
// Representation. A window of T frames on the canonical skeleton becomes 23 "nodes" x 7
// channels per frame: the 22 joints (6D rotation = first two columns of the local rotation
// matrix, plus the known flag) and one root-position node attached to the hips (root
// position, root velocity x 10, known flag), as Aberman et al. 2020 treat the root's
// translation as an extra edge. Gap frames hold the LERP/SLERP placeholders.
//
// Network. Encoder: two skeletal blocks (skeletal convolution over graph distance <= 2,
// temporal stride 2, LeakyReLU, skeletal pooling 23 -> 12 -> 6 nodes). Middle: a layer norm,
// then a pre-norm transformer encoder over the T/4 latent frames (d_model = 6 x c2,
// sinusoidal positions; each layer self-attention + a convolutional feed-forward block), or,
// for the ablation, the same layers without the attention. Decoder: mirrored
// (unpool, x2 upsampling, skeletal convolution), with U-Net skips from the encoder block of
// the same resolution and from the input. Output: a residual over the placeholders (6D per
// joint, root position), applied on gap frames only, so known frames pass through.
#include <torch/torch.h>

#include <array>
#include <map>
#include <string>
#include <vector>

#include "dancecraft/motion/motion.hpp"

namespace dancecraft::inbetween::detail {

inline constexpr int kJoints = 22;
inline constexpr int kNodes = 23;          // 22 joints + the root-position node
inline constexpr int kNodeChannels = 7;    // 6D (or position + velocity) + known flag
inline constexpr int kTemporalFactor = 4;  // two stride-2 blocks

struct NetConfig {
  bool use_transformer = true;
  int c1 = 16;     // channels per node after encoder block 1 (12 nodes)
  int c2 = 24;     // channels per node after encoder block 2 (6 nodes); d_model = 6 * c2
  int layers = 3;  // transformer layers (or conv blocks in the ablation)
  int heads = 4;
  int ff = 288;  // feed-forward width
  int d_model() const;

  std::map<std::string, std::string> to_metadata() const;
  // Throws Error naming `source` on missing or bad keys.
  static NetConfig from_metadata(const std::map<std::string, std::string>& meta,
                                 const std::string& source);
};

// The skeleton graphs at the three levels and the pooling between them.
struct Topology {
  // adjacency[level][node] = neighbours (undirected).
  std::array<std::vector<std::vector<int>>, 3> adjacency;
  // groups[level][coarse node] = fine nodes of level `level` merged into it (level 0 -> 1,
  // level 1 -> 2).
  std::array<std::vector<std::vector<int>>, 2> groups;
  int nodes(int level) const { return static_cast<int>(adjacency[level].size()); }
};
const Topology& topology();
// Graph distance between every pair of nodes of a level.
std::vector<std::vector<int>> graph_distances(const std::vector<std::vector<int>>& adjacency);

// A temporal convolution over nodes x channels whose weight is masked so that the output of
// node i only sees nodes within graph distance `radius` of i.
class SkeletalConvImpl : public torch::nn::Module {
 public:
  SkeletalConvImpl(const std::vector<std::vector<int>>& adjacency, int in_channels,
                   int out_channels, int kernel, int stride, int radius = 2);
  torch::Tensor forward(const torch::Tensor& x);  // [B, N*Cin, T] -> [B, N*Cout, T/stride]
  // Output frames [lo, hi) of a stride-1 forward(x), computed from only the input frames
  // they see (zero padding where those fall outside x, as forward's padding does).
  torch::Tensor forward_range(const torch::Tensor& x, int64_t lo, int64_t hi);
  torch::Tensor weight, bias, mask;
  int stride = 1, padding = 0;
};
TORCH_MODULE(SkeletalConv);

// Average of the nodes of each group: [B, Nin*C, T] -> [B, Nout*C, T], and its transpose
// (copy a coarse node to each of its fine nodes).
torch::Tensor skeletal_pool(const torch::Tensor& x, const torch::Tensor& pool, int channels);
torch::Tensor skeletal_unpool(const torch::Tensor& x, const torch::Tensor& unpool, int channels);
// Per-node channel concatenation of [B, N*Ca, T] and [B, N*Cb, T].
torch::Tensor cat_nodes(const torch::Tensor& a, const torch::Tensor& b, int nodes);

// The ablation's stand-in for a transformer layer: a pre-norm residual feed-forward block
// whose first layer is a temporal convolution (kernel 3), as in FastSpeech's FFT blocks.
class ConvBlockImpl : public torch::nn::Module {
 public:
  ConvBlockImpl(int d, int ff);
  torch::Tensor forward(const torch::Tensor& x);  // [T, B, d]
  torch::nn::Conv1d conv1{nullptr}, conv2{nullptr};
  torch::nn::LayerNorm norm{nullptr};
};
TORCH_MODULE(ConvBlock);

// A pre-norm transformer layer over [T, B, d]: self-attention, then the same convolutional
// feed-forward block (libtorch 1.13's TransformerEncoderLayer is post-norm only, and
// pre-norm trains faster from scratch). Without the attention it is the ablation's block.
class AttentionBlockImpl : public torch::nn::Module {
 public:
  AttentionBlockImpl(int d, int heads, int ff);
  torch::Tensor forward(const torch::Tensor& x);  // [T, B, d]
  torch::nn::LayerNorm norm{nullptr};
  torch::nn::MultiheadAttention attention{nullptr};
  ConvBlock ffn{nullptr};
};
TORCH_MODULE(AttentionBlock);

class TransitionModelImpl : public torch::nn::Module {
 public:
  explicit TransitionModelImpl(const NetConfig& config);
  // x: [B, 23*7, T] with T a multiple of 4. Returns the residual [B, 23*6, T].
  torch::Tensor forward(const torch::Tensor& x);
  // The same residual on frames [lo, hi) only: [B, 23*6, hi - lo], equal to
  // forward(x)[..., lo:hi] up to float rounding. Inference wants only the gap, and the
  // decoder's convolutions at full resolution are most of the work, so they run only where
  // the gap's receptive field reaches (the encoder and the transformer still see every frame).
  torch::Tensor forward_range(const torch::Tensor& x, int64_t lo, int64_t hi);

  // The encoder and the middle, shared by both: the first block's pooled output (the
  // decoder's skip) and the latent unpooled and upsampled to T/2 (the decoder's input).
  struct Encoded {
    torch::Tensor p1, u1;
  };
  Encoded encode(const torch::Tensor& x);

  NetConfig config;
  SkeletalConv enc1{nullptr}, enc2{nullptr}, dec1{nullptr}, dec2{nullptr};
  torch::nn::LayerNorm latent_norm{nullptr};  // on the pooled latent, before the middle
  torch::nn::ModuleList blocks{nullptr};      // AttentionBlock, or ConvBlock for the ablation
  torch::Tensor pool01, pool12, unpool10, unpool21;  // buffers
};
TORCH_MODULE(TransitionModel);

// ---------------------------------------------------------------------------------------
// Data.

// LERP of the root and SLERP of every rotation between frames past - 1 and past + count,
// written into frames [past, past + count) (the Interpolation baseline's placeholders).
void fill_placeholders(motion::Motion& window, int past, int count);

// A batch of windows of one length T that share (past, count).
struct Batch {
  int past = 0, count = 0, frames = 0;  // frames = T (unpadded)
  torch::Tensor input;                  // [B, 23*7, Tpad]
  torch::Tensor place_rot6;             // [B, T, 22, 6] placeholder 6D
  torch::Tensor place_root;             // [B, T, 3]
  torch::Tensor gap;                    // [B, T] 1 on gap frames
};
// `windows` hold placeholders in their gap already (fill_placeholders).
Batch make_batch(const std::vector<const motion::Motion*>& windows, int past, int count);

struct Prediction {
  torch::Tensor rot;   // [B, T, 22, 3, 3] local rotation matrices
  torch::Tensor root;  // [B, T, 3]
};
// The network's residual applied to the placeholders on gap frames only.
Prediction predict(TransitionModel& model, const Batch& batch);

torch::Tensor rot6_from_quat_tensor(const torch::Tensor& q);  // [..., 4] (w,x,y,z) -> [..., 6]
torch::Tensor matrix_from_rot6(const torch::Tensor& r6);      // [..., 6] -> [..., 3, 3]
// Quaternion (unit, w >= 0) of a rotation matrix.
Quat quat_from_matrix(const float* m3x3_row_major);

// Ground truth of a batch: rotations as matrices and joint positions from torch FK.
struct Truth {
  torch::Tensor rot;        // [B, T, 22, 3, 3]
  torch::Tensor positions;  // [B, T, 22, 3]
};
Truth make_truth(const std::vector<const motion::Motion*>& windows);

// Differentiable FK on the canonical skeleton: local rotation matrices [B, T, 22, 3, 3] and
// root translation [B, T, 3] -> joint world positions [B, T, 22, 3].
torch::Tensor torch_fk(const torch::Tensor& rot, const torch::Tensor& root);

struct LossParts {
  torch::Tensor total, rotation, position, velocity;
};
// Over the gap frames (velocity also across the two boundaries).
LossParts transition_loss(const Prediction& pred, const Truth& truth, const Batch& batch);

// Writes the model's parameters (float32) and the config as metadata, atomically.
void save_weights(TransitionModel& model, const std::string& path,
                  const std::map<std::string, std::string>& extra_metadata = {});
// Reads weights into a freshly built model; throws Error naming the file.
TransitionModel load_weights(const std::string& path);

}  // namespace dancecraft::inbetween::detail
