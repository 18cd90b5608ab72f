#pragma once
// The fixed train/test split of the in-betweening data. The test part is never trained on.
//  - Bandai-Namco dataset-2 (the LAFAN1 substitute): by take number. The shared subset keeps
//    takes 001, 004, 007, ...; take k (k = (id - 1) / 3) is a test take iff k % 4 == 3, so a
//    quarter of every (content, style) pair is tested and every pair is also trained on.
//  - Dance clips: by clip, held out iff crc32(key) % 4 == 0, where the key is the clip's
//    name, or for partnered clips the smaller of its and its partner's names (both dancers of
//    a couple fall on one side).
//  - Everything else in the transition corpus (Bandai dataset-1) is training material only.
#include <string_view>

#include "dancecraft/motion/library.hpp"

namespace dancecraft::inbetween {

enum class Split { kTrain, kTest, kUnused };
std::string_view split_name(Split split);

// The take number of a Bandai clip name ("bandai-2/walk_active_004" -> 4), or -1.
int bandai_take(std::string_view clip_name);

// Split for the LAFAN1-protocol benchmark on Bandai dataset-2: kUnused for other sources.
Split bandai_split(const motion::ClipInfo& info);
// Split for the dance benchmark (paper setting): kUnused for non-dance clips.
Split dance_split(const motion::ClipInfo& info);
// What training may use: Bandai-2 train takes, Bandai-1, and the training dance clips.
bool trainable(const motion::ClipInfo& info);

}  // namespace dancecraft::inbetween
