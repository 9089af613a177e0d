#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "cli/app.h"
#include "cli/commands.h"
#include "core/time.h"
#include "ingest/importers/carmen.h"
#include "ingest/importers/dpslam_log.h"
#include "ingest/importers/import_summary.h"
#include "ingest/importers/seven_scenes.h"
#include "ingest/importers/tinyslam_log.h"
#include "ingest/importers/tum.h"

namespace rfs::cli {
namespace {

// What every import subcommand takes.
struct CommonArgs {
  std::string input;
  std::string output;
  std::string survey_id;
  bool zstd = false;

  ingest::BundleWriterOptions bundle() const {
    ingest::BundleWriterOptions options;
    options.zstd = zstd;
    return options;
  }
};

void AddCommonArgs(CLI::App* command,
                   CommonArgs& args,
                   const std::string& input_help) {
  command->add_option("input", args.input, input_help)->required();
  command
      ->add_option("-o,--output", args.output, "The bundle to write (a .tar)")
      ->required();
  command->add_option(
      "--survey-id",
      args.survey_id,
      "Survey id for the bundle (default: derived from the input's name)");
  command->add_flag(
      "--zstd", args.zstd, "zstd-compress the bundle (write a .tar.zst)");
}

int Report(const StatusOr<ingest::ImportSummary>& summary) {
  if (!summary.ok()) return ReportError(summary.status());
  std::printf("%s\n", summary->ToString().c_str());
  return kExitOk;
}

// Parses "--start-time" seconds; unset means the importer's default.
StatusOr<std::optional<Time>> StartTime(const std::string& text) {
  if (text.empty()) return std::optional<Time>();
  StatusOr<Time> t = ParseSeconds(text);
  if (!t.ok()) return t.status().WithContext("--start-time");
  return std::optional<Time>(*t);
}

// `import tum`.
void RegisterTumImport(CommandRegistry& registry, CLI::App* group) {
  auto args = std::make_shared<CommonArgs>();
  auto preset = std::make_shared<std::string>("auto");
  CLI::App* c = registry.Add(
      group,
      "tum",
      "Import a TUM RGB-D sequence folder (rgb.txt, depth.txt, "
      "groundtruth.txt)",
      [args, preset] {
        auto parsed = ingest::ParseTumPreset(*preset);
        if (!parsed.ok()) return ReportError(parsed.status());
        ingest::TumImportOptions options;
        options.survey_id = args->survey_id;
        options.preset = *parsed;
        options.bundle = args->bundle();
        return Report(ingest::ImportTum(args->input, args->output, options));
      });
  AddCommonArgs(c, *args, "The sequence folder");
  c->add_option("--preset",
                *preset,
                "Camera calibration: fr1, fr2, fr3 or auto (from "
                "'freiburgN' or 'frN' in the folder name or list comments)");
}

// `import 7scenes`.
void RegisterSevenScenesImport(CommandRegistry& registry, CLI::App* group) {
  auto args = std::make_shared<CommonArgs>();
  auto start = std::make_shared<std::string>();
  auto rate_hz = std::make_shared<double>(30.0);
  CLI::App* c = registry.Add(
      group,
      "7scenes",
      "Import a Microsoft 7-Scenes sequence folder (frame-NNNNNN.color, "
      ".depth, .pose)",
      [args, start, rate_hz] {
        auto t = StartTime(*start);
        if (!t.ok()) return ReportError(t.status());
        ingest::SevenScenesImportOptions options;
        options.survey_id = args->survey_id;
        if (*t) options.start_time = **t;
        options.frame_rate_hz = *rate_hz;
        options.bundle = args->bundle();
        return Report(
            ingest::ImportSevenScenes(args->input, args->output, options));
      });
  AddCommonArgs(c, *args, "The sequence folder");
  c->add_option("--start-time",
                *start,
                "Time of frame 0, seconds since the epoch (default 0)");
  c->add_option(
      "--frame-rate", *rate_hz, "Frames per second (default 30, Kinect)");
}

// `import carmen`.
void RegisterCarmenImport(CommandRegistry& registry, CLI::App* group) {
  auto args = std::make_shared<CommonArgs>();
  auto reference = std::make_shared<bool>(false);
  auto seed = std::make_shared<std::optional<uint64_t>>();
  auto laser = std::make_shared<std::string>();
  auto clock = std::make_shared<std::string>("auto");
  auto rate_hz =
      std::make_shared<double>(ingest::CarmenImportOptions().rate_hz);
  CLI::App* c = registry.Add(
      group,
      "carmen",
      "Import a CARMEN laser log (FLASER, RLASER, ROBOTLASER, RAWLASER or "
      "LASER scans with their odometry; .gz accepted)",
      [args, reference, seed, laser, clock, rate_hz] {
        ingest::CarmenImportOptions options;
        options.survey_id = args->survey_id;
        options.reference_poses = *reference;
        options.perturb_odometry_seed = *seed;
        options.laser = *laser;
        auto parsed = ingest::ParseCarmenClock(*clock);
        if (!parsed.ok()) return ReportError(parsed.status());
        options.clock = *parsed;
        options.rate_hz = *rate_hz;
        options.bundle = args->bundle();
        return Report(ingest::ImportCarmen(args->input, args->output, options));
      });
  AddCommonArgs(c, *args, "The log file");
  c->add_flag("--reference-poses",
              *reference,
              "Also write the laser messages' poses as ground truth ('log "
              "reference')");
  c->add_option_function<uint64_t>(
      "--perturb-odometry",
      [seed](const uint64_t& value) { *seed = value; },
      "Replace the odometry by the reference poses plus seeded noise "
      "(docs/importers.md); implies --reference-poses");
  c->add_option("--laser",
                *laser,
                "The laser messages to import (FLASER, RLASER, ROBOTLASER1, "
                "RAWLASER2, ...; default: the front laser the log carries)");
  c->add_option("--clock",
                *clock,
                "The time stamps that order the scans: auto (default: "
                "ipc_timestamp, else logger_timestamp, else the file's "
                "order), ipc, logger or file-order");
  c->add_option("--rate",
                *rate_hz,
                "Scans per second when the file's order times them "
                "(default 5)");
}

// `import dpslam`.
void RegisterDpSlamImport(CommandRegistry& registry, CLI::App* group) {
  auto args = std::make_shared<CommonArgs>();
  auto start = std::make_shared<std::string>();
  auto rate_hz = std::make_shared<double>(5.0);
  CLI::App* c = registry.Add(
      group,
      "dpslam",
      "Import a DP-SLAM log (Odometry / Laser lines, e.g. loop5.log; .gz "
      "accepted)",
      [args, start, rate_hz] {
        auto t = StartTime(*start);
        if (!t.ok()) return ReportError(t.status());
        ingest::DpSlamImportOptions options;
        options.survey_id = args->survey_id;
        if (*t) options.start_time = **t;
        options.scan_rate_hz = *rate_hz;
        options.bundle = args->bundle();
        return Report(
            ingest::ImportDpSlamLog(args->input, args->output, options));
      });
  AddCommonArgs(c, *args, "The log file");
  c->add_option("--start-time",
                *start,
                "Time of the first reading, seconds since the epoch "
                "(default 0)");
  c->add_option("--scan-rate",
                *rate_hz,
                "Readings per second to synthesize times with (default 5; "
                "the log has no times)");
}

// `import tinyslam`.
void RegisterTinySlamImport(CommandRegistry& registry, CLI::App* group) {
  auto args = std::make_shared<CommonArgs>();
  CLI::App* c = registry.Add(
      group,
      "tinyslam",
      "Import a tinySLAM log (exp*.dat: wheel encoders and Hokuyo scans; "
      ".gz accepted)",
      [args] {
        ingest::TinySlamImportOptions options;
        options.survey_id = args->survey_id;
        options.bundle = args->bundle();
        return Report(
            ingest::ImportTinySlamLog(args->input, args->output, options));
      });
  AddCommonArgs(c, *args, "The log file");
}

}  // namespace

void RegisterImportCommands(CommandRegistry& registry) {
  CLI::App* group = registry.AddGroup(
      "import",
      "Turn a public dataset (TUM RGB-D, 7-Scenes, CARMEN, DP-SLAM, tinySLAM) "
      "into a survey bundle, or a WiFi fingerprinting dataset (UJI) into a "
      "fingerprint dataset");

  RegisterTumImport(registry, group);
  RegisterSevenScenesImport(registry, group);
  RegisterCarmenImport(registry, group);
  RegisterDpSlamImport(registry, group);
  RegisterTinySlamImport(registry, group);
}

}  // namespace rfs::cli
