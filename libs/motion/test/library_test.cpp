#include "dancecraft/motion/library.hpp"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <thread>
#include <vector>

#include "dancecraft/core/error.hpp"
#include "dancecraft/motion/canonical.hpp"

namespace dancecraft::motion {
namespace {

Library small_library() {
  Library lib;
  for (int c = 0; c < 3; ++c) {
    LibraryClip clip;
    clip.info.name = "test/clip" + std::to_string(c);
    clip.info.source = "test";
    clip.info.style = c == 0 ? "salsa" : "waltz";
    clip.info.kind = c == 2 ? ClipKind::kIdle : ClipKind::kDance;
    clip.info.music = c == 1 ? "audio/x.ogg" : "";
    clip.info.robot_derived = c == 1;
    clip.info.bone_direction_error_deg = 1.5f + c;
    clip.motion = Motion::with_size(10 + c, canonical::kJointCount, 30);
    for (int f = 0; f < clip.motion.num_frames; ++f) {
      clip.motion.rotation(f, 3) = Quat(Eigen::AngleAxisf(0.1f * f, Vec3::UnitY()));
      clip.motion.root_translation[f] = Vec3(0.01f * f, 0.9f, c);
    }
    lib.clips.push_back(clip);
  }
  return lib;
}

std::string error_of(const std::string& bytes) {
  try {
    parse_library(bytes, "lib.dclib");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

// Version 1 stores floats as they are; version 2's bounds are in library_format_test.cpp.
TEST(Library, RoundTripKeepsEverything) {
  const Library a = small_library();
  LibraryFormat v1;
  v1.version = 1;
  const Library b = parse_library(serialize_library(a, v1), "mem");
  ASSERT_EQ(b.clips.size(), a.clips.size());
  for (std::size_t c = 0; c < a.clips.size(); ++c) {
    EXPECT_EQ(b.clips[c].info.name, a.clips[c].info.name);
    EXPECT_EQ(b.clips[c].info.style, a.clips[c].info.style);
    EXPECT_EQ(b.clips[c].info.kind, a.clips[c].info.kind);
    EXPECT_EQ(b.clips[c].info.music, a.clips[c].info.music);
    EXPECT_EQ(b.clips[c].info.robot_derived, a.clips[c].info.robot_derived);
    EXPECT_FLOAT_EQ(b.clips[c].info.bone_direction_error_deg,
                    a.clips[c].info.bone_direction_error_deg);
    ASSERT_EQ(b.clips[c].motion.num_frames, a.clips[c].motion.num_frames);
    for (std::size_t i = 0; i < a.clips[c].motion.rotations.size(); ++i)
      EXPECT_EQ(b.clips[c].motion.rotations[i].coeffs(), a.clips[c].motion.rotations[i].coeffs());
    EXPECT_EQ(b.clips[c].motion.root_translation, a.clips[c].motion.root_translation);
  }
  EXPECT_NE(b.find("test/clip1"), nullptr);
  EXPECT_EQ(b.find("nope"), nullptr);
}

TEST(Library, CorruptionIsCaught) {
  const std::string good = serialize_library(small_library());
  std::string flipped = good;
  flipped[good.size() / 2] ^= 0x40;
  EXPECT_NE(error_of(flipped).find("checksum"), std::string::npos);
  EXPECT_NE(error_of(good.substr(0, good.size() - 100)).find("lib.dclib"), std::string::npos);
  EXPECT_NE(error_of("not a library at all, just text").find("not a DanceCraft library"),
            std::string::npos);
  std::string other_version = good;
  other_version[8] = 9;
  EXPECT_NE(error_of(other_version).find("version 9"), std::string::npos);
  EXPECT_NE(error_of("").find("lib.dclib"), std::string::npos);
  // Found by the fuzzer: a clip of zero frames.
  Library empty_clip = small_library();
  empty_clip.clips[1].motion = Motion::with_size(0, canonical::kJointCount, 30);
  EXPECT_NE(error_of(serialize_library(empty_clip)).find("has no frames"), std::string::npos);
}

TEST(Library, SaveIsAtomicAndLoadNamesTheFile) {
  const auto path = std::filesystem::temp_directory_path() / "dancecraft_lib_test.dclib";
  save_library(small_library(), path);
  EXPECT_EQ(load_library(path).clips.size(), 3u);
  try {
    load_library(path.string() + ".missing");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(".missing"), std::string::npos);
  }
}

namespace fs = std::filesystem;

// A folder of its own per test and process (ctest runs tests in parallel).
fs::path fresh_folder(const std::string& name) {
  const fs::path dir =
      fs::temp_directory_path() / ("dancecraft_lib_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string bytes_of(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::vector<std::string> names_in(const fs::path& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) out.push_back(e.path().filename().string());
  std::sort(out.begin(), out.end());
  return out;
}

LibraryClip named_clip(const std::string& name) {
  LibraryClip c = small_library().clips[0];
  c.info.name = name;
  return c;
}

// The replaced file keeps its mode, a temporary file never stays behind, and a save into a
// folder that does not exist fails naming the file.
TEST(LibrarySave, ReplacesTheFileLeavingNoTemporaryAndKeepsItsMode) {
  const fs::path dir = fresh_folder("save");
  const fs::path path = dir / "lib.dclib";
  save_library(small_library(), path);
  const mode_t umask_now = ::umask(022);
  ::umask(umask_now);
  EXPECT_EQ(fs::status(path).permissions() & fs::perms::all,
            static_cast<fs::perms>(0666 & ~umask_now));  // as any new file, not mkstemp's 0600
  fs::permissions(path, fs::perms::owner_read | fs::perms::owner_write);
  Library more = small_library();
  more.clips.push_back(named_clip("test/more"));
  save_library(more, path);
  EXPECT_EQ(load_library(path).clips.size(), 4u);
  EXPECT_EQ(fs::status(path).permissions() & fs::perms::all,
            fs::perms::owner_read | fs::perms::owner_write);
  EXPECT_EQ(names_in(dir), std::vector<std::string>{"lib.dclib"});
  try {
    save_library(more, dir / "missing" / "lib.dclib");
    ADD_FAILURE() << "saved into a folder that does not exist";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("missing/lib.dclib"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

// A save killed half-way (the file-size limit stops it with SIGXFSZ, as a crash or power cut
// would) leaves the old library byte for byte: the partial bytes are in a temporary file of
// their own, which does not replace it. With the signal ignored the write fails instead, the
// error names the file and the temporary is removed.
TEST(LibrarySave, ASaveCutShortLeavesTheOldLibraryWhole) {
  const fs::path dir = fresh_folder("crash");
  const fs::path path = dir / "lib.dclib";
  save_library(small_library(), path);
  const std::string before = bytes_of(path);
  Library bigger = small_library();
  for (int i = 0; i < 20; ++i) bigger.clips.push_back(named_clip("test/extra" + std::to_string(i)));
  // Version 1, whose size does not depend on how well the clips compress.
  LibraryFormat v1;
  v1.version = 1;
  ASSERT_GT(serialize_library(bigger, v1).size(), 8192u);

  const auto save_limited = [&](bool ignore_signal) {
    const pid_t child = ::fork();
    if (child == 0) {
      if (ignore_signal) std::signal(SIGXFSZ, SIG_IGN);
      const rlimit no_core{0, 0}, limit{4096, 4096};
      ::setrlimit(RLIMIT_CORE, &no_core);  // SIGXFSZ would dump core
      ::setrlimit(RLIMIT_FSIZE, &limit);
      int rc = 0;
      try {
        save_library(bigger, path, v1);
      } catch (const Error& e) {
        rc = std::string(e.what()).find("lib.dclib") != std::string::npos ? 3 : 4;
      }
      ::_exit(rc);
    }
    int status = 0;
    ::waitpid(child, &status, 0);
    return status;
  };
  const int killed = save_limited(false);
  ASSERT_TRUE(WIFSIGNALED(killed)) << killed;
  EXPECT_EQ(WTERMSIG(killed), SIGXFSZ);
  EXPECT_EQ(bytes_of(path), before);
  EXPECT_EQ(load_library(path).clips.size(), 3u);
  const std::vector<std::string> left = names_in(dir);
  ASSERT_EQ(left.size(), 2u);  // the library and the killed save's temporary file
  EXPECT_EQ(left[0], "lib.dclib");
  EXPECT_EQ(left[1].rfind("lib.dclib.tmp.", 0), 0u) << left[1];
  fs::remove(dir / left[1]);

  const int failed = save_limited(true);
  ASSERT_TRUE(WIFEXITED(failed)) << failed;
  EXPECT_EQ(WEXITSTATUS(failed), 3);  // an Error naming the file
  EXPECT_EQ(bytes_of(path), before);
  EXPECT_EQ(names_in(dir), (std::vector<std::string>{"lib.dclib"}));
  fs::remove_all(dir);
}

// Several read-modify-writes at once, each slow enough (20 ms between its read and its
// save) that without the lock they would read the same old library and all but one clip
// would be lost: every clip lands. Threads lock through descriptors of their own, as
// processes do.
TEST(LibraryUpdate, ConcurrentAddsFromThreadsAllLand) {
  const fs::path dir = fresh_folder("threads");
  const fs::path path = dir / "lib.dclib";
  save_library(small_library(), path);
  constexpr int kAdders = 6;
  std::vector<std::thread> adders;
  for (int i = 0; i < kAdders; ++i)
    adders.emplace_back([&, i] {
      update_library(path, [&](Library& l) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
        l.clips.push_back(named_clip("user/thread" + std::to_string(i)));
      });
    });
  for (auto& t : adders) t.join();
  const Library after = load_library(path);
  EXPECT_EQ(after.clips.size(), 3u + kAdders);
  for (int i = 0; i < kAdders; ++i)
    EXPECT_NE(after.find("user/thread" + std::to_string(i)), nullptr) << i;
  EXPECT_EQ(names_in(dir), (std::vector<std::string>{"lib.dclib", "lib.dclib.lock"}));
  fs::remove_all(dir);
}

TEST(LibraryUpdate, ConcurrentAddsFromProcessesAllLandAndAThrowingChangeSavesNothing) {
  const fs::path dir = fresh_folder("procs");
  const fs::path path = dir / "lib.dclib";
  save_library(small_library(), path);
  std::vector<pid_t> children;
  for (int i = 0; i < 3; ++i) {
    const pid_t child = ::fork();
    if (child == 0) {
      int rc = 0;
      try {
        update_library(path, [&](Library& l) {
          std::this_thread::sleep_for(std::chrono::milliseconds(30));
          l.clips.push_back(named_clip("user/process" + std::to_string(i)));
        });
      } catch (const Error&) {
        rc = 1;
      }
      ::_exit(rc);
    }
    children.push_back(child);
  }
  for (const pid_t c : children) {
    int status = 0;
    ::waitpid(c, &status, 0);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
  }
  const Library after = load_library(path);
  EXPECT_EQ(after.clips.size(), 6u);
  for (int i = 0; i < 3; ++i)
    EXPECT_NE(after.find("user/process" + std::to_string(i)), nullptr) << i;

  const std::string before = bytes_of(path);
  EXPECT_THROW(update_library(path,
                              [](Library& l) {
                                l.clips.clear();
                                fail("lib.dclib", "changed my mind");
                              }),
               Error);
  EXPECT_EQ(bytes_of(path), before);
  // The lock was released when the change threw: the next update goes through.
  const Library again = update_library(path, [](Library& l) { l.clips.pop_back(); });
  EXPECT_EQ(again.clips.size(), 5u);
  EXPECT_EQ(load_library(path).clips.size(), 5u);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace dancecraft::motion
