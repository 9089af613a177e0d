#include "ingest/validation.h"

#include "core/text.h"

namespace rfs::ingest {

std::string ValidationIssue::ToString() const {
  std::string out = severity == Severity::kWarning ? "warning: " : "";
  out += file.empty() ? "bundle" : file;
  if (line > 0) out += ":" + std::to_string(line);
  if (!field.empty()) out += ":" + field;
  out += ": " + message;
  return out;
}

void ValidationReport::Add(ValidationIssue issue) {
  // Messages quote the input; a report is shown and stored as text, so
  // whatever bytes the input held are escaped here, once.
  issue.file = EscapeBytes(issue.file);
  issue.field = EscapeBytes(issue.field);
  issue.message = EscapeBytes(issue.message);
  if (issue.severity == Severity::kError) {
    ++error_count_;
  } else {
    ++warning_count_;
  }
  if (issues_.size() < max_issues_) issues_.push_back(std::move(issue));
}

void ValidationReport::AddError(std::string file,
                                int64_t line,
                                std::string field,
                                std::string message) {
  Add({Severity::kError,
       std::move(file),
       line,
       std::move(field),
       std::move(message)});
}

void ValidationReport::AddWarning(std::string file,
                                  int64_t line,
                                  std::string field,
                                  std::string message) {
  Add({Severity::kWarning,
       std::move(file),
       line,
       std::move(field),
       std::move(message)});
}

void ValidationReport::AddStatus(const std::string& file,
                                 int64_t line,
                                 const Status& status) {
  if (status.ok()) return;
  if (status.code() == StatusCode::kDataLoss) data_loss_ = true;
  AddError(file, line, status.context(), status.message());
}

Status ValidationReport::ToStatus() const {
  if (ok()) return Status::Ok();
  const ValidationIssue* first = nullptr;
  for (const auto& issue : issues_) {
    if (issue.severity == Severity::kError) {
      first = &issue;
      break;
    }
  }
  std::string message = first != nullptr ? first->ToString() : "invalid bundle";
  if (error_count_ > 1) {
    message += " (and " + std::to_string(error_count_ - 1) + " more error" +
               (error_count_ > 2 ? "s" : "") + ")";
  }
  return Status(
      data_loss_ ? StatusCode::kDataLoss : StatusCode::kInvalidArgument,
      std::move(message));
}

std::string ValidationReport::ToString() const {
  std::string out;
  for (const auto& issue : issues_) out += issue.ToString() + "\n";
  const int64_t shown = static_cast<int64_t>(issues_.size());
  if (error_count_ + warning_count_ > shown) {
    out += "... " + std::to_string(error_count_ + warning_count_ - shown) +
           " more not shown\n";
  }
  out += std::to_string(error_count_) +
         (error_count_ == 1 ? " error, " : " errors, ") +
         std::to_string(warning_count_) +
         (warning_count_ == 1 ? " warning" : " warnings") + "\n";
  return out;
}

}  // namespace rfs::ingest
