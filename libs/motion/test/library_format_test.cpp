// Library file version 2 (quantised, predicted, zstd): what it keeps and what it refuses.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <unistd.h>
#include <zlib.h>
#include <zstd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <string>

#include "dancecraft/core/error.hpp"
#include "dancecraft/motion/canonical.hpp"
#include "dancecraft/motion/forward_kinematics.hpp"
#include "dancecraft/motion/library.hpp"
#include "dancecraft/motion/library_build.hpp"

namespace dancecraft::motion {
namespace {

namespace fs = std::filesystem;

// A clip that moves every joint and the root, with quaternion signs of both kinds.
Library moving_library(int frames = 120) {
  Library lib;
  LibraryClip clip;
  clip.info.name = "test/moving";
  clip.info.source = "test";
  clip.info.style = "salsa";
  clip.motion = Motion::with_size(frames, canonical::kJointCount, 30);
  for (int f = 0; f < frames; ++f) {
    for (int j = 0; j < canonical::kJointCount; ++j) {
      const float t = 0.05f * static_cast<float>(f) + 0.3f * static_cast<float>(j);
      Quat q = Quat(Eigen::AngleAxisf(1.2f * std::sin(t), Vec3::UnitX())) *
               Quat(Eigen::AngleAxisf(2.5f * std::cos(0.7f * t), Vec3::UnitY())) *
               Quat(Eigen::AngleAxisf(0.4f * t, Vec3::UnitZ()));
      if ((f + j) % 3 == 0) q.coeffs() = -q.coeffs();
      clip.motion.rotation(f, j) = q;
    }
    clip.motion.root_translation[static_cast<std::size_t>(f)] =
        Vec3(0.02f * static_cast<float>(f), 0.9f + 0.05f * std::sin(0.2f * static_cast<float>(f)),
             -1.5f);
  }
  lib.clips.push_back(clip);
  return lib;
}

struct Errors {
  double max_cm = 0, mean_cm = 0, max_deg = 0, max_root_mm = 0;
};

Errors compare(const Motion& a, const Motion& b) {
  Errors e;
  const auto pa = joint_positions(canonical::skeleton(), a);
  const auto pb = joint_positions(canonical::skeleton(), b);
  double sum = 0;
  for (std::size_t i = 0; i < pa.size(); ++i) {
    const double d = 100.0 * (pa[i] - pb[i]).norm();
    e.max_cm = std::max(e.max_cm, d);
    sum += d;
  }
  e.mean_cm = sum / static_cast<double>(pa.size());
  for (std::size_t i = 0; i < a.rotations.size(); ++i)
    e.max_deg =
        std::max(e.max_deg,
                 static_cast<double>(a.rotations[i].angularDistance(b.rotations[i])) * 180 / M_PI);
  for (std::size_t i = 0; i < a.root_translation.size(); ++i)
    e.max_root_mm = std::max(
        e.max_root_mm,
        1000.0 * static_cast<double>((a.root_translation[i] - b.root_translation[i]).norm()));
  return e;
}

std::string error_of(const std::string& bytes) {
  try {
    parse_library(bytes, "v2.dclib");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

// Replaces the trailing CRC so that the structural checks, not the checksum, are tested.
std::string with_crc(std::string bytes) {
  bytes.resize(bytes.size() - 4);
  const auto crc = static_cast<std::uint32_t>(
      crc32(0L, reinterpret_cast<const Bytef*>(bytes.data()), static_cast<uInt>(bytes.size())));
  bytes.append(reinterpret_cast<const char*>(&crc), 4);
  return bytes;
}

// Offset of the clip's codec header: after magic, version, joints, count, metadata, fps, frames.
std::size_t codec_offset(const std::string& bytes) {
  std::size_t pos = 8 + 12;
  for (int s = 0; s < 8; ++s) {
    std::uint32_t n = 0;
    std::memcpy(&n, bytes.data() + pos, 4);
    pos += 4 + n;
  }
  return pos + 2 + 5 * 4 + 4 + 4;
}

TEST(LibraryV2, RoundTripIsWithinItsBounds) {
  const Library a = moving_library();
  const std::string bytes = serialize_library(a);
  std::uint32_t version = 0;
  std::memcpy(&version, bytes.data() + 8, 4);
  EXPECT_EQ(version, 2u);
  const Library b = parse_library(bytes, "mem");
  ASSERT_EQ(b.clips.size(), 1u);
  EXPECT_EQ(b.clips[0].info.name, "test/moving");
  EXPECT_EQ(b.clips[0].info.style, "salsa");
  ASSERT_EQ(b.clips[0].motion.num_frames, a.clips[0].motion.num_frames);
  EXPECT_TRUE(b.clips[0].motion.joint_translation.empty());
  const Errors e = compare(a.clips[0].motion, b.clips[0].motion);
  // The default 12-bit components: a rotation within 0.08 degrees, a joint within 0.5 mm on
  // average and 3 mm at most.
  EXPECT_EQ(LibraryFormat{}.rotation_bits, 12);
  EXPECT_LT(e.max_deg, 0.08);
  EXPECT_LT(e.mean_cm, 0.05);
  EXPECT_LT(e.max_cm, 0.3);
  EXPECT_LE(e.max_root_mm, 0.05 + 1e-3);
  // The signs come back as they were saved.
  for (std::size_t i = 0; i < a.clips[0].motion.rotations.size(); ++i)
    ASSERT_GT(a.clips[0].motion.rotations[i].dot(b.clips[0].motion.rotations[i]), 0.99f) << i;
  // Decoding is exact on what it decoded: a second round trip changes nothing.
  const Library c = parse_library(serialize_library(b), "mem");
  for (std::size_t i = 0; i < b.clips[0].motion.rotations.size(); ++i)
    ASSERT_LT((b.clips[0].motion.rotations[i].coeffs() - c.clips[0].motion.rotations[i].coeffs())
                  .cwiseAbs()
                  .maxCoeff(),
              1e-6f);
  EXPECT_EQ(b.clips[0].motion.root_translation, c.clips[0].motion.root_translation);
}

TEST(LibraryV2, EveryFormatChoiceRoundTrips) {
  Library a = moving_library(40);
  // Per-joint translations travel in version 2 too.
  a.clips[0].motion.joint_translation.assign(40 * canonical::kJointCount, Vec3(0.1f, -0.2f, 3));
  a.clips[0].motion.joint_translation[77] = Vec3(-0.5f, 0.25f, 0.125f);
  for (int predictor : {1, 2})
    for (int bits : {8, 12, 16})
      for (int level : {1, 19}) {
        LibraryFormat f;
        f.predictor = predictor;
        f.rotation_bits = bits;
        f.zstd_level = level;
        f.translation_step_m = 1e-3f;
        const Library b = parse_library(serialize_library(a, f), "mem");
        const Errors e = compare(a.clips[0].motion, b.clips[0].motion);
        // Step / (2^(bits-1)-1) per component, 2 sqrt(3) of that at most in angle.
        const double bound = 4 * (180 / M_PI) * 0.7072 / ((1 << (bits - 1)) - 1);
        EXPECT_LT(e.max_deg, bound) << bits;
        EXPECT_LE(e.max_root_mm, 0.5 * std::sqrt(3.0) + 1e-3);
        ASSERT_EQ(b.clips[0].motion.joint_translation.size(),
                  a.clips[0].motion.joint_translation.size());
        for (std::size_t i = 0; i < a.clips[0].motion.joint_translation.size(); ++i)
          ASSERT_LT(
              (a.clips[0].motion.joint_translation[i] - b.clips[0].motion.joint_translation[i])
                  .cwiseAbs()
                  .maxCoeff(),
              0.5e-3f + 1e-6f);
      }
  LibraryFormat bad;
  bad.rotation_bits = 20;
  EXPECT_THROW(serialize_library(a, bad), Error);
  Library far = moving_library(3);
  far.clips[0].motion.root_translation[1] = Vec3(1e6f, 0, 0);
  EXPECT_THROW(serialize_library(far), Error);
}

TEST(LibraryV2, Version1FilesStillParse) {
  const Library a = moving_library(30);
  LibraryFormat v1;
  v1.version = 1;
  const std::string bytes = serialize_library(a, v1);
  std::uint32_t version = 0;
  std::memcpy(&version, bytes.data() + 8, 4);
  EXPECT_EQ(version, 1u);
  const Library b = parse_library(bytes, "old.dclib");
  ASSERT_EQ(b.clips.size(), 1u);
  EXPECT_EQ(b.file_version, 1u);  // what `library info` reports
  EXPECT_EQ(b.clips[0].motion.rotations[5].coeffs(), a.clips[0].motion.rotations[5].coeffs());
}

TEST(LibraryV2, CorruptTruncatedAndOtherVersionsAreRefusedNamingTheSource) {
  const std::string good = serialize_library(moving_library());
  ASSERT_EQ(error_of(good), "");
  std::string flipped = good;
  flipped[good.size() - 40] ^= 0x10;
  EXPECT_NE(error_of(flipped).find("checksum"), std::string::npos);
  EXPECT_NE(error_of(flipped).find("v2.dclib"), std::string::npos);
  for (std::size_t keep : {good.size() - 1, good.size() - 50, good.size() / 2, std::size_t{30}})
    EXPECT_NE(error_of(good.substr(0, keep)).find("v2.dclib"), std::string::npos) << keep;
  // Truncated with a valid checksum: the structure itself is refused.
  for (std::size_t cut : {std::size_t{1}, std::size_t{10}, std::size_t{200}}) {
    const std::string e = error_of(with_crc(good.substr(0, good.size() - 4 - cut) + "CRC!"));
    EXPECT_NE(e.find("v2.dclib"), std::string::npos) << cut;
  }
  std::string v3 = good;
  v3[8] = 3;
  const std::string e = error_of(v3);
  EXPECT_NE(e.find("version 3"), std::string::npos);
  EXPECT_NE(e.find("dancecraft library build"), std::string::npos);
  EXPECT_NE(e.find("v2.dclib"), std::string::npos);
}

TEST(LibraryV2, EveryHeaderFieldIsChecked) {
  const std::string good = serialize_library(moving_library());
  const std::size_t at = codec_offset(good);
  ASSERT_EQ(static_cast<unsigned char>(good[at + 1]), 12u);  // rotation bits
  const auto refused = [&](std::size_t offset, char value, const std::string& why) {
    std::string b = good;
    b[offset] = value;
    const std::string e = error_of(with_crc(b));
    EXPECT_NE(e.find(why), std::string::npos) << offset << ": " << e;
    EXPECT_NE(e.find("v2.dclib"), std::string::npos);
  };
  refused(at + 0, 2, "unknown flags");
  refused(at + 0, 1, "decoded size");  // per-joint translations it does not have
  refused(at + 1, 7, "rotation bits");
  refused(at + 1, 17, "rotation bits");
  refused(at + 2, 0, "predictor");
  refused(at + 2, 3, "predictor");
  refused(at + 3, 2, "encoding");
  refused(at + 3, 0, "claims more data");     // stored, but the stored size is not the decoded
  refused(at + 7, 0x7f, "translation step");  // a NaN
  refused(at + 8, 1, "decoded size");
  refused(at + 16 + 7, 0x10, "more bytes than the file");
  refused(at + 16 + 0, 1, "");     // a stored size one off: no longer the zstd frame
  refused(at + 24 + 2, 0x55, "");  // the zstd frame's magic
  // A rotation code and a component out of range, through the stored encoding (spliced in by
  // hand: the writer compresses whatever compresses).
  Library one = moving_library(4);
  one.clips[0].motion.rotations.assign(one.clips[0].motion.rotations.size(), Quat::Identity());
  const std::string packed = serialize_library(one);
  const std::size_t s = codec_offset(packed);
  ASSERT_EQ(packed[s + 3], 1);
  std::uint64_t raw_size = 0, stored_size = 0;
  std::memcpy(&raw_size, packed.data() + s + 8, 8);
  std::memcpy(&stored_size, packed.data() + s + 16, 8);
  std::string raw(raw_size, '\0');
  ASSERT_EQ(ZSTD_decompress(raw.data(), raw.size(), packed.data() + s + 24, stored_size), raw_size);
  std::string stored = packed.substr(0, s + 24) + raw + "CRC!";
  stored[s + 3] = 0;
  std::memcpy(stored.data() + s + 16, &raw_size, 8);
  EXPECT_EQ(error_of(with_crc(stored)), "");
  const std::size_t frames = 4, signs = s + 24;
  ASSERT_EQ(stored[signs], 3) << "the identity's largest component is w";
  std::string bad_code = stored;
  bad_code[signs] = 9;
  EXPECT_NE(error_of(with_crc(bad_code)).find("rotation code"), std::string::npos);
  // Joint 0's first component at frame 0: its high byte, so that it decodes to 2^14.
  std::string bad_component = stored;
  bad_component[signs + canonical::kJointCount * frames + frames] = static_cast<char>(0x80);
  EXPECT_NE(error_of(with_crc(bad_component)).find("out of range"), std::string::npos);
}

// A few hundred bytes that declare ten million frames: refused before anything that large
// is allocated (the address space is capped below what the claim would need).
TEST(LibraryV2, HostileSizesAreRefusedWithoutAllocating) {
  std::string b = serialize_library(moving_library(8));
  const std::size_t at = codec_offset(b);
  const std::uint32_t frames = 10'000'000;
  std::memcpy(b.data() + at - 4, &frames, 4);
  const std::uint64_t raw = std::uint64_t{frames} * canonical::kJointCount * 7 + frames * 12ull;
  std::memcpy(b.data() + at + 8, &raw, 8);
  b = with_crc(b);
  rlimit old{};
  ASSERT_EQ(getrlimit(RLIMIT_AS, &old), 0);
  rlimit capped = old;
  capped.rlim_cur = std::min<rlim_t>(old.rlim_cur, rlim_t{3} << 30);
  // Sanitizer builds reserve huge shadow regions; the cap applies only where it can.
  const bool cap = old.rlim_cur == RLIM_INFINITY && setrlimit(RLIMIT_AS, &capped) == 0;
  const std::string e = error_of(b);
  if (cap) setrlimit(RLIMIT_AS, &old);
  EXPECT_NE(e.find("claims more data"), std::string::npos) << e;
  EXPECT_NE(e.find("v2.dclib"), std::string::npos);
  // More frames than any clip may have.
  const std::uint32_t absurd = 0xfffffff0u;
  std::memcpy(b.data() + at - 4, &absurd, 4);
  EXPECT_NE(error_of(with_crc(b)).find("too many frames"), std::string::npos);
}

TEST(LibraryV2, SaveWritesVersion2AndLoadReadsIt) {
  const fs::path path =
      fs::temp_directory_path() / ("dancecraft_v2_" + std::to_string(::getpid()) + ".dclib");
  save_library(moving_library(), path);
  const Library b = load_library(path);
  EXPECT_EQ(b.clips.size(), 1u);
  EXPECT_EQ(b.file_version, 2u);
  LibraryFormat v1;
  v1.version = 1;
  save_library(moving_library(), path, v1);
  EXPECT_LT(fs::file_size(path), std::size_t{200'000});
  const Library old = load_library(path);
  EXPECT_EQ(old.clips.size(), 1u);
  EXPECT_EQ(old.file_version, 1u);
  fs::remove(path);
}

// A captured dance from the shared data, retargeted as the library build does: within the
// format's goal (a mean joint error under 1 mm) and far smaller than version 1.
TEST(LibraryV2, ARealClipIsWithinTheGoal) {
  const fs::path data = DANCECRAFT_TEST_DATA;
  if (!fs::is_directory(data / "motion" / "bandai-1")) GTEST_SKIP() << "no shared data";
  Library lib;
  for (const SourceFile& f : list_sources(data)) {
    if (f.source != "bandai-1" || f.info.kind != ClipKind::kDance) continue;
    for (LibraryClip& c : import_source(f)) lib.clips.push_back(std::move(c));
    if (lib.clips.size() >= 2) break;
  }
  ASSERT_FALSE(lib.clips.empty());
  LibraryFormat v1;
  v1.version = 1;
  const std::string old_bytes = serialize_library(lib, v1);
  const std::string new_bytes = serialize_library(lib);
  const Library b = parse_library(new_bytes, "real");
  ASSERT_EQ(b.clips.size(), lib.clips.size());
  for (std::size_t c = 0; c < lib.clips.size(); ++c) {
    const Errors e = compare(lib.clips[c].motion, b.clips[c].motion);
    EXPECT_LT(e.mean_cm, 0.1) << lib.clips[c].info.name;
    EXPECT_LT(e.max_cm, 0.5) << lib.clips[c].info.name;
  }
  EXPECT_LT(new_bytes.size() * 5, old_bytes.size())
      << new_bytes.size() << " bytes against " << old_bytes.size();
}

}  // namespace
}  // namespace dancecraft::motion
