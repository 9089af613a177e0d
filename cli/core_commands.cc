// rfsurvey qr parse (the landmark text codec) and qr decode (QR detection on
// image files, slam/qr_detection.h).
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

#include "cli/app.h"
#include "cli/commands.h"
#include "core/angle.h"
#include "core/qr_landmark.h"
#include "slam/image_io.h"
#include "slam/qr_detection.h"

namespace rfs::cli {
namespace {

StatusOr<std::vector<uint8_t>> ReadImageFile(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return NotFoundError("no such file", path);
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return IoError("cannot open for reading", path);
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), {});
  if (in.bad()) return IoError("read failed", path);
  return bytes;
}

// One line per code: "IMAGE 'TEXT' x0,y0 x1,y1 x2,y2 x3,y3 quality Q" with
// the corners top-left, top-right, bottom-right, bottom-left as the code
// reads; "IMAGE -" when nothing decodes. Texts that are not landmarks get a
// warning on stderr.
int RunQrDecode(const std::vector<std::string>& images, bool exhaustive) {
  int worst = kExitOk;
  slam::QrDetectionOptions options;
  options.exhaustive = exhaustive;
  for (const std::string& path : images) {
    auto bytes = ReadImageFile(path);
    if (!bytes.ok()) {
      worst = ReportError(bytes.status());
      continue;
    }
    auto image = slam::DecodeRgb(*bytes);
    if (!image.ok()) {
      worst = ReportError(image.status().WithContext(path));
      continue;
    }
    auto found = slam::DetectQrCodes(*image, options);
    if (!found.ok()) {
      worst = ReportError(found.status().WithContext(path));
      continue;
    }
    if (found->sightings.empty()) {
      std::printf("%s -\n", path.c_str());
      continue;
    }
    for (const slam::QrSighting& s : found->sightings) {
      std::string line = path + " '" + s.text + "'";
      char corner[64];
      for (const Eigen::Vector2d& c : s.corners_px) {
        std::snprintf(corner, sizeof(corner), " %.1f,%.1f", c.x(), c.y());
        line += corner;
      }
      std::snprintf(corner, sizeof(corner), " quality %.2f", s.quality);
      line += corner;
      std::printf("%s\n", line.c_str());
      if (!s.warning.empty()) {
        std::fprintf(stderr,
                     "rfsurvey: warning: %s: not a landmark: %s\n",
                     path.c_str(),
                     s.warning.c_str());
      }
    }
  }
  return worst;
}

}  // namespace

void RegisterCoreCommands(CommandRegistry& registry) {
  CLI::App* qr = registry.AddGroup(
      "qr", "QR landmark codes: check their text, decode them in images");
  auto texts = std::make_shared<std::vector<std::string>>();
  CLI::App* parse = registry.Add(
      qr,
      "parse",
      "Check landmark texts like 'i001 x4.6 y0.6 t-90' and print the pose each "
      "one encodes",
      [texts] {
        int worst = kExitOk;
        for (const std::string& text : *texts) {
          auto landmark = ParseQrLandmark(text);
          if (!landmark.ok()) {
            worst = ReportError(landmark.status());
            continue;
          }
          std::printf("id=%d x_m=%.3f y_m=%.3f theta_deg=%.2f canonical='%s'\n",
                      landmark->id.value(),
                      landmark->x_m,
                      landmark->y_m,
                      RadToDeg(landmark->theta_rad),
                      FormatQrLandmark(*landmark).c_str());
        }
        return worst;
      });
  parse->add_option("text", *texts, "Landmark texts (quote each one)")
      ->required();

  auto images = std::make_shared<std::vector<std::string>>();
  auto exhaustive = std::make_shared<bool>(false);
  CLI::App* decode = registry.Add(
      qr,
      "decode",
      "Find and decode the QR codes of images (PNG, JPEG): per code, its text "
      "and corners (top-left, top-right, bottom-right, bottom-left, pixels); "
      "'-' for an image without a code",
      [images, exhaustive] { return RunQrDecode(*images, *exhaustive); });
  decode->add_option("image", *images, "Image files")->required();
  decode->add_flag("--exhaustive",
                   *exhaustive,
                   "Run every binariser and pyramid level even after a code "
                   "decoded (more codes per image, better quality figures)");
}

}  // namespace rfs::cli
