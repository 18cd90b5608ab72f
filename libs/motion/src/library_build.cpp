#include "dancecraft/motion/library_build.hpp"

#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <mutex>
#include <thread>

#include "dancecraft/core/error.hpp"
#include "dancecraft/core/file_io.hpp"
#include "dancecraft/motion/bvh.hpp"
#include "dancecraft/motion/dance_with_melody.hpp"
#include "dancecraft/motion/foot_lock.hpp"
#include "dancecraft/motion/forward_kinematics.hpp"
#include "dancecraft/motion/g1_robot.hpp"
#include "dancecraft/motion/gltf.hpp"
#include "dancecraft/motion/resample.hpp"
#include "dancecraft/motion/retarget.hpp"
#include "dancecraft/motion/rig_map.hpp"

namespace dancecraft::motion {

namespace fs = std::filesystem;

namespace {

constexpr float kLibraryFps = 30.0f;

// The per-source corrections (shared/README.md, "Format notes that decide an importer").
struct SourceSpec {
  std::string_view id;
  std::string_view licence;
  std::optional<float> fps;  // overrides the header where it is wrong
  float to_metres;
  PositionChannels positions;
  std::string_view rig;
};
const SourceSpec kSpecs[] = {
    // Headers say 120 fps; the feet's period says 60. 1 unit = 1.28 m.
    {"cmu-salsa", "CMU Graphics Lab: free for research and commercial use; no resale of the data",
     60.0f, 1.28f, PositionChannels::kAuto, "cmu-daz"},
    // Root position channels are deltas on top of the OFFSET (about 105 cm).
    {"cmu-05-cc3", "CMU Graphics Lab: free for research and commercial use; no resale of the data",
     std::nullopt, 0.01f, PositionChannels::kAddToOffset, "cc3"},
    // Position channels on every joint replace the OFFSET.
    {"bandai-1", "CC BY-NC 4.0 (Bandai Namco Research)", std::nullopt, 0.01f,
     PositionChannels::kReplaceOffset, "bandai"},
    {"bandai-2", "CC BY-NC 4.0 (Bandai Namco Research)", std::nullopt, 0.01f,
     PositionChannels::kReplaceOffset, "bandai"},
    // glTF in metres; each GLB holds many clips on one rig (Rigify base, UE-style addon).
    {"mesh2motion", "CC0 1.0 (Mesh2Motion, Quaternius)", std::nullopt, 1.0f,
     PositionChannels::kAuto, ""},
    // Unitree G1 joint angles (human dances retargeted to the robot), FK to positions.
    {"g1-moves", "CC BY 4.0 (G1 moves dataset)", std::nullopt, 1.0f, PositionChannels::kAuto, ""},
    // Tracked joint positions in cm at 25 fps; bone lengths vary frame to frame.
    {"dance-with-melody", "no licence stated: research use with attribution (Tang, Jia, Mao 2018)",
     std::nullopt, 0.01f, PositionChannels::kAuto, ""},
};

const SourceSpec& spec(std::string_view id) {
  for (const SourceSpec& s : kSpecs)
    if (s.id == id) return s;
  fail(id, "no such source in the per-source table");
}

std::vector<fs::path> files_in(const fs::path& dir, std::string_view ext) {
  std::vector<fs::path> out;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && core::logical_extension(e.path()) == ext) out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

std::string relative_to(const fs::path& p, const fs::path& base) {
  return fs::relative(p, base).generic_string();
}

void add_cmu_salsa(const fs::path& data, std::vector<SourceFile>& out) {
  for (const char* who : {"60", "61"}) {
    for (const fs::path& p : files_in(data / "motion/cmu" / who, ".bvh")) {
      SourceFile s{p, "cmu-salsa", {}, ""};
      std::string stem = core::logical_stem(p);  // 60_01_scaled
      if (stem.ends_with("_scaled")) stem.resize(stem.size() - 7);
      s.info.name = "cmu-salsa/" + stem;
      s.info.style = "salsa";
      s.info.content = std::string(who) == "60" ? "salsa lead" : "salsa follow";
      const std::string other = std::string(who) == "60" ? "61" : "60";
      s.info.partner = "cmu-salsa/" + other + stem.substr(2);
      out.push_back(std::move(s));
    }
  }
}

void add_cc3(const fs::path& data, std::vector<SourceFile>& out) {
  for (const fs::path& p : files_in(data / "motion/cmu-05-cc3", ".bvh")) {
    SourceFile s{p, "cmu-05-cc3", {}, ""};
    s.info.name = "cmu-05/" + core::logical_stem(p);
    s.info.style = "modern";
    s.info.content = "modern dance / ballet";
    out.push_back(std::move(s));
  }
}

// dataset-1_{content}_{style}_{id}.bvh: the content decides dance or transition corpus.
void add_bandai(const fs::path& data, std::string_view id, std::vector<SourceFile>& out) {
  const fs::path dir = data / "motion" / id / "data";
  for (const fs::path& p : files_in(dir, ".bvh")) {
    const std::string stem = core::logical_stem(p);
    SourceFile s{p, std::string(id), {}, ""};
    const auto a = stem.find('_');
    const auto c = stem.rfind('_');
    const auto b = stem.rfind('_', c - 1);
    s.info.name = std::string(id) + "/" + stem.substr(a + 1);
    s.info.content = stem.substr(a + 1, b - a - 1);
    s.info.style = stem.substr(b + 1, c - b - 1);
    const bool dance = s.info.content.starts_with("dance");
    s.info.kind = dance ? ClipKind::kDance : ClipKind::kTransitionCorpus;
    if (dance) s.info.style = "freestyle";
    out.push_back(std::move(s));
  }
}

// One entry per GLB: its clips are read in one go (a GLB parse is the slow part).
void add_mesh2motion(const fs::path& data, std::vector<SourceFile>& out) {
  for (const char* f : {"human-base-animations.glb", "human-addon-animations.glb"}) {
    const fs::path p = data / "motion/mesh2motion" / f;
    if (!fs::exists(p)) continue;
    SourceFile s{p, "mesh2motion", {}, ""};
    s.info.name = "mesh2motion/" + core::logical_stem(p);
    out.push_back(std::move(s));
  }
}

// "J_Dance2_Salsa" -> "salsa", "B_DadDance" -> "dad-dance": the last name part, in words.
std::string g1_style(const std::string& stem) {
  const std::string last = stem.substr(stem.rfind('_') + 1);
  std::string out;
  for (std::size_t i = 0; i < last.size(); ++i) {
    const char c = last[i];
    if (std::isupper(static_cast<unsigned char>(c)) && i > 0) out += '-';
    out += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  }
  return out;
}

void add_g1(const fs::path& data, std::vector<SourceFile>& out) {
  for (const fs::path& p : files_in(data / "motion/g1-moves/retarget", ".csv")) {
    SourceFile s{p, "g1-moves", {}, ""};
    const std::string stem = core::logical_stem(p);
    s.info.name = "g1/" + stem;
    s.info.style = g1_style(stem);
    s.info.content = "dance (robot joint angles)";
    s.info.robot_derived = true;
    out.push_back(std::move(s));
  }
}

// The music is not in the data (commercial recordings): no paired audio file.
void add_dance_with_melody(const fs::path& data, std::vector<SourceFile>& out) {
  const fs::path dir = data / "dance-with-melody";
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return;
  for (const DwmClipInfo& c : list_dwm_clips(dir)) {
    SourceFile s{dwm_skeletons_path(dir / c.name), "dance-with-melody", {}, ""};
    s.info.name = "dance-with-melody/" + c.name;
    s.info.style = c.style;
    s.info.content = "ballroom dance (tracked positions)";
    out.push_back(std::move(s));
  }
}

}  // namespace

std::vector<SourceFile> list_sources(const fs::path& data) {
  std::vector<SourceFile> out;
  add_cmu_salsa(data, out);
  add_cc3(data, out);
  add_bandai(data, "bandai-1", out);
  add_bandai(data, "bandai-2", out);
  add_mesh2motion(data, out);
  add_g1(data, out);
  add_dance_with_melody(data, out);
  for (SourceFile& s : out) {
    s.info.source = s.source;
    s.info.licence = std::string(spec(s.source).licence);
    s.info.original = relative_to(s.path, data);
  }
  return out;
}

LibraryClip retarget_targets(const PoseTargets& targets, ClipInfo info) {
  const PoseTargets t = resample_targets(targets, kLibraryFps);
  LibraryClip clip;
  clip.motion = fit_to_targets(t);
  info.source_skate_cm = static_cast<float>(foot_skate(t).mean_slide_cm);
  info.skate_unlocked_cm =
      static_cast<float>(foot_skate(canonical::skeleton(), clip.motion).mean_slide_cm);
  lock_feet(canonical::skeleton(), clip.motion, detect_contacts(t));
  info.skate_cm = static_cast<float>(foot_skate(canonical::skeleton(), clip.motion).mean_slide_cm);
  // Judged on what the library stores, after the legs were bent to keep the feet planted.
  info.bone_direction_error_deg =
      static_cast<float>(bone_direction_error_deg(t, canonical::skeleton(), clip.motion));
  clip.info = std::move(info);
  return clip;
}

namespace {

PoseTargets bvh_targets(const fs::path& path, const SourceSpec& sp) {
  BvhImportOptions opt;
  opt.fps = sp.fps;
  opt.positions = sp.positions;
  BvhClip bvh = import_bvh(path, opt);
  const RigMap* map = find_rig_map(sp.rig);
  const BoundRig rig = bind_rig(bvh.skeleton, *map);
  if (rig.matched == 0)
    fail(path.string(), "skeleton does not match the " + std::string(sp.rig) + " bone map");
  // SLERP the source to the library rate first, so both sides of every figure are at 30 fps.
  const Motion m = resample(bvh.motion, kLibraryFps);
  return targets_from_skeleton(bvh.skeleton, m, rig, path.string(), sp.to_metres);
}

// Every animation of a glTF rig, as (animation name, targets). Static poses (T-Pose, Rest
// Pose: two keys, no motion) are not clips.
std::vector<std::pair<std::string, PoseTargets>> gltf_targets(const fs::path& path) {
  const GltfRig rig = import_gltf(path);
  const BoundRig bound = detect_rig(rig.skeleton);
  if (bound.map == nullptr) fail(path.string(), "no bone map matches this rig's joint names");
  std::vector<std::pair<std::string, PoseTargets>> out;
  for (const GltfAnimation& a : rig.animations) {
    if (a.name == "T-Pose" || a.name == "Rest Pose" || a.motion.num_frames < 3) continue;
    const Motion m = resample(a.motion, kLibraryFps);
    out.emplace_back(a.name,
                     targets_from_skeleton(rig.skeleton, m, bound, path.string() + ": " + a.name));
  }
  return out;
}

std::string slug(std::string s) {
  for (char& c : s)
    c = (c == ' ' || c == '_') ? '-'
                               : static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

}  // namespace

PoseTargets source_targets(const SourceFile& file) {
  if (file.source == "mesh2motion") {
    auto all = gltf_targets(file.path);
    if (all.empty()) fail(file.path.string(), "has no animation clips");
    return std::move(all.front().second);
  }
  if (file.source == "dance-with-melody") return load_dwm_targets(file.path);
  if (file.source == "g1-moves") {
    const fs::path model = file.path.parent_path().parent_path() / "robot/g1_29dof.xml";
    return import_g1_clip(load_g1_model(model), file.path);
  }
  return bvh_targets(file.path, spec(file.source));
}

// shared/README: fit one set of bone lengths per clip (the median), solve rotations, and
// report that fit's mean joint-position error; the library clip is then the usual retarget.
LibraryClip import_dance_with_melody(const SourceFile& file) {
  const PoseTargets t = load_dwm_targets(file.path);
  const Skeleton own = dwm_clip_skeleton(t);
  FitOptions fit;
  fit.skeleton = &own;
  fit.scale_root_by_leg_length = false;
  fit.ground_feet = false;
  const Motion m = fit_to_targets(t, fit);
  ClipInfo info = file.info;
  info.fit_error_cm = static_cast<float>(100.0 * joint_position_error_m(t, own, m));
  return retarget_targets(t, std::move(info));
}

std::vector<LibraryClip> import_source(const SourceFile& file) {
  if (file.source == "dance-with-melody") return {import_dance_with_melody(file)};
  if (file.source != "mesh2motion") return {retarget_targets(source_targets(file), file.info)};
  std::vector<LibraryClip> out;
  for (auto& [anim, targets] : gltf_targets(file.path)) {
    ClipInfo info = file.info;
    info.name = "mesh2motion/" + slug(anim);
    info.content = anim;
    // shared/README: Mesh2Motion's dances are dance; its idles and gestures are idle material.
    const bool dance = anim.starts_with("Dance");
    info.kind = dance ? ClipKind::kDance : ClipKind::kIdle;
    info.style = !dance
                     ? "idle"
                     : (anim.find("Charleston") != std::string::npos ? "charleston" : "freestyle");
    out.push_back(retarget_targets(targets, std::move(info)));
  }
  return out;
}

BuildResult build_library(const fs::path& data, unsigned threads,
                          const std::function<void(const BuildProgress&)>& progress) {
  const auto start = std::chrono::steady_clock::now();
  const std::vector<SourceFile> files = list_sources(data);
  if (files.empty()) fail(data.string(), "no motion files found: is this the shared data folder?");
  std::vector<std::vector<LibraryClip>> results(files.size());
  std::vector<std::string> errors(files.size());
  std::atomic<std::size_t> next{0}, done{0};
  std::mutex progress_mutex;
  auto worker = [&] {
    for (std::size_t i; (i = next++) < files.size();) {
      try {
        results[i] = import_source(files[i]);
      } catch (const Error& e) {
        errors[i] = e.what();
      }
      const std::size_t d = ++done;
      if (progress) {
        std::lock_guard lock(progress_mutex);
        progress({d, files.size(), files[i].info.name});
      }
    }
  };
  std::vector<std::thread> pool;
  for (unsigned t = 0; t < std::max(1u, threads); ++t) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  BuildResult out;
  for (std::size_t i = 0; i < files.size(); ++i) {
    if (!errors[i].empty()) out.rejected.emplace_back(files[i].path, errors[i]);
    for (LibraryClip& c : results[i]) out.library.clips.push_back(std::move(c));
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

std::vector<LibraryClip> import_user_file(const fs::path& path, const AddOptions& opt) {
  const std::string ext = core::logical_extension(path);
  ClipInfo info;
  info.name = opt.name.value_or("user/" + core::logical_stem(path));
  info.source = "user";
  info.licence = opt.licence;
  info.style = opt.style;
  info.content = "dance";
  info.music = opt.music;
  info.original = path.string();
  if (ext == ".bvh") {
    BvhClip bvh = import_bvh(path);
    const BoundRig rig = detect_rig(bvh.skeleton);
    if (rig.map == nullptr)
      fail(path.string(),
           "unknown skeleton: no bone map (cmu-daz, cc3, bandai, rigify, ue-mannequin, mixamo, "
           "vrm) matches its joint names");
    // Guess units from the hips' height: a standing human's hips are about 0.9 m up.
    const auto p = joint_positions(bvh.skeleton, bvh.motion.slice(0, 1));
    float lo = 1e30f, hi = -1e30f;
    for (const Vec3& v : p) {
      lo = std::min(lo, v.y());
      hi = std::max(hi, v.y());
    }
    const float height = hi - lo;
    const float to_metres = height > 20.0f ? 0.01f : 1.0f;
    const Motion m = resample(bvh.motion, kLibraryFps);
    return {retarget_targets(targets_from_skeleton(bvh.skeleton, m, rig, path.string(), to_metres),
                             info)};
  }
  if (ext == ".glb" || ext == ".gltf" || ext == ".vrm") {
    std::vector<LibraryClip> out;
    auto all = gltf_targets(path);
    if (all.empty()) fail(path.string(), "has no animation clips to add");
    for (auto& [anim, targets] : all) {
      ClipInfo i = info;
      if (all.size() > 1 || !opt.name) i.name = info.name + "/" + slug(anim);
      out.push_back(retarget_targets(targets, std::move(i)));
    }
    return out;
  }
  fail(path.string(), "unsupported file type '" + ext + "' (expected .bvh, .glb, .gltf or .vrm)");
}

}  // namespace dancecraft::motion
