#include "dancecraft/synth/routine.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "dancecraft/testing/error_of.hpp"
#include "synth_test_clips.hpp"

namespace dancecraft::synth {
namespace {

namespace fs = std::filesystem;
using testing_support::error_of;

const fs::path kData = DANCECRAFT_TEST_DATA;
const std::string kTango = "audio-examples/latin_tango_macleod_tango_de_manzana_first120s.ogg";

// A scratch folder of routine files, removed at the end of the test.
struct Folder {
  fs::path dir;
  explicit Folder(const std::string& name)
      : dir(fs::temp_directory_path() / ("dancecraft_routine_" + name)) {
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  ~Folder() { fs::remove_all(dir); }
  fs::path write(const std::string& file, const std::string& text) const {
    std::ofstream(dir / file) << text;
    return dir / file;
  }
};

std::string routine_json(const std::string& extra, double start = 20, double end = 35,
                         const std::string& audio = kTango) {
  return R"({"name": "steps", "audio": ")" + audio + R"(", "start_s": )" + std::to_string(start) +
         R"(, "end_s": )" + std::to_string(end) + (extra.empty() ? "" : ", " + extra) + "}";
}

motion::Library library() {
  motion::Library lib;
  lib.clips.push_back(
      test::clip("d/long", motion::ClipKind::kDance, "tango", test::flapping(1.0f, 30.0f)));
  lib.clips.push_back(
      test::clip("d/short", motion::ClipKind::kDance, "tango", test::flapping(1.0f, 5.0f)));
  return lib;
}

TEST(Routine, LoadsAndResolvesTheAudioUnderTheDataFolder) {
  Folder f("load");
  const fs::path p = f.write("a.json", routine_json(R"("clip": "d/long", "clip_start_s": 2.5)"));
  const Routine r = load_routine(p, kData);
  EXPECT_EQ(r.name, "steps");
  EXPECT_EQ(r.file, p);
  EXPECT_EQ(r.audio, (kData / kTango).lexically_normal());
  EXPECT_DOUBLE_EQ(r.start_s, 20);
  EXPECT_DOUBLE_EQ(r.end_s, 35);
  EXPECT_EQ(r.clip, "d/long");
  EXPECT_DOUBLE_EQ(r.clip_start_s, 2.5);
  // The name defaults to the file's stem; relative paths resolve beside the JSON first.
  fs::copy_file(kData / kTango, f.dir / "song.ogg");
  f.write("b.json", R"({"audio": "song.ogg", "start_s": 1, "end_s": 4, "clip": "d/long"})");
  const std::vector<Routine> all = load_routines(f.dir, kData);
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all[1].name, "b");
  EXPECT_EQ(all[1].audio, f.dir / "song.ogg");
  EXPECT_DOUBLE_EQ(all[1].clip_start_s, 0);
}

TEST(Routine, BadFilesGiveErrorsNamingThem) {
  Folder f("bad");
  auto error = [&](const std::string& text) {
    const fs::path p = f.write("bad.json", text);
    const std::string e = error_of([&] { load_routine(p, kData); });
    EXPECT_NE(e.find(p.string()), std::string::npos) << e;
    return e;
  };
  EXPECT_NE(error("{\"name\": ").find("not valid JSON"), std::string::npos);
  EXPECT_NE(error("[1, 2]").find("JSON object"), std::string::npos);
  EXPECT_NE(error(R"({"start_s": 1, "end_s": 5, "clip": "x"})").find("missing \"audio\""),
            std::string::npos);
  EXPECT_NE(error(routine_json(R"("clip": "x")", 1, 5, "audio-examples/nope.ogg"))
                .find("nope.ogg not found"),
            std::string::npos);
  EXPECT_NE(error(routine_json(R"("clip": "x")", 10, 5)).find("shorter than"), std::string::npos);
  EXPECT_NE(error(routine_json(R"("clip": "x")", 10, 11)).find("shorter than"), std::string::npos);
  EXPECT_NE(error(routine_json(R"("clip": "x")", -3, 5)).find("time >= 0"), std::string::npos);
  EXPECT_NE(error(R"({"audio": ")" + kTango + R"(", "start_s": "ten", "end_s": 5, "clip": "x"})")
                .find("not a number"),
            std::string::npos);
  EXPECT_NE(error(routine_json("")).find("exactly one of"), std::string::npos);
  EXPECT_NE(error(routine_json(R"("clip": "x", "motion": "y.bvh")")).find("exactly one of"),
            std::string::npos);
  EXPECT_NE(error(routine_json(R"("clip": "x", "tempo": 120)")).find("unknown field \"tempo\""),
            std::string::npos);
  EXPECT_NE(error(routine_json(R"("motion": "missing.bvh")")).find("missing.bvh not found"),
            std::string::npos);
  EXPECT_NE(error(routine_json(R"("clip": 7)")).find("\"clip\" is not a non-empty string"),
            std::string::npos);
  EXPECT_NE(error_of([&] { load_routine(f.dir / "absent.json", kData); }).find("absent.json"),
            std::string::npos);
  EXPECT_NE(
      error_of([&] { load_routines(f.dir / "no-such-folder", kData); }).find("no-such-folder"),
      std::string::npos);
}

TEST(Routine, BindsClipsAndTracksAndChecksRangesAgainstThem) {
  Folder f("bind");
  motion::Library lib = library();
  const fs::path a =
      f.write("a.json", routine_json(R"("clip": "d/long", "clip_start_s": 5)", 20, 35));
  const fs::path b = f.write("b.json", R"({"name": "later", "audio": ")" + kTango +
                                           R"(", "start_s": 60, "end_s": 64, "clip": "d/short"})");
  const RoutineSet set = bind_routines(load_routines(f.dir, kData), lib);
  // One song, fingerprinted once, for both.
  ASSERT_EQ(set.tracks.size(), 1u);
  EXPECT_NEAR(set.tracks[0].duration_s, 120.0, 1.0);
  ASSERT_EQ(set.routines.size(), 2u);
  EXPECT_EQ(set.routines[0].clip, 0);
  EXPECT_EQ(set.routines[1].clip, 1);
  EXPECT_EQ(set.routines[1].track, 0);
  EXPECT_DOUBLE_EQ(set.routines[0].clip_start_s, 5);

  auto bind_error = [&](const std::string& text) {
    Folder g("bind_bad");
    const fs::path p = g.write("x.json", text);
    motion::Library l = library();
    const std::string e = error_of([&] { bind_routines({load_routine(p, kData)}, l); });
    EXPECT_NE(e.find(p.string()), std::string::npos) << e;
    return e;
  };
  EXPECT_NE(bind_error(routine_json(R"("clip": "d/none")")).find("no clip named \"d/none\""),
            std::string::npos);
  EXPECT_NE(bind_error(routine_json(R"("clip": "d/long")", 110, 130)).find("past the end"),
            std::string::npos);
  EXPECT_NE(bind_error(routine_json(R"("clip": "d/short")", 20, 26)).find("the range needs"),
            std::string::npos);
  EXPECT_NE(bind_error(routine_json(R"("clip": "d/long", "clip_start_s": 28)", 20, 25))
                .find("the range needs"),
            std::string::npos);
  // Overlapping ranges on one song.
  f.write("c.json", R"({"name": "other", "audio": ")" + kTango +
                        R"(", "start_s": 30, "end_s": 40, "clip": "d/long"})");
  const std::string e = error_of([&] { bind_routines(load_routines(f.dir, kData), lib); });
  EXPECT_NE(e.find("c.json"), std::string::npos) << e;
  EXPECT_NE(e.find("overlaps routine \"steps\""), std::string::npos) << e;
  fs::remove(f.dir / "c.json");
  // Two routines of one name (the report and an imported clip's name go by it).
  f.write("c.json", R"({"name": "steps", "audio": ")" + kTango +
                        R"(", "start_s": 70, "end_s": 75, "clip": "d/long"})");
  const std::string e3 = error_of([&] { bind_routines(load_routines(f.dir, kData), lib); });
  EXPECT_NE(e3.find("c.json"), std::string::npos) << e3;
  EXPECT_NE(e3.find("already named \"steps\""), std::string::npos) << e3;
  fs::remove(f.dir / "c.json");
  // Audio that is no song: the decoder's error, under the routine's name.
  f.write("song.ogg", "this is not audio");
  const fs::path d =
      f.write("d.json", R"({"audio": "song.ogg", "start_s": 1, "end_s": 4, "clip": "d/long"})");
  const std::string e2 = error_of([&] { bind_routines({load_routine(d, kData)}, lib); });
  EXPECT_NE(e2.find(d.string()), std::string::npos) << e2;
  EXPECT_NE(e2.find("reference audio"), std::string::npos) << e2;
}

TEST(Routine, AMotionFileIsImportedIntoTheLibrary) {
  Folder f("motion");
  motion::Library lib = library();
  const fs::path bvh = kData / "motion/bandai-1/data/dataset-1_dance-short_normal_001.bvh.gz";
  const fs::path p =
      f.write("m.json", routine_json(R"("motion": ")" + bvh.string() + R"(")", 10, 12));
  const RoutineSet set = bind_routines({load_routine(p, kData)}, lib);
  ASSERT_EQ(lib.clips.size(), 3u);
  EXPECT_EQ(lib.clips[2].info.name, "routine/steps");
  EXPECT_EQ(lib.clips[2].motion.num_joints, motion::canonical::kJointCount);
  EXPECT_EQ(set.routines[0].clip, 2);
  // A file that is no BVH: the importer's error, under the routine's name.
  const fs::path junk = f.write("junk.bvh", "HIERARCHY\nnonsense");
  const fs::path q = f.write("n.json", routine_json(R"("motion": "junk.bvh")", 10, 12));
  const std::string e = error_of([&] { bind_routines({load_routine(q, kData)}, lib); });
  EXPECT_NE(e.find(q.string()), std::string::npos) << e;
  EXPECT_NE(e.find("junk.bvh"), std::string::npos) << e;
}

TEST(Routine, TheCommittedExampleLoads) {
  const std::vector<Routine> all = load_routines(DANCECRAFT_REPO_ROUTINES, kData);
  ASSERT_FALSE(all.empty());
  for (const Routine& r : all) {
    EXPECT_TRUE(fs::is_regular_file(r.audio)) << r.file;
    EXPECT_GE(r.end_s - r.start_s, kMinRoutineSeconds);
  }
}

}  // namespace
}  // namespace dancecraft::synth
