#include <cstdio>
#include <string>

#include "dancecraft/core/error.hpp"
#include "dancecraft/core/file_io.hpp"
#include "dancecraft/motion/bvh.hpp"

namespace dancecraft::motion {
namespace {

const char* axis_name(int a) { return a == 0 ? "X" : a == 1 ? "Y" : "Z"; }

void append_number(std::string& out, float v, int precision) {
  char buf[64];
  // Clean -0 so files diff nicely.
  if (v == 0.0f) v = 0.0f;
  const int n = std::snprintf(buf, sizeof buf, "%.*f", precision, static_cast<double>(v));
  out.append(buf, static_cast<std::size_t>(n));
}

}  // namespace

std::string write_bvh(const Skeleton& sk, const Motion& m, const BvhExportOptions& opt) {
  sk.validate("BVH export");
  m.validate("BVH export");
  if (m.num_joints != sk.size()) fail("BVH export", "motion and skeleton joint counts differ");
  for (const Quat& r : sk.rest_rotations)
    if (std::abs(std::abs(r.w()) - 1.0f) > 1e-6f)
      fail("BVH export", "BVH has no rest rotations; bake them into the motion first");
  const int J = sk.size();
  const bool per_joint = !m.joint_translation.empty();
  std::vector<std::vector<int>> children(static_cast<std::size_t>(J));
  for (int j = 1; j < J; ++j)
    children[static_cast<std::size_t>(sk.parents[static_cast<std::size_t>(j)])].push_back(j);
  std::vector<std::vector<int>> sites(static_cast<std::size_t>(J));
  for (std::size_t s = 0; s < sk.sites.size(); ++s)
    sites[static_cast<std::size_t>(sk.sites[s].parent)].push_back(static_cast<int>(s));

  std::string out = "HIERARCHY\n";
  std::vector<int> order;  // joints in the order their channels appear
  std::string rot_channels;
  for (int i = 0; i < 3; ++i)
    rot_channels +=
        std::string(" ") + axis_name(opt.order[static_cast<std::size_t>(i)]) + "rotation";
  // Depth-first, written iteratively: (joint, depth, state) where state 0 opens, 1 closes.
  struct Item {
    int joint;
    int depth;
    bool close;
  };
  std::vector<Item> todo{{0, 0, false}};
  while (!todo.empty()) {
    const Item it = todo.back();
    todo.pop_back();
    const std::string pad(static_cast<std::size_t>(it.depth), '\t');
    if (it.close) {
      out += pad + "}\n";
      continue;
    }
    const auto u = static_cast<std::size_t>(it.joint);
    out += pad + (it.joint == 0 ? "ROOT " : "JOINT ") + sk.names[u] + "\n" + pad + "{\n";
    // The root's OFFSET is written as zero: its channels carry the whole translation, so no
    // reader has to guess whether they add to it.
    const Vec3 off = it.joint == 0 ? Vec3::Zero() : sk.offsets[u];
    out += pad + "\tOFFSET";
    for (int i = 0; i < 3; ++i) {
      out += ' ';
      append_number(out, off[i], opt.precision);
    }
    out += "\n";
    const bool positions = it.joint == 0 || per_joint;
    out += pad + (positions ? "\tCHANNELS 6 Xposition Yposition Zposition" : "\tCHANNELS 3") +
           rot_channels + "\n";
    order.push_back(it.joint);
    for (int s : sites[u]) {
      const Vec3& so = sk.sites[static_cast<std::size_t>(s)].offset;
      out += pad + "\tEnd Site\n" + pad + "\t{\n" + pad + "\t\tOFFSET";
      for (int i = 0; i < 3; ++i) {
        out += ' ';
        append_number(out, so[i], opt.precision);
      }
      out += "\n" + pad + "\t}\n";
    }
    todo.push_back({it.joint, it.depth, true});
    const auto& ch = children[u];
    for (auto c = ch.rbegin(); c != ch.rend(); ++c) todo.push_back({*c, it.depth + 1, false});
  }
  out += "MOTION\nFrames: " + std::to_string(m.num_frames) + "\nFrame Time: ";
  append_number(out, 1.0f / m.fps, 8);
  out += "\n";
  for (int f = 0; f < m.num_frames; ++f) {
    bool first = true;
    for (int j : order) {
      const auto base = static_cast<std::size_t>(f) * J + j;
      if (j == 0 || per_joint) {
        const Vec3 t =
            per_joint ? m.joint_translation[base] : m.root_translation[static_cast<std::size_t>(f)];
        for (int i = 0; i < 3; ++i) {
          if (!first) out += ' ';
          first = false;
          append_number(out, t[i], opt.precision);
        }
      }
      const auto e = euler_deg_from_quat(opt.order, m.rotations[base]);
      for (int i = 0; i < 3; ++i) {
        if (!first) out += ' ';
        first = false;
        append_number(out, e[static_cast<std::size_t>(i)], opt.precision);
      }
    }
    out += '\n';
  }
  return out;
}

void export_bvh(const std::filesystem::path& path, const Skeleton& sk, const Motion& m,
                const BvhExportOptions& opt) {
  const std::string text = write_bvh(sk, m, opt);
  core::write_file_atomic(path, std::as_bytes(std::span(text)));
}

}  // namespace dancecraft::motion
