#include "ingest/importers/import_summary.h"

#include <cstdio>

namespace rfs::ingest {
namespace {

int64_t Total(const std::vector<ImportNote>& notes) {
  int64_t total = 0;
  for (const ImportNote& n : notes) total += n.count;
  return total;
}

std::string Describe(const std::vector<ImportNote>& notes) {
  std::string out;
  for (size_t i = 0; i < notes.size(); ++i) {
    const ImportNote& n = notes[i];
    out += (i == 0 ? "" : "; ") + std::to_string(n.count) + " x " + n.reason;
    if (!n.examples.empty()) {
      out += " (";
      for (size_t k = 0; k < n.examples.size(); ++k)
        out += (k == 0 ? "" : ", ") + n.examples[k];
      if (n.count > static_cast<int64_t>(n.examples.size())) out += ", ...";
      out += ")";
    }
  }
  return out;
}

}  // namespace

void AddImportNote(std::vector<ImportNote>& notes,
                   std::string_view reason,
                   std::string where) {
  for (ImportNote& n : notes) {
    if (n.reason == reason) {
      ++n.count;
      if (n.examples.size() < ImportNote::kMaxExamples && !where.empty())
        n.examples.push_back(std::move(where));
      return;
    }
  }
  ImportNote n;
  n.reason = std::string(reason);
  n.count = 1;
  if (!where.empty()) n.examples.push_back(std::move(where));
  notes.push_back(std::move(n));
}

std::string DescribeSkippedAndAdjusted(
    const std::vector<ImportNote>& skipped,
    const std::vector<ImportNote>& adjusted) {
  std::string out;
  if (skipped.empty()) {
    out += " Nothing was skipped.";
  } else {
    out += " Skipped " + std::to_string(Total(skipped)) +
           " items: " + Describe(skipped) + ".";
  }
  if (!adjusted.empty()) {
    out += " Adjusted " + std::to_string(Total(adjusted)) +
           " items: " + Describe(adjusted) + ".";
  }
  return out;
}

void ImportSummary::AddSkipped(std::string_view reason, std::string where) {
  AddImportNote(skipped, reason, std::move(where));
}

void ImportSummary::AddAdjusted(std::string_view reason, std::string where) {
  AddImportNote(adjusted, reason, std::move(where));
}

int64_t ImportSummary::skipped_count() const { return Total(skipped); }
int64_t ImportSummary::adjusted_count() const { return Total(adjusted); }

void ImportSummary::SawTime(Time t) {
  if (!first_time || t < *first_time) first_time = t;
  if (!last_time || t > *last_time) last_time = t;
}

std::string ImportSummary::ToString() const {
  std::string out = "Imported " + input.string() + " (" + kind + ") into " +
                    bundle.string() + " (" + std::to_string(bundle_bytes) +
                    " bytes, survey id '" + manifest.survey_id.value() + "'): ";
  std::vector<std::string> parts;
  auto count = [&](int64_t n, const char* what) {
    if (n > 0) parts.push_back(std::to_string(n) + " " + what);
  };
  count(frames, "RGB-D frames");
  count(scans, "laser scans");
  count(odometry_poses, "odometry poses");
  count(wheel_encoder_samples, "wheel encoder samples");
  count(groundtruth_poses, "ground-truth poses");
  if (parts.empty()) parts.push_back("no records");
  for (size_t i = 0; i < parts.size(); ++i) {
    if (i > 0) out += i + 1 == parts.size() ? " and " : ", ";
    out += parts[i];
  }
  out += " from " + std::to_string(lines_read) + " input lines";
  if (first_time && last_time) {
    char span[64];
    std::snprintf(span,
                  sizeof(span),
                  " spanning %.3f s",
                  (*last_time - *first_time).seconds());
    out += span;
    out += " from t = " + FormatSeconds(*first_time) + " s";
  }
  out += ".";
  out += DescribeSkippedAndAdjusted(skipped, adjusted);
  return out;
}

}  // namespace rfs::ingest
