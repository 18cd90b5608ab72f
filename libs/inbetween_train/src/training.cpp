// Training loop of the transition network (training.hpp).
#include "dancecraft/inbetween_train/training.hpp"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <fstream>
#include <random>
#include <sstream>

#include "dancecraft/core/error.hpp"
#include "dancecraft/inbetween/transition_net_impl.hpp"
#include "dancecraft/inbetween/window.hpp"
#include "dancecraft/inbetween_train/split.hpp"
#include "dancecraft/motion/mirror.hpp"

namespace dancecraft::inbetween {
namespace {

constexpr int kMinContext = 10, kMaxContext = 65, kMinGap = 5, kMaxGap = 45;

struct Shape {
  int past, count, future;
  int frames() const { return past + count + future; }
};

// 40 % benchmark-like (10 + n + 10), 40 % product-like (65 + n + 65), 20 % anything between.
Shape sample_shape(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::uniform_int_distribution<int> gap(kMinGap, kMaxGap), ctx(kMinContext, kMaxContext);
  const double r = u(rng);
  Shape s{};
  s.count = gap(rng);
  if (r < 0.4) {
    s.past = s.future = kMinContext;
  } else if (r < 0.8) {
    s.past = s.future = kMaxContext;
  } else {
    s.past = ctx(rng);
    s.future = ctx(rng);
  }
  return s;
}

std::string rng_state(const std::mt19937_64& rng) {
  std::ostringstream o;
  o << rng;
  return o.str();
}

void write_text_atomically(const std::filesystem::path& path, const std::string& text) {
  const auto tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    out << text;
    if (!out) fail(tmp, "write failed");
  }
  std::filesystem::rename(tmp, path);
}

struct Checkpoint {
  std::filesystem::path dir;
  std::filesystem::path state() const { return dir / "state.json"; }
  std::filesystem::path model() const { return dir / "model.pt"; }
  std::filesystem::path optimizer() const { return dir / "optimizer.pt"; }
};

nlohmann::json config_json(const detail::NetConfig& c) {
  return {{"use_transformer", c.use_transformer},
          {"c1", c.c1},
          {"c2", c.c2},
          {"layers", c.layers},
          {"heads", c.heads},
          {"ff", c.ff}};
}

}  // namespace

TrainResult train_transition_net(const motion::Library& library, const TrainOptions& opt) {
  using Clock = std::chrono::steady_clock;
  torch::set_num_threads(std::max(1, opt.threads));
  torch::manual_seed(opt.seed);
  std::mt19937_64 rng(opt.seed);

  // Trainable clips and their mirror images.
  std::vector<const motion::Motion*> clips;
  std::vector<motion::Motion> mirrored;
  for (const auto& c : library.clips)
    if (trainable(c.info) && c.motion.num_joints == detail::kJoints &&
        c.motion.num_frames > kMinContext * 2 + kMinGap)
      clips.push_back(&c.motion);
  TrainResult result;
  result.clips = static_cast<int>(clips.size());
  if (clips.empty()) fail("train-transition", "the library holds no trainable clip long enough");
  mirrored.reserve(clips.size());
  for (std::size_t i = 0, n = clips.size(); i < n; ++i)
    mirrored.push_back(motion::mirror_canonical(*clips[i]));
  for (const auto& m : mirrored) clips.push_back(&m);

  detail::NetConfig config;
  config.use_transformer = opt.use_transformer;
  config.c1 = opt.c1;
  config.c2 = opt.c2;
  config.layers = opt.layers;
  config.heads = opt.heads;
  config.ff = opt.ff;
  detail::TransitionModel model(config);
  model->train();
  torch::optim::AdamW optimizer(
      model->parameters(),
      torch::optim::AdamWOptions(opt.learning_rate).weight_decay(opt.weight_decay));

  long step = 0;
  double elapsed_before = 0;
  float ema = 0, ema_base = 0;
  const Checkpoint ck{opt.checkpoint_dir};
  if (opt.resume && !opt.checkpoint_dir.empty() && std::filesystem::exists(ck.state())) {
    nlohmann::json st;
    try {
      std::ifstream in(ck.state());
      st = nlohmann::json::parse(in);
    } catch (const std::exception& e) {
      fail(ck.state().string(), std::string("unreadable checkpoint state: ") + e.what());
    }
    if (st.value("config", nlohmann::json()) != config_json(config))
      fail(ck.state().string(), "checkpoint of another network configuration: " +
                                    st.value("config", nlohmann::json()).dump());
    try {
      torch::load(model, ck.model().string());
      torch::load(optimizer, ck.optimizer().string());
      step = st.at("step").get<long>();
      elapsed_before = st.at("elapsed_s").get<double>();
      ema = st.at("loss").get<float>();
      ema_base = st.at("baseline_loss").get<float>();
      std::istringstream r(st.at("rng").get<std::string>());
      r >> rng;
      if (!r) fail(ck.state().string(), "bad sampler state");
    } catch (const Error&) {
      throw;
    } catch (const std::exception& e) {
      fail(ck.dir.string(), std::string("unreadable checkpoint: ") + e.what());
    }
    result.resumed = true;
  }

  auto save_checkpoint = [&](double elapsed) {
    std::filesystem::create_directories(ck.dir);
    torch::save(model, ck.model().string() + ".tmp");
    std::filesystem::rename(ck.model().string() + ".tmp", ck.model());
    torch::save(optimizer, ck.optimizer().string() + ".tmp");
    std::filesystem::rename(ck.optimizer().string() + ".tmp", ck.optimizer());
    nlohmann::json st = {{"step", step},
                         {"elapsed_s", elapsed},
                         {"loss", ema},
                         {"baseline_loss", ema_base},
                         {"rng", rng_state(rng)},
                         {"seed", opt.seed},
                         {"config", config_json(config)}};
    write_text_atomically(ck.state(), st.dump(1));
  };

  const long first_step = step;
  const double budget_s = opt.minutes * 60.0;
  const auto t0 = Clock::now();
  auto last_checkpoint = t0;
  std::vector<motion::Motion> truth_windows(static_cast<std::size_t>(opt.batch_size));
  std::vector<motion::Motion> input_windows(static_cast<std::size_t>(opt.batch_size));
  std::vector<double> cumulative(clips.size());
  auto elapsed_now = [&] {
    return elapsed_before + std::chrono::duration<double>(Clock::now() - t0).count();
  };
  auto fraction_done = [&](double elapsed) {
    const double f = opt.max_steps > 0
                         ? static_cast<double>(step) / static_cast<double>(opt.max_steps)
                         : (budget_s > 0 ? elapsed / budget_s : 1.0);
    return std::min(1.0, std::max(0.0, f));
  };

  while (true) {
    const double elapsed = elapsed_now();
    if (opt.max_steps > 0 ? step >= opt.max_steps : elapsed >= budget_s) break;
    if (opt.pause_after_steps > 0 && step - first_step >= opt.pause_after_steps) break;
    // Learning rate: linear warmup, then cosine to 5 % of the peak over the schedule.
    const double frac = fraction_done(elapsed);
    double lr = opt.learning_rate * (0.05 + 0.95 * 0.5 * (1.0 + std::cos(kPi * frac)));
    if (step < opt.warmup_steps)
      lr *= static_cast<double>(step + 1) / static_cast<double>(opt.warmup_steps);
    for (auto& g : optimizer.param_groups())
      static_cast<torch::optim::AdamWOptions&>(g.options()).lr(lr);

    // A batch of one shape, windows drawn in proportion to how many each clip holds.
    Shape shape = sample_shape(rng);
    double total = 0;
    for (std::size_t i = 0; i < clips.size(); ++i) {
      total += std::max(0, clips[i]->num_frames - shape.frames());
      cumulative[i] = total;
    }
    if (total <= 0) {
      shape = {kMinContext, kMinGap, kMinContext};
      total = 0;
      for (std::size_t i = 0; i < clips.size(); ++i) {
        total += std::max(0, clips[i]->num_frames - shape.frames());
        cumulative[i] = total;
      }
    }
    std::uniform_real_distribution<double> pick(0.0, total);
    std::vector<const motion::Motion*> inputs, truths;
    for (int b = 0; b < opt.batch_size; ++b) {
      const double x = pick(rng);
      const std::size_t ci = std::min<std::size_t>(
          clips.size() - 1,
          static_cast<std::size_t>(std::upper_bound(cumulative.begin(), cumulative.end(), x) -
                                   cumulative.begin()));
      const motion::Motion& clip = *clips[ci];
      std::uniform_int_distribution<int> start(0, clip.num_frames - shape.frames());
      const auto u = static_cast<std::size_t>(b);
      truth_windows[u] = canonical_window(clip, start(rng), shape.frames(), shape.past - 1);
      input_windows[u] = truth_windows[u];
      detail::fill_placeholders(input_windows[u], shape.past, shape.count);
      inputs.push_back(&input_windows[u]);
      truths.push_back(&truth_windows[u]);
    }
    const auto batch = detail::make_batch(inputs, shape.past, shape.count);
    const auto truth = detail::make_truth(truths);

    optimizer.zero_grad();
    const auto pred = detail::predict(model, batch);
    const auto loss = detail::transition_loss(pred, truth, batch);
    loss.total.backward();
    torch::nn::utils::clip_grad_norm_(model->parameters(), 1.0);
    optimizer.step();
    float base = 0;
    {
      torch::NoGradGuard g;
      detail::Prediction p{detail::matrix_from_rot6(batch.place_rot6), batch.place_root};
      base = detail::transition_loss(p, truth, batch).total.item<float>();
    }
    const float l = loss.total.item<float>();
    if (!std::isfinite(l))
      fail("train-transition", "the loss diverged at step " + std::to_string(step));
    ema = step == 0 ? l : 0.98f * ema + 0.02f * l;
    ema_base = step == 0 ? base : 0.98f * ema_base + 0.02f * base;
    ++step;

    TrainProgress p;
    p.step = step;
    p.max_steps = opt.max_steps;
    p.elapsed_s = elapsed_now();
    p.budget_s = budget_s;
    p.fraction = fraction_done(p.elapsed_s);
    p.loss = ema;
    p.baseline_loss = ema_base;
    p.learning_rate = static_cast<float>(lr);
    if (!opt.checkpoint_dir.empty() &&
        std::chrono::duration<double>(Clock::now() - last_checkpoint).count() >=
            opt.checkpoint_minutes * 60.0) {
      save_checkpoint(p.elapsed_s);
      last_checkpoint = Clock::now();
      p.checkpointed = true;
    }
    if (opt.progress) opt.progress(p);
  }

  result.steps = step;
  result.elapsed_s = elapsed_now();
  result.loss = ema;
  result.baseline_loss = ema_base;
  if (!opt.checkpoint_dir.empty()) save_checkpoint(result.elapsed_s);
  if (!opt.output.empty()) {
    model->eval();
    std::ostringstream lossv;
    lossv << ema << " (placeholders " << ema_base << ")";
    detail::save_weights(
        model, opt.output.string(),
        {{"trained_steps", std::to_string(step)},
         {"trained_minutes", std::to_string(result.elapsed_s / 60.0)},
         {"seed", std::to_string(opt.seed)},
         {"batch_size", std::to_string(opt.batch_size)},
         {"final_loss", lossv.str()},
         {"trained_on", std::to_string(result.clips) +
                            " trainable library clips (split.hpp) and their mirror images"}});
  }
  return result;
}

}  // namespace dancecraft::inbetween
