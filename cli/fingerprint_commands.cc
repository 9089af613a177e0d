// rfsurvey commands of the fingerprint maps: importers of public
// WiFi fingerprint datasets, and the localisation evaluation of every method
// side by side.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "cli/app.h"
#include "cli/commands.h"
#include "cli/fingerprint_io.h"
#include "fingerprint/evaluation.h"
#include "fingerprint/localizer.h"
#include "fingerprint/map_builder.h"
#include "ingest/bundle_reader.h"
#include "ingest/importers/uji_lib.h"
#include "ingest/importers/ujiindoorloc.h"
#include "server/fingerprints/map_codec.h"
#include "server/runs/survey_inputs.h"
#include "storage/data_dir.h"
#include "storage/fingerprint_store.h"

namespace rfs::cli {
namespace {

namespace fp = ::rfs::fingerprint;

int Report(const StatusOr<ingest::FingerprintImportSummary>& summary) {
  if (!summary.ok()) return ReportError(summary.status());
  std::printf("%s\n", summary->ToString().c_str());
  return kExitOk;
}

struct LocateArgs {
  std::string dataset;
  // Or a built map and a walk with ground truth.
  std::string map;
  storage::StoreLocation data;
  double window_s = 3;
  double step_s = 2;
  // With --map: only windows whose true position is this close to a site
  // on its floor (0: all). A map says nothing of places its survey never
  // saw.
  double near_sites_m = 0;
  std::string train = "trn*";
  std::string queries = "tst*";
  bool leave_one_out = false;
  bool single_scans = false;
  bool pool_visits = false;
  std::string methods = "kl,knn,wknn,horus,sorensen";
  std::string plot;
  double kl_sigma = fp::KlOptions().kernel_sigma;
  int kl_k = fp::KlOptions().k;
  int knn_k = fp::KnnOptions().k;
  int sorensen_k = fp::SorensenOptions().k;
  std::string levels = "hierarchical";
  // Devices nobody calibrated: learn each one's levels from its own queries
  // (--calibrate), or align each query on its own (--align).
  bool calibrate = false;
  bool align = false;
  // Also the figures over each device's queries after its first N.
  int after = 0;
};

StatusOr<fp::LocalizerOptions> LocalizerOptionsOf(const LocateArgs& args) {
  fp::LocalizerOptions options;
  options.kl.kernel_sigma = args.kl_sigma;
  options.kl.k = args.kl_k;
  options.knn.k = args.knn_k;
  options.sorensen.k = args.sorensen_k;
  if (args.levels == "flat") {
    options.levels.selection = fp::LevelSelection::kFlat;
  } else if (args.levels != "hierarchical") {
    return InvalidArgumentError(
        "'" + args.levels + "' is not hierarchical or flat", "--levels");
  }
  return options;
}

StatusOr<fp::EvaluationOptions> EvaluationOptionsOf(
    const LocateArgs& args, const std::vector<fp::Method>& methods) {
  fp::EvaluationOptions o;
  o.methods = methods;
  if (args.calibrate && args.align) {
    return InvalidArgumentError("give --calibrate or --align, not both",
                                "--calibrate");
  }
  if (args.calibrate)
    o.device_levels = fp::EvaluationOptions::DeviceLevels::kCalibrate;
  if (args.align)
    o.device_levels = fp::EvaluationOptions::DeviceLevels::kAlignEach;
  return o;
}

// The figures over each device's queries after its first `after` (how well
// a device does once it calibrated), one row per method.
void PrintAfter(const fp::Evaluation& eval,
                const std::vector<fp::LabelledQuery>& queries,
                int after) {
  if (after <= 0) return;
  std::printf("after each device's first %d queries:\n", after);
  fp::Evaluation later;
  for (const fp::MethodResult& r : eval.methods) {
    std::map<std::string, int> seen;
    std::vector<double> errors;
    for (size_t i = 0; i < queries.size(); ++i) {
      if (seen[queries[i].device]++ < after) continue;
      if (!std::isnan(r.query_errors_m[i]))
        errors.push_back(r.query_errors_m[i]);
    }
    fp::MethodResult m;
    m.method = r.method;
    m.stats = fp::ComputeErrorStats(errors, {}, {});
    later.methods.push_back(std::move(m));
  }
  std::printf("%s", later.ToString().c_str());
}

StatusOr<std::vector<fp::Method>> ParseMethods(const std::string& text) {
  std::vector<fp::Method> out;
  size_t start = 0;
  while (start <= text.size()) {
    size_t comma = text.find(',', start);
    if (comma == std::string::npos) comma = text.size();
    const std::string name = text.substr(start, comma - start);
    if (!name.empty()) {
      StatusOr<fp::Method> m = fp::ParseMethod(name);
      if (!m.ok()) return m.status().WithContext("--methods");
      out.push_back(*m);
    }
    start = comma + 1;
  }
  if (out.empty()) return InvalidArgumentError("no method", "--methods");
  return out;
}

// The map of `eval locate --map`: a file written by `rfsurvey fingerprint
// export`, or a map id of the --data directory.
StatusOr<fp::FingerprintMap> LoadMap(const LocateArgs& args) {
  if (std::filesystem::is_regular_file(args.map)) {
    std::ifstream in(args.map, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), {});
    if (!in && !in.eof()) return IoError("cannot read", args.map);
    auto map = server::fingerprints::DecodeMap(bytes);
    if (!map.ok()) return map.status().WithContext(args.map);
    return map;
  }
  if (args.data.empty()) {
    return NotFoundError("no such file (give --data to name a stored map)",
                         args.map);
  }
  char* end = nullptr;
  const long long id = std::strtoll(args.map.c_str(), &end, 10);
  if (args.map.empty() || *end != '\0') {
    return InvalidArgumentError("neither a file nor a map id", "--map");
  }
  RFS_ASSIGN_OR_RETURN(auto dir, storage::DataDir::Open(args.data, false));
  storage::FingerprintStore store(dir.db());
  RFS_ASSIGN_OR_RETURN(auto record, store.Find(id));
  if (record && record->frame == "map") {
    std::fprintf(stderr,
                 "warning: map %lld's sites are in its run's own frame, not "
                 "the building's: the errors include where that run put its "
                 "start (register the run with QR codes first)\n",
                 id);
  }
  RFS_ASSIGN_OR_RETURN(auto cbor, store.LoadCbor(id));
  if (!cbor) {
    return FailedPreconditionError("fingerprint map " + args.map +
                                   " is not built yet");
  }
  return server::fingerprints::DecodeMap(*cbor);
}

// A walk with ground truth: its scans, its path, each pose's building and
// floor when the manifest describes the campus, and the device that walked
// it (the manifest's robot_id: a phone for simulated walks).
struct Walk {
  std::vector<WifiScan> scans;
  std::vector<fp::StampedPose2d> path;
  std::vector<std::optional<fp::PoseLevel>> levels;
  std::string device;
};

// The WiFi scans and ground truth of one of `--queries`: a bundle file, or a
// survey id of the --data directory.
StatusOr<Walk> LoadWalk(const LocateArgs& args, const std::string& source) {
  std::vector<WifiScan> scans;
  std::vector<GroundTruthPose> truth;
  ingest::Manifest manifest;
  if (std::filesystem::is_regular_file(source)) {
    ingest::MemorySink sink;
    ingest::ValidationReport report;
    auto read =
        ingest::ReadBundle(source, ingest::BundleReaderOptions{}, sink, report);
    if (!read.ok()) return read.status();
    if (!report.ok()) return report.ToStatus().WithContext(source);
    scans = std::move(sink.Of<streams::Wifi>());
    truth = std::move(sink.Of<streams::GroundTruth>());
    manifest = std::move(sink.manifest);
  } else {
    if (args.data.empty()) {
      return NotFoundError(
          "no such bundle (give --data to name a stored survey)", source);
    }
    RFS_ASSIGN_OR_RETURN(auto dir, storage::DataDir::Open(args.data, false));
    RFS_ASSIGN_OR_RETURN(
        auto inputs,
        server::runs::LoadSurveyInputs(dir.db(), SurveyId(source)));
    scans = std::move(inputs.records.Of<streams::Wifi>());
    truth = std::move(inputs.records.Of<streams::GroundTruth>());
    manifest = std::move(inputs.manifest);
  }
  if (truth.size() < 2) {
    return FailedPreconditionError(
        "has no ground truth: the queries' true positions are unknown", source);
  }
  const std::string frame =
      manifest.groundtruth ? manifest.groundtruth->frame : "building";
  if (frame != "building") {
    std::fprintf(stderr,
                 "rfsurvey: warning: %s's ground truth is in the '%s' frame, "
                 "not the building frame the map is in\n",
                 source.c_str(),
                 frame.c_str());
  }
  std::sort(scans.begin(),
            scans.end(),
            [](const WifiScan& a, const WifiScan& b) { return a.t < b.t; });
  Walk walk;
  walk.scans = std::move(scans);
  walk.device = manifest.robot_id;
  for (const GroundTruthPose& p : truth) {
    if (!walk.path.empty() && p.t <= walk.path.back().t) continue;
    walk.path.push_back({p.t, p.reference_T_body.ToRigid2()});
    if (!manifest.levels) continue;
    const Eigen::Vector3d x = p.reference_T_body.translation();
    const auto level = ingest::LevelAt(*manifest.levels, x.x(), x.y(), x.z());
    walk.levels.push_back(level ? std::optional<fp::PoseLevel>(fp::PoseLevel{
                                      level->building, level->floor})
                                : std::nullopt);
  }
  return walk;
}

std::vector<std::string> SplitList(const std::string& text) {
  std::vector<std::string> out;
  size_t start = 0;
  while (start <= text.size()) {
    size_t comma = text.find(',', start);
    if (comma == std::string::npos) comma = text.size();
    if (comma > start) out.push_back(text.substr(start, comma - start));
    start = comma + 1;
  }
  return out;
}

Status WritePlot(const fp::Evaluation& eval,
                 size_t queries,
                 const std::string& path) {
  std::vector<std::pair<std::string, std::vector<double>>> curves;
  for (const fp::MethodResult& r : eval.methods)
    curves.push_back({std::string(fp::MethodName(r.method)), r.errors_m});
  RFS_ASSIGN_OR_RETURN(
      auto png,
      PlotErrorCdfPng(
          curves,
          "localisation error cdf, " + std::to_string(queries) + " queries"));
  RFS_RETURN_IF_ERROR(WriteBytes(path, png));
  std::fprintf(stderr, "wrote %s\n", path.c_str());
  return Status::Ok();
}

int RunLocateOnMap(const LocateArgs& args,
                   const std::vector<fp::Method>& methods) {
  auto map = LoadMap(args);
  if (!map.ok()) return ReportError(map.status());
  // Every walk of --queries, each its device's queries in order.
  std::vector<fp::LabelledQuery> queries;
  size_t windows = 0, off_level = 0;
  for (const std::string& source : SplitList(args.queries)) {
    auto walk = LoadWalk(args, source);
    if (!walk.ok()) return ReportError(walk.status());
    std::vector<fp::LabelledQuery> all = fp::QueriesAlongTrajectory(
        walk->scans, walk->path, args.window_s, args.step_s);
    std::vector<fp::LabelledQuery> q =
        walk->levels.empty() ? all
                             : fp::QueriesAlongTrajectory(walk->scans,
                                                          walk->path,
                                                          args.window_s,
                                                          args.step_s,
                                                          std::nullopt,
                                                          std::nullopt,
                                                          walk->levels);
    windows += all.size();
    off_level += all.size() - q.size();
    for (fp::LabelledQuery& x : q) {
      x.device = walk->device;
      queries.push_back(std::move(x));
    }
  }
  if (queries.empty()) {
    return ReportError(FailedPreconditionError(
        "no query window: no WiFi scans within the ground truth's span (or "
        "every window outdoors or on stairs)",
        args.queries));
  }
  const size_t on_levels = queries.size();
  if (args.near_sites_m > 0) {
    const double r2 = args.near_sites_m * args.near_sites_m;
    std::erase_if(queries, [&](const fp::LabelledQuery& q) {
      for (const fp::Site& site : map->sites) {
        const bool same_floor =
            !site.floor || !q.floor || *site.floor == *q.floor;
        const bool same_building =
            !site.building || !q.building ||
            map->buildings[static_cast<size_t>(*site.building)] == *q.building;
        if (same_floor && same_building &&
            (site.position_m - q.position_m).squaredNorm() <= r2)
          return false;
      }
      return true;
    });
    if (queries.empty()) {
      return ReportError(FailedPreconditionError(
          "none of the " + std::to_string(windows) +
              " windows is within --near-sites of a site: is the map in the "
              "walk's frame (a registered run)?",
          args.queries));
    }
  }
  auto options = LocalizerOptionsOf(args);
  if (!options.ok()) return ReportError(options.status());
  auto localizer = fp::Localizer::Create(std::move(*map), *options);
  if (!localizer.ok()) return ReportError(localizer.status());
  auto eval_options = EvaluationOptionsOf(args, methods);
  if (!eval_options.ok()) return ReportError(eval_options.status());
  auto eval = fp::EvaluateQueries(*localizer, queries, *eval_options);
  if (!eval.ok()) return ReportError(eval.status());
  std::printf("map %s: %zu sites, %zu access points, %zu buildings\n",
              args.map.c_str(),
              localizer->map().sites.size(),
              localizer->map().access_points.size(),
              localizer->map().buildings.size());
  std::printf("queries %s: %zu windows of %.1f s every %.1f s",
              args.queries.c_str(),
              windows,
              args.window_s,
              args.step_s);
  if (off_level > 0)
    std::printf(", %zu outdoors or on stairs left out", off_level);
  if (args.near_sites_m > 0) {
    std::printf(", %zu of %zu within %.1f m of a site",
                queries.size(),
                on_levels,
                args.near_sites_m);
  }
  std::printf("\n");
  std::printf("%s", eval->ToString().c_str());
  PrintAfter(*eval, queries, args.after);
  if (!args.plot.empty()) {
    if (Status s = WritePlot(*eval, queries.size(), args.plot); !s.ok()) {
      return ReportError(s);
    }
  }
  return kExitOk;
}

int RunLocate(const LocateArgs& args) {
  auto methods = ParseMethods(args.methods);
  if (!methods.ok()) return ReportError(methods.status());
  if (args.dataset.empty() == args.map.empty()) {
    return ReportError(InvalidArgumentError(
        "give either --dataset (a fingerprint dataset) or --map with "
        "--queries (a built map and a walk with ground truth)"));
  }
  if (!args.map.empty()) return RunLocateOnMap(args, *methods);
  LocateDatasetOptions load;
  load.train_patterns = args.train;
  load.query_patterns = args.queries;
  load.pool_visits = args.pool_visits;
  load.single_scans = args.single_scans;
  auto data = LoadLocateDataset(args.dataset, load);
  if (!data.ok()) return ReportError(data.status().WithContext(args.dataset));
  for (const std::string& t : data->train_sets) {
    for (const std::string& q : data->query_sets) {
      if (t == q && !args.leave_one_out) {
        std::fprintf(stderr,
                     "rfsurvey: warning: set %s both trains and queries; the "
                     "figures are optimistic (--leave-one-out holds each "
                     "point out)\n",
                     t.c_str());
      }
    }
  }
  auto map = fp::BuildReferenceMap(data->reference);
  if (!map.ok()) return ReportError(map.status());
  auto options = LocalizerOptionsOf(args);
  if (!options.ok()) return ReportError(options.status());
  auto localizer = fp::Localizer::Create(std::move(map->map), *options);
  if (!localizer.ok()) return ReportError(localizer.status());
  auto eval_options = EvaluationOptionsOf(args, *methods);
  if (!eval_options.ok()) return ReportError(eval_options.status());
  eval_options->reference_points = data->points;
  eval_options->leave_one_out = args.leave_one_out;
  auto eval = fp::EvaluateQueries(*localizer, data->queries, *eval_options);
  if (!eval.ok()) return ReportError(eval.status());
  std::string train, query;
  for (const auto& s : data->train_sets)
    train += (train.empty() ? "" : ",") + s;
  for (const auto& s : data->query_sets)
    query += (query.empty() ? "" : ",") + s;
  std::printf("train %s: %zu scans, %zu sites, %zu access points\n",
              train.c_str(),
              data->reference.size(),
              localizer->map().sites.size(),
              localizer->map().access_points.size());
  std::printf("queries %s: %zu %s%s\n",
              query.c_str(),
              data->queries.size(),
              args.single_scans ? "single scans" : "windows",
              args.leave_one_out ? ", each without its own point's sites" : "");
  std::printf("%s", eval->ToString().c_str());
  PrintAfter(*eval, data->queries, args.after);
  if (!args.plot.empty()) {
    if (Status s = WritePlot(*eval, data->queries.size(), args.plot); !s.ok()) {
      return ReportError(s);
    }
  }
  return kExitOk;
}

// `import uji-lib`.
void RegisterUjiLibImport(CommandRegistry& registry, CLI::App* import) {
  auto dir = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto options = std::make_shared<ingest::UjiLibImportOptions>();
  auto drop = std::make_shared<bool>(false);
  CLI::App* c = registry.Add(
      import,
      "uji-lib",
      "Import the UJI long-term WiFi fingerprinting dataset "
      "(db/MM/{trn,tst}NN{rss,crd,tms,ids}.csv[.gz]) into a fingerprint "
      "dataset directory",
      [dir, out, options, drop] {
        ingest::UjiLibImportOptions o = *options;
        o.correct_bad_floors = !*drop;
        return Report(ingest::ImportUjiLib(*dir, *out, o));
      });
  c->add_option("input", *dir, "The dataset folder (with db/), db/ or a month")
      ->required();
  c->add_option(
       "-o,--output", *out, "The fingerprint dataset directory to write")
      ->required();
  c->add_option("--month",
                options->months,
                "Month folder to import (repeatable; default every one)");
  c->add_option("--floors",
                options->floors,
                "The floors that exist (default: inferred, a floor of one "
                "set only is not one)")
      ->delimiter(',');
  c->add_flag("--drop-bad-floors",
              *drop,
              "Drop blocks on a floor that does not exist instead of moving "
              "them to where the other sets put their point");
  c->add_option("--window-gap",
                options->window_gap_s,
                "Largest gap within one visit, seconds (default 10)");
}

// `import ujiindoorloc`.
void RegisterUjiIndoorLocImport(CommandRegistry& registry, CLI::App* import) {
  auto inputs = std::make_shared<std::vector<std::string>>();
  auto out = std::make_shared<std::string>();
  auto options = std::make_shared<ingest::UjiIndoorLocImportOptions>();
  CLI::App* c = registry.Add(
      import,
      "ujiindoorloc",
      "Import UJIIndoorLoc CSV files (trainingData.csv -> set trn, "
      "validationData.csv -> set tst) into a fingerprint dataset directory",
      [inputs, out, options] {
        std::vector<std::filesystem::path> paths(inputs->begin(),
                                                 inputs->end());
        return Report(ingest::ImportUjiIndoorLoc(paths, *out, *options));
      });
  c->add_option("input", *inputs, "CSV files, or a folder with both")
      ->required();
  c->add_option(
       "-o,--output", *out, "The fingerprint dataset directory to write")
      ->required();
  c->add_option("--window-gap",
                options->window_gap_s,
                "Group consecutive rows of one place, user and phone at most "
                "this many seconds apart into one query window (default 0: "
                "single scans)");
}

// What `eval locate` answers: a dataset's query sets, or walks against a
// map.
void AddLocateInputOptions(CLI::App* c, LocateArgs& args) {
  c->add_option("--dataset",
                args.dataset,
                "A fingerprint dataset directory (rfsurvey import uji-lib / "
                "ujiindoorloc)");
  c->add_option("--map",
                args.map,
                "Or a fingerprint map: a file from `rfsurvey fingerprint "
                "export`, or a map id with --data");
  AddStoreFlags(c, args.data, "Data directory (for map and survey ids)");
  c->add_option("--window-s",
                args.window_s,
                "With --map: query windows of this many seconds (default 3)");
  c->add_option("--step-s",
                args.step_s,
                "With --map: a window every this many seconds (default 2)");
  c->add_option("--near-sites",
                args.near_sites_m,
                "With --map: only the windows whose true position is "
                "within this many metres of a site (default 0: all)")
      ->check(CLI::Range(0.0, 1000.0));
  c->add_option("--train",
                args.train,
                "Sets that make the fingerprints: comma-separated shell "
                "patterns (default 'trn*')");
  c->add_option("--queries",
                args.queries,
                "With --dataset: sets whose windows are the queries "
                "(default 'tst*'); with --map: bundles or survey ids "
                "(with --data), comma-separated, whose ground truth labels "
                "the windows (its building and floor too when the manifest "
                "describes a campus)");
}

// How `eval locate` answers: the methods and their options.
void AddLocateMethodOptions(CLI::App* c, LocateArgs& args) {
  c->add_flag("--leave-one-out",
              args.leave_one_out,
              "Answer each query without the sites of its own point");
  c->add_flag("--single-scans",
              args.single_scans,
              "Each scan of a window is its own query");
  c->add_flag("--pool-visits",
              args.pool_visits,
              "One site per point instead of one per point and visit");
  c->add_option("--methods",
                args.methods,
                "Comma-separated: kl, knn, wknn, horus, sorensen (default "
                "all)");
  c->add_option(
      "--kl-sigma", args.kl_sigma, "KL kernel width, nats (default 3)");
  c->add_option("--kl-k", args.kl_k, "Places in KL's regression (default 3)");
  c->add_option("--knn-k", args.knn_k, "Neighbours of kNN (default 3)");
  c->add_option("--sorensen-k",
                args.sorensen_k,
                "Neighbours (fingerprints) of the Sorensen kNN (default 5)");
  c->add_option("--levels",
                args.levels,
                "hierarchical (building, then floor, then position) or "
                "flat (default hierarchical)");
  c->add_flag("--calibrate",
              args.calibrate,
              "Learn each device's levels online from its queries, in "
              "order (the walk's phone; a dataset scan's device), as "
              "/locate does for a query naming its device");
  c->add_flag("--align",
              args.align,
              "Remove each query's own offset (a level-independent "
              "alignment)");
  c->add_option("--after",
                args.after,
                "Also print the figures over each device's queries after "
                "its first N")
      ->check(CLI::Range(0, 1000000));
  c->add_option("--plot", args.plot, "Write the error CDFs to this PNG");
}

// `eval locate`.
void RegisterEvalLocate(CommandRegistry& registry, CLI::App* eval) {
  auto args = std::make_shared<LocateArgs>();
  CLI::App* c = registry.Add(
      eval,
      "locate",
      "Localisation error of every method (KL divergence, kNN, weighted "
      "kNN, Horus, Sorensen kNN), with building and floor hit rates, on a "
      "fingerprint dataset (fingerprints from the training sets, queries "
      "from the others) or on walks with ground truth against a map",
      [args] { return RunLocate(*args); });
  AddLocateInputOptions(c, *args);
  AddLocateMethodOptions(c, *args);
}

}  // namespace

void RegisterFingerprintCommands(CommandRegistry& registry) {
  CLI::App* import = registry.FindGroup("import");
  if (import == nullptr) {
    import = registry.AddGroup("import",
                               "Turn a public dataset into rfsurvey's formats");
  }
  RegisterUjiLibImport(registry, import);
  RegisterUjiIndoorLocImport(registry, import);
  CLI::App* eval = registry.FindGroup("eval");
  if (eval == nullptr) eval = registry.AddGroup("eval", "Evaluate results");
  RegisterEvalLocate(registry, eval);
}

}  // namespace rfs::cli
