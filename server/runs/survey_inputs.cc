#include "server/runs/survey_inputs.h"

#include <span>
#include <string>
#include <type_traits>
#include <vector>

#include "ingest/validation.h"

namespace rfs::server::runs {
namespace {

// Stream S's records as a variant reads them: the stored ones, frames by
// their images' keys, the ground truth the header already holds.
template <typename S>
Status ReadStream(storage::SurveyStore& store,
                  const SurveyInputs& header,
                  std::vector<slam::SurveyRecordOf<S>>& out) {
  const SurveyId& id = header.survey.id;
  if constexpr (std::is_same_v<S, streams::Frames>) {
    RFS_ASSIGN_OR_RETURN(std::vector<StoredFrame> stored,
                         store.Read<streams::Frames>(id));
    out.reserve(stored.size());
    for (StoredFrame& f : stored) {
      out.push_back({f.t, std::move(f.rgb_sha256), std::move(f.depth_sha256)});
    }
  } else if constexpr (std::is_same_v<S, streams::GroundTruth>) {
    out = header.ground_truth();
  } else {
    RFS_ASSIGN_OR_RETURN(out, store.Read<S>(id));
  }
  return Status::Ok();
}

}  // namespace

StatusOr<SurveyInputs> LoadSurveyHeader(storage::Database& db,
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
  RFS_ASSIGN_OR_RETURN(in.records.Of<streams::GroundTruth>(),
                       store.Read<streams::GroundTruth>(id));
  return in;
}

StatusOr<SurveyInputs> LoadSurveyInputs(storage::Database& db,
                                        const SurveyId& id) {
  RFS_ASSIGN_OR_RETURN(SurveyInputs in, LoadSurveyHeader(db, id));
  storage::SurveyStore store(db);
  RFS_ASSIGN_OR_RETURN(in.records,
                       store.ReadStreams<streams::BuiltinStreams>(id));
  RFS_ASSIGN_OR_RETURN(in.landmarks, store.Landmarks(id));
  return in;
}

StatusOr<slam::SurveyData> LoadSurveyData(storage::Database& db,
                                          const SurveyInputs& header,
                                          const slam::VariantInputs& inputs,
                                          storage::FrameStore& frames) {
  const SurveyId& id = header.survey.id;
  storage::SurveyStore store(db);
  slam::SurveyData out;
  out.id = id.value();
  out.rgbd = header.manifest.rgbd;
  out.motion = header.manifest.motion;
  out.laser = header.manifest.laser;
  out.wheels = header.manifest.wheels;
  out.start_pose = header.manifest.start_pose;
  out.groundtruth = header.manifest.groundtruth;
  Status status = Status::Ok();
  slam::SurveyStreams::Visit([&](auto stream) {
    using S = decltype(stream);
    if (status.ok() && inputs.Has<S>()) {
      status = ReadStream<S>(store, header, out.Get<S>());
    }
  });
  RFS_RETURN_IF_ERROR(status);
  if (inputs.landmarks()) {
    RFS_ASSIGN_OR_RETURN(const std::vector<storage::StoredLandmark> all,
                         store.Landmarks(id));
    for (const storage::StoredLandmark& l : all) {
      if (l.size_m) out.landmark_side_m[l.id.value()] = *l.size_m;
    }
  }
  out.read_image = [&frames](const std::string& ref) {
    return frames.Get(ref);
  };
  return out;
}

}  // namespace rfs::server::runs
