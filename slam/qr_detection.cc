#include "slam/qr_detection.h"

#define ZX_USE_UTF8
#include <ZXing/BarcodeFormat.h>
#include <ZXing/DecodeHints.h>
#include <ZXing/ReadBarcode.h>
#include <ZXing/Result.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <set>

#include "slam/internal/cv_image.h"

namespace rfs::slam {
namespace {

ZXing::Binarizer ToZxing(QrBinarizer b) {
  switch (b) {
    case QrBinarizer::kLocalAverage:
      return ZXing::Binarizer::LocalAverage;
    case QrBinarizer::kGlobalHistogram:
      return ZXing::Binarizer::GlobalHistogram;
    case QrBinarizer::kFixedThreshold:
      return ZXing::Binarizer::FixedThreshold;
  }
  return ZXing::Binarizer::LocalAverage;
}

// One decode of one variant, corners in input-image pixels.
struct RawCode {
  std::string text;
  std::array<Eigen::Vector2d, 4> corners;
  double scale = 1;
  int variant = 0;
};

Eigen::Vector2d DiagonalIntersection(const std::array<Eigen::Vector2d, 4>& c) {
  // Lines c0-c2 and c1-c3: c0 + s (c2 - c0) = c1 + u (c3 - c1).
  const Eigen::Vector2d d1 = c[2] - c[0];
  const Eigen::Vector2d d2 = c[3] - c[1];
  const double den = d1.x() * d2.y() - d1.y() * d2.x();
  if (std::abs(den) < 1e-12) return 0.25 * (c[0] + c[1] + c[2] + c[3]);
  const Eigen::Vector2d w = c[1] - c[0];
  const double s = (w.x() * d2.y() - w.y() * d2.x()) / den;
  return c[0] + s * d1;
}

double MeanSide(const std::array<Eigen::Vector2d, 4>& c) {
  double sum = 0;
  for (int i = 0; i < 4; ++i) sum += (c[(i + 1) % 4] - c[i]).norm();
  return 0.25 * sum;
}

RawCode ToRawCode(const ZXing::Result& r, double scale, int variant) {
  RawCode code;
  code.text = r.text();
  code.scale = scale;
  code.variant = variant;
  const ZXing::Position& p = r.position();
  for (int i = 0; i < 4; ++i) {
    // zxing's integer corners of the upscaled image: pixel centres map back
    // as (x + 0.5) / scale - 0.5.
    code.corners[static_cast<size_t>(i)] =
        Eigen::Vector2d((p[static_cast<size_t>(i)].x + 0.5) / scale - 0.5,
                        (p[static_cast<size_t>(i)].y + 0.5) / scale - 0.5);
  }
  return code;
}

// Decodes one pyramid level (upscaled by `scale`) with every binarizer, each
// a variant; invalid decodes count as candidates. Throws what zxing throws.
void DecodeLevel(const cv::Mat& level,
                 double scale,
                 const QrDetectionOptions& options,
                 QrDetectionResult& result,
                 std::vector<RawCode>& raw) {
  const ZXing::ImageView view(level.data,
                              level.cols,
                              level.rows,
                              ZXing::ImageFormat::Lum,
                              static_cast<int>(level.step));
  for (const QrBinarizer binarizer : options.binarizers) {
    ZXing::DecodeHints hints;
    hints.setFormats(ZXing::BarcodeFormat::QRCode);
    hints.setTryHarder(options.try_harder);
    hints.setTryRotate(options.try_rotate);
    // zxing's own downscaling would undo the pyramid's upscaling.
    hints.setTryDownscale(scale == 1.0);
    hints.setBinarizer(ToZxing(binarizer));
    hints.setReturnErrors(true);
    ++result.variants_run;
    for (const ZXing::Result& r : ZXing::ReadBarcodes(view, hints)) {
      if (r.format() != ZXing::BarcodeFormat::QRCode) continue;
      if (!r.isValid()) {
        ++result.candidates;
        continue;
      }
      raw.push_back(ToRawCode(r, scale, result.variants_run));
    }
  }
}

// Groups the variants' decodes of the same code: the same text, centres
// within `merge_distance_fraction` of the larger mean side.
std::vector<std::vector<size_t>> GroupDecodes(const std::vector<RawCode>& raw,
                                              double merge_distance_fraction) {
  std::vector<std::vector<size_t>> groups;
  for (size_t i = 0; i < raw.size(); ++i) {
    const Eigen::Vector2d c = DiagonalIntersection(raw[i].corners);
    const double side = MeanSide(raw[i].corners);
    bool placed = false;
    for (std::vector<size_t>& g : groups) {
      const RawCode& first = raw[g.front()];
      if (first.text != raw[i].text) continue;
      if ((DiagonalIntersection(first.corners) - c).norm() <=
          merge_distance_fraction * std::max(side, MeanSide(first.corners))) {
        g.push_back(i);
        placed = true;
        break;
      }
    }
    if (!placed) groups.push_back({i});
  }
  return groups;
}

// One sighting from a group of decodes: mean corners, the finest scale, and
// a quality from how many variants decoded it and how large it is.
QrSighting MergeGroup(const std::vector<RawCode>& raw,
                      const std::vector<size_t>& g,
                      int variants_run) {
  QrSighting s;
  s.text = raw[g.front()].text;
  s.scale = raw[g.front()].scale;
  for (auto& corner : s.corners_px) corner.setZero();
  for (const size_t i : g) {
    for (size_t k = 0; k < 4; ++k) s.corners_px[k] += raw[i].corners[k];
    s.scale = std::min(s.scale, raw[i].scale);
  }
  for (auto& corner : s.corners_px) corner /= static_cast<double>(g.size());
  std::set<int> variants;
  for (const size_t i : g) variants.insert(raw[i].variant);
  s.variants_decoded = static_cast<int>(variants.size());
  s.variants_tried = variants_run;
  s.quality = static_cast<double>(s.variants_decoded) / s.variants_tried *
              std::min(1.0, s.MeanSidePx() / 40.0);
  auto landmark = ParseQrLandmark(s.text);
  if (landmark.ok()) {
    s.landmark = *landmark;
  } else {
    const Status& why = landmark.status();
    s.warning = why.context().empty() ? why.message()
                                      : why.context() + ": " + why.message();
  }
  return s;
}

}  // namespace

StatusOr<QrBinarizer> ParseQrBinarizer(std::string_view text) {
  if (text == "local") return QrBinarizer::kLocalAverage;
  if (text == "global") return QrBinarizer::kGlobalHistogram;
  if (text == "fixed") return QrBinarizer::kFixedThreshold;
  return InvalidArgumentError("unknown binarizer '" + std::string(text) +
                              "' (expected local, global or fixed)");
}

std::string_view QrBinarizerName(QrBinarizer binarizer) {
  switch (binarizer) {
    case QrBinarizer::kLocalAverage:
      return "local";
    case QrBinarizer::kGlobalHistogram:
      return "global";
    case QrBinarizer::kFixedThreshold:
      return "fixed";
  }
  return "?";
}

Eigen::Vector2d QrSighting::Center() const {
  return DiagonalIntersection(corners_px);
}

double QrSighting::MeanSidePx() const { return MeanSide(corners_px); }

std::string QrDetectionResult::Summary() const {
  std::string out = std::to_string(sightings.size()) +
                    (sightings.size() == 1 ? " code" : " codes");
  if (!sightings.empty()) {
    out += " (";
    for (size_t i = 0; i < sightings.size(); ++i) {
      char q[32];
      std::snprintf(q, sizeof(q), "' q %.2f", sightings[i].quality);
      out += (i ? ", '" : "'") + sightings[i].text + q;
    }
    out += ")";
  }
  char tail[96];
  std::snprintf(tail,
                sizeof(tail),
                ", %d candidate%s, %d variants, %.1f ms",
                candidates,
                candidates == 1 ? "" : "s",
                variants_run,
                elapsed_ms);
  return out + tail;
}

StatusOr<QrDetectionResult> DetectQrCodes(const RgbImage& image,
                                          const QrDetectionOptions& options) {
  RFS_RETURN_IF_ERROR(options.Validate());
  if (image.width_px <= 0 || image.height_px <= 0 ||
      image.bgr.size() != static_cast<size_t>(image.width_px) *
                              static_cast<size_t>(image.height_px) * 3) {
    return InvalidArgumentError("image buffer does not match its size " +
                                std::to_string(image.width_px) + "x" +
                                std::to_string(image.height_px));
  }
  const auto start = std::chrono::steady_clock::now();
  QrDetectionResult result;
  std::vector<RawCode> raw;
  try {
    const cv::Mat grey = internal::GreyOf(image);
    std::vector<double> levels = {1.0};
    levels.insert(levels.end(),
                  options.upscale_factors.begin(),
                  options.upscale_factors.end());
    for (const double scale : levels) {
      if (!options.exhaustive && !raw.empty()) break;
      cv::Mat level = grey;
      if (scale != 1.0) {
        cv::resize(grey, level, cv::Size(), scale, scale, cv::INTER_CUBIC);
      }
      DecodeLevel(level, scale, options, result, raw);
    }
  } catch (const std::exception& e) {
    return InternalError(std::string("QR detection failed: ") + e.what());
  }

  for (const std::vector<size_t>& g :
       GroupDecodes(raw, options.merge_distance_fraction)) {
    result.sightings.push_back(MergeGroup(raw, g, result.variants_run));
  }
  std::sort(result.sightings.begin(),
            result.sightings.end(),
            [](const QrSighting& a, const QrSighting& b) {
              if (a.text != b.text) return a.text < b.text;
              return a.Center().x() < b.Center().x();
            });
  result.elapsed_ms = std::chrono::duration<double, std::milli>(
                          std::chrono::steady_clock::now() - start)
                          .count();
  return result;
}

std::string QrScanResult::Summary(size_t frame_count) const {
  return std::to_string(frames_examined) + " of " +
         std::to_string(frame_count) + " frames examined, " +
         std::to_string(sightings) + " sightings in " +
         std::to_string(frames.size()) + " frames";
}

StatusOr<QrScanResult> ScanFramesForQr(
    size_t frame_count,
    const std::vector<size_t>& likely_frames,
    const std::function<StatusOr<QrFrameDetections>(size_t frame)>& detect,
    const QrScheduleOptions& options,
    const std::function<void(double fraction, std::string_view stage)>&
        progress) {
  RFS_RETURN_IF_ERROR(options.Validate());
  std::vector<bool> queued(frame_count, false);
  std::set<size_t> pending;
  auto enqueue = [&](size_t f) {
    if (f < frame_count && !queued[f]) {
      queued[f] = true;
      pending.insert(f);
    }
  };
  auto around = [&](size_t f) {
    const size_t r = static_cast<size_t>(options.dense_radius_frames);
    for (size_t g = f >= r ? f - r : 0; g <= f + r; ++g) enqueue(g);
  };
  for (size_t f = 0; f < frame_count;
       f += static_cast<size_t>(options.every_k_frames)) {
    enqueue(f);
  }
  for (const size_t f : likely_frames) {
    if (f >= frame_count) {
      return InvalidArgumentError("frame " + std::to_string(f) +
                                      " is out of range (" +
                                      std::to_string(frame_count) + " frames)",
                                  "likely_frames");
    }
    around(f);
  }
  QrScanResult result;
  while (!pending.empty()) {
    const size_t f = *pending.begin();
    pending.erase(pending.begin());
    auto found = detect(f);
    if (!found.ok())
      return found.status().WithContext("frame " + std::to_string(f));
    ++result.frames_examined;
    if (!found->sightings.empty() || found->candidates > 0) around(f);
    if (!found->sightings.empty()) {
      result.sightings += static_cast<int>(found->sightings.size());
      result.frames.push_back({f, std::move(*found)});
    }
    if (progress && frame_count > 0) {
      progress(static_cast<double>(f + 1) / static_cast<double>(frame_count),
               "qr");
    }
  }
  std::sort(result.frames.begin(),
            result.frames.end(),
            [](const QrFrameSightings& a, const QrFrameSightings& b) {
              return a.frame < b.frame;
            });
  return result;
}

}  // namespace rfs::slam
