#include "server/runs/survey_inputs.h"

#include <span>
#include <string>

#include "ingest/validation.h"

namespace rfs::server::runs {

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
  RFS_ASSIGN_OR_RETURN(in.commands, store.Read<streams::Commands>(id));
  RFS_ASSIGN_OR_RETURN(in.odometry, store.Read<streams::Odometry>(id));
  RFS_ASSIGN_OR_RETURN(in.odometry_poses,
                       store.Read<streams::OdometryPoses>(id));
  RFS_ASSIGN_OR_RETURN(in.wheel_encoders,
                       store.Read<streams::WheelEncoders>(id));
  RFS_ASSIGN_OR_RETURN(in.frames, store.Read<streams::Frames>(id));
  RFS_ASSIGN_OR_RETURN(in.scans, store.Read<streams::Scans>(id));
  RFS_ASSIGN_OR_RETURN(in.wifi, store.Read<streams::Wifi>(id));
  RFS_ASSIGN_OR_RETURN(in.ground_truth, store.Read<streams::GroundTruth>(id));
  RFS_ASSIGN_OR_RETURN(in.landmarks, store.Landmarks(id));
  return in;
}

slam::SurveyData ToSurveyData(const SurveyInputs& in,
                              const std::vector<slam::SurveyStream>& streams,
                              storage::FrameStore& frames) {
  slam::SurveyData out;
  out.id = in.survey.id.value();
  out.rgbd = in.manifest.rgbd;
  out.motion = in.manifest.motion;
  out.laser = in.manifest.laser;
  out.wheels = in.manifest.wheels;
  out.start_pose = in.manifest.start_pose;
  out.groundtruth = in.manifest.groundtruth;
  using S = slam::SurveyStream;
  for (const S s : streams) {
    switch (s) {
      case S::kCommands:
        out.commands = in.commands;
        break;
      case S::kOdometry:
        out.odometry = in.odometry;
        break;
      case S::kOdometryPoses:
        out.odometry_poses = in.odometry_poses;
        break;
      case S::kWheelEncoders:
        out.wheel_encoders = in.wheel_encoders;
        break;
      case S::kFrames:
        out.frames.reserve(in.frames.size());
        for (const StoredFrame& f : in.frames) {
          out.frames.push_back({f.t, f.rgb_sha256, f.depth_sha256});
        }
        break;
      case S::kScans:
        out.scans = in.scans;
        break;
      case S::kGroundTruth:
        out.ground_truth = in.ground_truth;
        break;
      case S::kLandmarks:
        for (const storage::StoredLandmark& l : in.landmarks) {
          if (l.size_m) out.landmark_side_m[l.id.value()] = *l.size_m;
        }
        break;
    }
  }
  out.read_image = [&frames](const std::string& ref) {
    return frames.Get(ref);
  };
  return out;
}

}  // namespace rfs::server::runs
