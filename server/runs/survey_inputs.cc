#include "server/runs/survey_inputs.h"

#include <span>
#include <string>

#include "ingest/validation.h"

namespace rfs::server::runs {
namespace {

template <typename T>
auto AppendTo(std::vector<T>& out) {
  return [&out](std::span<const T> batch) {
    out.insert(out.end(), batch.begin(), batch.end());
    return Status::Ok();
  };
}

}  // namespace

StatusOr<SurveyInputs> LoadSurveyInputs(storage::Database& db,
                                        const SurveyId& id) {
  storage::SurveyStore store(db);
  RFS_ASSIGN_OR_RETURN(std::optional<storage::SurveyRecord> record,
                       store.Find(id));
  if (!record) return NotFoundError("no survey '" + id.value() + "'");
  SurveyInputs in;
  in.survey = std::move(*record);
  ingest::ValidationReport report;
  auto manifest = ingest::ParseManifest(in.survey.manifest_json, report);
  if (!manifest.ok()) {
    return DataLossError("the stored manifest of survey '" + id.value() +
                         "' does not parse: " + manifest.status().message());
  }
  in.manifest = std::move(*manifest);
  const storage::TimeRange all;
  RFS_RETURN_IF_ERROR(store.ForEachCommand(id, all, AppendTo(in.commands)));
  RFS_RETURN_IF_ERROR(store.ForEachOdometry(id, all, AppendTo(in.odometry)));
  RFS_RETURN_IF_ERROR(
      store.ForEachOdometryPose(id, all, AppendTo(in.odometry_poses)));
  RFS_RETURN_IF_ERROR(
      store.ForEachWheelEncoder(id, all, AppendTo(in.wheel_encoders)));
  RFS_RETURN_IF_ERROR(store.ForEachFrame(id, all, AppendTo(in.frames)));
  RFS_RETURN_IF_ERROR(store.ForEachScan(id, all, AppendTo(in.scans)));
  RFS_RETURN_IF_ERROR(store.ForEachWifiScan(id, all, AppendTo(in.wifi)));
  RFS_RETURN_IF_ERROR(
      store.ForEachGroundTruth(id, all, AppendTo(in.ground_truth)));
  RFS_ASSIGN_OR_RETURN(in.landmarks, store.Landmarks(id));
  return in;
}

}  // namespace rfs::server::runs
