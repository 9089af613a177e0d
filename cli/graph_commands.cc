// rfsurvey graph optimize / graph cost: 2D pose graph files (g2o
// VERTEX_SE2/EDGE_SE2, TORO VERTEX2/EDGE2, gzip-compressed or not) through
// slam/pose_graph.
#include <zlib.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>

#include "cli/app.h"
#include "cli/commands.h"
#include "slam/pose_graph/graph_io.h"
#include "slam/pose_graph/optimizer.h"

namespace rfs::cli {
namespace {

// The file's text, gunzipped when it is gzip (zlib reads plain files
// through the same calls).
StatusOr<std::string> ReadGraphFile(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return NotFoundError("no such file", path);
  }
  gzFile file = gzopen(path.c_str(), "rb");
  if (file == nullptr) return IoError("cannot open for reading", path);
  std::string text;
  char buf[1 << 16];
  for (;;) {
    const int n = gzread(file, buf, sizeof(buf));
    if (n < 0) {
      int code = 0;
      const std::string why = gzerror(file, &code);
      gzclose(file);
      return DataLossError("corrupt gzip stream: " + why, path);
    }
    if (n == 0) break;
    text.append(buf, static_cast<size_t>(n));
  }
  gzclose(file);
  return text;
}

// The name errors cite: the file name without ".gz" (line numbers count the
// decompressed text).
std::string DisplayName(const std::string& path) {
  std::string name = std::filesystem::path(path).filename().string();
  if (name.size() > 3 && name.ends_with(".gz")) name.resize(name.size() - 3);
  return name;
}

struct OptimizeArgs {
  std::string input;
  std::string output;
  std::string objective = "chi2";
  std::string optimizer = "ceres";
  std::string init = "chordal";
  std::string robust = "none";
  std::string format;
  int iterations = 200;
  int sgd_iterations = 100;
  int threads = 1;
};

int RunOptimize(const OptimizeArgs& args) {
  auto objective = slam::ParsePoseGraphObjective(args.objective);
  if (!objective.ok())
    return ReportError(objective.status().WithContext("--objective"));
  auto optimizer = slam::ParsePoseGraphOptimizer(args.optimizer);
  if (!optimizer.ok())
    return ReportError(optimizer.status().WithContext("--optimizer"));
  auto init = slam::ParsePoseGraphInitialization(args.init);
  if (!init.ok()) return ReportError(init.status().WithContext("--init"));
  auto robust = slam::ParseRobustLoss(args.robust);
  if (!robust.ok()) return ReportError(robust.status().WithContext("--robust"));
  // Output format: --format, else by extension (.graph: TORO, else g2o).
  slam::PoseGraphFormat format = slam::PoseGraphFormat::kG2o;
  if (!args.format.empty()) {
    auto parsed = slam::ParsePoseGraphFormat(args.format);
    if (!parsed.ok())
      return ReportError(parsed.status().WithContext("--format"));
    format = *parsed;
  } else if (std::filesystem::path(args.output).extension() == ".graph") {
    format = slam::PoseGraphFormat::kToro;
  }

  auto text = ReadGraphFile(args.input);
  if (!text.ok()) return ReportError(text.status());
  auto graph = slam::ParsePoseGraph(*text, DisplayName(args.input));
  if (!graph.ok()) return ReportError(graph.status());

  slam::PoseGraphOptions options;
  options.objective = *objective;
  options.optimizer = *optimizer;
  options.initialization = *init;
  options.robust_loss = *robust;
  options.robust_edges = *robust != slam::RobustLoss::kNone;
  options.max_iterations = args.iterations;
  options.sgd_iterations = args.sgd_iterations;
  options.num_threads = args.threads;
  auto result = slam::OptimizePoseGraph(*graph, options);
  if (!result.ok()) return ReportError(result.status().WithContext(args.input));
  auto out = slam::FormatPoseGraph(result->graph, format);
  if (!out.ok()) return ReportError(out.status().WithContext(args.output));
  const Status written = WriteText(args.output, *out);
  if (!written.ok()) return ReportError(written);
  std::printf("%s\n", result->summary.Summary().c_str());
  std::printf("final_cost %.10g\n", result->summary.final_cost);
  std::fprintf(stderr,
               "wrote %s (%s)\n",
               args.output.c_str(),
               std::string(slam::PoseGraphFormatName(format)).c_str());
  return kExitOk;
}

struct CostArgs {
  std::string input;
  std::string objective = "chi2";
};

int RunCost(const CostArgs& args) {
  auto objective = slam::ParsePoseGraphObjective(args.objective);
  if (!objective.ok())
    return ReportError(objective.status().WithContext("--objective"));
  auto text = ReadGraphFile(args.input);
  if (!text.ok()) return ReportError(text.status());
  auto graph = slam::ParsePoseGraph(*text, DisplayName(args.input));
  if (!graph.ok()) return ReportError(graph.status());
  auto guessed = slam::InitialGuessFromOdometry(*graph);
  if (!guessed.ok()) return ReportError(guessed.status());
  auto cost = slam::EvaluatePoseGraphCost(*guessed, *objective);
  if (!cost.ok()) return ReportError(cost.status());
  std::printf("nodes %zu\nedges %zu\npriors %zu\n%s %.10g\n",
              guessed->nodes.size(),
              guessed->edges.size(),
              guessed->priors.size(),
              std::string(slam::PoseGraphObjectiveName(*objective)).c_str(),
              *cost);
  return kExitOk;
}

}  // namespace

void RegisterGraphCommands(CommandRegistry& registry) {
  CLI::App* graph = registry.AddGroup(
      "graph",
      "2D pose graph files: g2o (VERTEX_SE2/EDGE_SE2) and TORO "
      "(VERTEX2/EDGE2), plain or .gz");
  {
    auto args = std::make_shared<OptimizeArgs>();
    CLI::App* c = registry.Add(
        graph,
        "optimize",
        "Optimise a pose graph file and write the result (g2o, or TORO for "
        "a .graph output)",
        [args] { return RunOptimize(*args); });
    c->add_option("input", args->input, "The graph (format detected)")
        ->required();
    c->add_option("-o,--output", args->output, "Where to write the result")
        ->required();
    c->add_option("--objective",
                  args->objective,
                  "chi2 (default: 1/2 sum e^T Omega e, errors in the frame of "
                  "the edge's first node), g2o-edgese2 (g2o's own error "
                  "vectors) or sesync (SE-Sync's objective)");
    c->add_option("--optimizer",
                  args->optimizer,
                  "ceres (default: Levenberg-Marquardt, sparse Cholesky) or "
                  "sgd (TORO's tree-parameterised SGD)");
    c->add_option("--init",
                  args->init,
                  "chordal (default: chordal relaxation, then translations) "
                  "or given (the file's VERTEX lines, chained odometry where "
                  "there are none)");
    c->add_option("--robust",
                  args->robust,
                  "Robust loss on every edge: none (default), huber or cauchy");
    c->add_option("--format", args->format, "Output format: g2o or toro");
    c->add_option("--iterations",
                  args->iterations,
                  "Levenberg-Marquardt iteration cap (default 200)");
    c->add_option("--sgd-iterations",
                  args->sgd_iterations,
                  "SGD sweeps (default 100, TORO's)");
    c->add_option("--threads", args->threads, "Solver threads (default 1)");
  }
  {
    auto args = std::make_shared<CostArgs>();
    CLI::App* c = registry.Add(
        graph,
        "cost",
        "Print a graph file's objective at its own poses (chained odometry "
        "where it has none)",
        [args] { return RunCost(*args); });
    c->add_option("input", args->input, "The graph (format detected)")
        ->required();
    c->add_option("--objective",
                  args->objective,
                  "chi2 (default), g2o-edgese2 or sesync");
  }
}

}  // namespace rfs::cli
