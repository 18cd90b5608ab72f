#include "static_files.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace dancecraft::server {
namespace {

namespace fs = std::filesystem;

struct Site {
  fs::path dir = fs::temp_directory_path() / "dancecraft_static_test";
  Site() {
    fs::remove_all(dir);
    fs::create_directories(dir / "web" / "js");
    fs::create_directories(dir / "avatars");
    write(dir / "web" / "index.html", "<html>hi</html>");
    write(dir / "web" / "js" / "app.js", "console.log(1)");
    write(dir / "web" / ".secret", "no");
    write(dir / "outside.txt", "outside");
    write(dir / "avatars" / "alice.vrm", "glTF-alice");
    write(dir / "avatars" / "bob.glb", "glTF-bob");
    write(dir / "avatars" / "notes.txt", "not an avatar");
    fs::create_symlink(dir / "outside.txt", dir / "web" / "link.txt");
  }
  ~Site() { fs::remove_all(dir); }
  static void write(const fs::path& p, const std::string& s) { std::ofstream(p) << s; }
};

TEST(StaticFiles, ServesTheClientWithItsType) {
  const Site s;
  const StaticFile index = read_static(s.dir / "web", "/");
  ASSERT_TRUE(index.found);
  EXPECT_EQ(index.body, "<html>hi</html>");
  EXPECT_EQ(index.content_type, "text/html; charset=utf-8");
  const StaticFile js = read_static(s.dir / "web", "/js/app.js");
  ASSERT_TRUE(js.found);
  EXPECT_EQ(js.content_type, "text/javascript; charset=utf-8");
  EXPECT_FALSE(read_static(s.dir / "web", "/missing.js").found);
}

TEST(StaticFiles, NeverLeavesItsFolder) {
  const Site s;
  for (const char* p :
       {"/../outside.txt", "/js/../../outside.txt", "/.secret", "/link.txt", "//etc/passwd",
        "/js\\..\\..\\outside.txt", "relative", "", "/js/", "/%2e%2e/outside.txt"})
    EXPECT_FALSE(read_static(s.dir / "web", p).found) << p;
  const std::string nul("/index.html\0.png", 16);
  EXPECT_FALSE(read_static(s.dir / "web", nul).found);
}

TEST(StaticFiles, OffersOnlyAvatarFiles) {
  const Site s;
  EXPECT_EQ(list_avatars(s.dir / "avatars"), (std::vector<std::string>{"alice.vrm", "bob.glb"}));
  const StaticFile a = read_avatar(s.dir / "avatars", "alice.vrm");
  ASSERT_TRUE(a.found);
  EXPECT_EQ(a.body, "glTF-alice");
  EXPECT_EQ(a.content_type, "model/gltf-binary");
  EXPECT_FALSE(read_avatar(s.dir / "avatars", "notes.txt").found);
  EXPECT_FALSE(read_avatar(s.dir / "avatars", "../outside.txt").found);
  EXPECT_TRUE(list_avatars(s.dir / "nowhere").empty());
}

TEST(StaticFiles, TheSharedAvatarsAreOffered) {
  const auto names = list_avatars(fs::path(DANCECRAFT_TEST_DATA) / "avatars");
  EXPECT_GE(names.size(), 10u);
  for (const std::string& n : names) EXPECT_TRUE(n.ends_with(".vrm") || n.ends_with(".glb")) << n;
}

}  // namespace
}  // namespace dancecraft::server
