#include "dancecraft/motion/g1_robot.hpp"

#include <gtest/gtest.h>

#include "dancecraft/testing/error_of.hpp"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>

#include "dancecraft/core/error.hpp"
#include "dancecraft/motion/retarget.hpp"

namespace dancecraft::motion {
namespace {

namespace fs = std::filesystem;
namespace C = canonical;

const fs::path kG1 = fs::path(DANCECRAFT_TEST_DATA) / "motion" / "g1-moves";
const fs::path kModelPath = kG1 / "robot" / "g1_29dof.xml";

const G1Model& model() {
  static const G1Model m = load_g1_model(kModelPath);
  return m;
}

// Frame counts of the 28 dance clips (SOURCE.md: 59,344 frames, 989 s at 60 fps).
const std::pair<const char*, int> kClips[] = {{"B_DadDance", 2509},
                                              {"B_LongDance", 7167},
                                              {"B_SpiralDance", 2868},
                                              {"B_StretchDance", 2586},
                                              {"B_WiggleDance", 2237},
                                              {"J_Dance0_StepTouch", 1949},
                                              {"J_Dance11_Gnarly", 2709},
                                              {"J_Dance12_LushLife", 2136},
                                              {"J_Dance17_Shuffle", 1922},
                                              {"J_Dance18_TikTok", 1077},
                                              {"J_Dance19_LetsGO", 1491},
                                              {"J_Dance1_Modern", 2265},
                                              {"J_Dance20_DWG", 938},
                                              {"J_Dance21_Blunt", 1725},
                                              {"J_Dance22_Thrilling", 1619},
                                              {"J_Dance23_MidnightSun", 2915},
                                              {"J_Dance2_Salsa", 2151},
                                              {"J_Dance3_Woah", 1800},
                                              {"J_Dance4_Broadway", 1677},
                                              {"J_Dance5_Hype", 1896},
                                              {"J_Dance6_Sassy", 1914},
                                              {"J_Dance7_Party", 2773},
                                              {"J_Dance8_WestCoast", 2395},
                                              {"J_Dance9_PeaceMaker", 3501},
                                              {"J_ShortDance13_SingleLadies", 842},
                                              {"J_ShortDance14_Disco", 858},
                                              {"J_ShortDance15_Nineties", 787},
                                              {"J_ShortDance16_JazzWalk", 637}};

fs::path clip_path(const std::string& name) { return kG1 / "retarget" / (name + ".csv.gz"); }

fs::path temp_file(const std::string& name, const std::string& text) {
  const fs::path p = fs::temp_directory_path() / ("dancecraft_g1_" + name);
  std::ofstream(p, std::ios::binary | std::ios::trunc) << text;
  return p;
}

using dancecraft::testing_support::error_of;

// One standing frame: the MJCF's initial pelvis height, all hinges at zero.
G1Clip zero_pose_clip(float pelvis_height = 0.793f) {
  G1Clip c;
  c.num_frames = 1;
  c.num_angles = static_cast<int>(model().hinges.size());
  c.root_position = {Vec3(0, 0, pelvis_height)};
  c.root_rotation = {Quat::Identity()};
  c.angles.assign(model().hinges.size(), 0.0f);
  return c;
}

Vec3 body_origin(const std::vector<Vec3>& links, const char* name) {
  return links[static_cast<std::size_t>(model().find_body(name))];
}

std::string csv_row(int angles, const std::string& quat = "0,0,0,1") {
  std::string r = "0.1,0.2,0.79," + quat;
  for (int i = 0; i < angles; ++i) r += ",0";
  return r + "\n";
}

// --- the model ---------------------------------------------------------------------------

TEST(G1Model, ParsesTwentyNineHingesInClipOrder) {
  const G1Model& m = model();
  ASSERT_EQ(m.hinges.size(), 29u);
  EXPECT_EQ(m.bodies.size(), 30u);
  EXPECT_EQ(m.bodies[0].name, "pelvis");
  // The CSV's angle columns, as SOURCE.md lists them.
  const char* order[] = {
      "left_hip_pitch",     "left_hip_roll",     "left_hip_yaw",         "left_knee",
      "left_ankle_pitch",   "left_ankle_roll",   "right_hip_pitch",      "right_hip_roll",
      "right_hip_yaw",      "right_knee",        "right_ankle_pitch",    "right_ankle_roll",
      "waist_yaw",          "waist_roll",        "waist_pitch",          "left_shoulder_pitch",
      "left_shoulder_roll", "left_shoulder_yaw", "left_elbow",           "left_wrist_roll",
      "left_wrist_pitch",   "left_wrist_yaw",    "right_shoulder_pitch", "right_shoulder_roll",
      "right_shoulder_yaw", "right_elbow",       "right_wrist_roll",     "right_wrist_pitch",
      "right_wrist_yaw"};
  for (std::size_t i = 0; i < 29; ++i)
    EXPECT_EQ(m.hinges[i].name, std::string(order[i]) + "_joint");
  EXPECT_LT((m.hinges[3].axis - Vec3::UnitY()).norm(), 1e-6f);  // the knee pitches
  EXPECT_EQ(m.spheres.size(), 8u);                              // four per sole
  EXPECT_EQ(m.sole_spheres.size(), 8u);
}

TEST(G1Model, EveryRequiredTargetIsOnTheRobot) {
  for (int t :
       {C::kHips, C::kNeck, C::kLeftUpperArm, C::kLeftLowerArm, C::kLeftHand, C::kRightUpperArm,
        C::kRightLowerArm, C::kRightHand, C::kLeftUpperLeg, C::kLeftLowerLeg, C::kLeftFoot,
        C::kRightUpperLeg, C::kRightLowerLeg, C::kRightFoot}) {
    EXPECT_GE(model().targets[static_cast<std::size_t>(t)].body, 0) << C::target_name(t);
  }
  // The robot has no toe segment: the tips are left to complete_targets().
  EXPECT_LT(model().targets[C::kSiteBase + C::kLeftToesTip].body, 0);
}

// --- forward kinematics -----------------------------------------------------------------

TEST(G1Fk, ZeroPoseStandsThePelvisOverTheAnkles) {
  const std::vector<float> zero(29, 0.0f);
  const auto links = g1_link_positions(model(), Vec3(0, 0, 0.793f), Quat::Identity(), zero);
  const Vec3 pelvis = body_origin(links, "pelvis");
  const Vec3 ankle = body_origin(links, "left_ankle_pitch_link");
  EXPECT_NEAR(pelvis.z(), 0.793f, 1e-6f);
  EXPECT_NEAR(pelvis.z() - ankle.z(), 0.74f, 0.02f);
  EXPECT_NEAR(ankle.z(), 0.054f, 0.005f);  // ankles near the floor
  EXPECT_GT(ankle.y(), 0.1f);              // MuJoCo: the robot's left is +Y
  EXPECT_LT(body_origin(links, "right_ankle_pitch_link").y(), -0.1f);
  EXPECT_NEAR(body_origin(links, "torso_link").z(), 0.847f, 1e-3f);
}

TEST(G1Fk, HingesTurnAboutTheirAxes) {
  std::vector<float> q(29, 0.0f);
  q[3] = kPi / 2;  // left knee
  const auto links = g1_link_positions(model(), Vec3::Zero(), Quat::Identity(), q);
  // The shin (0.3 m) swings from straight down to straight back: knees bend backwards.
  const Vec3 shin =
      body_origin(links, "left_ankle_pitch_link") - body_origin(links, "left_knee_link");
  EXPECT_LT((shin - Vec3(-0.3f, 0, 0)).norm(), 1e-3f);
  // A root yaw of 90 degrees turns the robot's left (+Y) to -X.
  const std::vector<float> zero(29, 0.0f);
  const Quat yaw(Eigen::AngleAxisf(kPi / 2, Vec3::UnitZ()));
  const auto turned = g1_link_positions(model(), Vec3::Zero(), yaw, zero);
  EXPECT_LT(body_origin(turned, "left_hip_roll_link").x(), -0.1f);
}

// --- the canonical map -------------------------------------------------------------------

TEST(G1Targets, AxisConversionIsAProperRotation) {
  // MuJoCo forward (+X), left (+Y), up (+Z) become canonical +Z, +X, +Y; no mirroring.
  EXPECT_EQ(g1_to_canonical(Vec3::UnitX()), Vec3::UnitZ());
  EXPECT_EQ(g1_to_canonical(Vec3::UnitY()), Vec3::UnitX());
  EXPECT_EQ(g1_to_canonical(Vec3::UnitZ()), Vec3::UnitY());
  const Vec3 x = g1_to_canonical(Vec3::UnitX());
  const Vec3 y = g1_to_canonical(Vec3::UnitY());
  EXPECT_EQ(x.cross(y), g1_to_canonical(Vec3::UnitZ()));
}

TEST(G1Targets, InconsistentClipsAreErrors) {
  G1Clip c = zero_pose_clip();
  c.angles.pop_back();
  EXPECT_NE(error_of([&] { g1_targets(model(), c); }).find("G1 clip"), std::string::npos);
  c = zero_pose_clip();
  c.num_angles = 28;
  EXPECT_NE(error_of([&] { g1_targets(model(), c); }).find("g1_29dof.xml"), std::string::npos);
  c = zero_pose_clip();
  c.num_frames = 0;
  EXPECT_NE(error_of([&] { g1_targets(model(), c); }).find("G1 clip"), std::string::npos);
}

TEST(G1Targets, ZeroPoseFacesCanonicalForwardWithLeftOnPlusX) {
  const PoseTargets t = g1_targets(model(), zero_pose_clip());
  // The hip centre: on the pitch axis, as far out as the roll and yaw axes cross.
  EXPECT_LT((t.at(0, C::kLeftUpperLeg) - Vec3(0.1165f, 0.689f, 0.0f)).norm(), 2e-3f);
  EXPECT_LT((t.at(0, C::kRightUpperLeg) - Vec3(-0.1165f, 0.689f, 0.0f)).norm(), 2e-3f);
  EXPECT_GT(t.at(0, C::kLeftToes).z() - t.at(0, C::kLeftFoot).z(), 0.1f);  // facing +Z
  EXPECT_FLOAT_EQ(left_side_agreement(t), 1.0f);
  EXPECT_NEAR(t.at(0, C::kHips).y(), 0.76f, 0.02f);
  EXPECT_GT(t.at(0, C::kSiteBase + C::kHeadTop).y(), 1.3f);  // the G1 is 1.32 m tall
}

TEST(G1Targets, RestBonesPointAsOnTheCanonicalSkeleton) {
  // Points were chosen so that the robot's zero pose gives canonical rest directions where
  // the canonical rest pose has them (hips, shoulders), so a fit does not bend them.
  const PoseTargets t = g1_targets(model(), zero_pose_clip());
  const Skeleton& cs = C::skeleton();
  const auto bone = [&](int from, int to) { return Vec3(t.at(0, to) - t.at(0, from)); };
  EXPECT_LT(angle_deg(bone(C::kHips, C::kLeftUpperLeg), cs.offsets[C::kLeftUpperLeg]), 1.0f);
  EXPECT_LT(angle_deg(bone(C::kHips, C::kSpine), cs.offsets[C::kSpine]), 3.0f);
  EXPECT_LT(angle_deg(bone(C::kUpperChest, C::kLeftShoulder), cs.offsets[C::kLeftShoulder]), 1.0f);
  EXPECT_LT(angle_deg(bone(C::kLeftShoulder, C::kLeftUpperArm), cs.offsets[C::kLeftUpperArm]),
            1.0f);
  EXPECT_LT(angle_deg(bone(C::kLeftFoot, C::kLeftToes), cs.offsets[C::kLeftToes]), 5.0f);
}

TEST(G1Targets, SetsTheSolesOnTheFloor) {
  // Lifted half a metre, the robot still lands with its soles at y = 0.
  const PoseTargets t = g1_targets(model(), zero_pose_clip(1.293f));
  EXPECT_NEAR(t.at(0, C::kHips).y(), 0.76f, 0.02f);
  EXPECT_NEAR(t.at(0, C::kLeftToes).y(), 0.005f, 1e-3f);  // a sole sphere's centre
}

// --- the clips ---------------------------------------------------------------------------

TEST(G1Clips, AllTwentyEightImportUprightOnTheirFeet) {
  long total = 0;
  for (const auto& [name, frames] : kClips) {
    SCOPED_TRACE(name);
    const PoseTargets t = import_g1_clip(model(), clip_path(name));
    ASSERT_EQ(t.num_frames, frames);
    EXPECT_FLOAT_EQ(t.fps, 60.0f);
    total += t.num_frames;
    EXPECT_GT(left_side_agreement(t), 0.9f);
    std::vector<float> hips;
    int grounded = 0;
    float lowest = 1e9f;
    for (int f = 0; f < t.num_frames; ++f) {
      hips.push_back(t.at(f, C::kHips).y());
      const float low = std::min({t.at(f, C::kLeftFoot).y(), t.at(f, C::kRightFoot).y(),
                                  t.at(f, C::kLeftToes).y(), t.at(f, C::kRightToes).y()});
      grounded += low < 0.05f ? 1 : 0;
      lowest = std::min(lowest, low);
    }
    EXPECT_GT(static_cast<float>(grounded) / static_cast<float>(t.num_frames), 0.9f);
    EXPECT_GT(lowest, -0.03f);  // the few frames where the retarget sinks a foot
    std::nth_element(hips.begin(), hips.begin() + static_cast<long>(hips.size() / 2), hips.end());
    EXPECT_GT(hips[hips.size() / 2], 0.70f);
    EXPECT_LT(hips[hips.size() / 2], 0.85f);
  }
  EXPECT_EQ(total, 59344);
  EXPECT_NEAR(static_cast<double>(total) / 60.0 / 60.0, 16.5, 0.05);  // minutes
}

TEST(G1Clips, RootQuaternionIsXyzwAndKeepsThePelvisUpright) {
  // Read as w,x,y,z the same columns would tip the robot over in most frames.
  const G1Clip c = load_g1_csv(clip_path("J_Dance2_Salsa"), 29);
  int upright = 0;
  for (const Quat& q : c.root_rotation) upright += (q * Vec3::UnitZ()).z() > 0.8f ? 1 : 0;
  EXPECT_EQ(upright, c.num_frames);
  EXPECT_NEAR(c.root_position[0].z(), 0.82f, 0.05f);
}

TEST(G1Clips, FitKeepsTheRobotsBoneDirections) {
  const PoseTargets t = import_g1_clip(model(), clip_path("J_ShortDance16_JazzWalk"));
  const Motion m = fit_to_targets(t);
  ASSERT_EQ(m.num_frames, t.num_frames);
  EXPECT_LT(bone_direction_error_deg(t, C::skeleton(), m), 5.0);
}

// --- bad input ---------------------------------------------------------------------------

TEST(G1Csv, ParsesRowsBlankLinesAndCrlf) {
  const std::string text = csv_row(2) + "\r\n" + csv_row(2, "0,0,0.7071068,0.7071068");
  const G1Clip c = parse_g1_csv(text, 2, "two.csv");
  ASSERT_EQ(c.num_frames, 2);
  EXPECT_LT((c.root_position[1] - Vec3(0.1f, 0.2f, 0.79f)).norm(), 1e-6f);
  // x,y,z,w: a quarter turn about Z takes +X to +Y.
  EXPECT_LT((c.root_rotation[1] * Vec3::UnitX() - Vec3::UnitY()).norm(), 1e-5f);
}

TEST(G1Csv, BadRowsNameTheFileAndLine) {
  const auto bad = [](const std::string& text) {
    return error_of([&] { parse_g1_csv(text, 2, "bad.csv"); });
  };
  const std::string good = csv_row(2);
  EXPECT_NE(bad(good + "0,0,0,0,0,0,1\n").find("bad.csv:2: expected 9 columns, found 7"),
            std::string::npos);
  EXPECT_NE(bad(good + good + "0,0,x,0,0,0,1,0,0\n").find("bad.csv:3: column 3"),
            std::string::npos);
  EXPECT_NE(bad("0,0,0,0,0,0,1,nan,0\n").find("bad.csv:1:"), std::string::npos);
  EXPECT_NE(bad("0,0,0,0,0,0,1,inf,0\n").find("bad.csv:1:"), std::string::npos);
  EXPECT_NE(bad("0,0,0,0,0,0,1,,0\n").find("bad.csv:1:"), std::string::npos);
  EXPECT_NE(bad(csv_row(2, "0,0,0,0")).find("not unit length"), std::string::npos);
  EXPECT_NE(bad("\n\n").find("bad.csv: no frames"), std::string::npos);
}

TEST(G1Csv, RefusesAbsurdRowCounts) {
  std::string text;
  const std::string row = csv_row(0);
  text.reserve(row.size() * (kMaxG1Frames + 1));
  for (int i = 0; i <= kMaxG1Frames; ++i) text += row;
  const std::string e = error_of([&] { parse_g1_csv(text, 0, "huge.csv"); });
  EXPECT_NE(e.find("huge.csv:" + std::to_string(kMaxG1Frames + 1) + ": more than"),
            std::string::npos)
      << e;
}

TEST(G1Csv, ImportNamesTheFile) {
  const fs::path p = temp_file("short_row.csv", csv_row(29) + csv_row(28));
  const std::string e = error_of([&] { import_g1_clip(model(), p); });
  EXPECT_NE(e.find(p.string() + ":2: expected 36 columns"), std::string::npos) << e;
  fs::remove(p);
  const std::string missing = error_of([&] { import_g1_clip(model(), "/nonexistent/x.csv.gz"); });
  EXPECT_NE(missing.find("/nonexistent/x.csv.gz"), std::string::npos) << missing;
}

TEST(G1Mjcf, MalformedModelsNameTheFileAndLine) {
  const auto bad = [](const std::string& xml) {
    return error_of([&] { parse_g1_model(xml, "bad.xml"); });
  };
  EXPECT_NE(bad("<mujoco>\n<worldbody>\n<body name='a'>\n</mujoco>").find("bad.xml:"),
            std::string::npos);
  EXPECT_NE(bad("<robot/>").find("bad.xml:1: root element is not <mujoco>"), std::string::npos);
  EXPECT_NE(bad("<mujoco>\n<worldbody>\n<body name='p' pos='0 0 x'><freejoint/></body>"
                "</worldbody></mujoco>")
                .find("bad.xml:3: pos: expected a finite number"),
            std::string::npos);
  EXPECT_NE(bad("<mujoco><worldbody><body name='p' pos='0 0'><freejoint/></body>"
                "</worldbody></mujoco>")
                .find("expected 3 numbers, found 2"),
            std::string::npos);
  EXPECT_NE(bad("<mujoco><worldbody>\n<body name='p'><freejoint/>\n<body name='c'>"
                "<joint name='j' type='ball'/></body></body></worldbody></mujoco>")
                .find("bad.xml:3: joint type 'ball' is not supported"),
            std::string::npos);
  EXPECT_NE(bad("<mujoco><worldbody><body name='p' euler='0 0 1'><freejoint/></body>"
                "</worldbody></mujoco>")
                .find("not supported"),
            std::string::npos);
  EXPECT_NE(bad("<mujoco><worldbody><body name='p'/></worldbody></mujoco>").find("no free joint"),
            std::string::npos);
  // Well-formed MJCF, but not a G1.
  EXPECT_NE(bad("<mujoco><worldbody><body name='pelvis'><freejoint/></body></worldbody>"
                "</mujoco>")
                .find("bad.xml: not a G1 model"),
            std::string::npos);
}

TEST(G1Mjcf, LoadNamesTheFile) {
  const fs::path p = temp_file("truncated.xml", "<mujoco>\n<worldbody>\n<body name='pelvis'");
  const std::string e = error_of([&] { load_g1_model(p); });
  EXPECT_NE(e.find(p.string() + ":"), std::string::npos) << e;
  fs::remove(p);
}

}  // namespace
}  // namespace dancecraft::motion
