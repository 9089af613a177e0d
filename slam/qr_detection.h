#ifndef RFS_SLAM_QR_DETECTION_H_
#define RFS_SLAM_QR_DETECTION_H_

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/image.h"
#include "core/options.h"
#include "core/qr_landmark.h"
#include "core/status.h"

namespace rfs::slam {

// QR code detection on robot frames (paper section III-E: self-describing
// landmarks "i001 x4.6 y0.6 t-90"), with zxing-cpp (Debian's OpenCV 4.6 has
// no QR decoder). Robot frames are small, blurred, unevenly lit and see codes
// from afar, so each frame goes through several preprocessing variants:
// zxing's try-harder mode with each configured binariser, on the image as it
// is and, when nothing decoded there, on upscaled copies (a pyramid for small
// codes). Results of all variants are merged per code.

// zxing's binarisers (how grey becomes black and white).
enum class QrBinarizer {
  // Threshold from the local mean (zxing's HybridBinarizer): robust to
  // uneven light and self-shadowing.
  kLocalAverage,
  // Threshold at the valley of the global histogram: better on blur and low
  // contrast when the light is even.
  kGlobalHistogram,
  // Fixed threshold 127.
  kFixedThreshold,
};
// "local", "global", "fixed".
StatusOr<QrBinarizer> ParseQrBinarizer(std::string_view text);
std::string_view QrBinarizerName(QrBinarizer binarizer);

struct QrDetectionOptions {
  // zxing's tryHarder: a denser scan for finder patterns. Off saves about
  // half the time and loses codes seen small or at steep angles.
  bool try_harder = true;
  // zxing's tryRotate: also scans rotated images (matters for codes whose
  // finder patterns are hard to find upright).
  bool try_rotate = true;
  // Binarisers tried on every pyramid level; more find more codes under
  // hard light at a linear cost.
  std::vector<QrBinarizer> binarizers = {QrBinarizer::kLocalAverage,
                                         QrBinarizer::kGlobalHistogram};
  // Upscale factors tried, in order, when no code decoded at the previous
  // levels: a 0.4 m code at 4 m spans 59 px at f = 589 px (2.4 px per module
  // for a 25-module code), below what zxing's finder-pattern scan needs;
  // doubling gives it 4.7. Each level costs about factor^2 of the native one.
  // Empty: native resolution only.
  std::vector<double> upscale_factors = {2.0};
  // Run every level and binariser even after a code decoded (a better quality
  // estimate and more codes per frame, at the cost of the upscaled passes).
  bool exhaustive = false;
  // Codes of the same text whose centres are nearer than this fraction of
  // their side are the same code seen by several variants.
  double merge_distance_fraction = 0.5;

  // Every option but the binarisers and upscale factors, with their ranges
  // (qr_options.cc).
  static const OptionSchema<QrDetectionOptions>& Schema();
  // InvalidArgument naming the field
  // ("QrDetectionOptions.upscale_factors[1]").
  Status Validate() const;
};

// One decoded code in one frame.
struct QrSighting {
  std::string text;
  // The symbol's outer corners in pixels of the input image: top-left,
  // top-right, bottom-right, bottom-left as the code reads (zxing's order),
  // averaged over the variants that decoded it.
  std::array<Eigen::Vector2d, 4> corners_px;
  // The landmark the text encodes, when it is one (core/qr_landmark.h).
  std::optional<QrLandmark> landmark;
  // Why the text is not a landmark (the codec's message); empty when it is.
  // Not an error: codes of other uses hang on walls too.
  std::string warning;
  // In [0, 1]: the share of the variants tried that decoded this code, times
  // min(1, side / 40 px). 1 is a crisp, large code; low values are codes at
  // the edge of legibility whose corners are less precise.
  double quality = 0;
  int variants_decoded = 0;
  int variants_tried = 0;
  // Smallest upscale factor that decoded it (1 at native resolution).
  double scale = 1;

  Eigen::Vector2d Center() const;  // Intersection of the diagonals.
  double MeanSidePx() const;
};

struct QrDetectionResult {
  std::vector<QrSighting> sightings;
  // QR symbols found whose data did not decode (zxing's error results): a
  // code is likely in view, so nearby frames deserve a look.
  int candidates = 0;
  int variants_run = 0;
  double elapsed_ms = 0;

  // "2 codes ('i001 x0 y1.2 t0' q 0.83, ...), 1 candidate, 4 variants,
  // 23.1 ms".
  std::string Summary() const;
};

// Detects and decodes the QR codes of one colour image. Errors:
// InvalidArgument for bad options or an image whose buffer does not match
// its size; Internal when zxing or OpenCV throws. An image without codes is
// not an error. Thread-safe (no shared state).
StatusOr<QrDetectionResult> DetectQrCodes(
    const RgbImage& image, const QrDetectionOptions& options = {});

// Which frames of a run to look at: zxing costs tens of milliseconds per
// frame and codes are in view for seconds at a time, so every k-th frame is
// examined, and every frame within dense_radius_frames of a frame that gave
// a sighting or a candidate (and of the caller's likely frames, e.g. where a
// registry landmark should be in view), recursively, so that a code's whole
// pass gets dense sightings.
struct QrScheduleOptions {
  // At 5 Hz and 0.23 m/s, 5 frames are 1 s and 0.23 m: a code legible over
  // 1.5 m of approach is examined about 6 times. Raising it saves time and
  // risks missing short passes.
  int every_k_frames = 5;
  // Lowering it saves time; 0 examines only the sparse frames.
  int dense_radius_frames = 4;

  static const OptionSchema<QrScheduleOptions>& Schema();
  Status Validate() const;
};

// What the caller's detector found in one frame.
struct QrFrameDetections {
  std::vector<QrSighting> sightings;
  int candidates = 0;
};

struct QrFrameSightings {
  size_t frame = 0;
  QrFrameDetections detections;
};

struct QrScanResult {
  // Every examined frame with a sighting, in frame order.
  std::vector<QrFrameSightings> frames;
  int frames_examined = 0;
  int sightings = 0;

  // "412 of 1801 frames examined, 58 sightings in 31 frames".
  std::string Summary(size_t frame_count) const;
};

// Runs `detect` (the caller decodes frame i and calls DetectQrCodes) on the
// frames the schedule picks, each at most once, in increasing frame order
// within each wave. Errors: InvalidArgument for bad options or a likely
// frame out of range; the first error `detect` returns.
StatusOr<QrScanResult> ScanFramesForQr(
    size_t frame_count,
    const std::vector<size_t>& likely_frames,
    const std::function<StatusOr<QrFrameDetections>(size_t frame)>& detect,
    const QrScheduleOptions& options = {},
    const std::function<void(double fraction, std::string_view stage)>&
        progress = {});

}  // namespace rfs::slam

#endif  // RFS_SLAM_QR_DETECTION_H_
