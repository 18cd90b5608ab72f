#include "dancecraft/analysis_train/corpus.hpp"

#include <algorithm>
#include <nlohmann/json.hpp>

#include "dancecraft/core/error.hpp"
#include "dancecraft/core/file_io.hpp"

namespace dancecraft::analysis {

std::vector<CorpusItem> load_corpus(const std::filesystem::path& manifest) {
  const nlohmann::json j = nlohmann::json::parse(core::read_file(manifest), nullptr, false);
  if (j.is_discarded() || !j.is_object() || !j.contains("items") || !j["items"].is_array())
    fail(manifest.string(), "not a corpus manifest (needs an \"items\" array)");
  std::vector<CorpusItem> out;
  std::size_t index = 0;
  for (const auto& i : j["items"]) {
    ++index;
    const std::string where = manifest.string() + ": item " + std::to_string(index);
    try {
      CorpusItem c;
      c.id = i.value("id", "");
      c.kind = i.at("kind").get<std::string>();
      c.split = i.at("split").get<std::string>();
      c.source = i.value("source", "");
      c.family = i.value("family", "");
      c.path = i.at("path").get<std::string>();
      if (c.path.is_relative()) c.path = manifest.parent_path() / c.path;
      const std::string t = i.value("music_type", "none");
      c.type = t == "fast" ? MusicType::kFast : t == "slow" ? MusicType::kSlow : MusicType::kNone;
      c.pace_known = c.type != MusicType::kNone;
      c.is_music = c.pace_known || t == "music";
      if (i.contains("tempo_map") && i["tempo_map"].is_array())
        for (const auto& seg : i["tempo_map"])
          c.tempo_map.emplace_back(seg.at(0).get<double>(), seg.at(1).get<double>());
      std::sort(c.tempo_map.begin(), c.tempo_map.end());
      if (i.contains("duration_s") && i["duration_s"].is_number())
        c.duration_s = i["duration_s"].get<double>();
      if (c.is_music) {
        c.onset_s =
            i.contains("onset_s") && i["onset_s"].is_number() ? i["onset_s"].get<double>() : 0.0;
        c.offset_s = i.contains("offset_s") && i["offset_s"].is_number()
                         ? i["offset_s"].get<double>()
                         : 1e12;
      }
      c.meter = i.contains("meter") && i["meter"].is_string() ? i["meter"].get<std::string>() : "";
      if (i.contains("category") && i["category"].is_string()) {
        c.category = i["category"].get<std::string>();
      } else if (c.kind == "mix") {
        c.category =
            "mix:" +
            (i.contains("mix") && i["mix"].is_string() ? i["mix"].get<std::string>() : "other");
      } else if (c.kind == "music") {
        c.category = c.source == "mma"                               ? "groove"
                     : c.source == "openmsx"                         ? "song"
                     : c.source.starts_with("wesnoth")               ? "produced"
                     : c.source.starts_with("shared/audio-examples") ? "recording"
                                                                     : c.source;
      } else {
        c.category = c.kind;
      }
      const std::string change = i.contains("tempo_change") && i["tempo_change"].is_string()
                                     ? i["tempo_change"].get<std::string>()
                                     : "none";
      c.steady = c.kind == "music" && c.is_music && change == "none" && c.tempo_map.size() <= 1;
      out.push_back(std::move(c));
    } catch (const nlohmann::json::exception& e) {
      fail(where, std::string("malformed: ") + e.what());
    }
  }
  return out;
}

std::optional<bool> music_at(const CorpusItem& item, double t, double margin_s) {
  if (!item.is_music || item.onset_s < 0) return false;
  if (std::abs(t - item.onset_s) < margin_s || std::abs(t - item.offset_s) < margin_s)
    return std::nullopt;
  return t >= item.onset_s && t < item.offset_s;
}

std::optional<MusicType> type_at(const CorpusItem& item, double t, double margin_s) {
  const auto music = music_at(item, t, margin_s);
  if (!music) return std::nullopt;
  if (!*music) return MusicType::kNone;
  if (!item.pace_known) return std::nullopt;
  return item.type;
}

std::optional<double> tempo_over(const CorpusItem& item, double t, double window_s) {
  if (item.tempo_map.empty() || item.onset_s < 0) return std::nullopt;
  const double a = t - window_s;
  if (a < item.onset_s || t > item.offset_s) return std::nullopt;
  // The segment holding a must also hold t.
  std::optional<double> bpm;
  for (std::size_t k = 0; k < item.tempo_map.size(); ++k) {
    const double from = item.tempo_map[k].first;
    const double to = k + 1 < item.tempo_map.size() ? item.tempo_map[k + 1].first : 1e300;
    if (a >= from && a < to) {
      if (t > to) return std::nullopt;
      bpm = item.tempo_map[k].second;
    }
  }
  return bpm;
}

std::uint32_t family_hash(const CorpusItem& item) {
  std::uint32_t h = 2166136261u;
  for (char c : (item.family.empty() ? item.id : item.family))
    h = (h ^ static_cast<unsigned char>(c)) * 16777619u;
  return h;
}

}  // namespace dancecraft::analysis
