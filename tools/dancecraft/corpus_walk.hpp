#pragma once
// What the two training commands share: one corpus item walked through a fresh Analyzer hop by
// hop, and many items walked on a few threads with a progress line.
#include <cstddef>
#include <functional>
#include <memory>
#include <span>

#include "dancecraft/analysis/analyzer.hpp"
#include "dancecraft/analysis_train/corpus.hpp"

namespace dancecraft::cli {

// Feeds the item to a fresh Analyzer in blocks of `block_s` seconds (at most one hop each) and
// calls on_hop after every block that completed a hop. An item that cannot be decoded gets a
// line on stderr naming the file and no hops, so the caller's tally skips it. `level_lufs`
// other than 0 first sets the item to that integrated loudness (analysis::at_loudness).
void walk_item(
    const analysis::CorpusItem& item, const std::shared_ptr<const analysis::AnalyzerModels>& models,
    double block_s,
    const std::function<void(const analysis::Analyzer&, const analysis::Descriptor&)>& on_hop,
    float level_lufs = 0);

// The one extra level (LUFS) an item is also gathered at by the trainers' --levels: picked by
// the FNV-1a of its id alone, so a style's two tempi get different levels. 0 when `levels` is
// empty (as rendered only).
float extra_level(const analysis::CorpusItem& item, std::span<const float> levels);

// Runs work(k) for every k in [0, n) on `jobs` threads, with "[done/n] seconds" on stderr.
void for_each_item(std::size_t n, int jobs, const std::function<void(std::size_t)>& work);

}  // namespace dancecraft::cli
