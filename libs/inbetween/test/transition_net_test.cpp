// The transition network G_T: skeleton-aware operators, representation, FK, weights I/O,
// inference contract, the SLERP fallback and the speed budget.
#include "dancecraft/inbetween/transition_net.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>

#include "dancecraft/core/safetensors.hpp"
#include "dancecraft/inbetween/baselines.hpp"
#include "dancecraft/inbetween/transition_net_impl.hpp"
#include "dancecraft/motion/canonical.hpp"
#include "dancecraft/motion/forward_kinematics.hpp"
#include "dancecraft/testing/error_of.hpp"
#include "test_clips.hpp"

namespace dancecraft::inbetween {
namespace {

namespace fs = std::filesystem;
using testing_support::error_of;
namespace cn = motion::canonical;

fs::path temp_path(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / "dancecraft_transition_net_test";
  fs::create_directories(dir);
  return dir / name;
}

detail::NetConfig small_config(bool transformer = true) {
  detail::NetConfig c;
  c.use_transformer = transformer;
  c.c1 = 8;
  c.c2 = 8;
  c.layers = 1;
  c.heads = 2;
  c.ff = 32;
  return c;
}

// A random network whose residual is large enough to move every gap frame.
fs::path random_weights(const std::string& name, const detail::NetConfig& config, int seed = 3) {
  torch::manual_seed(seed);
  detail::TransitionModel model(config);
  {
    torch::NoGradGuard g;
    model->dec2->weight.mul_(100.0f);
    model->dec2->bias.normal_(0.0, 0.05);
  }
  const fs::path p = temp_path(name);
  detail::save_weights(model, p.string());
  return p;
}

Quat random_quat(std::mt19937& rng) {
  std::normal_distribution<float> n;
  return Quat(n(rng), n(rng), n(rng), n(rng)).normalized();
}

float quat_distance(const Quat& a, const Quat& b) { return 1.0f - std::abs(a.dot(b)); }

TEST(TransitionTopology, LevelsPoolAlongChains) {
  const auto& t = detail::topology();
  EXPECT_EQ(t.nodes(0), 23);
  EXPECT_EQ(t.nodes(1), 12);
  EXPECT_EQ(t.nodes(2), 6);
  for (int level = 0; level < 2; ++level) {
    std::vector<int> seen(static_cast<std::size_t>(t.nodes(level)), 0);
    for (const auto& g : t.groups[level])
      for (int m : g) ++seen[static_cast<std::size_t>(m)];
    for (int s : seen) EXPECT_EQ(s, 1) << "level " << level;
  }
  // Each level stays one connected tree: n - 1 undirected edges, all reachable.
  for (int level = 0; level < 3; ++level) {
    int edges = 0;
    for (const auto& a : t.adjacency[level]) edges += static_cast<int>(a.size());
    EXPECT_EQ(edges, 2 * (t.nodes(level) - 1)) << "level " << level;
    const auto d = detail::graph_distances(t.adjacency[level]);
    for (const auto& row : d)
      for (int x : row) EXPECT_LT(x, t.nodes(level));
  }
  // Pooled groups are adjacent joints (a chain link), never two limbs.
  const auto d0 = detail::graph_distances(t.adjacency[0]);
  for (const auto& g : t.groups[0])
    if (g.size() == 2) {
      EXPECT_EQ(d0[static_cast<std::size_t>(g[0])][static_cast<std::size_t>(g[1])], 1);
    }
}

TEST(SkeletalConv, OutputOfAJointSeesOnlyItsNeighbourhood) {
  torch::manual_seed(1);
  const auto& adj = detail::topology().adjacency[0];
  detail::SkeletalConv conv(adj, 2, 3, 3, 1);
  const auto d = detail::graph_distances(adj);
  auto x = torch::randn({1, 23 * 2, 16}, torch::requires_grad());
  auto y = conv->forward(x);
  ASSERT_EQ(y.size(1), 23 * 3);
  ASSERT_EQ(y.size(2), 16);
  const int probe = cn::kLeftLowerArm;
  y.reshape({1, 23, 3, 16}).index({0, probe}).sum().backward();
  auto g = x.grad().reshape({23, 2, 16}).abs().sum({1, 2});
  int near = 0;
  for (int j = 0; j < 23; ++j) {
    const float gj = g[j].item<float>();
    if (d[probe][static_cast<std::size_t>(j)] <= 2) {
      EXPECT_GT(gj, 0.0f) << "joint " << j << " is within distance 2";
      ++near;
    } else {
      EXPECT_EQ(gj, 0.0f) << "joint " << j << " is " << d[probe][static_cast<std::size_t>(j)]
                          << " away";
    }
  }
  EXPECT_EQ(near, 4);  // shoulder, upper arm, itself, hand (the upper chest is 3 away)
  // The mask holds after training: the weight's gradient outside the neighbourhood is zero.
  EXPECT_EQ((conv->weight.grad() * (1 - conv->mask)).abs().sum().item<float>(), 0.0f);
}

TEST(SkeletalConv, StrideHalvesTimeAndPoolingAverages) {
  const auto& t = detail::topology();
  detail::SkeletalConv conv(t.adjacency[0], 7, 4, 3, 2);
  auto y = conv->forward(torch::randn({2, 23 * 7, 20}));
  EXPECT_EQ(y.size(2), 10);
  detail::TransitionModel model(small_config());
  auto x = torch::arange(23 * 2 * 1, torch::kFloat).reshape({1, 23 * 2, 1});
  auto p = detail::skeletal_pool(x, model->pool01, 2).reshape({12, 2});
  // Group 0 merges the hips (node 0) and the root-position node (22).
  EXPECT_FLOAT_EQ(p[0][0].item<float>(), (0.0f + 44.0f) / 2.0f);
  auto u = detail::skeletal_unpool(p.reshape({1, 24, 1}), model->unpool10, 2).reshape({23, 2});
  EXPECT_FLOAT_EQ(u[22][0].item<float>(), 22.0f);
  EXPECT_FLOAT_EQ(u[cn::kUpperChest][1].item<float>(),
                  x[0][cn::kUpperChest * 2 + 1][0].item<float>());
}

TEST(TransitionRepresentation, SixDRoundTripsQuaternions) {
  std::mt19937 rng(5);
  std::vector<float> q;
  std::vector<Quat> in;
  for (int i = 0; i < 200; ++i) {
    in.push_back(random_quat(rng));
    q.insert(q.end(), {in.back().w(), in.back().x(), in.back().y(), in.back().z()});
  }
  auto m =
      detail::matrix_from_rot6(detail::rot6_from_quat_tensor(torch::from_blob(q.data(), {200, 4})));
  m = m.contiguous();
  for (int i = 0; i < 200; ++i) {
    const Quat back = detail::quat_from_matrix(m.data_ptr<float>() + i * 9);
    EXPECT_LT(quat_distance(back, in[static_cast<std::size_t>(i)]), 1e-5f) << i;
    const Mat3 r = in[static_cast<std::size_t>(i)].toRotationMatrix();
    EXPECT_NEAR(m[i][0][2].item<float>(), r(0, 2), 1e-5f);
  }
  // Gram-Schmidt repairs a perturbed 6D into a rotation.
  auto r6 = torch::tensor({1.0f, 0.1f, 0.0f, 0.2f, 2.0f, 0.0f});
  auto r = detail::matrix_from_rot6(r6);
  EXPECT_TRUE(torch::allclose(torch::matmul(r.transpose(0, 1), r), torch::eye(3), 1e-5, 1e-5));
  EXPECT_NEAR(torch::det(r).item<float>(), 1.0f, 1e-5f);
}

TEST(TransitionRepresentation, TorchFkEqualsMotionFkOnARealClip) {
  motion::Library lib = test::bandai_sample(DANCECRAFT_TEST_DATA, 1);
  ASSERT_FALSE(lib.clips.empty());
  motion::Motion m = lib.clips.front().motion.slice(0, 40);
  m.joint_translation.clear();  // the network's FK uses the canonical offsets
  ASSERT_EQ(m.num_joints, 22);
  const auto truth = detail::make_truth({&m});
  const auto expect = motion::joint_positions(cn::skeleton(), m);
  auto pos = truth.positions.contiguous();
  float worst = 0;
  for (int f = 0; f < m.num_frames; ++f)
    for (int j = 0; j < 22; ++j) {
      const std::size_t k = static_cast<std::size_t>(f) * 22 + static_cast<std::size_t>(j);
      const Vec3 p(pos.data_ptr<float>() + k * 3);
      worst = std::max(worst, (p - expect[k]).norm());
    }
  EXPECT_LT(worst, 1e-4f);
  // And the clip really moves (the comparison is not of rest poses).
  EXPECT_GT((expect[0] - expect[39 * 22]).norm() + (expect[9] - expect[39 * 22 + 9]).norm(), 0.01f);
}

TEST(TransitionRepresentation, BatchFeaturesAreMaskedAndPadded) {
  motion::Motion w = test::walking_clip(30, 20.0f, Vec3::Zero());
  detail::fill_placeholders(w, 10, 9);
  const auto b = detail::make_batch({&w}, 10, 9);
  EXPECT_EQ(b.input.size(2), 32);  // padded to a multiple of 4
  auto x = b.input.reshape({23, 7, 32});
  EXPECT_EQ(x[0][6][9].item<float>(), 1.0f);
  EXPECT_EQ(x[0][6][10].item<float>(), 0.0f);
  EXPECT_EQ(x[22][6][18].item<float>(), 0.0f);
  EXPECT_EQ(x[22][6][19].item<float>(), 1.0f);
  EXPECT_EQ(b.gap.sum().item<float>(), 9.0f);
  EXPECT_FLOAT_EQ(x[22][0][31].item<float>(), w.root_translation[29].x());
}

TEST(TransitionNet, KnownFramesPassThroughAndGapIsFilled) {
  const auto path = random_weights("pass.safetensors", small_config());
  auto net = TransitionNet::load(path);
  EXPECT_EQ(net->name(), "transition-net");
  motion::Motion truth = test::walking_clip(60, 30.0f, Vec3(1, 0, 2));
  motion::Motion w = truth;
  for (int f = 15; f < 45; ++f) {
    for (auto& q : w.frame(f)) q = Quat(NAN, NAN, NAN, NAN);
    w.root_translation[static_cast<std::size_t>(f)] = Vec3::Constant(NAN);
  }
  net->fill(w, 15, 30);
  motion::Motion interp = truth;
  Interpolation{}.fill(interp, 15, 30);
  float moved = 0;
  for (int f = 0; f < 60; ++f) {
    const bool gap = f >= 15 && f < 45;
    for (int j = 0; j < 22; ++j) {
      const Quat& q = w.rotation(f, j);
      if (!gap) {
        EXPECT_EQ(q.coeffs(), truth.rotation(f, j).coeffs()) << f << " " << j;
      } else {
        EXPECT_TRUE(q.coeffs().allFinite());
        EXPECT_NEAR(q.norm(), 1.0f, 1e-5f);
        moved = std::max(moved, quat_distance(q, interp.rotation(f, j)));
      }
    }
    if (!gap) {
      EXPECT_EQ(w.root_translation[static_cast<std::size_t>(f)],
                truth.root_translation[static_cast<std::size_t>(f)]);
    } else {
      EXPECT_TRUE(w.root_translation[static_cast<std::size_t>(f)].allFinite());
    }
  }
  EXPECT_GT(moved, 1e-4f);  // the network changed the placeholders
  // Bad gaps are errors, not crashes.
  EXPECT_NE(error_of([&] { net->fill(w, 0, 10); }), "");
  EXPECT_NE(error_of([&] { net->fill(w, 30, 30); }), "");
}

TEST(TransitionNet, UntrainedNetworkReturnsThePlaceholders) {
  // The residual's last layer starts at zero: before training, G_T is SLERP.
  detail::TransitionModel model(small_config());
  const auto path = temp_path("untrained.safetensors");
  detail::save_weights(model, path.string());
  motion::Motion w = test::walking_clip(60, 30.0f, Vec3(1, 0, 2));
  motion::Motion interp = w;
  TransitionNet::load(path)->fill(w, 20, 15);
  Interpolation{}.fill(interp, 20, 15);
  for (int f = 20; f < 35; ++f) {
    for (int j = 0; j < 22; ++j)
      EXPECT_LT(quat_distance(w.rotation(f, j), interp.rotation(f, j)), 1e-6f);
    EXPECT_LT((w.root_translation[static_cast<std::size_t>(f)] -
               interp.root_translation[static_cast<std::size_t>(f)])
                  .norm(),
              1e-6f);
  }
}

TEST(TransitionNet, SaveLoadReproducesOutputsExactly) {
  for (bool transformer : {true, false}) {
    torch::manual_seed(11);
    detail::TransitionModel model(small_config(transformer));
    model->eval();
    const auto path = temp_path(transformer ? "rt.safetensors" : "rt_nt.safetensors");
    detail::save_weights(model, path.string(), {{"note", "test"}});
    auto loaded = detail::load_weights(path.string());
    EXPECT_EQ(loaded->config.use_transformer, transformer);
    auto x = torch::randn({2, 23 * 7, 24});
    torch::NoGradGuard g;
    EXPECT_TRUE(torch::equal(model->forward(x), loaded->forward(x)));
    core::SafeTensors st(path);
    EXPECT_EQ(st.metadata().at("note"), "test");
    // Skeletal convolutions keep only their unmasked weights.
    EXPECT_EQ(st.at("enc1.weight").shape,
              std::vector<std::int64_t>{model->enc1->mask.sum().item<std::int64_t>()});
    EXPECT_LT(st.at("enc1.weight").elements(), model->enc1->weight.numel() / 2);
    EXPECT_EQ(st.metadata().at("use_transformer"), transformer ? "true" : "false");
    EXPECT_EQ(TransitionNet::load(path)->name(),
              transformer ? "transition-net" : "transition-net-no-transformer");
  }
}

// Inference runs the decoder only where the gap's receptive field reaches; it must give the
// full forward's frames, at the window's edges too.
TEST(TransitionNet, ForwardOnARangeEqualsTheFullForward) {
  for (bool transformer : {true, false}) {
    torch::manual_seed(5);
    detail::TransitionModel model(small_config(transformer));
    model->eval();
    torch::NoGradGuard g;
    for (auto& p : model->parameters()) p.normal_(0.0, 0.3);
    const auto x = torch::randn({1, 23 * 7, 160});
    const auto full = model->forward(x);
    for (auto [lo, hi] : {std::pair<int64_t, int64_t>{65, 95},
                          {0, 7},
                          {1, 2},
                          {150, 160},
                          {64, 96},
                          {0, 160},
                          {33, 34}}) {
      const auto part = model->forward_range(x, lo, hi);
      ASSERT_EQ(part.size(2), hi - lo);
      const float err = (part - full.index({torch::indexing::Slice(), torch::indexing::Slice(),
                                            torch::indexing::Slice(lo, hi)}))
                            .abs()
                            .max()
                            .item<float>();
      EXPECT_LT(err, 1e-4f * std::max(1.0f, full.abs().max().item<float>()))
          << transformer << " [" << lo << ", " << hi << ")";
    }
    EXPECT_NE(error_of([&] { (void)model->forward_range(x, 10, 5); }), "");
  }
}

TEST(TransitionNet, BadWeightsAreErrorsNamingTheFile) {
  const auto good = random_weights("good.safetensors", small_config());
  std::string bytes;
  {
    std::ifstream in(good, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  const auto truncated = temp_path("truncated.safetensors");
  std::ofstream(truncated, std::ios::binary)
      .write(bytes.data(), static_cast<std::streamsize>(bytes.size() / 2));
  const auto garbage = temp_path("garbage.safetensors");
  std::ofstream(garbage, std::ios::binary) << "this is not a safetensors file at all";
  const auto missing = temp_path("missing.safetensors");
  fs::remove(missing);
  // Another network's weights: the right format, the wrong metadata.
  const auto other = temp_path("other.safetensors");
  {
    std::string s = bytes;
    const auto at = s.find("dancecraft-transition-net");
    ASSERT_NE(at, std::string::npos);
    s.replace(at, 10, "somebodyel");
    std::ofstream(other, std::ios::binary).write(s.data(), static_cast<std::streamsize>(s.size()));
  }
  for (const auto& p : {truncated, garbage, missing, other}) {
    const std::string e = error_of([&] { TransitionNet::load(p); });
    EXPECT_NE(e.find(p.string()), std::string::npos) << e;
  }
  // Metadata that does not match the tensors (c1 = 12 stored, 10 claimed).
  auto c = small_config();
  c.c1 = 12;
  const auto bigger = random_weights("bigger.safetensors", c);
  EXPECT_EQ(error_of([&] { TransitionNet::load(bigger); }), "");
  {
    std::ifstream in(bigger, std::ios::binary);
    std::string s(std::istreambuf_iterator<char>(in), {});
    const auto at = s.find("\"c1\":\"12\"");
    ASSERT_NE(at, std::string::npos);
    s.replace(at, 10, "\"c1\":\"10\"");
    const auto mismatched = temp_path("mismatched.safetensors");
    std::ofstream(mismatched, std::ios::binary)
        .write(s.data(), static_cast<std::streamsize>(s.size()));
    const std::string e = error_of([&] { TransitionNet::load(mismatched); });
    EXPECT_NE(e.find(mismatched.string()), std::string::npos) << e;
  }
}

motion::Motion concat_window(const motion::Motion& past, const motion::Motion& target) {
  motion::Motion w = motion::Motion::with_size(160, 22, 30.0f);
  for (int f = 0; f < 65; ++f) {
    std::copy(past.frame(f).begin(), past.frame(f).end(), w.frame(f).begin());
    w.root_translation[static_cast<std::size_t>(f)] =
        past.root_translation[static_cast<std::size_t>(f)];
    std::copy(target.frame(f).begin(), target.frame(f).end(), w.frame(95 + f).begin());
    w.root_translation[static_cast<std::size_t>(95 + f)] =
        target.root_translation[static_cast<std::size_t>(f)];
  }
  return w;
}

TEST(TransitionGenerator, CorruptWeightsFallBackToSlerpWithAWarning) {
  const auto garbage = temp_path("garbage2.safetensors");
  std::ofstream(garbage, std::ios::binary) << "\x10\x00\x00\x00\x00\x00\x00\x00{\"a\":";
  TransitionGenerator gen(garbage);
  EXPECT_FALSE(gen.learned());
  EXPECT_NE(gen.warning().find(garbage.string()), std::string::npos) << gen.warning();
  EXPECT_NE(gen.warning().find("SLERP"), std::string::npos);
  const motion::Motion clip = test::walking_clip(200, 40.0f, Vec3(3, 0, -1));
  const motion::Motion past = clip.slice(0, 65), target = clip.slice(95, 160);
  const motion::Motion out = gen.generate(past, target);
  ASSERT_EQ(out.num_frames, 30);
  motion::Motion w = concat_window(past, target);
  Interpolation{}.fill(w, 65, 30);
  for (int f = 0; f < 30; ++f) {
    for (int j = 0; j < 22; ++j)
      EXPECT_EQ(out.rotation(f, j).coeffs(), w.rotation(65 + f, j).coeffs());
    EXPECT_EQ(out.root_translation[static_cast<std::size_t>(f)],
              w.root_translation[static_cast<std::size_t>(65 + f)]);
  }
  EXPECT_NE(error_of([&] { gen.generate(clip.slice(0, 64), target); }), "");
  TransitionGenerator missing(temp_path("nowhere.safetensors"));
  EXPECT_FALSE(missing.learned());
  EXPECT_FALSE(missing.warning().empty());
}

TEST(TransitionGenerator, WorksInTheCallersWorldFrame) {
  TransitionGenerator gen(random_weights("gen.safetensors", small_config()));
  ASSERT_TRUE(gen.learned());
  EXPECT_TRUE(gen.warning().empty());
  const motion::Motion clip = test::walking_clip(200, 10.0f, Vec3(0.5f, 0, 0.2f));
  const motion::Motion out = gen.generate(clip.slice(0, 65), clip.slice(95, 160));
  // The same motion turned and moved elsewhere: the transition turns and moves with it.
  const Quat yaw(Eigen::AngleAxisf(1.1f, Vec3::UnitY()));
  const Vec3 shift(-4, 0, 7);
  motion::Motion moved = clip;
  for (int f = 0; f < moved.num_frames; ++f) {
    moved.rotation(f, 0) = yaw * moved.rotation(f, 0);
    moved.root_translation[static_cast<std::size_t>(f)] =
        yaw * moved.root_translation[static_cast<std::size_t>(f)] + shift;
  }
  const motion::Motion out2 = gen.generate(moved.slice(0, 65), moved.slice(95, 160));
  motion::Motion interp = concat_window(clip.slice(0, 65), clip.slice(95, 160));
  Interpolation{}.fill(interp, 65, 30);
  float differs = 0;
  for (int f = 0; f < 30; ++f) {
    const auto u = static_cast<std::size_t>(f);
    EXPECT_LT((out2.root_translation[u] - (yaw * out.root_translation[u] + shift)).norm(), 1e-4f)
        << f;
    EXPECT_LT(quat_distance(out2.rotation(f, 0), yaw * out.rotation(f, 0)), 1e-5f) << f;
    for (int j = 1; j < 22; ++j)
      EXPECT_LT(quat_distance(out2.rotation(f, j), out.rotation(f, j)), 1e-5f);
    for (int j = 0; j < 22; ++j)
      differs = std::max(differs, quat_distance(out.rotation(f, j), interp.rotation(65 + f, j)));
  }
  EXPECT_GT(differs, 1e-4f);
}

// The synthesizer's budget: one 160-frame transition on one thread. The shipped network is
// timed if present, else a random one of the same size. The bound here is loose (shared CI
// machines); the figure is printed.
TEST(TransitionNet, OneTransitionFitsTheFrameBudget) {
  fs::path weights = default_transition_weights();
  if (!fs::exists(weights)) weights = random_weights("full.safetensors", detail::NetConfig{});
  auto net = TransitionNet::load(weights);
  EXPECT_EQ(torch::get_num_threads(), 1);
  const motion::Motion clip = test::walking_clip(160, 0.0f, Vec3::Zero());
  std::vector<double> ms;
  for (int i = 0; i < 25; ++i) {
    motion::Motion w = clip;
    const auto t0 = std::chrono::steady_clock::now();
    net->fill(w, 65, 30);
    ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(ms.begin(), ms.end());
  std::printf("one 160-frame transition (%s): median %.2f ms, min %.2f ms on one thread\n",
              weights.filename().c_str(), ms[ms.size() / 2], ms.front());
  EXPECT_LT(ms[ms.size() / 2], 50.0);
}

}  // namespace
}  // namespace dancecraft::inbetween
