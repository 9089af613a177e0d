#include "ingest/internal/members.h"

#include <nlohmann/json.hpp>
#include <set>
#include <vector>

#include "core/qr_landmark.h"
#include "core/text.h"

namespace rfs::ingest::internal {

Status LandmarksMember::Finish() {
  const std::string file(kLandmarksMember);
  if (JsonNestingDepth(text_, kMaxJsonDepth) > kMaxJsonDepth) {
    report_.AddError(file,
                     0,
                     "",
                     "nests arrays and objects deeper than " +
                         std::to_string(kMaxJsonDepth) + " levels");
    return Status::Ok();
  }
  auto j = nlohmann::json::parse(text_, nullptr, false);
  if (j.is_discarded() || !j.is_object() || !j.contains("landmarks") ||
      !j["landmarks"].is_array()) {
    report_.AddError(
        file, 0, "landmarks", "must be a JSON object with a 'landmarks' array");
    return Status::Ok();
  }
  for (const auto& [key, value] : j.items()) {
    if (key != "landmarks") report_.AddError(file, 0, key, "unknown key");
  }
  std::vector<LandmarkEntry> entries;
  std::set<int> ids;
  const auto& list = j["landmarks"];
  for (size_t i = 0; i < list.size(); ++i) {
    const std::string field = "landmarks[" + std::to_string(i) + "]";
    const auto& e = list[i];
    if (!e.is_object() || !e.contains("text") || !e["text"].is_string()) {
      report_.AddError(
          file, 0, field, "must be an object with a 'text' string");
      continue;
    }
    LandmarkEntry entry;
    entry.text = e["text"].get<std::string>();
    for (const auto& [key, value] : e.items()) {
      if (key != "text" && key != "size_m")
        report_.AddError(file, 0, field + "." + key, "unknown key");
    }
    if (e.contains("size_m")) {
      if (!e["size_m"].is_number() || !(e["size_m"].get<double>() > 0) ||
          e["size_m"].get<double>() > 5) {
        report_.AddError(
            file, 0, field + ".size_m", "must be a size in (0, 5] m");
        continue;
      }
      entry.size_m = e["size_m"].get<double>();
    }
    auto parsed = ParseQrLandmark(entry.text);
    if (!parsed.ok()) {
      report_.AddError(
          file,
          0,
          field + ".text",
          parsed.status().message() + " (" + parsed.status().context() + ")");
      continue;
    }
    if (!ids.insert(parsed->id.value()).second) {
      report_.AddError(file,
                       0,
                       field + ".text",
                       "landmark id " + std::to_string(parsed->id.value()) +
                           " appears twice");
      continue;
    }
    entries.push_back(std::move(entry));
  }
  count = static_cast<int64_t>(entries.size());
  if (!report_.ok()) return Status::Ok();
  return sink_.OnLandmarks(entries);
}

}  // namespace rfs::ingest::internal
