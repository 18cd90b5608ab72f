#include "dancecraft/motion/g1_robot.hpp"

#include <tinyxml2.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <initializer_list>
#include <limits>
#include <string>

#include "dancecraft/core/error.hpp"
#include "dancecraft/core/file_io.hpp"

namespace dancecraft::motion {
namespace {

using tinyxml2::XMLElement;
namespace canon = canonical;

constexpr std::size_t kMaxBodies = 1024;
constexpr std::size_t kMaxCsvBytes = std::size_t{256} << 20;  // ~300 B a row at kMaxG1Frames
constexpr int kRootColumns = 7;                               // position, quaternion x y z w
constexpr float kUnitQuatTolerance = 0.05f;
// The rubber hand ends about this far along the wrist yaw link's x axis (the hand geom sits
// at 4 cm, its centre of mass at 7 cm). Only the direction wrist -> tip reaches the solver.
constexpr float kHandTipReach = 0.14f;
// Sole spheres within this distance of the foremost one form the toe end of the foot.
constexpr float kToeBand = 0.01f;
constexpr float kFloorQuantile = 0.05f;

// ---------------------------------------------------------------------------------------
// Numbers

// A finite float filling the whole token (surrounding blanks allowed), or false.
bool parse_float(std::string_view token, float& out) {
  const auto blank = [](char c) { return c == ' ' || c == '\t'; };
  while (!token.empty() && blank(token.front())) token.remove_prefix(1);
  while (!token.empty() && blank(token.back())) token.remove_suffix(1);
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);  // from_chars rejects '+'
  if (token.empty()) return false;
  const char* end = token.data() + token.size();
  const auto [p, ec] = std::from_chars(token.data(), end, out);
  return ec == std::errc() && p == end && std::isfinite(out);
}

std::string quoted(std::string_view s) { return "'" + std::string(s.substr(0, 40)) + "'"; }

// ---------------------------------------------------------------------------------------
// MJCF

// Walks the XML into a G1Model, failing with the element's line on anything it cannot
// represent exactly (so a model is never read silently wrong).
class MjcfReader {
 public:
  explicit MjcfReader(G1Model& model) : m_(model) {}

  [[noreturn]] void error(const XMLElement& e, const std::string& msg) const {
    fail(m_.source, static_cast<std::size_t>(std::max(0, e.GetLineNum())), msg);
  }

  void read_document(const XMLElement& root) {
    if (std::string_view(root.Name()) != "mujoco") error(root, "root element is not <mujoco>");
    reject_unsupported_children(root);
    reject_kinematic_defaults(root);
    const XMLElement* world = root.FirstChildElement("worldbody");
    if (world == nullptr) error(root, "no <worldbody>");
    if (world->NextSiblingElement("worldbody") != nullptr) error(*world, "several <worldbody>");
    read_world(*world);
  }

 private:
  std::vector<float> numbers(const XMLElement& e, const char* attr, std::size_t count) const {
    const char* raw = e.Attribute(attr);
    std::string_view text = raw != nullptr ? raw : "";
    std::vector<float> values;
    while (true) {
      const std::size_t start = text.find_first_not_of(" \t\r\n");
      if (start == std::string_view::npos) break;
      text.remove_prefix(start);
      const std::size_t stop = std::min(text.find_first_of(" \t\r\n"), text.size());
      float v = 0.0f;
      if (!parse_float(text.substr(0, stop), v)) {
        error(e, std::string(attr) + ": expected a finite number, found " +
                     quoted(text.substr(0, stop)));
      }
      values.push_back(v);
      text.remove_prefix(stop);
    }
    if (values.size() != count) {
      error(e, std::string(attr) + ": expected " + std::to_string(count) + " numbers, found " +
                   std::to_string(values.size()));
    }
    return values;
  }

  Vec3 vec3(const XMLElement& e, const char* attr, const Vec3& fallback) const {
    if (e.Attribute(attr) == nullptr) return fallback;
    const auto v = numbers(e, attr, 3);
    return {v[0], v[1], v[2]};
  }

  // MJCF quaternions are w x y z; MuJoCo normalises them, so do we.
  Quat quat(const XMLElement& e) const {
    if (e.Attribute("quat") == nullptr) return Quat::Identity();
    const auto v = numbers(e, "quat", 4);
    Quat q(v[0], v[1], v[2], v[3]);
    if (q.norm() < 1e-6f) error(e, "quat is zero");
    return q.normalized();
  }

  void reject_unsupported_children(const XMLElement& e) const {
    for (const char* tag : {"include", "frame", "attach", "replicate"}) {
      if (const XMLElement* c = e.FirstChildElement(tag)) {
        error(*c, std::string("<") + tag + "> is not supported");
      }
    }
  }

  // Defaults that change a joint's or a geom's geometry would need class resolution; the
  // G1 model sets only dynamics there, so anything else is refused rather than ignored.
  void reject_kinematic_defaults(const XMLElement& root) const {
    for (const XMLElement* d = root.FirstChildElement("default"); d != nullptr;
         d = d->NextSiblingElement("default")) {
      check_default(*d);
    }
  }
  void check_default(const XMLElement& d) const {
    for (const XMLElement* c = d.FirstChildElement(); c != nullptr; c = c->NextSiblingElement()) {
      const std::string_view tag = c->Name();
      if (tag == "default") check_default(*c);
      if (tag == "joint") reject_attributes(*c, {"axis", "pos", "type", "ref"});
      if (tag == "geom") reject_attributes(*c, {"type", "pos", "size"});
    }
  }
  void reject_attributes(const XMLElement& e, std::initializer_list<const char*> attrs) const {
    for (const char* attr : attrs) {
      if (e.Attribute(attr) != nullptr) {
        error(e, std::string("a default ") + e.Name() + " '" + attr + "' is not supported");
      }
    }
  }

  void read_world(const XMLElement& world) {
    reject_unsupported_children(world);
    const XMLElement* robot = world.FirstChildElement("body");
    if (robot == nullptr) error(world, "<worldbody> has no body");
    if (const XMLElement* other = robot->NextSiblingElement("body")) {
      error(*other, "expected one robot body in <worldbody>, found another");
    }
    read_body(*robot, -1);
  }

  void read_body(const XMLElement& e, int parent) {
    for (const char* attr : {"euler", "axisangle", "xyaxes", "zaxis"}) {
      if (e.Attribute(attr) != nullptr)
        error(e, std::string("body '") + attr + "' is not supported");
    }
    reject_unsupported_children(e);
    if (m_.bodies.size() >= kMaxBodies) error(e, "more than 1024 bodies");
    const char* name = e.Attribute("name");
    if (name == nullptr || *name == '\0') error(e, "body without a name");
    if (m_.find_body(name) >= 0) error(e, std::string("body '") + name + "' appears twice");
    G1Body b;
    b.name = name;
    b.parent = parent;
    b.pos = vec3(e, "pos", Vec3::Zero());
    b.quat = quat(e);
    const int index = static_cast<int>(m_.bodies.size());
    m_.bodies.push_back(std::move(b));
    read_body_contents(e, index);
    // Children after the body's own joints: MuJoCo numbers qpos by body, parents first.
    for (const XMLElement* c = e.FirstChildElement("body"); c != nullptr;
         c = c->NextSiblingElement("body")) {
      read_body(*c, index);
    }
  }

  void read_body_contents(const XMLElement& e, int body) {
    bool free = false;
    for (const XMLElement* c = e.FirstChildElement(); c != nullptr; c = c->NextSiblingElement()) {
      const std::string_view tag = c->Name();
      if (tag == "freejoint") {
        free = true;
      } else if (tag == "joint") {
        free = read_joint(*c, body) || free;
      } else if (tag == "geom") {
        read_geom(*c, body);
      }
    }
    const bool root = m_.bodies[static_cast<std::size_t>(body)].parent < 0;
    if (root && !free) error(e, "the root body has no free joint");
    if (!root && free) error(e, "a free joint below the root is not supported");
    if (root && !m_.bodies.front().hinges.empty()) error(e, "the root body has hinge joints");
  }

  // Returns true for the free joint; records hinges.
  bool read_joint(const XMLElement& e, int body) {
    const char* type_attr = e.Attribute("type");
    const std::string_view type = type_attr != nullptr ? type_attr : "hinge";
    if (type == "free") return true;
    if (type != "hinge") error(e, "joint type '" + std::string(type) + "' is not supported");
    if (e.Attribute("ref") != nullptr) error(e, "joint 'ref' is not supported");
    G1Hinge h;
    const char* name = e.Attribute("name");
    if (name == nullptr || *name == '\0') error(e, "joint without a name");
    if (m_.find_hinge(name) >= 0) error(e, std::string("joint '") + name + "' appears twice");
    h.name = name;
    h.body = body;
    h.axis = vec3(e, "axis", Vec3::UnitZ());
    if (h.axis.norm() < 1e-6f) error(e, "joint axis is zero");
    h.axis.normalize();
    h.anchor = vec3(e, "pos", Vec3::Zero());
    m_.bodies[static_cast<std::size_t>(body)].hinges.push_back(static_cast<int>(m_.hinges.size()));
    m_.hinges.push_back(std::move(h));
    return false;
  }

  // Spheres (MJCF's default geom type) are kept: the G1's soles are spheres.
  void read_geom(const XMLElement& e, int body) {
    const char* type = e.Attribute("type");
    if (type != nullptr && std::string_view(type) != "sphere") return;
    if (e.Attribute("size") == nullptr) error(e, "sphere geom without a size");
    G1Sphere s;
    s.body = body;
    s.center = vec3(e, "pos", Vec3::Zero());
    s.radius = numbers(e, "size", 1)[0];
    if (s.radius < 0.0f) error(e, "sphere radius is negative");
    m_.spheres.push_back(s);
  }

  G1Model& m_;
};

// ---------------------------------------------------------------------------------------
// The G1 -> canonical map

// A hinge axis as a line in the MuJoCo world.
struct Line {
  Vec3 point;
  Vec3 dir;
};

// The point of a line nearest to p.
Vec3 nearest_on(const Line& line, const Vec3& p) {
  return line.point + (p - line.point).dot(line.dir) * line.dir;
}

// Midpoint of the shortest segment between two lines: the centre of a joint built from two
// hinges whose axes (nearly) cross, such as the hip's roll and yaw.
Vec3 axes_centre(const Line& a, const Line& b) {
  const Vec3 w = a.point - b.point;
  const float d = a.dir.dot(b.dir);
  const float denom = 1.0f - d * d;                                     // directions are unit
  if (denom < 1e-6f) return 0.5f * (a.point + nearest_on(b, a.point));  // parallel
  const float s = (d * b.dir.dot(w) - a.dir.dot(w)) / denom;
  const float t = (b.dir.dot(w) - d * a.dir.dot(w)) / denom;
  return 0.5f * ((a.point + s * a.dir) + (b.point + t * b.dir));
}

// Binds canonical targets to points on the robot, using its zero pose.
class G1Binder {
 public:
  explicit G1Binder(G1Model& model) : m_(model), world_(model.bodies.size()) {
    const std::vector<float> zero(model.hinges.size(), 0.0f);
    g1_forward_kinematics(model, Vec3::Zero(), Quat::Identity(), zero, world_);
  }

  void bind() {
    bind_leg("left_", canon::kLeftUpperLeg);
    bind_leg("right_", canon::kRightUpperLeg);
    bind_arm("left_", canon::kLeftUpperArm, canon::kSiteBase + canon::kLeftHandTip);
    bind_arm("right_", canon::kRightUpperArm, canon::kSiteBase + canon::kRightHandTip);
    bind_pelvis();
    bind_torso();
  }

 private:
  [[noreturn]] void missing(const std::string& what) const {
    fail(m_.source, "not a G1 model: " + what);
  }

  int body(const std::string& name) const {
    const int b = m_.find_body(name);
    if (b < 0) missing("no body '" + name + "'");
    return b;
  }

  // The single hinge of a named body, as a world line.
  Line axis(const std::string& body_name) const {
    const int b = body(body_name);
    const auto& hinges = m_.bodies[static_cast<std::size_t>(b)].hinges;
    if (hinges.size() != 1) missing("body '" + body_name + "' does not have exactly one hinge");
    const G1Hinge& h = m_.hinges[static_cast<std::size_t>(hinges[0])];
    const Transform& t = world_[static_cast<std::size_t>(b)];
    return {t * h.anchor, t.rotation * h.axis};
  }

  // Fixes a world point (zero pose) to a body.
  void pin(int target, const std::string& body_name, const Vec3& world_point) {
    const int b = body(body_name);
    const Transform& t = world_[static_cast<std::size_t>(b)];
    m_.targets[static_cast<std::size_t>(target)] = {
        b, t.rotation.conjugate() * (world_point - t.translation)};
  }

  Vec3 world_of(int target) const {
    const G1Point& p = m_.targets[static_cast<std::size_t>(target)];
    return world_[static_cast<std::size_t>(p.body)] * p.offset;
  }

  // The hip is three hinges: roll and yaw axes cross, the pitch axis passes 4 cm from that
  // point. The upper leg goes on the pitch axis nearest the crossing, which keeps it rigid
  // on the pelvis (as a human hip centre is) so hips and both upper legs move as one. The
  // ankle's axes nearly cross: their centre. The knee is one hinge, at its body's origin.
  void bind_leg(const std::string& side, int upper_leg) {
    const Vec3 crossing = axes_centre(axis(side + "hip_roll_link"), axis(side + "hip_yaw_link"));
    pin(upper_leg, side + "hip_pitch_link", nearest_on(axis(side + "hip_pitch_link"), crossing));
    pin(upper_leg + 1, side + "knee_link", axis(side + "knee_link").point);
    pin(upper_leg + 2, side + "ankle_pitch_link",
        axes_centre(axis(side + "ankle_pitch_link"), axis(side + "ankle_roll_link")));
    bind_toes(upper_leg + 3, side + "ankle_roll_link");
  }

  // Shoulder: where the roll and yaw axes (nearly) cross, 3 mm off the pitch axis. Wrist:
  // between the pitch and yaw axes, 4.6 cm apart along the forearm. The hand tip continues
  // along the hand (the wrist yaw link's x axis).
  void bind_arm(const std::string& side, int upper_arm, int hand_tip) {
    pin(upper_arm, side + "shoulder_roll_link",
        axes_centre(axis(side + "shoulder_roll_link"), axis(side + "shoulder_yaw_link")));
    pin(upper_arm + 1, side + "elbow_link", axis(side + "elbow_link").point);
    pin(upper_arm + 2, side + "wrist_pitch_link",
        axes_centre(axis(side + "wrist_pitch_link"), axis(side + "wrist_yaw_link")));
    const std::string hand = side + "wrist_yaw_link";
    pin(hand_tip, hand, world_[static_cast<std::size_t>(body(hand))] * Vec3(kHandTipReach, 0, 0));
  }

  // The toes joint goes to the front of the sole (the G1 foot points along its link's +x):
  // from the ankle it slopes down about as the canonical foot bone does. The toe tip is left
  // to complete_targets(), which continues the foot, since the robot has no toe segment.
  void bind_toes(int toes, const std::string& foot) {
    const int b = body(foot);
    std::vector<const G1Sphere*> sole;
    for (std::size_t i = 0; i < m_.spheres.size(); ++i) {
      if (m_.spheres[i].body != b) continue;
      sole.push_back(&m_.spheres[i]);
      m_.sole_spheres.push_back(static_cast<int>(i));
    }
    if (sole.empty()) missing("no sole spheres on '" + foot + "'");
    float front = -1e9f;
    for (const G1Sphere* s : sole) front = std::max(front, s->center.x());
    Vec3 sum = Vec3::Zero();
    int n = 0;
    for (const G1Sphere* s : sole) {
      if (s->center.x() < front - kToeBand) continue;
      sum += s->center;
      ++n;
    }
    m_.targets[static_cast<std::size_t>(toes)] = {b, sum / static_cast<float>(n)};
  }

  // Hips sit on the line from the upper legs' midpoint up to the waist, above that midpoint
  // by the canonical hips' rise over hip half-width times the robot's half-width, so hips ->
  // each upper leg points as on the canonical skeleton. The spine is the waist's roll/pitch
  // centre, where the robot's trunk bends.
  void bind_pelvis() {
    const Vec3 hip = canon::skeleton().offsets[canon::kLeftUpperLeg];
    const Vec3 waist = axes_centre(axis("waist_roll_link"), axis("torso_link"));
    pin(canon::kSpine, "waist_roll_link", waist);
    const Vec3 left = world_of(canon::kLeftUpperLeg);
    const Vec3 right = world_of(canon::kRightUpperLeg);
    const Vec3 mid = 0.5f * (left + right);
    const float rise = 0.5f * (left - right).norm() * -hip.y() / hip.x();
    pin(canon::kHips, m_.bodies.front().name, mid + rise * (waist - mid).normalized());
  }

  // The robot has no clavicle, neck or head joints: upperChest, the shoulders, neck, head and
  // headTop are fixed on the torso, at the canonical skeleton's offsets scaled by the
  // robot's shoulder width, measured in the torso's own axes. Measuring the shoulders (not
  // leaving them to complete_targets(), which would put them on the straight line from
  // upperChest to the upper arm) keeps the canonical bend at the shoulder, so the fitted
  // upper arms do not tilt up.
  void bind_torso() {
    const Skeleton& cs = canon::skeleton();
    const std::string torso = "torso_link";
    const Vec3 left = world_of(canon::kLeftUpperArm);
    const Vec3 right = world_of(canon::kRightUpperArm);
    const Vec3 arm = cs.offsets[canon::kLeftShoulder] + cs.offsets[canon::kLeftUpperArm];
    const float scale = 0.5f * (left - right).norm() / arm.x();
    const Vec3 lateral = (left - right).normalized();
    const Vec3 up = world_[static_cast<std::size_t>(body(torso))].rotation * Vec3::UnitZ();
    // Canonical axes (x left, y up, z forward) expressed on the robot, times the scale.
    const auto robot = [&](const Vec3& c) {
      return Vec3(scale * (c.x() * lateral + c.y() * up + c.z() * lateral.cross(up)));
    };
    const Vec3 upper_chest = 0.5f * (left + right) - robot(Vec3(0, arm.y(), 0));
    const Vec3 neck = upper_chest + robot(cs.offsets[canon::kNeck]);
    const Vec3 head = neck + robot(cs.offsets[canon::kHead]);
    pin(canon::kUpperChest, torso, upper_chest);
    pin(canon::kLeftShoulder, torso, upper_chest + robot(cs.offsets[canon::kLeftShoulder]));
    pin(canon::kRightShoulder, torso, upper_chest + robot(cs.offsets[canon::kRightShoulder]));
    pin(canon::kNeck, torso, neck);
    pin(canon::kHead, torso, head);
    pin(canon::kSiteBase + canon::kHeadTop, torso, head + robot(cs.sites[canon::kHeadTop].offset));
  }

  G1Model& m_;
  std::vector<Transform> world_;
};

// ---------------------------------------------------------------------------------------
// CSV

// Splits one row into `columns` floats or fails naming the line and column.
void parse_row(std::string_view row, std::span<float> out, std::string_view source,
               std::size_t line) {
  const std::size_t found = static_cast<std::size_t>(std::count(row.begin(), row.end(), ',')) + 1;
  if (found != out.size()) {
    fail(source, line,
         "expected " + std::to_string(out.size()) + " columns, found " + std::to_string(found));
  }
  for (std::size_t c = 0; c < out.size(); ++c) {
    const std::size_t stop = std::min(row.find(','), row.size());
    if (!parse_float(row.substr(0, stop), out[c])) {
      fail(source, line,
           "column " + std::to_string(c + 1) + ": expected a finite number, found " +
               quoted(row.substr(0, stop)));
    }
    row.remove_prefix(std::min(stop + 1, row.size()));
  }
}

// Root quaternion from columns 3..6 (x y z w), unit length within tolerance.
Quat root_quaternion(std::span<const float> row, std::string_view source, std::size_t line) {
  const Quat q(row[6], row[3], row[4], row[5]);
  if (std::abs(q.norm() - 1.0f) > kUnitQuatTolerance) {
    fail(source, line, "root quaternion (columns 4-7) is not unit length");
  }
  return q.normalized();
}

void reserve_rows(G1Clip& clip, std::string_view text) {
  const auto lines = static_cast<std::size_t>(std::count(text.begin(), text.end(), '\n')) + 1;
  const std::size_t rows = std::min(lines, static_cast<std::size_t>(kMaxG1Frames));
  clip.root_position.reserve(rows);
  clip.root_rotation.reserve(rows);
  clip.angles.reserve(rows * static_cast<std::size_t>(clip.num_angles));
}

// Height (canonical y) of the lowest sole sphere's bottom in one pose.
float lowest_sole_point(const G1Model& model, std::span<const Transform> world) {
  float lowest = std::numeric_limits<float>::infinity();
  for (int s : model.sole_spheres) {
    const G1Sphere& sphere = model.spheres[static_cast<std::size_t>(s)];
    const Vec3 c = g1_to_canonical(world[static_cast<std::size_t>(sphere.body)] * sphere.center);
    lowest = std::min(lowest, c.y() - sphere.radius);
  }
  return lowest;
}

// The floor is a low quantile of each frame's lowest sole point, not its minimum: the
// clips were grounded on their single lowest frame, and where the retarget sinks a foot for
// a moment (B_LongDance, J_Dance8_WestCoast) the minimum left the feet 2-3 cm above the
// floor everywhere else.
float floor_height(std::vector<float> lowest_per_frame) {
  const auto k =
      static_cast<std::size_t>(kFloorQuantile * static_cast<float>(lowest_per_frame.size() - 1));
  std::nth_element(lowest_per_frame.begin(),
                   lowest_per_frame.begin() + static_cast<std::ptrdiff_t>(k),
                   lowest_per_frame.end());
  return lowest_per_frame[k];
}

void lower_measured(PoseTargets& targets, float height) {
  for (int f = 0; f < targets.num_frames; ++f) {
    for (int t = 0; t < canon::kTargetCount; ++t) {
      if (targets.measured[static_cast<std::size_t>(t)]) targets.at(f, t).y() -= height;
    }
  }
}

// A clip built by hand (not by parse_g1_csv) may disagree with itself or with the model.
void check_clip(const G1Model& model, const G1Clip& clip) {
  if (clip.num_angles != static_cast<int>(model.hinges.size())) {
    fail(model.source, "clip has " + std::to_string(clip.num_angles) + " angles, the model " +
                           std::to_string(model.hinges.size()) + " hinges");
  }
  const auto frames = static_cast<std::size_t>(std::max(0, clip.num_frames));
  if (clip.num_frames <= 0 || clip.root_position.size() != frames ||
      clip.root_rotation.size() != frames ||
      clip.angles.size() != frames * static_cast<std::size_t>(clip.num_angles)) {
    fail("G1 clip", "no frames, or arrays that do not match the frame count");
  }
}

}  // namespace

// ---------------------------------------------------------------------------------------

int G1Model::find_body(std::string_view name) const {
  for (std::size_t i = 0; i < bodies.size(); ++i) {
    if (bodies[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

int G1Model::find_hinge(std::string_view name) const {
  for (std::size_t i = 0; i < hinges.size(); ++i) {
    if (hinges[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

G1Model parse_g1_model(std::string_view xml, std::string_view source) {
  tinyxml2::XMLDocument doc;
  if (doc.Parse(xml.data(), xml.size()) != tinyxml2::XML_SUCCESS) {
    fail(source, static_cast<std::size_t>(std::max(0, doc.ErrorLineNum())),
         std::string("malformed XML: ") + doc.ErrorName());
  }
  G1Model model;
  model.source = std::string(source);
  if (doc.RootElement() == nullptr) fail(source, "no XML root element");
  MjcfReader(model).read_document(*doc.RootElement());
  G1Binder(model).bind();
  return model;
}

G1Model load_g1_model(const std::filesystem::path& path) {
  return parse_g1_model(core::read_file(path), path.string());
}

G1Clip parse_g1_csv(std::string_view text, int num_angles, std::string_view source, float fps) {
  if (num_angles < 0 || num_angles > 1000) fail(source, "bad joint-angle count");
  if (!(fps > 0.0f) || !std::isfinite(fps)) fail(source, "frame rate must be positive");
  G1Clip clip;
  clip.fps = fps;
  clip.num_angles = num_angles;
  reserve_rows(clip, text);
  std::vector<float> row(static_cast<std::size_t>(kRootColumns + num_angles));
  std::size_t line = 0;
  while (!text.empty()) {
    const std::size_t eol = std::min(text.find('\n'), text.size());
    std::string_view r = text.substr(0, eol);
    text.remove_prefix(std::min(eol + 1, text.size()));
    ++line;
    if (!r.empty() && r.back() == '\r') r.remove_suffix(1);
    if (r.find_first_not_of(" \t") == std::string_view::npos) continue;  // blank line
    if (clip.num_frames == kMaxG1Frames) {
      fail(source, line, "more than " + std::to_string(kMaxG1Frames) + " rows");
    }
    parse_row(r, row, source, line);
    clip.root_position.emplace_back(row[0], row[1], row[2]);
    clip.root_rotation.push_back(root_quaternion(row, source, line));
    clip.angles.insert(clip.angles.end(), row.begin() + kRootColumns, row.end());
    ++clip.num_frames;
  }
  if (clip.num_frames == 0) fail(source, "no frames");
  return clip;
}

G1Clip load_g1_csv(const std::filesystem::path& path, int num_angles, float fps) {
  return parse_g1_csv(core::read_file(path, kMaxCsvBytes), num_angles, path.string(), fps);
}

void g1_forward_kinematics(const G1Model& model, const Vec3& root_position,
                           const Quat& root_rotation, std::span<const float> angles,
                           std::span<Transform> world) {
  if (world.size() != model.bodies.size() || angles.size() != model.hinges.size()) {
    fail(model.source, "forward kinematics: pose does not match the model");
  }
  for (std::size_t b = 0; b < model.bodies.size(); ++b) {
    const G1Body& body = model.bodies[b];
    if (body.parent < 0) {
      world[b] = {root_rotation, root_position};  // a free joint's qpos is its world pose
      continue;
    }
    Transform local{body.quat, body.pos};
    for (int h : body.hinges) {
      const G1Hinge& hinge = model.hinges[static_cast<std::size_t>(h)];
      const Quat q(Eigen::AngleAxisf(angles[static_cast<std::size_t>(h)], hinge.axis));
      local = local * Transform{q, hinge.anchor - q * hinge.anchor};  // about the anchor
    }
    world[b] = world[static_cast<std::size_t>(body.parent)] * local;
  }
}

std::vector<Vec3> g1_link_positions(const G1Model& model, const Vec3& root_position,
                                    const Quat& root_rotation, std::span<const float> angles) {
  std::vector<Transform> world(model.bodies.size());
  g1_forward_kinematics(model, root_position, root_rotation, angles, world);
  std::vector<Vec3> out;
  out.reserve(world.size());
  for (const Transform& t : world) out.push_back(t.translation);
  return out;
}

PoseTargets g1_targets(const G1Model& model, const G1Clip& clip) {
  check_clip(model, clip);
  PoseTargets out = PoseTargets::with_size(clip.num_frames, clip.fps);
  for (int t = 0; t < canon::kTargetCount; ++t) {
    out.measured[static_cast<std::size_t>(t)] =
        model.targets[static_cast<std::size_t>(t)].body >= 0;
  }
  std::vector<Transform> world(model.bodies.size());
  std::vector<float> lowest_sole(static_cast<std::size_t>(clip.num_frames));
  // The hands' roll (the wrist's roll hinge) from the link the hand tip is on, in canonical
  // axes; the robot's head is fixed on its torso, so it has no twist of its own to give.
  Mat3 axes;
  axes << 0, 1, 0, 0, 0, 1, 1, 0, 0;  // g1_to_canonical as a rotation
  const Quat to_canonical(axes);
  const int hand_body[2] = {model.targets[canon::kSiteBase + canon::kLeftHandTip].body,
                            model.targets[canon::kSiteBase + canon::kRightHandTip].body};
  std::array<std::vector<Quat>, 2> hand_rot;
  for (int s = 0; s < 2; ++s)
    if (hand_body[s] >= 0) hand_rot[s].resize(static_cast<std::size_t>(clip.num_frames));
  for (int f = 0; f < clip.num_frames; ++f) {
    const auto fi = static_cast<std::size_t>(f);
    g1_forward_kinematics(model, clip.root_position[fi], clip.root_rotation[fi],
                          clip.frame_angles(f), world);
    for (int s = 0; s < 2; ++s)
      if (!hand_rot[s].empty())
        hand_rot[s][fi] = to_canonical * world[static_cast<std::size_t>(hand_body[s])].rotation;
    for (int t = 0; t < canon::kTargetCount; ++t) {
      const G1Point& p = model.targets[static_cast<std::size_t>(t)];
      if (p.body >= 0)
        out.at(f, t) = g1_to_canonical(world[static_cast<std::size_t>(p.body)] * p.offset);
    }
    lowest_sole[fi] = lowest_sole_point(model, world);
  }
  lower_measured(out, floor_height(std::move(lowest_sole)));
  complete_targets(out);
  if (!hand_rot[0].empty()) calibrate_twist(out, kTwistLeftHand, hand_rot[0]);
  if (!hand_rot[1].empty()) calibrate_twist(out, kTwistRightHand, hand_rot[1]);
  return out;
}

PoseTargets import_g1_clip(const G1Model& model, const std::filesystem::path& csv) {
  PoseTargets targets = g1_targets(model, load_g1_csv(csv, static_cast<int>(model.hinges.size())));
  targets.validate(csv.string());
  return targets;
}

}  // namespace dancecraft::motion
