#include "server/runs/survey_inputs.h"

#include <span>
#include <string>

#include "ingest/validation.h"

namespace rfs::server::runs {
namespace {

template <typename Stream, typename Records>
Status ReadInto(storage::SurveyStore& store, const SurveyId& id, Records& out) {
  RFS_ASSIGN_OR_RETURN(out, store.Read<Stream>(id));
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
  RFS_ASSIGN_OR_RETURN(in.ground_truth, store.Read<streams::GroundTruth>(id));
  return in;
}

StatusOr<SurveyInputs> LoadSurveyInputs(storage::Database& db,
                                        const SurveyId& id) {
  RFS_ASSIGN_OR_RETURN(SurveyInputs in, LoadSurveyHeader(db, id));
  storage::SurveyStore store(db);
  RFS_ASSIGN_OR_RETURN(in.commands, store.Read<streams::Commands>(id));
  RFS_ASSIGN_OR_RETURN(in.odometry, store.Read<streams::Odometry>(id));
  RFS_ASSIGN_OR_RETURN(in.odometry_poses,
                       store.Read<streams::OdometryPoses>(id));
  RFS_ASSIGN_OR_RETURN(in.wheel_encoders,
                       store.Read<streams::WheelEncoders>(id));
  RFS_ASSIGN_OR_RETURN(in.frames, store.Read<streams::Frames>(id));
  RFS_ASSIGN_OR_RETURN(in.scans, store.Read<streams::Scans>(id));
  RFS_ASSIGN_OR_RETURN(in.wifi, store.Read<streams::Wifi>(id));
  RFS_ASSIGN_OR_RETURN(in.landmarks, store.Landmarks(id));
  return in;
}

StatusOr<slam::SurveyData> LoadSurveyData(
    storage::Database& db,
    const SurveyInputs& header,
    const std::vector<slam::SurveyStream>& streams,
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
  using S = slam::SurveyStream;
  for (const S s : streams) {
    switch (s) {
      case S::kCommands:
        RFS_RETURN_IF_ERROR(
            ReadInto<streams::Commands>(store, id, out.commands));
        break;
      case S::kOdometry:
        RFS_RETURN_IF_ERROR(
            ReadInto<streams::Odometry>(store, id, out.odometry));
        break;
      case S::kOdometryPoses:
        RFS_RETURN_IF_ERROR(
            ReadInto<streams::OdometryPoses>(store, id, out.odometry_poses));
        break;
      case S::kWheelEncoders:
        RFS_RETURN_IF_ERROR(
            ReadInto<streams::WheelEncoders>(store, id, out.wheel_encoders));
        break;
      case S::kFrames: {
        RFS_ASSIGN_OR_RETURN(std::vector<StoredFrame> stored,
                             store.Read<streams::Frames>(id));
        out.frames.reserve(stored.size());
        for (StoredFrame& f : stored) {
          out.frames.push_back(
              {f.t, std::move(f.rgb_sha256), std::move(f.depth_sha256)});
        }
        break;
      }
      case S::kScans:
        RFS_RETURN_IF_ERROR(ReadInto<streams::Scans>(store, id, out.scans));
        break;
      case S::kGroundTruth:
        out.ground_truth = header.ground_truth;
        break;
      case S::kLandmarks: {
        RFS_ASSIGN_OR_RETURN(const std::vector<storage::StoredLandmark> all,
                             store.Landmarks(id));
        for (const storage::StoredLandmark& l : all) {
          if (l.size_m) out.landmark_side_m[l.id.value()] = *l.size_m;
        }
        break;
      }
    }
  }
  out.read_image = [&frames](const std::string& ref) {
    return frames.Get(ref);
  };
  return out;
}

}  // namespace rfs::server::runs
