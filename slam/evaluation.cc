#include "slam/evaluation.h"

#include <Eigen/SVD>
#include <algorithm>
#include <charconv>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <span>
#include <tuple>

#include "slam/internal/text_fields.h"

namespace rfs::slam {
namespace {

Status CheckOrdered(const Trajectory& trajectory, std::string_view what) {
  for (size_t i = 1; i < trajectory.size(); ++i) {
    if (!(trajectory[i].t > trajectory[i - 1].t)) {
      return InvalidArgumentError(
          std::string(what) + " pose " + std::to_string(i) + " at " +
          FormatSeconds(trajectory[i].t) + " s is not after the one before");
    }
  }
  return Status::Ok();
}

// TUM's find_closest_index, ported as it is: a binary search that keeps the
// best element it has visited. On a sorted list that is the nearest one,
// with the script's own way of breaking ties, which the RPE pairing inherits.
template <typename T>
size_t FindClosestIndex(const std::vector<T>& list, T t) {
  size_t beginning = 0;
  auto distance = [](T a, T b) { return a > b ? a - b : b - a; };
  T difference = distance(list[0], t);
  size_t best = 0;
  size_t end = list.size();
  while (beginning < end) {
    const size_t middle = (end + beginning) / 2;
    if (distance(list[middle], t) < difference) {
      difference = distance(list[middle], t);
      best = middle;
    }
    if (t == list[middle]) return middle;
    if (list[middle] > t) {
      end = middle;
    } else {
      beginning = middle + 1;
    }
  }
  return best;
}

double RotationAngle(const Eigen::Matrix3d& r) {
  return std::acos(std::clamp((r.trace() - 1.0) / 2.0, -1.0, 1.0));
}

std::string FormatStats(const ErrorStats& s, double scale, const char* unit) {
  char buffer[256];
  std::snprintf(buffer,
                sizeof(buffer),
                "rmse %.6g %s, mean %.6g, median %.6g, std %.6g, min %.6g, "
                "max %.6g",
                s.rmse * scale,
                unit,
                s.mean * scale,
                s.median * scale,
                s.std * scale,
                s.min * scale,
                s.max * scale);
  return buffer;
}

}  // namespace

Trajectory TrajectoryFromPoses2d(const std::vector<OdometryPose>& poses) {
  Trajectory out;
  out.reserve(poses.size());
  for (const OdometryPose& p : poses) {
    out.push_back({p.t, Rigid3d::FromRigid2(p.odom_T_base)});
  }
  return out;
}

Trajectory TrajectoryFromGroundTruth(
    const std::vector<GroundTruthPose>& poses) {
  Trajectory out;
  out.reserve(poses.size());
  for (const GroundTruthPose& p : poses) {
    out.push_back({p.t, p.reference_T_body});
  }
  return out;
}

StatusOr<Trajectory> ParseTumTrajectory(std::string_view text,
                                        std::string_view name) {
  static constexpr const char* kFieldNames[8] = {
      "timestamp", "tx", "ty", "tz", "qx", "qy", "qz", "qw"};
  Trajectory trajectory;
  const auto parse_line =
      [&](const std::string& context,
          const std::vector<std::string_view>& fields) -> Status {
    RFS_RETURN_IF_ERROR(internal::CheckFieldCount(
        fields.size(), 8, "timestamp tx ty tz qx qy qz qw", context));
    StatusOr<Time> t = ParseSeconds(fields[0]);
    if (!t.ok()) {
      return InvalidArgumentError(t.status().message(),
                                  context + ": timestamp");
    }
    // tx ty tz qx qy qz qw.
    RFS_ASSIGN_OR_RETURN(
        const std::vector<double> v,
        internal::ParseFiniteFields(std::span(fields).subspan(1),
                                    std::span(kFieldNames).subspan(1),
                                    context));
    const Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);
    if (q.norm() < 1e-9) {
      return InvalidArgumentError("zero quaternion", context + ": qx..qw");
    }
    if (!trajectory.empty() && !(*t > trajectory.back().t)) {
      return InvalidArgumentError("timestamp is not after the previous line's",
                                  context + ": timestamp");
    }
    trajectory.push_back({*t, Rigid3d(Eigen::Vector3d(v[0], v[1], v[2]), q)});
    return Status::Ok();
  };
  RFS_RETURN_IF_ERROR(
      internal::ForEachFieldLine(text, name, /*commas=*/true, parse_line));
  return trajectory;
}

std::string FormatTumTrajectory(const Trajectory& trajectory) {
  std::string out;
  out.reserve(trajectory.size() * 160);
  char buffer[256];
  for (const StampedPose& p : trajectory) {
    Eigen::Quaterniond q = p.frame_T_body.rotation();
    if (q.w() < 0) q.coeffs() = -q.coeffs();
    const Eigen::Vector3d& t = p.frame_T_body.translation();
    std::snprintf(buffer,
                  sizeof(buffer),
                  " %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n",
                  t.x(),
                  t.y(),
                  t.z(),
                  q.x(),
                  q.y(),
                  q.z(),
                  q.w());
    out += FormatSeconds(p.t);
    out += buffer;
  }
  return out;
}

std::vector<std::pair<size_t, size_t>> AssociateByTime(
    const Trajectory& first,
    const Trajectory& second,
    const AssociationOptions& options) {
  // (difference, first time, second time, first index, second index).
  std::vector<std::tuple<int64_t, int64_t, int64_t, size_t, size_t>> candidates;
  const int64_t max_ns = options.max_difference.ns();
  size_t lo = 0;
  for (size_t i = 0; i < first.size(); ++i) {
    const int64_t a = first[i].t.ns();
    // The second trajectory's shifted times increase, so the window of
    // candidates slides forward with i.
    while (lo < second.size() &&
           (second[lo].t.ns() + options.offset.ns()) <= a - max_ns) {
      ++lo;
    }
    for (size_t j = lo; j < second.size(); ++j) {
      const int64_t b = second[j].t.ns() + options.offset.ns();
      if (b >= a + max_ns) break;
      const int64_t diff = a > b ? a - b : b - a;
      if (diff < max_ns) {
        candidates.emplace_back(diff, a, second[j].t.ns(), i, j);
      }
    }
  }
  std::sort(candidates.begin(), candidates.end());
  std::vector<bool> used_first(first.size(), false);
  std::vector<bool> used_second(second.size(), false);
  std::vector<std::pair<size_t, size_t>> matches;
  for (const auto& [diff, a, b, i, j] : candidates) {
    if (used_first[i] || used_second[j]) continue;
    used_first[i] = true;
    used_second[j] = true;
    matches.emplace_back(i, j);
  }
  std::sort(matches.begin(), matches.end());
  return matches;
}

StatusOr<Alignment> ParseAlignment(std::string_view text) {
  if (text == "none") return Alignment::kNone;
  if (text == "se2") return Alignment::kSe2;
  if (text == "se3") return Alignment::kSe3;
  if (text == "origin") return Alignment::kOrigin;
  return InvalidArgumentError("unknown alignment '" + std::string(text) +
                              "' (expected se3, se2, origin or none)");
}

std::string_view AlignmentName(Alignment alignment) {
  switch (alignment) {
    case Alignment::kNone:
      return "none";
    case Alignment::kSe2:
      return "se2";
    case Alignment::kSe3:
      return "se3";
    case Alignment::kOrigin:
      return "origin";
  }
  return "?";
}

ErrorStats ComputeErrorStats(std::vector<double> errors) {
  ErrorStats s;
  s.count = static_cast<int64_t>(errors.size());
  if (errors.empty()) return s;
  const double n = static_cast<double>(errors.size());
  double sum = 0, sum_sq = 0;
  for (double e : errors) {
    sum += e;
    sum_sq += e * e;
  }
  s.mean = sum / n;
  s.rmse = std::sqrt(sum_sq / n);
  double var = 0;
  for (double e : errors) var += (e - s.mean) * (e - s.mean);
  s.std = std::sqrt(var / n);
  std::sort(errors.begin(), errors.end());
  s.min = errors.front();
  s.max = errors.back();
  const size_t m = errors.size() / 2;
  s.median =
      errors.size() % 2 == 1 ? errors[m] : 0.5 * (errors[m - 1] + errors[m]);
  return s;
}

std::string AteResult::Summary() const {
  return "ATE (" + std::to_string(matches.size()) +
         " pairs): " + FormatStats(translation_m, 1.0, "m");
}

StatusOr<AteResult> ComputeAte(const Trajectory& estimate,
                               const Trajectory& ground_truth,
                               const AteOptions& options) {
  RFS_RETURN_IF_ERROR(CheckOrdered(estimate, "estimate"));
  RFS_RETURN_IF_ERROR(CheckOrdered(ground_truth, "ground truth"));
  if (!(options.scale > 0) || !std::isfinite(options.scale)) {
    return InvalidArgumentError("scale must be positive and finite, not " +
                                std::to_string(options.scale));
  }
  AteResult result;
  // associate(first = ground truth, second = estimate) in evaluate_ate.py.
  const auto gt_est =
      AssociateByTime(ground_truth, estimate, options.association);
  if (gt_est.size() < 2) {
    return InvalidArgumentError(
        "only " + std::to_string(gt_est.size()) +
        " estimate poses have a ground-truth pose within " +
        std::to_string(options.association.max_difference.seconds()) +
        " s; at least 2 are needed (wrong files, or times in other units?)");
  }
  const size_t n = gt_est.size();
  Eigen::Matrix3Xd model(3, n), data(3, n);  // model: estimate, data: gt.
  for (size_t k = 0; k < n; ++k) {
    model.col(k) =
        options.scale * estimate[gt_est[k].second].frame_T_body.translation();
    data.col(k) = ground_truth[gt_est[k].first].frame_T_body.translation();
  }
  const Eigen::Vector3d model_mean = model.rowwise().mean();
  const Eigen::Vector3d data_mean = data.rowwise().mean();
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  switch (options.alignment) {
    case Alignment::kNone:
      break;
    case Alignment::kSe3: {
      // Horn / Kabsch as evaluate_ate.py's align(): W = sum m_c d_c^T,
      // U D Vh = svd(W^T), rot = U S Vh with S flipping the last axis when
      // det(U) det(Vh) < 0.
      const Eigen::Matrix3Xd mc = model.colwise() - model_mean;
      const Eigen::Matrix3Xd dc = data.colwise() - data_mean;
      const Eigen::Matrix3d w = mc * dc.transpose();
      Eigen::JacobiSVD<Eigen::Matrix3d> svd(
          w.transpose(), Eigen::ComputeFullU | Eigen::ComputeFullV);
      const Eigen::Matrix3d u = svd.matrixU();
      const Eigen::Matrix3d vh = svd.matrixV().transpose();
      Eigen::Matrix3d s = Eigen::Matrix3d::Identity();
      if (u.determinant() * vh.determinant() < 0) s(2, 2) = -1;
      rotation = u * s * vh;
      translation = data_mean - rotation * model_mean;
      break;
    }
    case Alignment::kSe2: {
      double sin_sum = 0, cos_sum = 0;
      for (size_t k = 0; k < n; ++k) {
        const Eigen::Vector2d m = (model.col(k) - model_mean).head<2>();
        const Eigen::Vector2d d = (data.col(k) - data_mean).head<2>();
        sin_sum += m.x() * d.y() - m.y() * d.x();
        cos_sum += m.x() * d.x() + m.y() * d.y();
      }
      const double yaw = std::atan2(sin_sum, cos_sum);
      rotation = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).matrix();
      translation = data_mean - rotation * model_mean;
      translation.z() = 0;
      break;
    }
    case Alignment::kOrigin: {
      const Rigid3d& gt0 = ground_truth[gt_est[0].first].frame_T_body;
      const Rigid3d& est0 = estimate[gt_est[0].second].frame_T_body;
      rotation = (gt0.rotation() * est0.rotation().inverse()).matrix();
      translation = data.col(0) - rotation * model.col(0);
      break;
    }
  }
  result.ground_truth_T_estimate =
      Rigid3d(translation, Eigen::Quaterniond(rotation));
  result.errors_m.reserve(n);
  for (size_t k = 0; k < n; ++k) {
    const Eigen::Vector3d aligned = rotation * model.col(k) + translation;
    result.errors_m.push_back((aligned - data.col(k)).norm());
    result.matches.emplace_back(gt_est[k].second, gt_est[k].first);
  }
  result.aligned_estimate.reserve(estimate.size());
  const Eigen::Quaterniond q(rotation);
  for (const StampedPose& p : estimate) {
    result.aligned_estimate.push_back(
        {p.t,
         Rigid3d(rotation * (options.scale * p.frame_T_body.translation()) +
                     translation,
                 q * p.frame_T_body.rotation())});
  }
  result.translation_m = ComputeErrorStats(result.errors_m);
  return result;
}

StatusOr<DeltaUnit> ParseDeltaUnit(std::string_view text) {
  if (text == "s") return DeltaUnit::kSeconds;
  if (text == "m") return DeltaUnit::kMeters;
  if (text == "rad") return DeltaUnit::kRadians;
  if (text == "f" || text == "frames") return DeltaUnit::kFrames;
  return InvalidArgumentError("unknown delta unit '" + std::string(text) +
                              "' (expected s, m, rad or frames)");
}

std::string_view DeltaUnitName(DeltaUnit unit) {
  switch (unit) {
    case DeltaUnit::kSeconds:
      return "s";
    case DeltaUnit::kMeters:
      return "m";
    case DeltaUnit::kRadians:
      return "rad";
    case DeltaUnit::kFrames:
      return "frames";
  }
  return "?";
}

std::string RpeResult::Summary(const RpeOptions& options) const {
  char head[128];
  std::snprintf(head,
                sizeof(head),
                "RPE (delta %g %s, %zu pairs): translation ",
                options.delta,
                std::string(DeltaUnitName(options.unit)).c_str(),
                pairs.size());
  return head + FormatStats(translation_m, 1.0, "m") + "; rotation " +
         FormatStats(rotation_rad, 180.0 / std::numbers::pi, "deg");
}

StatusOr<RpeResult> ComputeRpe(const Trajectory& estimate,
                               const Trajectory& ground_truth,
                               const RpeOptions& options) {
  RFS_RETURN_IF_ERROR(CheckOrdered(estimate, "estimate"));
  RFS_RETURN_IF_ERROR(CheckOrdered(ground_truth, "ground truth"));
  if (!(options.delta >= 0) || !std::isfinite(options.delta)) {
    return InvalidArgumentError("delta must be finite and not negative, not " +
                                std::to_string(options.delta));
  }
  if (!(options.scale > 0) || !std::isfinite(options.scale)) {
    return InvalidArgumentError("scale must be positive and finite, not " +
                                std::to_string(options.scale));
  }
  if (estimate.size() < 2 || ground_truth.size() < 2) {
    return InvalidArgumentError(
        "the estimate and the ground truth need at least 2 poses each");
  }
  const size_t n = estimate.size();
  // The delta index of every estimate pose.
  std::vector<double> index(n, 0.0);
  for (size_t i = 1; i < n; ++i) {
    const Rigid3d step =
        estimate[i].frame_T_body.inverse() * estimate[i - 1].frame_T_body;
    switch (options.unit) {
      case DeltaUnit::kSeconds:
        index[i] = (estimate[i].t - estimate[0].t).seconds();
        break;
      case DeltaUnit::kMeters:
        index[i] = index[i - 1] + step.translation().norm();
        break;
      case DeltaUnit::kRadians:
        index[i] =
            index[i - 1] + RotationAngle(step.rotation().toRotationMatrix());
        break;
      case DeltaUnit::kFrames:
        index[i] = static_cast<double>(i);
        break;
    }
  }
  std::vector<int64_t> gt_times;
  gt_times.reserve(ground_truth.size());
  for (const StampedPose& p : ground_truth) gt_times.push_back(p.t.ns());
  std::vector<int64_t> intervals;
  for (size_t i = 1; i < gt_times.size(); ++i) {
    intervals.push_back(gt_times[i] - gt_times[i - 1]);
  }
  std::sort(intervals.begin(), intervals.end());
  const size_t mid = intervals.size() / 2;
  // numpy.median of the intervals, times 2, in (fractional) nanoseconds.
  const double gt_max_difference_ns =
      intervals.size() % 2 == 1 ? 2.0 * static_cast<double>(intervals[mid])
                                : static_cast<double>(intervals[mid - 1]) +
                                      static_cast<double>(intervals[mid]);

  RpeResult result;
  std::vector<double> trans, rot;
  for (size_t i = 0; i < n; ++i) {
    const size_t j = FindClosestIndex(index, index[i] + options.delta);
    if (j == n - 1) continue;  // As evaluate_rpe.py does.
    const int64_t t0 = estimate[i].t.ns() + options.offset.ns();
    const int64_t t1 = estimate[j].t.ns() + options.offset.ns();
    const size_t g0 = FindClosestIndex(gt_times, t0);
    const size_t g1 = FindClosestIndex(gt_times, t1);
    if (std::abs(static_cast<double>(gt_times[g0] - t0)) >
            gt_max_difference_ns ||
        std::abs(static_cast<double>(gt_times[g1] - t1)) >
            gt_max_difference_ns) {
      continue;
    }
    Rigid3d est_motion =
        estimate[i].frame_T_body.inverse() * estimate[j].frame_T_body;
    est_motion = Rigid3d(options.scale * est_motion.translation(),
                         est_motion.rotation());
    const Rigid3d gt_motion =
        ground_truth[g0].frame_T_body.inverse() * ground_truth[g1].frame_T_body;
    const Rigid3d error = est_motion * gt_motion.inverse();
    RpePair pair;
    pair.estimate_from = i;
    pair.estimate_to = j;
    pair.ground_truth_from = g0;
    pair.ground_truth_to = g1;
    pair.translation_m = error.translation().norm();
    pair.rotation_rad = RotationAngle(error.rotation().toRotationMatrix());
    trans.push_back(pair.translation_m);
    rot.push_back(pair.rotation_rad);
    result.pairs.push_back(pair);
  }
  if (result.pairs.size() < 2) {
    return InvalidArgumentError(
        "only " + std::to_string(result.pairs.size()) +
        " pose pairs could be compared; at least 2 are needed (is delta "
        "longer than the trajectory, or do the times not overlap?)");
  }
  result.translation_m = ComputeErrorStats(std::move(trans));
  result.rotation_rad = ComputeErrorStats(std::move(rot));
  return result;
}

namespace {

constexpr int kShift = 4;  // Sub-pixel drawing: coordinates times 16.

// Metres to pixels: both trajectories fitted inside the margins, centred, at
// one scale for x and y.
struct PlotView {
  int width_px = 0;
  int height_px = 0;
  double px_per_m = 1;
  double cx = 0;  // The centre, m.
  double cy = 0;

  cv::Point2d ToPx(const Eigen::Vector3d& v) const {
    return cv::Point2d(0.5 * width_px + (v.x() - cx) * px_per_m,
                       0.5 * height_px - (v.y() - cy) * px_per_m);
  }
  // For cv drawing with kShift fractional bits.
  cv::Point Fixed(const Eigen::Vector3d& v) const {
    const cv::Point2d p = ToPx(v);
    return cv::Point(static_cast<int>(std::lround(p.x * (1 << kShift))),
                     static_cast<int>(std::lround(p.y * (1 << kShift))));
  }
};

PlotView FitView(const Trajectory& ground_truth,
                 const Trajectory& estimate,
                 const TrajectoryPlotOptions& options) {
  double min_x = ground_truth[0].frame_T_body.translation().x();
  double max_x = min_x;
  double min_y = ground_truth[0].frame_T_body.translation().y();
  double max_y = min_y;
  for (const Trajectory* t : {&ground_truth, &estimate}) {
    for (const StampedPose& p : *t) {
      const Eigen::Vector3d& v = p.frame_T_body.translation();
      min_x = std::min(min_x, v.x());
      max_x = std::max(max_x, v.x());
      min_y = std::min(min_y, v.y());
      max_y = std::max(max_y, v.y());
    }
  }
  const double span_x = std::max(max_x - min_x, 1e-3);
  const double span_y = std::max(max_y - min_y, 1e-3);
  const double usable_w = options.width_px - 2.0 * options.margin_px;
  const double usable_h = options.height_px - 2.0 * options.margin_px;
  PlotView view;
  view.width_px = options.width_px;
  view.height_px = options.height_px;
  view.px_per_m = std::min(usable_w / span_x, usable_h / span_y);
  view.cx = 0.5 * (min_x + max_x);
  view.cy = 0.5 * (min_y + max_y);
  return view;
}

// A grid whose step gives at least 25 px between lines: 1, 2, 5, 10... m.
// Returns the step.
double DrawGrid(const PlotView& view, cv::Mat& image) {
  double step_m = 0.01;
  for (const double candidate :
       {0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0}) {
    step_m = candidate;
    if (candidate * view.px_per_m >= 25) break;
  }
  const cv::Scalar grid(225, 225, 225);
  const double half_w_m = 0.5 * view.width_px / view.px_per_m;
  const double half_h_m = 0.5 * view.height_px / view.px_per_m;
  for (double x = std::floor((view.cx - half_w_m) / step_m) * step_m;
       x <= view.cx + half_w_m;
       x += step_m) {
    const cv::Point2d p = view.ToPx(Eigen::Vector3d(x, view.cy, 0));
    cv::line(image,
             cv::Point(static_cast<int>(p.x), 0),
             cv::Point(static_cast<int>(p.x), view.height_px - 1),
             grid);
  }
  for (double y = std::floor((view.cy - half_h_m) / step_m) * step_m;
       y <= view.cy + half_h_m;
       y += step_m) {
    const cv::Point2d p = view.ToPx(Eigen::Vector3d(view.cx, y, 0));
    cv::line(image,
             cv::Point(0, static_cast<int>(p.y)),
             cv::Point(view.width_px - 1, static_cast<int>(p.y)),
             grid);
  }
  return step_m;
}

// The line from each matched estimate pose to its ground truth pose.
void DrawResiduals(const PlotView& view,
                   const Trajectory& ground_truth,
                   const AteResult& ate,
                   cv::Mat& image) {
  for (const auto& [e, g] : ate.matches) {
    if (e >= ate.aligned_estimate.size() || g >= ground_truth.size()) {
      continue;
    }
    cv::line(image,
             view.Fixed(ate.aligned_estimate[e].frame_T_body.translation()),
             view.Fixed(ground_truth[g].frame_T_body.translation()),
             cv::Scalar(160, 160, 255),
             1,
             cv::LINE_AA,
             kShift);
  }
}

// The path, with a circle at its start.
void DrawTrajectory(const PlotView& view,
                    const Trajectory& t,
                    const cv::Scalar& colour,
                    cv::Mat& image) {
  for (size_t i = 1; i < t.size(); ++i) {
    cv::line(image,
             view.Fixed(t[i - 1].frame_T_body.translation()),
             view.Fixed(t[i].frame_T_body.translation()),
             colour,
             2,
             cv::LINE_AA,
             kShift);
  }
  if (!t.empty()) {
    cv::circle(image,
               view.Fixed(t.front().frame_T_body.translation()),
               5 << kShift,
               colour,
               2,
               cv::LINE_AA,
               kShift);
  }
}

void DrawLegend(const AteResult& ate,
                double step_m,
                const cv::Scalar& gt_colour,
                const cv::Scalar& est_colour,
                cv::Mat& image) {
  char legend[160];
  std::snprintf(legend,
                sizeof(legend),
                "ATE rmse %.4f m over %zu poses; grid %g m",
                ate.translation_m.rmse,
                ate.matches.size(),
                step_m);
  cv::putText(image,
              "ground truth",
              cv::Point(10, 20),
              cv::FONT_HERSHEY_SIMPLEX,
              0.5,
              gt_colour,
              1,
              cv::LINE_AA);
  cv::putText(image,
              "estimate (aligned)",
              cv::Point(130, 20),
              cv::FONT_HERSHEY_SIMPLEX,
              0.5,
              est_colour,
              1,
              cv::LINE_AA);
  cv::putText(image,
              legend,
              cv::Point(10, image.rows - 10),
              cv::FONT_HERSHEY_SIMPLEX,
              0.45,
              cv::Scalar(0, 0, 0),
              1,
              cv::LINE_AA);
}

}  // namespace

StatusOr<std::vector<uint8_t>> PlotTrajectoriesPng(
    const Trajectory& ground_truth,
    const AteResult& ate,
    const TrajectoryPlotOptions& options) {
  if (ground_truth.empty()) {
    return InvalidArgumentError("nothing to plot: empty ground truth");
  }
  if (options.width_px < 100 || options.height_px < 100 ||
      options.margin_px < 0 || 2 * options.margin_px >= options.width_px ||
      2 * options.margin_px >= options.height_px) {
    return InvalidArgumentError(
        "plot size must be at least 100x100 px with "
        "margins inside it");
  }
  const PlotView view = FitView(ground_truth, ate.aligned_estimate, options);
  cv::Mat image(
      options.height_px, options.width_px, CV_8UC3, cv::Scalar(255, 255, 255));
  const double step_m = DrawGrid(view, image);
  if (options.draw_residuals) DrawResiduals(view, ground_truth, ate, image);
  const cv::Scalar gt_colour(40, 40, 40);    // Dark grey (BGR).
  const cv::Scalar est_colour(200, 90, 20);  // Blue.
  DrawTrajectory(view, ground_truth, gt_colour, image);
  DrawTrajectory(view, ate.aligned_estimate, est_colour, image);
  DrawLegend(ate, step_m, gt_colour, est_colour, image);
  std::vector<uint8_t> png;
  try {
    if (!cv::imencode(".png", image, png)) {
      return InternalError("OpenCV could not encode the plot as PNG");
    }
  } catch (const cv::Exception& e) {
    return InternalError(std::string("OpenCV: ") + e.what());
  }
  return png;
}

}  // namespace rfs::slam
