#include "ingest/importers/internal/import_writer.h"

namespace rfs::ingest::internal {
namespace {

// Rows per writer call: large enough to amortise the call, small enough that
// a batch of 682-beam scans stays around a megabyte.
constexpr size_t kBatchRecords = 256;

// The widest beam spacing ReadBundle accepts in scans.csv (bundle_reader.cc);
// checked here so that an import never writes a bundle the reader refuses.

}  // namespace

ImportWriter::ImportWriter(std::filesystem::path output,
                           Manifest manifest,
                           BundleWriterOptions options,
                           ImportSummary& summary)
    : output_(std::move(output)),
      manifest_(std::move(manifest)),
      options_(std::move(options)),
      summary_(summary) {}

Status ImportWriter::Start(Time start_time) {
  if (writer_ != nullptr) return Status::Ok();
  return Open(start_time);
}

Status ImportWriter::Open(Time first) {
  manifest_.start_time = first;
  RFS_ASSIGN_OR_RETURN(writer_,
                       BundleWriter::Create(output_, manifest_, options_));
  return Status::Ok();
}

Status ImportWriter::Flush() {
  if (!scans_.empty())
    RFS_RETURN_IF_ERROR(writer_->Write<streams::Scans>(scans_));
  if (!odometry_poses_.empty())
    RFS_RETURN_IF_ERROR(
        writer_->Write<streams::OdometryPoses>(odometry_poses_));
  if (!groundtruth_.empty())
    RFS_RETURN_IF_ERROR(writer_->Write<streams::GroundTruth>(groundtruth_));
  if (!wheel_encoders_.empty())
    RFS_RETURN_IF_ERROR(
        writer_->Write<streams::WheelEncoders>(wheel_encoders_));
  scans_.clear();
  odometry_poses_.clear();
  groundtruth_.clear();
  wheel_encoders_.clear();
  return Status::Ok();
}

Status ImportWriter::AddScan(Scan2d scan) {
  if (!(scan.angle_increment_rad > 0) ||
      scan.angle_increment_rad > streams::kMaxAngleIncrementRad) {
    return InvalidArgumentError(
        std::to_string(scan.ranges_m.size()) + " beams lie " +
        std::to_string(scan.angle_increment_rad) +
        " rad apart; the bundle format allows at most 0.5 rad");
  }
  if (writer_ == nullptr) RFS_RETURN_IF_ERROR(Open(scan.t));
  summary_.SawTime(scan.t);
  ++summary_.scans;
  scans_.push_back(std::move(scan));
  return scans_.size() >= kBatchRecords ? Flush() : Status::Ok();
}

Status ImportWriter::AddOdometryPose(const OdometryPose& pose) {
  if (writer_ == nullptr) RFS_RETURN_IF_ERROR(Open(pose.t));
  summary_.SawTime(pose.t);
  ++summary_.odometry_poses;
  odometry_poses_.push_back(pose);
  return odometry_poses_.size() >= kBatchRecords ? Flush() : Status::Ok();
}

Status ImportWriter::AddGroundTruth(const GroundTruthPose& pose) {
  if (writer_ == nullptr) RFS_RETURN_IF_ERROR(Open(pose.t));
  summary_.SawTime(pose.t);
  ++summary_.groundtruth_poses;
  groundtruth_.push_back(pose);
  return groundtruth_.size() >= kBatchRecords ? Flush() : Status::Ok();
}

Status ImportWriter::AddWheelEncoders(const WheelEncoderSample& sample) {
  if (writer_ == nullptr) RFS_RETURN_IF_ERROR(Open(sample.t));
  summary_.SawTime(sample.t);
  ++summary_.wheel_encoder_samples;
  wheel_encoders_.push_back(sample);
  return wheel_encoders_.size() >= kBatchRecords ? Flush() : Status::Ok();
}

Status ImportWriter::AddFrameFiles(Time t,
                                   const std::filesystem::path& rgb_file,
                                   const std::filesystem::path& depth_file) {
  if (writer_ == nullptr) RFS_RETURN_IF_ERROR(Open(t));
  RFS_RETURN_IF_ERROR(writer_->AddFrameFiles(t, rgb_file, depth_file));
  summary_.SawTime(t);
  ++summary_.frames;
  return Status::Ok();
}

Status ImportWriter::Finish() {
  if (writer_ == nullptr) {
    return InvalidArgumentError(
        "the input holds no records to import; no bundle was written",
        summary_.input.string());
  }
  RFS_RETURN_IF_ERROR(Flush());
  RFS_ASSIGN_OR_RETURN(summary_.manifest, writer_->Finish());
  writer_.reset();
  std::error_code ec;
  const auto size = std::filesystem::file_size(output_, ec);
  summary_.bundle_bytes = ec ? 0 : static_cast<uint64_t>(size);
  summary_.bundle = output_;
  return Status::Ok();
}

}  // namespace rfs::ingest::internal
