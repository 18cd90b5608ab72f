#include <charconv>
#include <cmath>
#include <string>

#include "dancecraft/core/error.hpp"
#include "dancecraft/core/file_io.hpp"
#include "dancecraft/motion/bvh.hpp"

namespace dancecraft::motion {
namespace {

constexpr int kMaxJoints = 4096;

// Whitespace tokenizer that knows the line of every token.
class Tokens {
 public:
  Tokens(std::string_view text, std::string_view source) : text_(text), source_(source) {}

  bool at_end() {
    skip_space();
    return pos_ >= text_.size();
  }
  std::size_t line() const { return line_; }
  std::size_t remaining_bytes() const { return text_.size() - pos_; }

  std::string_view next(std::string_view what) {
    skip_space();
    if (pos_ >= text_.size()) error("unexpected end of file, expected " + std::string(what));
    const std::size_t start = pos_;
    while (pos_ < text_.size() && !is_space(text_[pos_])) ++pos_;
    return text_.substr(start, pos_ - start);
  }
  void expect(std::string_view word) {
    const std::size_t at = line_;
    const auto t = next(word);
    if (t != word)
      error_at(at, "expected '" + std::string(word) + "', found '" + std::string(t) + "'");
  }
  float number(std::string_view what) {
    const auto t = next(what);
    float v = 0.0f;
    const auto* end = t.data() + t.size();
    auto [p, ec] = std::from_chars(t.data(), end, v);
    if (ec != std::errc() || p != end)
      error("expected a number for " + std::string(what) + ", found '" +
            std::string(t.substr(0, 40)) + "'");
    if (!std::isfinite(v)) error("non-finite value for " + std::string(what));
    return v;
  }
  long integer(std::string_view what) {
    const auto t = next(what);
    long v = 0;
    const auto* end = t.data() + t.size();
    auto [p, ec] = std::from_chars(t.data(), end, v);
    if (ec != std::errc() || p != end) error("expected an integer for " + std::string(what));
    return v;
  }
  [[noreturn]] void error(const std::string& msg) const { fail(source_, line_, msg); }
  [[noreturn]] void error_at(std::size_t line, const std::string& msg) const {
    fail(source_, line, msg);
  }

 private:
  static bool is_space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }
  void skip_space() {
    while (pos_ < text_.size() && is_space(text_[pos_])) {
      if (text_[pos_] == '\n') ++line_;
      ++pos_;
    }
  }
  std::string_view text_;
  std::string_view source_;
  std::size_t pos_ = 0;
  std::size_t line_ = 1;
};

struct JointChannels {
  int position_index[3] = {-1, -1, -1};  // value index within the joint's channels, x y z
  int rotation_index[3] = {-1, -1, -1};  // in the listed order
  EulerOrder order{};
  int count = 0;
  int first = 0;  // index of the joint's first value in a frame row
};

void parse_channels(Tokens& tok, JointChannels& ch, int first_value, const std::string& joint) {
  const std::size_t line = tok.line();
  const long n = tok.integer("channel count");
  if (n != 3 && n != 6)
    tok.error_at(line, "joint " + joint + " has " + std::to_string(n) +
                           " channels; 3 (rotation) or 6 (position + rotation) are supported");
  ch.count = static_cast<int>(n);
  ch.first = first_value;
  int rotations = 0;
  for (int i = 0; i < n; ++i) {
    const auto name = tok.next("channel name");
    if (name.size() != 9 || (name.substr(1) != "position" && name.substr(1) != "rotation"))
      tok.error("unknown channel '" + std::string(name.substr(0, 40)) + "' on joint " + joint);
    const char a = name[0];
    const int axis = (a == 'X' || a == 'x')   ? 0
                     : (a == 'Y' || a == 'y') ? 1
                     : (a == 'Z' || a == 'z') ? 2
                                              : -1;
    if (axis < 0) tok.error("unknown channel axis in '" + std::string(name) + "'");
    if (name.substr(1) == "position") {
      if (ch.position_index[axis] >= 0) tok.error("position channel repeats on joint " + joint);
      ch.position_index[axis] = i;
    } else {
      if (rotations >= 3) tok.error("more than 3 rotation channels on joint " + joint);
      for (int k = 0; k < rotations; ++k)
        if (ch.order[k] == axis) tok.error("rotation axis repeats on joint " + joint);
      ch.order[rotations] = axis;
      ch.rotation_index[rotations] = i;
      ++rotations;
    }
  }
  if (rotations != 3) tok.error_at(line, "joint " + joint + " needs 3 rotation channels");
  const int positions =
      (ch.position_index[0] >= 0) + (ch.position_index[1] >= 0) + (ch.position_index[2] >= 0);
  if (positions != 0 && positions != 3)
    tok.error_at(line, "joint " + joint + " has a partial set of position channels");
}

}  // namespace

BvhClip parse_bvh(std::string_view text, std::string_view source, const BvhImportOptions& opt) {
  if (!(opt.scale > 0.0f) || !std::isfinite(opt.scale)) fail(source, "scale must be positive");
  Tokens tok(text, source);
  BvhClip clip;
  Skeleton& sk = clip.skeleton;
  std::vector<JointChannels> channels;
  int total_values = 0;

  tok.expect("HIERARCHY");
  tok.expect("ROOT");
  // Explicit stack of open braces: each entry is the joint index or -2 for an End Site.
  std::vector<int> stack;
  std::string name(tok.next("root name"));
  auto open_joint = [&](int parent) {
    if (sk.size() >= kMaxJoints) tok.error("more than " + std::to_string(kMaxJoints) + " joints");
    tok.expect("{");
    tok.expect("OFFSET");
    Vec3 off;
    for (int i = 0; i < 3; ++i) off[i] = tok.number("OFFSET") * opt.scale;
    tok.expect("CHANNELS");
    JointChannels ch;
    if (sk.find(name) >= 0) tok.error("joint name repeats: " + name);
    parse_channels(tok, ch, total_values, name);
    total_values += ch.count;
    sk.add_joint(name, parent, off);
    channels.push_back(ch);
    stack.push_back(sk.size() - 1);
  };
  open_joint(-1);
  while (!stack.empty()) {
    const std::size_t line = tok.line();
    const auto t = tok.next("JOINT, End Site or }");
    if (t == "}") {
      stack.pop_back();
    } else if (t == "JOINT") {
      if (stack.back() < 0) tok.error("JOINT inside an End Site");
      name = std::string(tok.next("joint name"));
      open_joint(stack.back());
    } else if (t == "End") {
      tok.expect("Site");
      const int parent = stack.back();
      if (parent < 0) tok.error("End Site inside an End Site");
      tok.expect("{");
      tok.expect("OFFSET");
      Vec3 off;
      for (int i = 0; i < 3; ++i) off[i] = tok.number("OFFSET") * opt.scale;
      tok.expect("}");
      std::string site = sk.names[static_cast<std::size_t>(parent)] + "_end";
      if (sk.find_site(site) >= 0) site += std::to_string(sk.sites.size());
      sk.sites.push_back({site, parent, off});
    } else {
      tok.error_at(line,
                   "expected JOINT, End Site or }, found '" + std::string(t.substr(0, 40)) + "'");
    }
  }
  tok.expect("MOTION");
  tok.expect("Frames:");
  const std::size_t frames_line = tok.line();
  const long frames = tok.integer("frame count");
  if (frames < 1 || frames > opt.max_frames)
    tok.error_at(frames_line, "frame count " + std::to_string(frames) + " is out of range (1.." +
                                  std::to_string(opt.max_frames) + ")");
  tok.expect("Frame");
  tok.expect("Time:");
  const float frame_time = tok.number("Frame Time");
  if (!(frame_time > 1e-5f && frame_time < 10.0f))
    tok.error("Frame Time " + std::to_string(frame_time) + " is out of range");
  clip.header_fps = 1.0f / frame_time;
  const float fps = opt.fps.value_or(clip.header_fps);

  // Every value needs at least two bytes ("0 "): refuse counts the file cannot hold before
  // allocating for them.
  const auto values_needed =
      static_cast<std::size_t>(frames) * static_cast<std::size_t>(total_values);
  if (values_needed * 2 > tok.remaining_bytes() + 1)
    tok.error_at(frames_line, "truncated: Frames says " + std::to_string(frames) + " frames of " +
                                  std::to_string(total_values) + " values, the file is too short");

  const int J = sk.size();
  Motion m = Motion::with_size(static_cast<int>(frames), J, fps);
  const bool any_joint_positions = [&] {
    for (int j = 1; j < J; ++j)
      if (channels[static_cast<std::size_t>(j)].position_index[0] >= 0) return true;
    return false;
  }();
  std::vector<Vec3> raw_positions(static_cast<std::size_t>(frames) * J, Vec3::Zero());
  std::vector<float> row(static_cast<std::size_t>(total_values));
  for (long f = 0; f < frames; ++f) {
    for (int v = 0; v < total_values; ++v) {
      if (tok.at_end())
        tok.error("truncated: frame " + std::to_string(f + 1) + " of " + std::to_string(frames) +
                  " has " + std::to_string(v) + " of " + std::to_string(total_values) + " values");
      row[static_cast<std::size_t>(v)] = tok.number("channel value");
    }
    for (int j = 0; j < J; ++j) {
      const JointChannels& ch = channels[static_cast<std::size_t>(j)];
      const float* vals = row.data() + ch.first;
      m.rotation(static_cast<int>(f), j) = quat_from_euler_deg(
          ch.order,
          {vals[ch.rotation_index[0]], vals[ch.rotation_index[1]], vals[ch.rotation_index[2]]});
      if (ch.position_index[0] >= 0)
        raw_positions[static_cast<std::size_t>(f) * J + j] =
            Vec3(vals[ch.position_index[0]], vals[ch.position_index[1]],
                 vals[ch.position_index[2]]) *
            opt.scale;
    }
  }
  if (!tok.at_end())
    tok.error("more values than Frames (" + std::to_string(frames) + ") x channels (" +
              std::to_string(total_values) + ")");

  // Decide per joint whether position channels replace or add to the OFFSET.
  std::vector<bool> add(static_cast<std::size_t>(J), false);
  for (int j = 0; j < J; ++j) {
    if (channels[static_cast<std::size_t>(j)].position_index[0] < 0) continue;
    if (opt.positions == PositionChannels::kAddToOffset) {
      add[static_cast<std::size_t>(j)] = true;
    } else if (opt.positions == PositionChannels::kAuto) {
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (long f = 0; f < frames; ++f)
        mean += raw_positions[static_cast<std::size_t>(f) * J + j].cast<double>();
      mean /= static_cast<double>(frames);
      const Eigen::Vector3d off = sk.offsets[static_cast<std::size_t>(j)].cast<double>();
      // Channels that hover around the OFFSET already contain it; channels near zero while
      // the OFFSET is not are deltas on top of it.
      add[static_cast<std::size_t>(j)] = (mean - off).norm() > mean.norm();
    }
  }
  auto local_t = [&](long f, int j) -> Vec3 {
    const auto u = static_cast<std::size_t>(j);
    if (channels[u].position_index[0] < 0) return sk.offsets[u];
    const Vec3& p = raw_positions[static_cast<std::size_t>(f) * J + j];
    return add[u] ? Vec3(p + sk.offsets[u]) : p;
  };
  for (long f = 0; f < frames; ++f) m.root_translation[static_cast<std::size_t>(f)] = local_t(f, 0);
  if (any_joint_positions) {
    m.joint_translation.resize(static_cast<std::size_t>(frames) * J);
    for (long f = 0; f < frames; ++f)
      for (int j = 0; j < J; ++j)
        m.joint_translation[static_cast<std::size_t>(f) * J + j] = local_t(f, j);
  }
  for (int j = 0; j < J; ++j)
    clip.rotation_orders.push_back(channels[static_cast<std::size_t>(j)].order);
  clip.motion = std::move(m);
  // Values are checked one by one as read, but sums (channels added to an OFFSET) and the
  // scale can still overflow: check the result as a whole.
  clip.skeleton.validate(source);
  clip.motion.validate(source);
  return clip;
}

BvhClip import_bvh(const std::filesystem::path& path, const BvhImportOptions& opt) {
  const std::string text = core::read_file(path);
  return parse_bvh(text, path.string(), opt);
}

}  // namespace dancecraft::motion
