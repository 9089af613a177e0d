// rfsurvey commands of the online stage: drift calibration on a
// bundle with ground truth, and trajectory evaluation (ATE, RPE) of TUM-format
// files.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <numbers>
#include <string>

#include "cli/app.h"
#include "cli/commands.h"
#include "ingest/bundle_reader.h"
#include "slam/evaluation.h"
#include "slam/relations.h"
#include "slam/wheel_odometry.h"
#include "storage/data_dir.h"
#include "storage/run_store.h"
#include "storage/survey_store.h"

namespace rfs::cli {
namespace {

StatusOr<std::string> ReadTextFile(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return NotFoundError("no such file", path);
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return IoError("cannot open for reading", path);
  std::string text((std::istreambuf_iterator<char>(in)), {});
  if (in.bad()) return IoError("read failed", path);
  return text;
}

StatusOr<slam::Trajectory> ReadTrajectory(const std::string& path) {
  RFS_ASSIGN_OR_RETURN(std::string text, ReadTextFile(path));
  return slam::ParseTumTrajectory(text, path);
}

void PrintStats(const char* prefix,
                const slam::ErrorStats& s,
                double scale,
                const char* unit) {
  std::printf("%s.rmse %f %s\n", prefix, s.rmse * scale, unit);
  std::printf("%s.mean %f %s\n", prefix, s.mean * scale, unit);
  std::printf("%s.median %f %s\n", prefix, s.median * scale, unit);
  std::printf("%s.std %f %s\n", prefix, s.std * scale, unit);
  std::printf("%s.min %f %s\n", prefix, s.min * scale, unit);
  std::printf("%s.max %f %s\n", prefix, s.max * scale, unit);
}

struct EvalArgs {
  std::string estimate;
  std::string ground_truth;
  int64_t run = 0;  // A stored run instead of --est.
  storage::StoreLocation data;
  std::string frame = "map";
  std::string align = "se3";
  double max_dt_s = 0.02;
  std::string plot;
  double delta = 1.0;
  std::string delta_unit = "s";
};

// The estimate and ground truth an evaluation compares: TUM files, or a
// stored run and (unless --gt names a file) its survey's ground truth.
// Without need_ground_truth (relations given as a file) the second trajectory
// is left empty when there is none.
StatusOr<std::pair<slam::Trajectory, slam::Trajectory>> EvalInputs(
    const EvalArgs& args, bool need_ground_truth = true) {
  if ((args.run > 0) == !args.estimate.empty()) {
    return InvalidArgumentError(
        "give either --est FILE or --run RUN --data DIR", "--est");
  }
  if (args.run <= 0) {
    if (args.ground_truth.empty()) {
      if (!need_ground_truth) {
        RFS_ASSIGN_OR_RETURN(slam::Trajectory est,
                             ReadTrajectory(args.estimate));
        return std::make_pair(std::move(est), slam::Trajectory());
      }
      return InvalidArgumentError("--gt is required with --est", "--gt");
    }
    RFS_ASSIGN_OR_RETURN(slam::Trajectory est, ReadTrajectory(args.estimate));
    RFS_ASSIGN_OR_RETURN(slam::Trajectory gt,
                         ReadTrajectory(args.ground_truth));
    return std::make_pair(std::move(est), std::move(gt));
  }
  if (args.data.empty()) {
    return InvalidArgumentError("--run needs --data DIR", "--data");
  }
  RFS_ASSIGN_OR_RETURN(storage::PoseFrame frame,
                       storage::ParsePoseFrame(args.frame));
  RFS_ASSIGN_OR_RETURN(storage::DataDir dir,
                       storage::DataDir::Open(args.data, /*create=*/false));
  storage::RunStore runs(dir.db());
  RFS_ASSIGN_OR_RETURN(std::optional<storage::RunRecord> run,
                       runs.Find(RunId(args.run)));
  if (!run) {
    return NotFoundError("no run " + std::to_string(args.run) + " in " +
                         args.data.Describe());
  }
  RFS_ASSIGN_OR_RETURN(std::vector<storage::RunPose> poses,
                       runs.Poses(RunId(args.run), frame));
  if (poses.empty()) {
    return NotFoundError("run " + std::to_string(args.run) +
                         " has no trajectory in the " + args.frame + " frame");
  }
  slam::Trajectory est;
  for (const auto& p : poses) est.push_back({p.t, p.frame_T_base});
  slam::Trajectory gt;
  if (!args.ground_truth.empty()) {
    RFS_ASSIGN_OR_RETURN(gt, ReadTrajectory(args.ground_truth));
  } else {
    std::vector<GroundTruthPose> g;
    RFS_RETURN_IF_ERROR(
        storage::SurveyStore(dir.db()).ForEach<streams::GroundTruth>(
            run->survey_id, {}, [&g](std::span<const GroundTruthPose> batch) {
              g.insert(g.end(), batch.begin(), batch.end());
              return Status::Ok();
            }));
    if (g.empty() && !need_ground_truth) {
      return std::make_pair(std::move(est), slam::Trajectory());
    }
    if (g.empty()) {
      return NotFoundError("survey '" + run->survey_id.value() +
                           "' has no ground truth; give --gt FILE");
    }
    gt = slam::TrajectoryFromGroundTruth(g);
  }
  return std::make_pair(std::move(est), std::move(gt));
}

int RunAte(const EvalArgs& args) {
  auto alignment = slam::ParseAlignment(args.align);
  if (!alignment.ok())
    return ReportError(alignment.status().WithContext("--align"));
  if (!(args.max_dt_s > 0)) {
    return ReportError(InvalidArgumentError("must be positive", "--max-dt"));
  }
  auto inputs = EvalInputs(args);
  if (!inputs.ok()) return ReportError(inputs.status());
  const slam::Trajectory* estimate = &inputs->first;
  const slam::Trajectory* ground_truth = &inputs->second;
  slam::AteOptions options;
  options.alignment = *alignment;
  options.association.max_difference = Duration::FromSeconds(args.max_dt_s);
  auto ate = slam::ComputeAte(*estimate, *ground_truth, options);
  if (!ate.ok()) return ReportError(ate.status());
  // The lines evaluate_ate.py --verbose prints, plus the alignment used.
  std::printf("alignment %s\n",
              std::string(slam::AlignmentName(*alignment)).c_str());
  std::printf("compared_pose_pairs %zu pairs\n", ate->matches.size());
  PrintStats("absolute_translational_error", ate->translation_m, 1.0, "m");
  if (!args.plot.empty()) {
    auto png = slam::PlotTrajectoriesPng(*ground_truth, *ate);
    if (!png.ok()) return ReportError(png.status());
    const Status written = WriteBytes(args.plot, *png);
    if (!written.ok()) return ReportError(written);
    std::fprintf(stderr, "wrote %s\n", args.plot.c_str());
  }
  return kExitOk;
}

int RunRpe(const EvalArgs& args) {
  auto unit = slam::ParseDeltaUnit(args.delta_unit);
  if (!unit.ok()) return ReportError(unit.status().WithContext("--delta-unit"));
  auto inputs = EvalInputs(args);
  if (!inputs.ok()) return ReportError(inputs.status());
  const slam::Trajectory* estimate = &inputs->first;
  const slam::Trajectory* ground_truth = &inputs->second;
  slam::RpeOptions options;
  options.delta = args.delta;
  options.unit = *unit;
  auto rpe = slam::ComputeRpe(*estimate, *ground_truth, options);
  if (!rpe.ok()) return ReportError(rpe.status());
  // The lines evaluate_rpe.py --fixed_delta --verbose prints.
  std::printf("delta %g %s\n",
              args.delta,
              std::string(slam::DeltaUnitName(*unit)).c_str());
  std::printf("compared_pose_pairs %zu pairs\n", rpe->pairs.size());
  PrintStats("translational_error", rpe->translation_m, 1.0, "m");
  PrintStats(
      "rotational_error", rpe->rotation_rad, 180.0 / std::numbers::pi, "deg");
  return kExitOk;
}

struct CalibrateArgs {
  std::string bundle;
  double window_s = 1.0;
  bool drift_only = false;
  double latency_s = 0.0;
};

int RunCalibrateDrift(const CalibrateArgs& args) {
  ingest::MemorySink sink;
  ingest::ValidationReport report;
  auto stats = ingest::ReadBundle(
      args.bundle, ingest::BundleReaderOptions{}, sink, report);
  if (!stats.ok()) return ReportError(stats.status());
  if (!report.ok()) {
    std::fprintf(stderr, "%s", report.ToString().c_str());
    return ReportError(report.ToStatus());
  }
  if (sink.Of<streams::Odometry>().empty() ||
      sink.Of<streams::Commands>().empty()) {
    return ReportError(FailedPreconditionError(
        "the bundle has no encoder (odometry.csv) or no motor commands "
        "(commands.csv): drift calibration needs both",
        args.bundle));
  }
  if (sink.Of<streams::GroundTruth>().empty()) {
    return ReportError(FailedPreconditionError(
        "the bundle has no ground truth (groundtruth.csv)", args.bundle));
  }
  if (sink.manifest.groundtruth && sink.manifest.groundtruth->body != "base") {
    return ReportError(FailedPreconditionError(
        "the ground truth is the pose of the '" +
            sink.manifest.groundtruth->body +
            "', not of the base: its heading is not the base's",
        args.bundle));
  }
  slam::DriftCalibrationOptions options;
  options.window_s = args.window_s;
  options.fit_turn_scales = !args.drift_only;
  options.odometry.command_latency_s = args.latency_s;
  if (sink.manifest.motion) {
    options.odometry.turn_speed_radps = sink.manifest.motion->turn_speed_radps;
  }
  auto fit = slam::CalibrateDrift(sink.Of<streams::Odometry>(),
                                  sink.Of<streams::Commands>(),
                                  sink.Of<streams::GroundTruth>(),
                                  options);
  if (!fit.ok()) return ReportError(fit.status().WithContext(args.bundle));
  std::printf("%s\n", fit->Summary().c_str());
  std::printf("drift_rad_per_m %.8f\n", fit->calibrated.drift_rad_per_m);
  std::printf("left_turn_scale %.6f\n", fit->calibrated.left_turn_scale);
  std::printf("right_turn_scale %.6f\n", fit->calibrated.right_turn_scale);
  std::printf("turn_speed_radps %.6f\n", fit->calibrated.turn_speed_radps);
  std::printf("command_latency_s %.6f\n", fit->calibrated.command_latency_s);
  return kExitOk;
}

struct RelationArgs {
  EvalArgs eval;
  std::string relations;  // A relations file instead of generated pairs.
  double max_distance_m = 1.0;
  double min_separation_s = 0.0;
  int max_per_pose = 0;
  double revisit_min_path_m = 10.0;
  std::string output;  // make-relations: where to write.
};

// --est takes a run id as well as a file: digits that name no file are a run
// of --data.
void ResolveRunEstimate(EvalArgs& args) {
  if (args.run > 0 || args.estimate.empty() || args.data.empty()) return;
  if (args.estimate.find_first_not_of("0123456789") != std::string::npos) {
    return;
  }
  std::error_code ec;
  if (std::filesystem::exists(args.estimate, ec)) return;
  args.run = std::stoll(args.estimate);
  args.estimate.clear();
}

StatusOr<slam::RelationGeneratorOptions> GeneratorOptions(
    const RelationArgs& args) {
  slam::RelationGeneratorOptions o;
  o.max_distance_m = args.max_distance_m;
  o.min_separation = Duration::FromSeconds(args.min_separation_s);
  o.max_relations_per_pose = args.max_per_pose;
  RFS_RETURN_IF_ERROR(o.Validate());
  return o;
}

// The reference at the estimate's times (interpolated between the reference
// poses around each; estimate times outside the reference are dropped), so
// that generated relations link poses the estimate has: Kümmerle et al.'s
// relations are between the poses of the SLAM run's own scans.
slam::Trajectory ReferenceAtEstimateTimes(const slam::Trajectory& reference,
                                          const slam::Trajectory& estimate) {
  slam::Trajectory out;
  if (reference.size() < 2) return reference;
  for (const slam::StampedPose& e : estimate) {
    const auto it = std::lower_bound(
        reference.begin(),
        reference.end(),
        e.t,
        [](const slam::StampedPose& p, Time t) { return p.t < t; });
    if (it == reference.end()) break;
    if (it->t == e.t) {
      out.push_back(*it);
      continue;
    }
    if (it == reference.begin()) continue;
    const slam::StampedPose& a = *(it - 1);
    const double f = (e.t - a.t).seconds() / (it->t - a.t).seconds();
    out.push_back({e.t, Interpolate(a.frame_T_body, it->frame_T_body, f)});
  }
  return out;
}

// Kümmerle et al.'s relative error: mean and std of the translational and
// rotational errors over relations (generated from the reference, or a file).
int RunRelations(RelationArgs args) {
  ResolveRunEstimate(args.eval);
  auto inputs = EvalInputs(args.eval, args.relations.empty());
  if (!inputs.ok()) return ReportError(inputs.status());
  std::vector<slam::Relation> relations;
  if (!args.relations.empty()) {
    auto text = ReadTextFile(args.relations);
    if (!text.ok()) return ReportError(text.status());
    auto parsed = slam::ParseRelations(*text, args.relations);
    if (!parsed.ok()) return ReportError(parsed.status());
    relations = std::move(*parsed);
  } else {
    auto options = GeneratorOptions(args);
    if (!options.ok()) return ReportError(options.status());
    auto generated = slam::GenerateRelations(
        ReferenceAtEstimateTimes(inputs->second, inputs->first), *options);
    if (!generated.ok()) return ReportError(generated.status());
    relations = std::move(*generated);
  }
  if (!(args.eval.max_dt_s > 0)) {
    return ReportError(InvalidArgumentError("must be positive", "--max-dt"));
  }
  slam::RelationErrorOptions options;
  options.max_time_difference = Duration::FromSeconds(args.eval.max_dt_s);
  options.revisit_min_path_m = args.revisit_min_path_m;
  auto errors = slam::ComputeRelationErrors(inputs->first, relations, options);
  if (!errors.ok()) return ReportError(errors.status());
  std::printf("relations %zu given\n", relations.size());
  std::printf("compared_relations %lld used\n",
              static_cast<long long>(errors->used));
  std::printf("skipped_relations %lld skipped\n",
              static_cast<long long>(errors->skipped));
  PrintStats("translational_error", errors->translation_m, 1.0, "m");
  PrintStats("rotational_error",
             errors->rotation_rad,
             180.0 / std::numbers::pi,
             "deg");
  std::printf("translational_error.mean_squared %f m^2\n",
              errors->mean_squared_translation_m2);
  std::printf("rotational_error.mean_squared %f deg^2\n",
              errors->mean_squared_rotation_rad2 * (180.0 / std::numbers::pi) *
                  (180.0 / std::numbers::pi));
  std::printf("revisit_relations %lld used\n",
              static_cast<long long>(errors->revisits));
  if (errors->revisits > 0) {
    PrintStats(
        "revisit_translational_error", errors->revisit_translation_m, 1.0, "m");
    PrintStats("revisit_rotational_error",
               errors->revisit_rotation_rad,
               180.0 / std::numbers::pi,
               "deg");
  }
  return kExitOk;
}

// Writes the relations of a reference trajectory (every pair within
// --max-distance) as a Kümmerle relations file.
int RunMakeRelations(const RelationArgs& args) {
  if (args.eval.ground_truth.empty()) {
    return ReportError(
        InvalidArgumentError("the reference trajectory is required", "--ref"));
  }
  if (args.output.empty()) {
    return ReportError(InvalidArgumentError("is required", "-o"));
  }
  auto reference = ReadTrajectory(args.eval.ground_truth);
  if (!reference.ok()) return ReportError(reference.status());
  auto options = GeneratorOptions(args);
  if (!options.ok()) return ReportError(options.status());
  auto relations = slam::GenerateRelations(*reference, *options);
  if (!relations.ok()) return ReportError(relations.status());
  const std::string text = slam::FormatRelations(*relations);
  const Status written =
      WriteBytes(args.output, std::vector<uint8_t>(text.begin(), text.end()));
  if (!written.ok()) return ReportError(written);
  std::fprintf(stderr,
               "wrote %zu relations to %s\n",
               relations->size(),
               args.output.c_str());
  return kExitOk;
}

void AddGeneratorOptions(CLI::App* c, RelationArgs& args) {
  c->add_option("--max-distance",
                args.max_distance_m,
                "Pairs of reference poses at most this far apart, metres "
                "(default 1)");
  c->add_option("--min-separation",
                args.min_separation_s,
                "Skip pairs closer in time than this, seconds (default 0)");
  c->add_option("--max-per-pose",
                args.max_per_pose,
                "At most this many pairs per pose, nearest in time first "
                "(default 0: no cap)");
}

void AddEvalOptions(CLI::App* command, EvalArgs& args) {
  command->add_option(
      "--est", args.estimate, "Estimated trajectory (TUM format)");
  command->add_option("--gt,--ref",
                      args.ground_truth,
                      "Ground-truth trajectory (TUM format; with --run, the "
                      "survey's own by default)");
  command->add_option("--run", args.run, "A stored run instead of --est");
  AddStoreFlags(command, args.data, "Data directory of --run");
  command->add_option("--frame",
                      args.frame,
                      "Frame of --run's trajectory: map (default) or "
                      "building");
}

}  // namespace

void RegisterSlamCommands(CommandRegistry& registry) {
  {
    auto args = std::make_shared<CalibrateArgs>();
    CLI::App* c = registry.Add(
        nullptr,
        "calibrate-drift",
        "Fit the dead-reckoning drift (rad per metre) and turn-rate scales "
        "of a bundle with encoder, commands and ground truth of the base",
        [args] { return RunCalibrateDrift(*args); });
    c->add_option(
         "bundle", args->bundle, "The survey bundle (.tar or .tar.zst)")
        ->required();
    c->add_option("--window",
                  args->window_s,
                  "Window length in seconds for the heading equations "
                  "(default 1)");
    c->add_flag("--drift-only",
                args->drift_only,
                "Fit only drift_rad_per_m, keeping the turn scales at 1");
    c->add_option("--latency",
                  args->latency_s,
                  "Command-to-motion latency in seconds (default 0)");
  }
  CLI::App* eval = registry.AddGroup(
      "eval",
      "Evaluate a trajectory against ground truth (TUM format files), or "
      "localisation on a fingerprint dataset");
  {
    auto args = std::make_shared<EvalArgs>();
    CLI::App* c = registry.Add(
        eval,
        "ate",
        "Absolute trajectory error, as TUM's evaluate_ate.py computes it",
        [args] { return RunAte(*args); });
    AddEvalOptions(c, *args);
    c->add_option("--align",
                  args->align,
                  "Alignment: se3 (default), se2, origin (the first pose "
                  "placed on the truth's) or none");
    c->add_option("--max-dt",
                  args->max_dt_s,
                  "Largest time difference of associated poses, seconds "
                  "(default 0.02)");
    c->add_option("--plot", args->plot, "Write a top-view plot to this PNG");
  }
  {
    auto args = std::make_shared<EvalArgs>();
    CLI::App* c = registry.Add(
        eval,
        "rpe",
        "Relative pose error, as TUM's evaluate_rpe.py --fixed_delta "
        "computes it",
        [args] { return RunRpe(*args); });
    AddEvalOptions(c, *args);
    c->add_option("--delta", args->delta, "Pair spacing (default 1)");
    c->add_option("--delta-unit",
                  args->delta_unit,
                  "Unit of --delta: s (default), m, rad or frames");
  }
  {
    auto args = std::make_shared<RelationArgs>();
    CLI::App* c = registry.Add(
        eval,
        "relations",
        "Relative error over pose pairs (Kuemmerle et al. 2009): mean and "
        "std of translational and rotational errors; --est takes a file or, "
        "with --data, a run id",
        [args] { return RunRelations(*args); });
    AddEvalOptions(c, args->eval);
    c->add_option("--relations",
                  args->relations,
                  "Relations file (t1 t2 x y z roll pitch yaw) instead of "
                  "pairs generated from --ref");
    AddGeneratorOptions(c, *args);
    c->add_option("--max-dt",
                  args->eval.max_dt_s,
                  "Largest time difference between a relation's time and "
                  "the estimate pose used, seconds (default 0.02)");
    c->add_option("--revisit-min-path",
                  args->revisit_min_path_m,
                  "Pairs the robot travelled at least this far between are "
                  "loop revisits, reported apart, metres (default 10)");
  }
  {
    auto args = std::make_shared<RelationArgs>();
    CLI::App* c = registry.Add(
        eval,
        "make-relations",
        "Write the relations of a reference trajectory (TUM format) as a "
        "relations file",
        [args] { return RunMakeRelations(*args); });
    c->add_option("--ref,--gt", args->eval.ground_truth, "Reference trajectory")
        ->required();
    c->add_option("-o,--output", args->output, "Relations file to write")
        ->required();
    AddGeneratorOptions(c, *args);
  }
}

}  // namespace rfs::cli
