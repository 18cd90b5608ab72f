// Training of the transition network: the loss falls, the job is reproducible, checkpoints
// resume exactly, and bad inputs are errors.
#include "dancecraft/inbetween_train/training.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "dancecraft/core/safetensors.hpp"
#include "dancecraft/inbetween/transition_net.hpp"
#include "dancecraft/inbetween/transition_net_impl.hpp"
#include "dancecraft/inbetween/window.hpp"
#include "dancecraft/testing/error_of.hpp"
#include "test_clips.hpp"

namespace dancecraft::inbetween {
namespace {

namespace fs = std::filesystem;
using testing_support::error_of;

fs::path temp_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / "dancecraft_training_test" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

motion::Library walking_library() {
  motion::Library lib;
  for (int i = 0; i < 3; ++i) {
    motion::LibraryClip c;
    c.info.name = "bandai-1/walk_" + std::to_string(i);
    c.info.source = "bandai-1";
    c.info.kind = motion::ClipKind::kTransitionCorpus;
    c.motion =
        test::walking_clip(240, 30.0f * static_cast<float>(i), Vec3(static_cast<float>(i), 0, 0));
    lib.clips.push_back(std::move(c));
  }
  return lib;
}

TrainOptions tiny_options() {
  TrainOptions o;
  o.seed = 7;
  o.threads = 1;
  o.batch_size = 2;
  o.c1 = 8;
  o.c2 = 8;
  o.layers = 1;
  o.heads = 2;
  o.ff = 32;
  o.warmup_steps = 2;
  return o;
}

std::vector<float> all_floats(const fs::path& p) {
  core::SafeTensors st(p);
  std::vector<float> v;
  for (const auto& n : st.names()) {
    const auto f = st.floats(n);
    v.insert(v.end(), f.begin(), f.end());
  }
  return v;
}

TEST(TransitionTraining, StepsReduceTheLossOnAFixedBatch) {
  torch::manual_seed(2);
  torch::set_num_threads(1);
  const detail::NetConfig c;  // the shipped size
  detail::TransitionModel model(c);
  {
    // Away from the zero residual it starts with, so the first steps have work to do.
    torch::NoGradGuard g;
    model->dec2->weight.copy_(torch::randn_like(model->dec2->weight) * 0.02 * model->dec2->mask);
  }
  const motion::Motion clip = test::walking_clip(200, 25.0f, Vec3::Zero());
  std::vector<motion::Motion> truth, input;
  for (int s = 0; s < 4; ++s) truth.push_back(canonical_window(clip, 7 * s, 50, 9));
  input = truth;
  std::vector<const motion::Motion*> ti, ii;
  for (int s = 0; s < 4; ++s) {
    detail::fill_placeholders(input[static_cast<std::size_t>(s)], 10, 30);
    ii.push_back(&input[static_cast<std::size_t>(s)]);
    ti.push_back(&truth[static_cast<std::size_t>(s)]);
  }
  const auto batch = detail::make_batch(ii, 10, 30);
  const auto tr = detail::make_truth(ti);
  torch::optim::AdamW opt(model->parameters(), torch::optim::AdamWOptions(1e-3));
  float first = 0, last = 0, placeholders = 0;
  {
    torch::NoGradGuard g;
    detail::Prediction p{detail::matrix_from_rot6(batch.place_rot6), batch.place_root};
    placeholders = detail::transition_loss(p, tr, batch).total.item<float>();
  }
  for (int i = 0; i < 40; ++i) {
    opt.zero_grad();
    auto l = detail::transition_loss(detail::predict(model, batch), tr, batch);
    if (i == 0) first = l.total.item<float>();
    last = l.total.item<float>();
    l.total.backward();
    opt.step();
  }
  EXPECT_GT(first, placeholders);
  EXPECT_LT(last, 0.7f * first) << "first " << first << " last " << last;
}

TEST(TransitionTraining, WritesLoadableWeightsWithItsMetadata) {
  const auto dir = temp_dir("weights");
  TrainOptions o = tiny_options();
  o.max_steps = 4;
  o.output = dir / "net.safetensors";
  long calls = 0;
  o.progress = [&](const TrainProgress& p) {
    ++calls;
    EXPECT_EQ(p.step, calls);
    EXPECT_GT(p.baseline_loss, 0.0f);
  };
  const auto r = train_transition_net(walking_library(), o);
  EXPECT_EQ(r.steps, 4);
  EXPECT_EQ(calls, 4);
  EXPECT_EQ(r.clips, 3);
  core::SafeTensors st(o.output);
  EXPECT_EQ(st.metadata().at("trained_steps"), "4");
  EXPECT_EQ(st.metadata().at("seed"), "7");
  auto net = TransitionNet::load(o.output);
  EXPECT_EQ(net->name(), "transition-net");
  // Same seed, same job, same weights.
  TrainOptions again = o;
  again.output = dir / "again.safetensors";
  again.progress = nullptr;
  train_transition_net(walking_library(), again);
  EXPECT_EQ(all_floats(o.output), all_floats(again.output));
}

TEST(TransitionTraining, ResumeContinuesExactly) {
  const auto dir = temp_dir("resume");
  TrainOptions straight = tiny_options();
  straight.max_steps = 6;
  straight.use_transformer = false;
  straight.output = dir / "straight.safetensors";
  train_transition_net(walking_library(), straight);

  TrainOptions part = straight;
  part.output = dir / "resumed.safetensors";
  part.checkpoint_dir = dir / "ck";
  part.pause_after_steps = 3;
  EXPECT_EQ(train_transition_net(walking_library(), part).steps, 3);
  EXPECT_TRUE(fs::exists(part.checkpoint_dir / "state.json"));
  part.pause_after_steps = 0;
  part.resume = true;
  const auto r = train_transition_net(walking_library(), part);
  EXPECT_TRUE(r.resumed);
  EXPECT_EQ(r.steps, 6);
  EXPECT_EQ(all_floats(straight.output), all_floats(part.output));
  EXPECT_EQ(TransitionNet::load(part.output)->name(), "transition-net-no-transformer");

  // A checkpoint of the other configuration is refused, naming it.
  TrainOptions other = part;
  other.use_transformer = true;
  const std::string e = error_of([&] { train_transition_net(walking_library(), other); });
  EXPECT_NE(e.find((part.checkpoint_dir / "state.json").string()), std::string::npos) << e;
  // A corrupt state file is an error, not a crash.
  std::ofstream(part.checkpoint_dir / "state.json") << "{ nope";
  EXPECT_NE(error_of([&] { train_transition_net(walking_library(), part); }), "");
}

TEST(TransitionTraining, NeedsTrainableClips) {
  motion::Library lib = walking_library();
  for (auto& c : lib.clips) {
    c.info.source = "bandai-2";
    c.info.name = "bandai-2/walk_normal_010";  // take 3: the test split
  }
  TrainOptions o = tiny_options();
  o.max_steps = 1;
  EXPECT_NE(error_of([&] { train_transition_net(lib, o); }).find("trainable"), std::string::npos);
}

}  // namespace
}  // namespace dancecraft::inbetween
