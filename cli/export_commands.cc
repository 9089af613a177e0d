// rfsurvey export: a run's or a survey's results as files (trajectories,
// ground truth, the fused cloud, pose graphs, GeoJSON, nav2 maps).
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "cli/app.h"
#include "cli/commands.h"
#include "fingerprint/map_builder.h"
#include "server/runs/export.h"
#include "server/runs/geojson.h"
#include "server/runs/run_job.h"
#include "server/runs/survey_inputs.h"
#include "slam/pose_graph/graph_io.h"
#include "slam/pose_graph/qr_registration.h"
#include "slam/variant.h"
#include "storage/data_dir.h"
#include "storage/fingerprint_store.h"
#include "storage/run_store.h"
#include "storage/survey_store.h"

namespace rfs::cli {
namespace {

// A run id from the command line, or kInvalidArgument naming `what`.
StatusOr<RunId> ParseRunId(const std::string& text, const char* what) {
  char* end = nullptr;
  const long long id = std::strtoll(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0' || id <= 0) {
    return InvalidArgumentError(
        "'" + text + "' is not a run id (see rfsurvey runs)", what);
  }
  return RunId(id);
}

StatusOr<storage::RunRecord> FindRun(storage::RunStore& store,
                                     RunId id,
                                     const storage::StoreLocation& data) {
  RFS_ASSIGN_OR_RETURN(auto run, store.Find(id));
  if (!run) {
    return NotFoundError("no run " + std::to_string(id.value()) + " in " +
                         data.Describe());
  }
  return *run;
}

// A run named on the command line and the data directory that holds it.
struct StoredRun {
  storage::DataDir dir;
  storage::RunRecord run;
};

// Opens `data` and finds the run `text` names: kInvalidArgument for a bad id,
// kNotFound when `data` has no such run.
StatusOr<StoredRun> OpenRun(const std::string& text,
                            const storage::StoreLocation& data) {
  RFS_ASSIGN_OR_RETURN(const RunId id, ParseRunId(text, "RUN"));
  RFS_ASSIGN_OR_RETURN(storage::DataDir dir,
                       storage::DataDir::Open(data, /*create=*/false));
  storage::RunStore store(dir.db());
  RFS_ASSIGN_OR_RETURN(storage::RunRecord run, FindRun(store, id, data));
  return StoredRun{std::move(dir), std::move(run)};
}

// Writes `text` to `output` ("-" for stdout) and, for a file, says on stderr
// that it wrote `what` there.
int WriteOutput(const std::string& output,
                const std::string& text,
                const std::string& what) {
  if (Status s = WriteText(output, text); !s.ok()) return ReportError(s);
  if (output != "-") {
    std::fprintf(stderr, "wrote %s to %s\n", what.c_str(), output.c_str());
  }
  return kExitOk;
}

struct ExportArgs {
  std::string what;  // A run id or a survey id.
  storage::StoreLocation data;
  std::string format = "tum";
  std::string frame = "map";
  std::string output = "-";
};

int RunExportTrajectory(const ExportArgs& a) {
  auto format = server::runs::ParseTrajectoryFormat(a.format);
  if (!format.ok()) return ReportError(format.status().WithContext("--format"));
  auto frame = storage::ParsePoseFrame(a.frame);
  if (!frame.ok()) return ReportError(frame.status().WithContext("--frame"));
  auto opened = OpenRun(a.what, a.data);
  if (!opened.ok()) return ReportError(opened.status());
  const storage::RunRecord& run = opened->run;
  storage::RunStore store(opened->dir.db());
  auto poses = store.Poses(run.id, *frame);
  if (!poses.ok()) return ReportError(poses.status());
  if (poses->empty()) {
    return ReportError(NotFoundError(
        "run " + a.what + " (" + std::string(storage::JobStateName(run.state)) +
        ") has no trajectory in the " + a.frame + " frame"));
  }
  const std::string text = server::runs::FormatTrajectory(
      *poses,
      *format,
      {"rfsurvey run " + a.what + ", variant " + run.variant + ", survey " +
           run.survey_id.value() + ", seed " + std::to_string(run.seed),
       "frame: " + a.frame + " (" + a.frame + "_T_base)"});
  return WriteOutput(a.output, text, std::to_string(poses->size()) + " poses");
}

int RunExportGroundTruth(const ExportArgs& a) {
  auto format = server::runs::ParseTrajectoryFormat(a.format);
  if (!format.ok()) return ReportError(format.status().WithContext("--format"));
  auto dir = storage::DataDir::Open(a.data, /*create=*/false);
  if (!dir.ok()) return ReportError(dir.status());
  auto inputs = server::runs::LoadSurveyInputs(dir->db(), SurveyId(a.what));
  if (!inputs.ok()) return ReportError(inputs.status());
  std::vector<storage::RunPose> poses;
  std::string frame;
  std::string what;
  if (!inputs->ground_truth().empty()) {
    poses = server::runs::GroundTruthPoses(inputs->ground_truth());
    frame = inputs->manifest.groundtruth ? inputs->manifest.groundtruth->frame
                                         : std::string("building");
    what = "ground truth";
  } else if (!inputs->records.Of<streams::OdometryPoses>().empty()) {
    // Logs without ground truth carry the robot's own reference poses.
    for (const auto& p : inputs->records.Of<streams::OdometryPoses>()) {
      if (!poses.empty() && p.t <= poses.back().t) continue;
      poses.push_back({p.t, Rigid3d::FromRigid2(p.odom_T_base), "odometry"});
    }
    frame = "odom";
    what = "reference odometry poses (the survey has no ground truth)";
  } else {
    return ReportError(NotFoundError("survey '" + a.what +
                                     "' has no ground truth or reference "
                                     "poses"));
  }
  const std::string text = server::runs::FormatTrajectory(
      poses, *format, {what + " of survey " + a.what, "frame: " + frame});
  return WriteOutput(a.output, text, std::to_string(poses.size()) + " poses");
}

int RunExportGraph(const ExportArgs& a) {
  auto opened = OpenRun(a.what, a.data);
  if (!opened.ok()) return ReportError(opened.status());
  const storage::RunRecord& run = opened->run;
  storage::RunStore store(opened->dir.db());
  // A +qr run stored the graph it optimised; any other run's graph is its
  // trajectory's keyframes with the motion between them as edges.
  auto stored = store.FindArtifact(run.id, "graph.g2o");
  if (!stored.ok()) return ReportError(stored.status());
  std::string text;
  std::string what;
  if (stored->has_value()) {
    text = (*stored)->bytes;
    what = "the optimised pose graph of run " + a.what;
  } else {
    auto poses = store.Poses(run.id, storage::PoseFrame::kMap);
    if (!poses.ok()) return ReportError(poses.status());
    if (poses->size() < 2) {
      return ReportError(FailedPreconditionError(
          "run " + a.what + " (" +
          std::string(storage::JobStateName(run.state)) +
          ") has no trajectory to build a pose graph from"));
    }
    std::vector<OdometryPose> map_T_base;
    for (const storage::RunPose& p : *poses) {
      map_T_base.push_back({p.t, p.frame_T_base.ToRigid2()});
    }
    auto graph = slam::BuildRunPoseGraph(map_T_base, {});
    if (!graph.ok()) return ReportError(graph.status());
    auto formatted =
        slam::FormatPoseGraph(graph->graph, slam::PoseGraphFormat::kG2o);
    if (!formatted.ok()) return ReportError(formatted.status());
    text = "# rfsurvey run " + a.what + ", variant " + run.variant +
           ": keyframes of its map-frame trajectory, odometry edges\n" +
           *formatted;
    what = "the keyframe graph of run " + a.what;
  }
  return WriteOutput(a.output, text, what);
}

struct GeoJsonArgs {
  std::string run;
  std::string survey;
  storage::StoreLocation data;
  std::string output = "-";
};

int RunExportGeoJson(const GeoJsonArgs& a) {
  if (a.run.empty() == a.survey.empty()) {
    return ReportError(
        InvalidArgumentError("give a run id or --survey, not both"));
  }
  auto dir = storage::DataDir::Open(a.data, /*create=*/false);
  if (!dir.ok()) return ReportError(dir.status());
  storage::RunStore store(dir->db());
  std::vector<storage::RunRecord> runs;
  SurveyId survey(a.survey);
  if (!a.run.empty()) {
    auto id = ParseRunId(a.run, "RUN");
    if (!id.ok()) return ReportError(id.status());
    auto run = FindRun(store, *id, a.data);
    if (!run.ok()) return ReportError(run.status());
    survey = run->survey_id;
    runs.push_back(*run);
  } else {
    auto all = store.ListBySurvey(survey, 100000, 0);
    if (!all.ok()) return ReportError(all.status());
    runs = *all;
  }
  auto inputs = server::runs::LoadSurveyInputs(dir->db(), survey);
  if (!inputs.ok()) return ReportError(inputs.status());
  if (!inputs->manifest.georeference) {
    return ReportError(FailedPreconditionError(
        "survey '" + survey.value() +
        "' has no georeference in its manifest (the building frame's "
        "latitude, longitude, height and heading): GeoJSON needs WGS84"));
  }
  server::runs::GeoJsonContent content;
  content.landmarks = inputs->landmarks;
  for (const storage::RunRecord& r : runs) {
    auto poses = store.Poses(r.id, storage::PoseFrame::kBuilding);
    if (!poses.ok()) return ReportError(poses.status());
    if (poses->empty()) {
      if (!a.run.empty()) {
        return ReportError(FailedPreconditionError(
            "run " + a.run + " (" + r.variant +
            ") has no building-frame trajectory; register it with a +qr "
            "variant (rfsurvey run --variant " +
            r.variant + "+qr --options-json '{\"source_run\": " + a.run +
            "}')"));
      }
      continue;
    }
    content.tracks.push_back(
        {"run " + std::to_string(r.id.value()) + " (" + r.variant + ")",
         {{"run_id", r.id.value()}, {"variant", r.variant}},
         std::move(*poses)});
  }
  if (a.run.empty() && !inputs->ground_truth().empty() &&
      (!inputs->manifest.groundtruth ||
       inputs->manifest.groundtruth->frame == "building")) {
    content.tracks.push_back(
        {"ground truth",
         {{"ground_truth", true}},
         server::runs::GroundTruthPoses(inputs->ground_truth())});
  }
  // Fingerprint sites along the newest registered run (the server keeps no
  // fingerprint maps of its own yet): every 2 m, from the survey's scans.
  for (auto it = content.tracks.rbegin(); it != content.tracks.rend(); ++it) {
    if (!it->properties.contains("run_id") ||
        inputs->records.Of<streams::Wifi>().empty())
      continue;
    std::vector<fingerprint::StampedPose2d> trajectory;
    for (const storage::RunPose& p : it->building_T_base) {
      trajectory.push_back({p.t, p.frame_T_base.ToRigid2()});
    }
    auto map = fingerprint::BuildFingerprintMap(
        trajectory, inputs->records.Of<streams::Wifi>());
    if (map.ok()) {
      content.sites = std::move(map->map.sites);
      content.sites_from = it->name;
    } else {
      std::fprintf(stderr,
                   "no fingerprint sites: %s\n",
                   map.status().ToString().c_str());
    }
    break;
  }
  auto text =
      server::runs::FormatGeoJson(*inputs->manifest.georeference, content);
  if (!text.ok()) return ReportError(text.status());
  return WriteOutput(
      a.output,
      *text,
      std::to_string(content.tracks.size()) + " trajectories, " +
          std::to_string(content.landmarks.size()) + " landmarks and " +
          std::to_string(content.sites.size()) + " fingerprint sites");
}

// The fused model of an rgbd run, as stored with it.
int RunExportCloud(const ExportArgs& a) {
  auto opened = OpenRun(a.what, a.data);
  if (!opened.ok()) return ReportError(opened.status());
  const storage::RunRecord& run = opened->run;
  storage::RunStore store(opened->dir.db());
  const std::string name(slam::kRgbdModelArtifact);
  auto artifact = store.FindArtifact(run.id, name);
  if (!artifact.ok()) return ReportError(artifact.status());
  if (!artifact->has_value()) {
    return ReportError(
        NotFoundError("run " + a.what + " (variant " + run.variant + ", " +
                      std::string(storage::JobStateName(run.state)) +
                      ") has no " + name + "; the rgbd variant makes one"));
  }
  return WriteOutput(a.output,
                     (*artifact)->bytes,
                     std::to_string((*artifact)->bytes.size()) + " bytes");
}

// A run's occupancy grid as a nav2 map_server map: the YAML at -o and the
// PGM beside it (same stem), its `image:` field naming that PGM.
int RunExportMap(const ExportArgs& a) {
  const std::filesystem::path yaml_path(a.output);
  if (a.output.empty() || a.output == "-" || yaml_path.extension() != ".yaml") {
    return ReportError(
        InvalidArgumentError("give the YAML file to write (floor.yaml); the "
                             "PGM goes next to it",
                             "-o"));
  }
  auto opened = OpenRun(a.what, a.data);
  if (!opened.ok()) return ReportError(opened.status());
  const storage::RunRecord& run = opened->run;
  storage::RunStore store(opened->dir.db());
  auto pgm = store.FindArtifact(run.id, "occupancy.pgm");
  if (!pgm.ok()) return ReportError(pgm.status());
  auto yaml = store.FindArtifact(run.id, "occupancy.yaml");
  if (!yaml.ok()) return ReportError(yaml.status());
  if (!pgm->has_value() || !yaml->has_value()) {
    return ReportError(
        NotFoundError("run " + a.what + " (" + run.variant + ", " +
                      std::string(storage::JobStateName(run.state)) +
                      ") has no occupancy grid (variants with a map: dpslam)"));
  }
  std::filesystem::path pgm_path = yaml_path;
  pgm_path.replace_extension(".pgm");
  std::string text;
  std::istringstream lines((*yaml)->bytes);
  std::string line;
  while (std::getline(lines, line)) {
    if (line.rfind("image:", 0) == 0) {
      line = "image: " + pgm_path.filename().string();
    }
    text += line + "\n";
  }
  if (Status s = WriteText(pgm_path.string(), (*pgm)->bytes); !s.ok()) {
    return ReportError(s);
  }
  if (Status s = WriteText(yaml_path.string(), text); !s.ok()) {
    return ReportError(s);
  }
  std::fprintf(
      stderr, "wrote %s and %s\n", yaml_path.c_str(), pgm_path.c_str());
  return kExitOk;
}

// `export trajectory|cloud|groundtruth`.
void RegisterPoseExports(CommandRegistry& registry, CLI::App* group) {
  auto traj = std::make_shared<ExportArgs>();
  CLI::App* c = registry.Add(
      group, "trajectory", "A run's trajectory (TUM or CSV)", [traj] {
        return RunExportTrajectory(*traj);
      });
  c->add_option("RUN", traj->what, "Run id")->required();
  AddStoreFlags(c, traj->data);
  c->add_option("--format", traj->format, "tum or csv")->capture_default_str();
  c->add_option("--frame", traj->frame, "map or building")
      ->capture_default_str();
  c->add_option("-o,--output", traj->output, "Output file ('-': stdout)")
      ->capture_default_str();
  auto cloud = std::make_shared<ExportArgs>();
  c = registry.Add(group,
                   "cloud",
                   "An rgbd run's fused coloured point cloud (binary PLY)",
                   [cloud] { return RunExportCloud(*cloud); });
  c->add_option("RUN", cloud->what, "Run id")->required();
  AddStoreFlags(c, cloud->data);
  c->add_option("-o,--output", cloud->output, "Output file ('-': stdout)")
      ->required();
  auto gt = std::make_shared<ExportArgs>();
  c = registry.Add(group,
                   "groundtruth",
                   "A survey's ground truth or reference poses (TUM or CSV)",
                   [gt] { return RunExportGroundTruth(*gt); });
  c->add_option("SURVEY", gt->what, "Survey id")->required();
  AddStoreFlags(c, gt->data);
  c->add_option("--format", gt->format, "tum or csv")->capture_default_str();
  c->add_option("-o,--output", gt->output, "Output file ('-': stdout)")
      ->capture_default_str();
}

// `export graph|geojson|map`.
void RegisterMapExports(CommandRegistry& registry, CLI::App* group) {
  auto graph = std::make_shared<ExportArgs>();
  CLI::App* c =
      registry.Add(group,
                   "graph",
                   "A run's pose graph as g2o (a +qr run's optimised graph; "
                   "otherwise its trajectory's keyframes and odometry edges)",
                   [graph] { return RunExportGraph(*graph); });
  c->add_option("RUN", graph->what, "Run id")->required();
  AddStoreFlags(c, graph->data);
  c->add_option("-o,--output", graph->output, "Output file ('-': stdout)")
      ->capture_default_str();
  auto geo = std::make_shared<GeoJsonArgs>();
  c = registry.Add(group,
                   "geojson",
                   "A run's (or every run of a survey's) building-frame "
                   "trajectory, the landmarks and fingerprint sites as "
                   "GeoJSON in WGS84 (needs the manifest's georeference)",
                   [geo] { return RunExportGeoJson(*geo); });
  c->add_option("RUN", geo->run, "Run id");
  c->add_option("--survey", geo->survey, "Every run of this survey instead");
  AddStoreFlags(c, geo->data);
  c->add_option("-o,--output", geo->output, "Output file ('-': stdout)")
      ->capture_default_str();
  auto map = std::make_shared<ExportArgs>();
  map->output.clear();
  c = registry.Add(group,
                   "map",
                   "A run's occupancy grid as a nav2 map_server map (YAML + "
                   "PGM next to it)",
                   [map] { return RunExportMap(*map); });
  c->add_option("RUN", map->what, "Run id")->required();
  AddStoreFlags(c, map->data);
  c->add_option("-o,--output", map->output, "The YAML file (floor.yaml)")
      ->required();
}

}  // namespace

void RegisterExportCommands(CommandRegistry& registry) {
  CLI::App* group = registry.AddGroup(
      "export", "Write a run's or a survey's results to files");
  RegisterPoseExports(registry, group);
  RegisterMapExports(registry, group);
}

}  // namespace rfs::cli
