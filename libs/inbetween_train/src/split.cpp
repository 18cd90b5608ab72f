#include "dancecraft/inbetween_train/split.hpp"

#include <zlib.h>

#include <charconv>
#include <string>

namespace dancecraft::inbetween {

std::string_view split_name(Split split) {
  switch (split) {
    case Split::kTrain:
      return "train";
    case Split::kTest:
      return "test";
    case Split::kUnused:
      return "unused";
  }
  return "?";
}

int bandai_take(std::string_view clip_name) {
  const auto underscore = clip_name.rfind('_');
  if (underscore == std::string_view::npos || underscore + 1 >= clip_name.size()) return -1;
  const std::string_view digits = clip_name.substr(underscore + 1);
  int take = -1;
  const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), take);
  if (ec != std::errc{} || end != digits.data() + digits.size() || take < 1) return -1;
  return take;
}

Split bandai_split(const motion::ClipInfo& info) {
  if (info.source != "bandai-2") return Split::kUnused;
  const int take = bandai_take(info.name);
  if (take < 0) return Split::kUnused;
  return ((take - 1) / 3) % 4 == 3 ? Split::kTest : Split::kTrain;
}

Split dance_split(const motion::ClipInfo& info) {
  if (info.kind != motion::ClipKind::kDance) return Split::kUnused;
  const std::string& key =
      !info.partner.empty() && info.partner < info.name ? info.partner : info.name;
  const auto crc =
      crc32(0L, reinterpret_cast<const Bytef*>(key.data()), static_cast<uInt>(key.size()));
  return crc % 4 == 0 ? Split::kTest : Split::kTrain;
}

bool trainable(const motion::ClipInfo& info) {
  if (info.source == "bandai-2") return bandai_split(info) == Split::kTrain;
  if (info.kind == motion::ClipKind::kDance) return dance_split(info) == Split::kTrain;
  return info.kind == motion::ClipKind::kTransitionCorpus;
}

}  // namespace dancecraft::inbetween
