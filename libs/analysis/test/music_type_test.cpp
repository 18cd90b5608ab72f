#include "dancecraft/analysis/music_type.hpp"

#include <gtest/gtest.h>

#include <unistd.h>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>

#include "dancecraft/analysis_train/training.hpp"
#include "dancecraft/core/error.hpp"

namespace dancecraft::analysis {
namespace {

MusicTypeInput input_with(const std::vector<float>& emb, float bpm, float lufs = -20) {
  MusicTypeInput in;
  in.embedding = emb;
  in.tempo_bpm = bpm;
  in.tempo_confidence = 0.8f;
  in.energy = 0.3f;
  in.loudness_lufs = lufs;
  in.beat_strength = 0.5f;
  return in;
}

TEST(MusicType, RuleSeparatesSilenceSpeechAndSlowAndFastMusic) {
  const std::vector<float> emb(1024, 0.f);
  std::array<float, 521> s{};
  EXPECT_EQ(decide_music_type(s, input_with(emb, 120, -80), nullptr).reason, NoneReason::kSilence);
  s[kYamnetSpeech] = 0.9f;
  auto d = decide_music_type(s, input_with(emb, 0), nullptr);
  EXPECT_EQ(d.type, MusicType::kNone);
  EXPECT_EQ(d.reason, NoneReason::kSpeech);
  s = {};
  s[kYamnetMusic] = 0.9f;
  EXPECT_EQ(decide_music_type(s, input_with(emb, 140), nullptr).type, MusicType::kFast);
  d = decide_music_type(s, input_with(emb, 75), nullptr);
  EXPECT_EQ(d.type, MusicType::kSlow);
  EXPECT_NEAR(d.probability[0] + d.probability[1] + d.probability[2], 1.0, 1e-5);
  s = {};
  s[514] = 0.6f;  // white noise
  EXPECT_EQ(decide_music_type(s, input_with(emb, 0), nullptr).reason, NoneReason::kNoise);
}

TEST(MusicType, HybridTakesPresenceFromTheHeadAndPaceFromTheTempo) {
  // A head that always says "slow music" with p = 0.8 and "none" with p = 0.1.
  MusicTypeHead head;
  head.mean.assign(kHeadFeatures, 0.f);
  head.inv_std.assign(kHeadFeatures, 1.f);
  head.weight.assign(3 * kHeadFeatures, 0.f);
  head.bias = {0.f, std::log(8.f), 0.f};
  const std::vector<float> emb(1024, 0.f);
  std::array<float, 521> s{};
  const auto by_head = decide_music_type(s, input_with(emb, 140), &head, MusicTypeMethod::kHead);
  EXPECT_EQ(by_head.type, MusicType::kSlow);
  EXPECT_NEAR(by_head.probability[0], 0.1, 1e-5);
  const auto hybrid = decide_music_type(s, input_with(emb, 140), &head, MusicTypeMethod::kHybrid);
  EXPECT_EQ(hybrid.type, MusicType::kFast);
  EXPECT_NEAR(hybrid.probability[0], 0.1, 1e-5);
  EXPECT_NEAR(hybrid.probability[1] + hybrid.probability[2], 0.9, 1e-5);
  // The rule ignores the head: YAMNet hears no music here.
  EXPECT_EQ(decide_music_type(s, input_with(emb, 140), &head, MusicTypeMethod::kRule).type,
            MusicType::kNone);
  // The pace comes from pace_bpm when it is set (the octave-corrected tempo): a tracker at
  // 80 BPM that the corrector doubles is fast, and the head's own tempo feature is untouched.
  MusicTypeInput doubled = input_with(emb, 80);
  EXPECT_EQ(decide_music_type(s, doubled, &head, MusicTypeMethod::kHybrid).type, MusicType::kSlow);
  doubled.pace_bpm = 160;
  EXPECT_EQ(decide_music_type(s, doubled, &head, MusicTypeMethod::kHybrid).type, MusicType::kFast);
  EXPECT_EQ(decide_music_type(s, doubled, &head, MusicTypeMethod::kHead).type, MusicType::kSlow);
}

TEST(MusicType, TrainedHeadLearnsSeparableClassesAndRoundTrips) {
  // Three clusters in embedding space; the head must separate them.
  std::mt19937 rng(4);
  std::normal_distribution<float> g(0, 1);
  std::vector<float> feats;
  std::vector<int> labels;
  std::vector<float> emb(1024), f(kHeadFeatures);
  for (int r = 0; r < 300; ++r) {
    const int label = r % 3;
    for (int i = 0; i < 1024; ++i) emb[i] = 0.3f * g(rng) + (i % 3 == label ? 1.f : 0.f);
    head_features(input_with(emb, label == 2 ? 140.f : 80.f), f);
    feats.insert(feats.end(), f.begin(), f.end());
    labels.push_back(label);
  }
  TrainOptions opt;
  opt.iterations = 100;
  MusicTypeHead head = train_music_type_head(feats, labels, opt);
  head.trained_on = "test clusters";
  int correct = 0;
  for (int r = 0; r < 300; ++r) {
    const auto p = head.predict(std::span<const float>(feats).subspan(
        static_cast<std::size_t>(r) * kHeadFeatures, kHeadFeatures));
    correct +=
        (std::max_element(p.begin(), p.end()) - p.begin()) == labels[static_cast<std::size_t>(r)];
  }
  EXPECT_GE(correct, 297);

  const auto dir =
      std::filesystem::temp_directory_path() / ("dc_head_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  save_music_type_head(head, dir / "head.json");
  const MusicTypeHead back = load_music_type_head(dir / "head.json");
  EXPECT_EQ(back.trained_on, "test clusters");
  const auto row = std::span<const float>(feats).subspan(0, kHeadFeatures);
  EXPECT_NEAR(back.predict(row)[0], head.predict(row)[0], 1e-5);

  // A corrupt head file names itself.
  {
    std::FILE* fp = std::fopen((dir / "bad.json").c_str(), "w");
    std::fputs("{\"mean\": [1, 2]}", fp);
    std::fclose(fp);
  }
  try {
    load_music_type_head(dir / "bad.json");
    FAIL() << "accepted a bad head";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.json"), std::string::npos);
  }
  // A number beyond float's range reads as inf: a head whose normalisation overflows would
  // answer NaN for every hop, so it is refused like non-finite weights.
  {
    MusicTypeHead huge = back;
    save_music_type_head(huge, dir / "huge.json");
    std::string text;
    {
      std::ifstream in(dir / "huge.json");
      text.assign(std::istreambuf_iterator<char>(in), {});
    }
    const auto at = text.find("\"inv_std\":[");
    ASSERT_NE(at, std::string::npos);
    text.insert(at + 11, "1e39,");
    const auto comma = text.find(',', at + 16);  // drop the old first value: sizes still match
    text.erase(at + 16, comma - (at + 16) + 1);
    std::ofstream(dir / "huge.json", std::ios::trunc) << text;
    try {
      load_music_type_head(dir / "huge.json");
      FAIL() << "accepted an overflowing head";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("non-finite"), std::string::npos) << e.what();
    }
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace dancecraft::analysis
