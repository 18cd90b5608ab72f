// The dancecraft CLI end to end on the shared data: build, info --json, add, and bad input.
#include <gtest/gtest.h>

#include <unistd.h>
#include <array>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

namespace {

namespace fs = std::filesystem;
const fs::path kData = DANCECRAFT_TEST_DATA;
const fs::path kCli = DANCECRAFT_CLI;
// ctest runs each test in its own process, in parallel: each process gets its own folder.
const fs::path kTmp =
    fs::temp_directory_path() / ("dancecraft_cli_test_" + std::to_string(getpid()));

struct RunResult {
  int code;
  std::string out;
};

// stderr is merged into the output unless `keep_stderr` is false (then it is discarded).
RunResult run(const std::string& args, bool keep_stderr = true) {
  const std::string cmd = kCli.string() + " " + args + (keep_stderr ? " 2>&1" : " 2>/dev/null");
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  std::array<char, 4096> buf;
  while (std::size_t n = fread(buf.data(), 1, buf.size(), p)) out.append(buf.data(), n);
  const int status = pclose(p);
  return {WEXITSTATUS(status), out};
}

class Cli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    fs::create_directories(kTmp);
    build_ = run("library build --data " + kData.string() + " --out " +
                 (kTmp / "lib.dclib").string() + " --json");
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    fs::remove_all(kTmp, ec);
  }
  static RunResult build_;
};
RunResult Cli::build_;

TEST_F(Cli, BuildImportsEveryClipAndReportsFigures) {
  ASSERT_EQ(build_.code, 0) << build_.out.substr(0, 2000);
  // Progress goes to stderr, merged here: the JSON starts at the first '{' on its own line.
  const auto j = nlohmann::json::parse(build_.out.substr(build_.out.find("\n{") + 1));
  EXPECT_TRUE(j["rejected"].empty()) << j["rejected"].dump();
  EXPECT_GE(j["totals"]["clips"].get<int>(), 1367);
  const auto& sources = j["sources"];
  for (const char* s : {"cmu-salsa", "cmu-05-cc3", "bandai-1", "bandai-2", "mesh2motion",
                        "g1-moves", "dance-with-melody"}) {
    ASSERT_TRUE(sources.contains(s)) << s;
    EXPECT_LT(sources[s]["bone_direction_error_deg"].get<double>(), 8.0) << s;
    // Foot locking must leave the feet sliding less than the plain retarget does.
    EXPECT_LT(sources[s]["skate_cm"].get<double>(), sources[s]["skate_unlocked_cm"].get<double>())
        << s;
  }
  EXPECT_NEAR(sources["cmu-salsa"]["minutes"].get<double>(), 15.3, 0.2);
  EXPECT_NEAR(sources["g1-moves"]["minutes"].get<double>(), 16.5, 0.2);
  EXPECT_NEAR(sources["dance-with-melody"]["minutes"].get<double>(), 51.0, 0.3);
  // The position fit of the tracked ballroom points, with per-clip bone lengths.
  EXPECT_LT(sources["dance-with-melody"]["fit_error_cm"].get<double>(), 5.0);
  EXPECT_GT(j["totals"]["minutes_by_kind"]["idle"].get<double>(), 1.0);
  EXPECT_GT(j["totals"]["dance_minutes_by_style"]["salsa"].get<double>(), 15.0);
}

TEST_F(Cli, InfoJsonListsClipsWithMetadata) {
  ASSERT_EQ(build_.code, 0);
  const RunResult r = run("library info " + (kTmp / "lib.dclib").string() + " --json");
  ASSERT_EQ(r.code, 0) << r.out.substr(0, 500);
  const auto j = nlohmann::json::parse(r.out);
  bool found = false;
  for (const auto& c : j["clips"]) {
    if (c["name"] != "cmu-salsa/60_01") continue;
    found = true;
    EXPECT_EQ(c["partner"], "cmu-salsa/61_01");
    EXPECT_EQ(c["kind"], "dance");
    EXPECT_EQ(c["fps"], 30.0);
    EXPECT_EQ(c["frames"], 1121);  // 2242 frames at 60 fps
  }
  for (const auto& c : j["clips"]) {
    if (c["source"] == "g1-moves") {
      EXPECT_TRUE(c["robot_derived"].get<bool>()) << c["name"];
    }
    if (c["source"] == "bandai-2") {
      EXPECT_EQ(c["kind"], "transition-corpus") << c["name"];
    }
    if (c["name"] == "mesh2motion/dance-charleston") {
      EXPECT_EQ(c["kind"], "dance");
    }
    if (c["name"] == "mesh2motion/idle-loop") {
      EXPECT_EQ(c["kind"], "idle");
    }
  }
  EXPECT_TRUE(found);
}

TEST_F(Cli, AddAppendsWithoutRebuilding) {
  ASSERT_EQ(build_.code, 0);
  const fs::path lib = kTmp / "lib_add.dclib";
  fs::copy_file(kTmp / "lib.dclib", lib, fs::copy_options::overwrite_existing);
  const std::string bvh = (kData / "motion/cmu-05-cc3/005_03.bvh.gz").string();
  RunResult r = run("library add " + bvh + " --library " + lib.string() +
                    " --style ballet --name user/arabesque");
  ASSERT_EQ(r.code, 0) << r.out;
  const int before = nlohmann::json::parse(
      run("library info " + (kTmp / "lib.dclib").string() + " --json").out)["totals"]["clips"];
  const auto j = nlohmann::json::parse(run("library info " + lib.string() + " --json").out);
  EXPECT_EQ(j["totals"]["clips"].get<int>(), before + 1);
  // The same name twice is refused, and the library is left as it was.
  r = run("library add " + bvh + " --library " + lib.string() +
          " --style ballet --name user/arabesque");
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("already has a clip named user/arabesque"), std::string::npos) << r.out;
  EXPECT_EQ(
      nlohmann::json::parse(run("library info " + lib.string() + " --json").out)["totals"]["clips"],
      before + 1);
  // A GLB routine: every animation in it comes in, named after the file and the animation.
  const std::string glb = (kData / "motion/mesh2motion/human-addon-animations.glb").string();
  r = run("library add " + glb + " -l " + lib.string() + " --style mixed");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("added user/human-addon-animations/dance-body-roll"), std::string::npos)
      << r.out;
  // Two adds at once: each holds the library's lock across its read, check and save, so
  // neither overwrites the other's clip.
  const std::string add = kCli.string() + " library add " + bvh + " -l " + lib.string() +
                          " --style ballet --name user/together";
  ASSERT_EQ(std::system((add + "1 >/dev/null 2>&1 & " + add + "2 >/dev/null 2>&1; wait").c_str()),
            0);
  const auto both = nlohmann::json::parse(run("library info " + lib.string() + " --json").out);
  std::set<std::string> names;
  for (const auto& c : both["clips"]) names.insert(c["name"].get<std::string>());
  EXPECT_EQ(names.count("user/together1"), 1u);
  EXPECT_EQ(names.count("user/together2"), 1u);
  EXPECT_EQ(names.count("user/arabesque"), 1u);
}

TEST_F(Cli, BenchInbetweenScoresTheBaselinesOnTheFixedSplit) {
  ASSERT_EQ(build_.code, 0);
  const RunResult r = run("bench inbetween --library " + (kTmp / "lib.dclib").string() +
                              " --model none --ablation none --json --threads 2",
                          false);
  ASSERT_EQ(r.code, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j.size(), 2u);
  const auto& lafan = j[0];
  EXPECT_EQ(lafan["setting"], "lafan1-bandai2");
  // The split of the shared Bandai-2 subset: 991 clips, a quarter of the takes tested.
  EXPECT_EQ(lafan["train_clips"].get<int>() + lafan["test_clips"].get<int>(), 991);
  EXPECT_GT(lafan["test_windows"].get<int>(), 300);
  EXPECT_EQ(lafan["rows"].size(), 8u);  // 2 methods x 4 gaps
  for (const auto& row : lafan["rows"]) {
    if (row["method"] == "interpolation") {
      EXPECT_DOUBLE_EQ(row["l2p_ratio"].get<double>(), 1.0);
    } else {
      EXPECT_GT(row["l2p_ratio"].get<double>(), 1.5) << row.dump();  // zero-velocity
    }
  }
  const auto& dance = j[1];
  EXPECT_EQ(dance["past"], 65);
  EXPECT_EQ(dance["future"], 65);
  ASSERT_EQ(dance["rows"].size(), 2u);
  EXPECT_EQ(dance["rows"][0]["n"], 30);
  // Unknown settings and weights that do not load are errors naming them.
  RunResult bad = run("bench inbetween --library " + (kTmp / "lib.dclib").string() +
                      " --setting nope --model none --ablation none");
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.out.find("nope"), std::string::npos) << bad.out;
  bad = run("bench inbetween --library " + (kTmp / "lib.dclib").string() +
            " --model /nonexistent/w.safetensors --ablation none");
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.out.find("/nonexistent/w.safetensors"), std::string::npos) << bad.out;
}

TEST_F(Cli, DanceWritesABvhThatReimportsAndAReportOfItsTimeline) {
  ASSERT_EQ(build_.code, 0);
  const std::string song = (kData / "audio-examples/latin_samba_brid_M4-01-SA.flac").string();
  const fs::path bvh = kTmp / "dance.bvh", report = kTmp / "dance.json";
  const RunResult r = run("dance " + song + " -o " + bvh.string() + " --report " + report.string() +
                          " --seed 3 --library " + (kTmp / "lib.dclib").string());
  ASSERT_EQ(r.code, 0) << r.out;
  std::ifstream in(report);
  const auto j = nlohmann::json::parse(in);
  // 5.7 s of samba at 30 fps; the music starts at once, so the dancer leaves idle.
  EXPECT_EQ(j["frames"].get<int>(), 171);
  ASSERT_FALSE(j["transitions"].empty());
  EXPECT_EQ(j["transitions"][0]["reason"], "music started");
  EXPECT_LT(j["transitions"][0]["time_s"].get<double>(), 1.0);
  bool danced = false;
  for (const auto& t : j["timeline"]) danced |= t["activity"] == "dance";
  EXPECT_TRUE(danced);
  // The BVH is the canonical skeleton's, one frame per output frame.
  const fs::path copy = kTmp / "lib_dance.dclib";
  fs::copy_file(kTmp / "lib.dclib", copy, fs::copy_options::overwrite_existing);
  const RunResult add = run("library add " + bvh.string() + " --library " + copy.string() +
                            " --style test --name user/danced");
  EXPECT_EQ(add.code, 0) << add.out;
  // The same seed dances the same dance.
  const fs::path again = kTmp / "again.bvh";
  ASSERT_EQ(run("dance " + song + " -o " + again.string() + " --seed 3 --library " +
                (kTmp / "lib.dclib").string())
                .code,
            0);
  std::ifstream a(bvh), b(again);
  const std::string sa((std::istreambuf_iterator<char>(a)), std::istreambuf_iterator<char>());
  const std::string sb((std::istreambuf_iterator<char>(b)), std::istreambuf_iterator<char>());
  EXPECT_TRUE(sa == sb) << "two runs with --seed 3 differ";
}

// The GLB of the first 4 bytes-length-prefixed JSON chunk.
nlohmann::json glb_json(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  const std::string s((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (s.size() < 20 || s.compare(0, 4, "glTF") != 0) return {};
  std::uint32_t length = 0;
  std::memcpy(&length, s.data() + 12, 4);
  return nlohmann::json::parse(s.substr(20, length));
}

// The same dance as BVH and as GLB on a VRM avatar and on the mannequin, in one run each.
TEST_F(Cli, DanceWritesAGlbOnTheAvatarOrAMannequin) {
  ASSERT_EQ(build_.code, 0);
  const std::string song = (kData / "audio-examples/latin_samba_brid_M4-01-SA.flac").string();
  const fs::path avatar = kData / "avatars/godette.vrm";
  const fs::path glb = kTmp / "godette_dance.glb", bvh = kTmp / "godette_dance.bvh";
  RunResult r = run("dance " + song + " -o " + bvh.string() + " -o " + glb.string() + " --avatar " +
                    avatar.string() + " --seed 3 --library " + (kTmp / "lib.dclib").string());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_TRUE(fs::exists(bvh));
  const nlohmann::json j = glb_json(glb);
  ASSERT_TRUE(j.is_object()) << "not a GLB";
  EXPECT_TRUE(j["extensions"].contains("VRM")) << "the avatar's VRM data is kept";
  ASSERT_GE(j["animations"].size(), 1u);
  EXPECT_EQ(j["animations"][0]["name"], "dancecraft");
  const int input = j["animations"][0]["samplers"][0]["input"].get<int>();
  EXPECT_EQ(j["accessors"][input]["count"].get<int>(), 171);  // every frame of the 5.7 s song
  EXPECT_NEAR(j["accessors"][input]["max"][0].get<double>(), 170 / 30.0, 1e-4);
  EXPECT_GE(j["animations"][0]["channels"].size(), 20u);
  // No avatar: the mannequin.
  const fs::path plain = kTmp / "mannequin_dance.glb";
  r = run("dance " + song + " -o " + plain.string() + " --seed 3 --library " +
          (kTmp / "lib.dclib").string());
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(glb_json(plain)["asset"]["generator"], "dancecraft mannequin");
  // An avatar it cannot use, or an output it cannot write, stops before the song is danced.
  r = run("dance " + song + " -o " + (kTmp / "x.glb").string() +
          " --avatar /nonexistent/me.vrm --library " + (kTmp / "lib.dclib").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("/nonexistent/me.vrm"), std::string::npos) << r.out;
  r = run("dance " + song + " -o " + (kTmp / "x.bvh").string() + " --avatar " + avatar.string() +
          " --library " + (kTmp / "lib.dclib").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("needs a .glb output"), std::string::npos) << r.out;
  r = run("dance " + song + " -o " + (kTmp / "x.fbx").string() + " --library " +
          (kTmp / "lib.dclib").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("x.fbx: an output must end in .bvh, .glb or .vrm"), std::string::npos)
      << r.out;
  // -o takes one file each time, so the song may come after it.
  r = run("dance -o " + (kTmp / "after.bvh").string() + " " + song + " --library " +
          (kTmp / "lib.dclib").string());
  EXPECT_EQ(r.code, 0) << r.out;
  // CesiumMan's bone names match no rule: it dances by its skeleton's shape.
  r = run("dance " + song + " -o " + (kTmp / "y.glb").string() + " --avatar " +
          (kData / "avatars/khronos-cesiumman.glb").string() + " --library " +
          (kTmp / "lib.dclib").string());
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(glb_json(kTmp / "y.glb")["animations"][0]["name"], "dancecraft");
  // A GLB with no skin has no rig to dance.
  const fs::path cube = kTmp / "cube.glb";
  {
    std::string text =
        R"({"asset":{"version":"2.0"},"nodes":[{"name":"Cube"}],"scenes":[{"nodes":[0]}]})";
    text.resize((text.size() + 3) / 4 * 4, ' ');
    const std::uint32_t header[5] = {0x46546C67u, 2, static_cast<std::uint32_t>(20 + text.size()),
                                     static_cast<std::uint32_t>(text.size()), 0x4E4F534Au};
    std::ofstream(cube, std::ios::binary).write(reinterpret_cast<const char*>(header), 20) << text;
  }
  r = run("dance " + song + " -o " + (kTmp / "z.glb").string() + " --avatar " + cube.string() +
          " --library " + (kTmp / "lib.dclib").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("cube.glb: no skin"), std::string::npos) << r.out;
}

// The committed routine on its song: entered at its range's start, left at its end.
TEST_F(Cli, DanceWithRoutinesPlaysTheTangoRoutineInItsRange) {
  ASSERT_EQ(build_.code, 0);
  const std::string song =
      (kData / "audio-examples/latin_tango_macleod_tango_de_manzana_first120s.ogg").string();
  const fs::path report = kTmp / "tango.json";
  const RunResult r = run("dance " + song + " -o " + (kTmp / "tango.bvh").string() + " --report " +
                          report.string() + " --routines " + DANCECRAFT_REPO_ROUTINES + " --data " +
                          kData.string() + " --library " + (kTmp / "lib.dclib").string());
  ASSERT_EQ(r.code, 0) << r.out;
  std::ifstream in(report);
  const auto j = nlohmann::json::parse(in);
  ASSERT_EQ(j["routines"].size(), 1u);
  const auto& routine = j["routines"][0];
  EXPECT_TRUE(routine["played"].get<bool>());
  EXPECT_NEAR(routine["entry_delay_s"].get<double>(), 0.0, 0.1);
  EXPECT_NEAR(routine["exit_delay_s"].get<double>(), 0.0, 0.1);
  EXPECT_LT(routine["sync_error_max_s"].get<double>(), 0.1);
  bool marked = false;
  for (const auto& t : j["timeline"]) marked |= t["activity"] == "routine:tango-de-manzana";
  EXPECT_TRUE(marked);
  // Bad routines stop the dance with the file's name.
  RunResult bad =
      run("dance " + song + " -o " + (kTmp / "x.bvh").string() +
          " --routines /nonexistent/routines --library " + (kTmp / "lib.dclib").string());
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.out.find("/nonexistent/routines"), std::string::npos) << bad.out;
  fs::create_directories(kTmp / "routines");
  std::ofstream(kTmp / "routines" / "typo.json")
      << R"({"audio": ")" << song << R"(", "start_s": 10, "end_s": 20, "clip": "no/such-clip"})";
  bad = run("dance " + song + " -o " + (kTmp / "x.bvh").string() + " --routines " +
            (kTmp / "routines").string() + " --library " + (kTmp / "lib.dclib").string());
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.out.find("typo.json"), std::string::npos) << bad.out;
  EXPECT_NE(bad.out.find("no/such-clip"), std::string::npos) << bad.out;
}

TEST_F(Cli, BadInputGetsAClearError) {
  const fs::path bad = kTmp / "broken.bvh";
  std::ofstream(bad)
      << "HIERARCHY\nROOT hip\n{\n OFFSET 0 0 0\n CHANNELS 2 Xrotation Yrotation\n}\n";
  RunResult r = run("library add " + bad.string() + " --library " + (kTmp / "lib.dclib").string() +
                    " --style x");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("broken.bvh:5:"), std::string::npos) << r.out;
  const fs::path junk = kTmp / "junk.dclib";
  std::ofstream(junk) << "garbage";
  r = run("library info " + junk.string());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("junk.dclib: not a DanceCraft library"), std::string::npos) << r.out;
  r = run("library build --data /nonexistent --out " + (kTmp / "x.dclib").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("/nonexistent"), std::string::npos) << r.out;
}

}  // namespace

namespace {

// Runs the CLI with stdout only (stderr, with progress lines, discarded).
RunResult run_stdout(const std::string& args) { return run(args, false); }

TEST(AnalyzeCli, PrintsTheTimelineAsJsonAndCsvAndDrawsIt) {
  const fs::path song =
      kData / "audio-examples" / "latin_samba_brid_M4-01-SA.flac";  // 80 BPM, 5.7 s
  if (!fs::exists(song)) GTEST_SKIP() << song;
  fs::create_directories(kTmp);
  const fs::path png = kTmp / "samba.png";
  const RunResult r = run_stdout("analyze " + song.string() + " --json --plot " + png.string());
  ASSERT_EQ(r.code, 0) << r.out.substr(0, 500);
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["sample_rate"].get<int>(), 44100);
  const auto& hops = j["hops"];
  ASSERT_EQ(hops.size(), static_cast<std::size_t>(5.7 / 0.3));
  EXPECT_NEAR(hops.back()["tempo_bpm"].get<double>(), 80, 3.2);
  EXPECT_NE(hops.back()["type"].get<std::string>(), "none");
  for (const auto& h : hops) {
    const double p = h["type_probability"]["none"].get<double>() +
                     h["type_probability"]["slow"].get<double>() +
                     h["type_probability"]["fast"].get<double>();
    EXPECT_NEAR(p, 1.0, 1e-3);
  }
  EXPECT_GT(fs::file_size(png), 10000u);
  const RunResult csv = run_stdout("analyze " + song.string() + " --csv");
  ASSERT_EQ(csv.code, 0);
  EXPECT_EQ(std::count(csv.out.begin(), csv.out.end(), '\n'), static_cast<long>(hops.size()) + 1);
  EXPECT_EQ(csv.out.rfind("time_s,energy,loudness_lufs,tempo_bpm", 0), 0u);
  fs::remove_all(kTmp);
}

TEST(AnalyzeCli, RefusesBadInputNamingIt) {
  fs::create_directories(kTmp);
  const fs::path text = kTmp / "not_audio.wav";
  std::ofstream(text) << "this is not a sound file";
  RunResult r = run("analyze " + text.string());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("not_audio.wav"), std::string::npos) << r.out;
  r = run("analyze " + (kTmp / "missing.ogg").string());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("missing.ogg"), std::string::npos) << r.out;
  r = run("analyze " + text.string() + " --json --csv");
  EXPECT_NE(r.code, 0);
  fs::remove_all(kTmp);
}

}  // namespace

namespace {

// A corpus manifest of shared recordings, written in the test: two music items of known pace,
// speech and noise for "none", and a held-out item whose file does not exist (the command must
// never read the held-out split).
fs::path write_small_corpus(const fs::path& dir) {
  fs::create_directories(dir);
  const fs::path a = kData / "audio-examples", sp = kData / "speech", no = kData / "noise";
  nlohmann::json items = nlohmann::json::array();
  const auto music = [&](const std::string& name, double bpm, const char* type, double len) {
    items.push_back({{"id", "shared/" + name},
                     {"kind", "music"},
                     {"split", "train"},
                     {"family", name},
                     {"path", (a / name).string()},
                     {"tempo_map", {{0.0, bpm}}},
                     {"onset_s", 0.0},
                     {"offset_s", len},
                     {"duration_s", len},
                     {"music_type", type}});
  };
  music("latin_samba_brid_M4-01-SA.flac", 80, "slow", 5.7);
  music("latin_tango_macleod_tango_de_manzana_first120s.ogg", 127, "fast", 120.01);
  items.push_back({{"id", "speech"},
                   {"kind", "speech"},
                   {"split", "train"},
                   {"family", "speech"},
                   {"path", (sp / "en_librispeech_198-209-0000.ogg").string()},
                   {"music_type", "none"}});
  items.push_back({{"id", "noise"},
                   {"kind", "noise"},
                   {"split", "train"},
                   {"family", "noise"},
                   {"path", (no / "applause_osu.mp3").string()},
                   {"music_type", "none"}});
  items.push_back({{"id", "held"},
                   {"kind", "music"},
                   {"split", "heldout"},
                   {"family", "held"},
                   {"path", (dir / "held_out_never_read.wav").string()},
                   {"music_type", "fast"}});
  std::ofstream(dir / "manifest.json") << nlohmann::json{{"items", items}}.dump();
  return dir;
}

TEST(TrainMusicTypeCli, TrainsAHeadOnTheTrainingSplitAndCrossValidatesByFamily) {
  if (!fs::exists(kData / "audio-examples") || !fs::exists(kData / "speech") ||
      !fs::exists(kData / "noise"))
    GTEST_SKIP();
  const fs::path corpus = write_small_corpus(kTmp / "corpus");
  const fs::path head = kTmp / "head.json";
  const RunResult r =
      run("train-music-type --corpus " + corpus.string() + " -o " + head.string() + " --cv");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(r.out.find("held_out_never_read"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("[4/4]"), std::string::npos) << r.out;
  // Every class is present: slow from the samba, fast from the tango, none from the rest.
  unsigned none = 0, slow = 0, fast = 0;
  ASSERT_EQ(std::sscanf(r.out.substr(r.out.find("examples: ")).c_str(),
                        "examples: none %u, slow %u, fast %u", &none, &slow, &fast),
            3)
      << r.out;
  EXPECT_GT(none, 10u);
  EXPECT_GT(slow, 5u);
  EXPECT_GT(fast, 300u);
  // Cross-validation scores at most the 4 training clips, each by a head that never saw it.
  const auto cv = r.out.find("family 4-fold cross-validation on the training split (");
  ASSERT_NE(cv, std::string::npos) << r.out;
  unsigned clips = 99;
  std::sscanf(r.out.c_str() + cv, "family 4-fold cross-validation on the training split (%u clips)",
              &clips);
  EXPECT_LE(clips, 4u);
  for (const char* row :
       {"head (the paper's)", "hybrid (head presence, tempo pace)", "true presence, tempo pace"})
    EXPECT_NE(r.out.find(row, cv), std::string::npos) << row;
  // The head written is complete: 3 classes over 1024 embedding values and 8 features.
  const auto j = nlohmann::json::parse(std::ifstream(head));
  EXPECT_EQ(j["mean"].size(), 1032u);
  EXPECT_EQ(j["weight"].size(), 3u * 1032u);
  EXPECT_NE(j["trained_on"].get<std::string>().find("4 training items"), std::string::npos);
  // A missing corpus is an error naming its manifest.
  const RunResult bad =
      run("train-music-type --corpus " + (kTmp / "nowhere").string() + " -o " + head.string());
  EXPECT_EQ(bad.code, 1);
  EXPECT_NE(bad.out.find("nowhere"), std::string::npos) << bad.out;
  fs::remove_all(kTmp);
}

}  // namespace

namespace {

TEST(LabelCli, LabelsEveryDanceWithMelodySequenceThatHasAnOnsetEnvelope) {
  if (!fs::exists(kData / "dance-with-melody")) GTEST_SKIP();
  const RunResult r = run("label-dwm-tempo --json --data " + kData.string(), false);
  ASSERT_EQ(r.code, 0) << r.out.substr(0, 500);
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j.size(), 43u);  // 48 sequences with motion, 5 of them without a readable mp3
  int waltzes = 0;
  for (const auto& s : j) {
    const double bpm = s["tempo_bpm"].get<double>();
    EXPECT_GT(bpm, 60) << s.dump();
    EXPECT_LT(bpm, 140) << s.dump();
    // The shared SOURCE.md's check: waltz foot motion repeats at 83-94 BPM.
    if (s["style"] == "waltz") {
      ++waltzes;
      EXPECT_GE(bpm, 80) << s.dump();
      EXPECT_LE(bpm, 97) << s.dump();
    }
  }
  EXPECT_EQ(waltzes, 30);
}

}  // namespace
