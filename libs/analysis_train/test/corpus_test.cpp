#include "dancecraft/analysis_train/corpus.hpp"

#include <gtest/gtest.h>

#include <unistd.h>
#include <cstdio>

#include "dancecraft/core/error.hpp"

namespace dancecraft::analysis {
namespace {

std::filesystem::path write_manifest(const std::string& name, const std::string& text) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("dc_corpus_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto p = dir / name;
  std::FILE* f = std::fopen(p.c_str(), "w");
  std::fputs(text.c_str(), f);
  std::fclose(f);
  return p;
}

TEST(Corpus, ReadsItemsAndLabelsTimes) {
  const auto p = write_manifest("m.json", R"({"items":[
    {"id":"a","kind":"music","split":"train","path":"music/a.wav","music_type":"fast",
     "tempo_map":[[0,120],[10,90]],"onset_s":6,"offset_s":21,"duration_s":27},
    {"id":"b","kind":"speech","split":"heldout","path":"/abs/b.wav","music_type":"none"},
    {"id":"c","kind":"music","split":"train","path":"c.ogg","music_type":"music"}]})");
  const auto items = load_corpus(p);
  ASSERT_EQ(items.size(), 3u);
  // Music of unknown pace: music, but no slow/fast label.
  EXPECT_EQ(music_at(items[2], 5, 0.5), true);
  EXPECT_EQ(type_at(items[2], 5, 0.5), std::nullopt);
  EXPECT_EQ(music_at(items[1], 5, 0.5), false);
  EXPECT_EQ(items[0].path, p.parent_path() / "music/a.wav");
  EXPECT_EQ(items[1].path, "/abs/b.wav");
  EXPECT_EQ(items[0].type, MusicType::kFast);
  EXPECT_EQ(type_at(items[0], 3, 0.5), MusicType::kNone);
  EXPECT_EQ(type_at(items[0], 6.2, 0.5), std::nullopt);
  EXPECT_EQ(type_at(items[0], 12, 0.5), MusicType::kFast);
  EXPECT_EQ(type_at(items[0], 24, 0.5), MusicType::kNone);
  EXPECT_EQ(type_at(items[1], 3, 0.5), MusicType::kNone);
  // Tempo only for windows inside the music and inside one tempo segment.
  EXPECT_EQ(tempo_over(items[0], 8, 3), std::nullopt);  // starts before the onset
  EXPECT_EQ(tempo_over(items[0], 9.5, 3), 120.0);
  EXPECT_EQ(tempo_over(items[0], 11, 3), std::nullopt);  // straddles the change at 10 s
  EXPECT_EQ(tempo_over(items[0], 14, 3), 90.0);
  EXPECT_EQ(tempo_over(items[0], 22, 3), std::nullopt);  // past the offset
  EXPECT_EQ(tempo_over(items[1], 5, 3), std::nullopt);
}

TEST(Corpus, ReadsCategoryMeterAndWhetherAnItemIsSteady) {
  const auto p = write_manifest("c.json", R"({"items":[
    {"id":"p","kind":"music","split":"train","path":"p.wav","music_type":"fast","category":"percussion",
     "meter":"3/4","tempo_map":[[0,124]],"tempo_change":"none"},
    {"id":"s","kind":"music","split":"train","path":"s.wav","music_type":"fast","source":"mma",
     "tempo_map":[[0,120],[12,100]],"tempo_change":"sudden"},
    {"id":"m","kind":"mix","split":"train","path":"m.wav","music_type":"slow","mix":"start_stop"},
    {"id":"n","kind":"noise","split":"train","path":"n.wav","music_type":"none"}]})");
  const auto items = load_corpus(p);
  ASSERT_EQ(items.size(), 4u);
  EXPECT_EQ(items[0].category, "percussion");
  EXPECT_EQ(items[0].meter, "3/4");
  EXPECT_TRUE(items[0].steady);
  EXPECT_EQ(items[1].category, "groove");  // from the source where the manifest has none
  EXPECT_FALSE(items[1].steady);           // a tempo step
  EXPECT_EQ(items[2].category, "mix:start_stop");
  EXPECT_FALSE(items[2].steady);  // mixtures are not steady songs
  EXPECT_EQ(items[3].category, "noise");
  EXPECT_FALSE(items[3].steady);
}

TEST(Corpus, FamilyHashIsFnv1aOfTheFamilyOrTheId) {
  CorpusItem a, b, c;
  a.id = "mma/waltz_95";
  a.family = "a";
  b.id = "mma/waltz_110";
  b.family = "a";
  c.id = "a";                              // no family: the id is hashed
  EXPECT_EQ(family_hash(a), 0xe40c292cu);  // the published FNV-1a 32 value of "a"
  EXPECT_EQ(family_hash(b), family_hash(a)) << "a style's tempi stay together";
  EXPECT_EQ(family_hash(c), family_hash(a));
  b.family = "b";
  EXPECT_NE(family_hash(b), family_hash(a));
}

TEST(Corpus, MalformedManifestNamesItself) {
  const auto p = write_manifest("bad.json", R"({"items":[{"kind":"music"}]})");
  try {
    load_corpus(p);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.json: item 1"), std::string::npos) << e.what();
  }
  EXPECT_THROW(load_corpus(write_manifest("arr.json", "[1,2]")), Error);
  std::filesystem::remove_all(p.parent_path());
}

}  // namespace
}  // namespace dancecraft::analysis
