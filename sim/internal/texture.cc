#include "sim/internal/texture.h"

#define ZX_USE_UTF8
#include <ZXing/BarcodeFormat.h>
#include <ZXing/BitMatrix.h>
#include <ZXing/MultiFormatWriter.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <exception>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "core/qr_landmark.h"
#include "sim/internal/random.h"

namespace rfs::sim::internal {
namespace {

// Quiet zone around a QR symbol, in modules (ISO/IEC 18004 asks for 4).
constexpr int kQuietZoneModules = 4;
// The caption strip under a poster's code, as a fraction of the code side.
constexpr double kCaptionFraction = 0.15;

Texture FromMat(const cv::Mat& bgr,
                double texels_per_m,
                bool wrap_u,
                bool wrap_v) {
  Texture t;
  t.texels_per_m = texels_per_m;
  t.wrap_u = wrap_u;
  t.wrap_v = wrap_v;
  cv::Mat level;
  cv::cvtColor(bgr, level, cv::COLOR_BGR2BGRA);
  while (true) {
    Texture::Level l;
    l.width = level.cols;
    l.height = level.rows;
    l.bgrx.resize(static_cast<size_t>(l.width) * l.height * 4);
    for (int y = 0; y < l.height; ++y) {
      std::copy_n(level.ptr<uint8_t>(y),
                  static_cast<size_t>(l.width) * 4,
                  l.bgrx.data() + static_cast<size_t>(y) * l.width * 4);
    }
    t.levels.push_back(std::move(l));
    if (level.cols == 1 && level.rows == 1) break;
    cv::Mat next;
    cv::resize(level,
               next,
               cv::Size(std::max(1, (level.cols + 1) / 2),
                        std::max(1, (level.rows + 1) / 2)),
               0,
               0,
               cv::INTER_AREA);
    level = next;
  }
  return t;
}

cv::Scalar Jitter(Rng& rng, const cv::Scalar& c, double amount) {
  return cv::Scalar(
      std::clamp(c[0] + rng.Uniform(-amount, amount), 0.0, 255.0),
      std::clamp(c[1] + rng.Uniform(-amount, amount), 0.0, 255.0),
      std::clamp(c[2] + rng.Uniform(-amount, amount), 0.0, 255.0));
}

// Adds smooth large-scale shading (`low_db` levels, features of about
// `scale_px`) and fine grain (`grain` levels) to an 8-bit image.
void AddPaintVariation(cv::Mat& img,
                       double low_levels,
                       double scale_px,
                       double grain_levels,
                       uint64_t seed) {
  cv::RNG cvrng(seed | 1);
  const int sw = std::max(2, static_cast<int>(img.cols / scale_px) + 2);
  const int sh = std::max(2, static_cast<int>(img.rows / scale_px) + 2);
  cv::Mat small(sh, sw, CV_32F);
  cvrng.fill(small, cv::RNG::NORMAL, 0.0, low_levels);
  cv::Mat low;
  cv::resize(small, low, img.size(), 0, 0, cv::INTER_CUBIC);
  cv::Mat grain(img.size(), CV_32F);
  cvrng.fill(grain, cv::RNG::NORMAL, 0.0, grain_levels);
  cv::Mat delta = low + grain;
  cv::Mat delta3;
  cv::merge(std::vector<cv::Mat>{delta, delta, delta}, delta3);
  cv::Mat f;
  img.convertTo(f, CV_32FC3);
  f += delta3;
  f.convertTo(img, CV_8UC3);
}

const std::array<const char*, 24> kWords = {
    "ROOM",   "LAB",   "MEETING", "PRINTER", "EXIT",    "NOTICE",
    "SAFETY", "FLOOR", "WIFI",    "SERVER",  "KITCHEN", "OFFICE",
    "BELL",   "LABS",  "PROJECT", "SEMINAR", "TUESDAY", "3F",
    "RADIO",  "ROBOT", "SLAM",    "DEPTH",   "MAP",     "TEAM"};

std::string RandomText(Rng& rng, int words) {
  std::string s;
  for (int i = 0; i < words; ++i) {
    if (i > 0) s += ' ';
    s += kWords[static_cast<size_t>(rng.UniformInt(0, kWords.size() - 1))];
  }
  return s;
}

// Text scaled to fit a box of `height_px`, left-aligned at `origin`.
void Text(cv::Mat& img,
          const std::string& text,
          cv::Point origin,
          double height_px,
          const cv::Scalar& colour,
          int thickness = 1) {
  const double scale = std::max(0.2, height_px / 22.0);
  cv::putText(img,
              text,
              origin,
              cv::FONT_HERSHEY_SIMPLEX,
              scale,
              colour,
              std::max(1, thickness),
              cv::LINE_AA);
}

class WallPainter {
 public:
  WallPainter(cv::Mat& img, double tpm, double height_m, Rng& rng)
      : img_(img), tpm_(tpm), height_m_(height_m), rng_(rng) {}

  // A rectangle from metres along the wall and heights above the floor.
  cv::Rect R(double x_m, double bottom_m, double w_m, double h_m) const {
    const int x0 = static_cast<int>(std::lround(x_m * tpm_));
    const int y0 =
        static_cast<int>(std::lround((height_m_ - bottom_m - h_m) * tpm_));
    return cv::Rect(x0,
                    y0,
                    std::max(1, static_cast<int>(std::lround(w_m * tpm_))),
                    std::max(1, static_cast<int>(std::lround(h_m * tpm_))));
  }
  int Px(double m) const {
    return std::max(1, static_cast<int>(std::lround(m * tpm_)));
  }

  void Fill(const cv::Rect& r, const cv::Scalar& c) {
    cv::rectangle(img_, r & Bounds(), c, cv::FILLED);
  }
  void Frame(const cv::Rect& r, const cv::Scalar& c, int px) {
    cv::rectangle(img_, r, c, px);
  }
  cv::Rect Bounds() const { return cv::Rect(0, 0, img_.cols, img_.rows); }

  void Door(double x, double width) {
    const cv::Scalar frame = Jitter(rng_, {70, 80, 90}, 15);
    const cv::Scalar wood = Jitter(rng_, {70, 110, 160}, 25);
    const cv::Rect outer = R(x - 0.05, 0, width + 0.1, 2.15);
    Fill(outer, frame);
    const cv::Rect leaf = R(x, 0, width, 2.1);
    Fill(leaf, wood);
    // Wood grain: faint vertical streaks.
    for (int i = 0; i < 30; ++i) {
      const int gx = leaf.x + rng_.UniformInt(0, leaf.width - 1);
      cv::line(img_,
               {gx, leaf.y},
               {gx + rng_.UniformInt(-3, 3), leaf.y + leaf.height - 1},
               Jitter(rng_, wood, 18),
               1);
    }
    // Two recessed panels, a kick plate and a handle.
    Frame(R(x + 0.12, 1.15, width - 0.24, 0.8),
          Jitter(rng_, wood, 30),
          Px(0.015));
    Frame(
        R(x + 0.12, 0.2, width - 0.24, 0.8), Jitter(rng_, wood, 30), Px(0.015));
    Fill(R(x + 0.02, 0.02, width - 0.04, 0.15), {150, 155, 160});
    const bool hinge_left = rng_.Bernoulli(0.5);
    const double hx = hinge_left ? x + width - 0.14 : x + 0.06;
    Fill(R(hx, 0.98, 0.08, 0.04), {185, 190, 195});
    Fill(R(hx + (hinge_left ? 0.0 : 0.05), 0.93, 0.03, 0.14), {120, 125, 130});
    // Room number plate beside the door.
    const double px = hinge_left ? x - 0.3 : x + width + 0.1;
    const cv::Rect plate = R(px, 1.45, 0.2, 0.1);
    Fill(plate, {235, 235, 235});
    Frame(plate, {40, 40, 40}, 1);
    Text(img_,
         "3-" + std::to_string(rng_.UniformInt(100, 399)),
         {plate.x + 2, plate.y + plate.height - 3},
         plate.height * 0.6,
         {20, 20, 20},
         1);
  }

  void NoticeBoard(double x, double width) {
    const cv::Rect board = R(x, 1.0, width, 0.8);
    Fill(board, Jitter(rng_, {80, 125, 175}, 15));
    Frame(board, {50, 70, 90}, Px(0.025));
    const int sheets = rng_.UniformInt(5, 9);
    for (int i = 0; i < sheets; ++i) {
      const double w = rng_.Uniform(0.15, 0.3);
      const double h = rng_.Uniform(0.15, 0.3);
      const double sx =
          x + rng_.Uniform(0.03, std::max(0.04, width - w - 0.03));
      const double sy = 1.0 + rng_.Uniform(0.03, 0.8 - h - 0.03);
      static const std::array<cv::Scalar, 4> papers = {
          cv::Scalar(245, 245, 245),
          {170, 240, 250},
          {220, 200, 250},
          {240, 230, 200}};
      const cv::Rect sheet = R(sx, sy, w, h);
      Fill(sheet, papers[static_cast<size_t>(rng_.UniformInt(0, 3))]);
      const int lines = rng_.UniformInt(2, 6);
      for (int l = 0; l < lines; ++l) {
        const int ly = sheet.y + (l + 1) * sheet.height / (lines + 1);
        if (rng_.Bernoulli(0.4)) {
          Text(img_,
               RandomText(rng_, 2),
               {sheet.x + 2, ly},
               Px(0.025),
               {40, 40, 40});
        } else {
          cv::line(
              img_,
              {sheet.x + 3, ly},
              {sheet.x + 3 + rng_.UniformInt(sheet.width / 3, sheet.width - 6),
               ly},
              {60, 60, 60},
              1);
        }
      }
      cv::circle(img_,
                 {sheet.x + sheet.width / 2, sheet.y + 3},
                 std::max(1, Px(0.008)),
                 Jitter(rng_, {40, 40, 200}, 40),
                 cv::FILLED);
    }
  }

  void Picture(double x, double width) {
    const double h = rng_.Uniform(0.4, 0.6);
    const cv::Rect frame = R(x, 1.5 - h / 2, width, h);
    Fill(frame, Jitter(rng_, {30, 30, 30}, 20));
    const cv::Rect inner =
        R(x + 0.04, 1.5 - h / 2 + 0.04, width - 0.08, h - 0.08);
    Fill(inner, Jitter(rng_, {200, 200, 200}, 50));
    const int shapes = rng_.UniformInt(4, 10);
    for (int i = 0; i < shapes; ++i) {
      const cv::Point p(inner.x + rng_.UniformInt(0, inner.width - 1),
                        inner.y + rng_.UniformInt(0, inner.height - 1));
      const cv::Scalar c(rng_.UniformInt(0, 255),
                         rng_.UniformInt(0, 255),
                         rng_.UniformInt(0, 255));
      const int s =
          std::max(2, rng_.UniformInt(inner.height / 8, inner.height / 3));
      cv::Mat roi = img_(inner);
      const cv::Point q = p - inner.tl();
      switch (rng_.UniformInt(0, 2)) {
        case 0:
          cv::circle(roi, q, s, c, cv::FILLED, cv::LINE_AA);
          break;
        case 1:
          cv::rectangle(roi, q, q + cv::Point(s, s * 2 / 3), c, cv::FILLED);
          break;
        default:
          cv::line(roi,
                   q,
                   q + cv::Point(rng_.UniformInt(-s, s), s),
                   c,
                   std::max(1, s / 6),
                   cv::LINE_AA);
      }
    }
  }

  void Sign(double x) {
    const bool exit = rng_.Bernoulli(0.3);
    const cv::Rect sign = R(x, rng_.Uniform(1.6, 1.9), 0.32, 0.14);
    Fill(sign, exit ? cv::Scalar(60, 150, 40) : cv::Scalar(150, 90, 30));
    Text(img_,
         exit ? "EXIT" : RandomText(rng_, 1),
         {sign.x + 3, sign.y + sign.height - 3},
         sign.height * 0.7,
         {250, 250, 250},
         2);
  }

  void FireStation(double x) {
    Fill(R(x, 0.7, 0.35, 0.6), {40, 40, 190});
    Frame(R(x, 0.7, 0.35, 0.6), {30, 30, 90}, Px(0.01));
    Fill(R(x + 0.05, 0.8, 0.25, 0.35), {210, 225, 235});
    Fill(R(x + 0.02, 1.45, 0.3, 0.2), {40, 40, 200});
    Text(img_,
         "FIRE",
         {R(x + 0.02, 1.45, 0.3, 0.2).x + 2, R(x, 1.47, 0.3, 0.05).y},
         Px(0.06),
         {250, 250, 250},
         2);
  }

  void Whiteboard(double x, double width) {
    const cv::Rect board = R(x, 0.9, width, 1.0);
    Fill(board, {242, 242, 240});
    Frame(board, {160, 160, 165}, Px(0.02));
    const int strokes = rng_.UniformInt(4, 9);
    static const std::array<cv::Scalar, 3> pens = {
        cv::Scalar(160, 60, 20), {30, 30, 190}, {30, 30, 30}};
    for (int i = 0; i < strokes; ++i) {
      std::vector<cv::Point> pts;
      cv::Point p(board.x + rng_.UniformInt(5, board.width - 6),
                  board.y + rng_.UniformInt(5, board.height - 6));
      for (int k = 0; k < 6; ++k) {
        pts.push_back(p);
        p += cv::Point(rng_.UniformInt(-12, 12), rng_.UniformInt(-8, 8));
        p.x = std::clamp(p.x, board.x + 2, board.x + board.width - 3);
        p.y = std::clamp(p.y, board.y + 2, board.y + board.height - 3);
      }
      cv::polylines(img_,
                    pts,
                    false,
                    pens[static_cast<size_t>(rng_.UniformInt(0, 2))],
                    1,
                    cv::LINE_AA);
    }
    Text(img_,
         RandomText(rng_, 2),
         {board.x + 6, board.y + board.height / 4},
         Px(0.05),
         {160, 60, 20});
  }

  void Switch(double x) {
    Fill(R(x, 1.1, 0.08, 0.12), {225, 225, 225});
    Frame(R(x, 1.1, 0.08, 0.12), {150, 150, 150}, 1);
    Fill(R(x + 0.025, 1.13, 0.03, 0.06), {190, 190, 190});
  }

 private:
  cv::Mat& img_;
  double tpm_;
  double height_m_;
  Rng& rng_;
};

cv::Scalar PaintColour(Rng& rng) {
  static const std::array<cv::Scalar, 6> palette = {cv::Scalar(222, 230, 234),
                                                    {186, 210, 226},
                                                    {204, 204, 198},
                                                    {226, 212, 190},
                                                    {198, 222, 204},
                                                    {210, 218, 228}};
  return Jitter(rng, palette[static_cast<size_t>(rng.UniformInt(0, 5))], 6);
}

void Skirting(cv::Mat& img, double tpm, Rng& rng) {
  const int h = std::max(1, static_cast<int>(std::lround(0.1 * tpm)));
  cv::rectangle(img,
                cv::Rect(0, img.rows - h, img.cols, h),
                Jitter(rng, {70, 72, 80}, 10),
                cv::FILLED);
  cv::line(
      img, {0, img.rows - h}, {img.cols - 1, img.rows - h}, {45, 45, 50}, 1);
}

}  // namespace

PosterSheet PosterSheetFor(const Poster& poster, int modules) {
  const double s = poster.code_side_m;
  const double half = s * (modules / 2.0 + kQuietZoneModules) / modules;
  return {2 * half, half, half + kCaptionFraction * s};
}

StatusOr<PosterTexture> MakePosterTexture(const Poster& poster,
                                          int texels_per_module) {
  const std::string text = poster.Text();
  ZXing::BitMatrix bits;
  try {
    ZXing::MultiFormatWriter writer(ZXing::BarcodeFormat::QRCode);
    writer.setMargin(0);
    writer.setEccLevel(4);  // Level M: 15 % of the codewords can be restored.
    bits = writer.encode(text, 0, 0);
  } catch (const std::exception& e) {
    return InternalError(std::string("zxing-cpp could not encode '") + text +
                         "': " + e.what());
  }
  const int modules = bits.width();
  if (modules < 21 || bits.height() != modules)
    return InternalError("zxing-cpp returned a " +
                         std::to_string(bits.width()) + "x" +
                         std::to_string(bits.height()) + " QR matrix");
  const auto matrix = ZXing::ToMatrix<uint8_t>(bits, 0, 255);
  const int tpmod = texels_per_module;
  const int side = (modules + 2 * kQuietZoneModules) * tpmod;
  const int caption =
      static_cast<int>(std::lround(kCaptionFraction * modules * tpmod));
  cv::Mat img(side + caption, side, CV_8UC3, cv::Scalar(244, 244, 242));
  const int q = kQuietZoneModules * tpmod;
  for (int y = 0; y < modules; ++y) {
    for (int x = 0; x < modules; ++x) {
      if (matrix(x, y) == 0) {
        cv::rectangle(img,
                      cv::Rect(q + x * tpmod, q + y * tpmod, tpmod, tpmod),
                      cv::Scalar(24, 24, 24),
                      cv::FILLED);
      }
    }
  }
  const std::string label =
      "LANDMARK " + std::to_string(poster.landmark.id.value());
  Text(img, label, {q, side + caption * 2 / 3}, caption * 0.5, {60, 60, 60}, 2);
  cv::rectangle(img, cv::Rect(0, 0, img.cols, img.rows), {190, 190, 190}, 1);
  PosterTexture out;
  out.modules = modules;
  out.sheet = PosterSheetFor(poster, modules);
  out.texture =
      FromMat(img, modules * tpmod / poster.code_side_m, false, false);
  return out;
}

Texture MakeWallTexture(WallLook look,
                        double length_m,
                        double height_m,
                        double texels_per_m,
                        const std::vector<Interval>& keep_clear,
                        uint64_t seed) {
  Rng rng(seed);
  const int w =
      std::max(2, static_cast<int>(std::ceil(length_m * texels_per_m)));
  const int h =
      std::max(2, static_cast<int>(std::ceil(height_m * texels_per_m)));
  cv::Mat img(h, w, CV_8UC3, PaintColour(rng));
  const bool rich = look == WallLook::kFeatureRich;
  AddPaintVariation(img,
                    rich ? 4.0 : 2.5,
                    0.8 * texels_per_m,
                    rich ? 2.5 : 1.2,
                    StreamSeed(seed, "paint"));
  Skirting(img, texels_per_m, rng);
  if (!rich) return FromMat(img, texels_per_m, false, false);
  WallPainter paint(img, texels_per_m, height_m, rng);
  double x = rng.Uniform(0.2, 1.0);
  while (true) {
    const int kind = rng.UniformInt(0, 99);
    double width = 0;
    if (kind < 28) {
      width = 0.9;
    } else if (kind < 42) {
      width = rng.Uniform(0.9, 1.5);
    } else if (kind < 60) {
      width = rng.Uniform(0.5, 0.8);
    } else if (kind < 72) {
      width = 0.32;
    } else if (kind < 82) {
      width = 0.35;
    } else if (kind < 92) {
      width = rng.Uniform(1.2, 1.8);
    } else {
      width = 0.08;
    }
    if (x + width + 0.35 > length_m) break;
    const bool clear = std::none_of(
        keep_clear.begin(), keep_clear.end(), [&](const Interval& i) {
          return x - 0.15 < i.end_m && x + width + 0.15 > i.begin_m;
        });
    if (!clear) {
      // Keep the poster's surroundings bare.
    } else if (kind < 28) {
      if (x > 0.35) paint.Door(x, width);
    } else if (kind < 42) {
      paint.NoticeBoard(x, width);
    } else if (kind < 60) {
      paint.Picture(x, width);
    } else if (kind < 72) {
      paint.Sign(x);
    } else if (kind < 82) {
      paint.FireStation(x);
    } else if (kind < 92) {
      paint.Whiteboard(x, width);
    } else {
      paint.Switch(x);
    }
    x += width + rng.Uniform(0.35, 1.4);
  }
  return FromMat(img, texels_per_m, false, false);
}

Texture MakeBackFaceTexture(double height_m, uint64_t seed) {
  Rng rng(seed);
  constexpr double kTpm = 64;
  const int h = std::max(2, static_cast<int>(std::ceil(height_m * kTpm)));
  cv::Mat img(h, 256, CV_8UC3, Jitter(rng, {214, 220, 224}, 4));
  AddPaintVariation(img, 3.0, 40, 1.5, StreamSeed(seed, "paint"));
  Skirting(img, kTpm, rng);
  // A shelf and a window frame, so rooms seen through doorways are not blank.
  cv::rectangle(img, cv::Rect(20, h - 90, 90, 60), {90, 110, 130}, cv::FILLED);
  cv::rectangle(
      img, cv::Rect(150, h - 140, 80, 70), {180, 160, 140}, cv::FILLED);
  cv::rectangle(img, cv::Rect(150, h - 140, 80, 70), {90, 90, 90}, 2);
  return FromMat(img, kTpm, true, false);
}

Texture MakeFloorTexture(uint64_t seed) {
  Rng rng(seed);
  constexpr int kSize = 512;
  constexpr int kTile = 32;  // 0.5 m carpet tiles at 64 texels per metre.
  cv::Mat img(kSize, kSize, CV_8UC3);
  const cv::Scalar base(112, 104, 96);
  for (int ty = 0; ty < kSize / kTile; ++ty) {
    for (int tx = 0; tx < kSize / kTile; ++tx) {
      cv::rectangle(img,
                    cv::Rect(tx * kTile, ty * kTile, kTile, kTile),
                    Jitter(rng, base, 7),
                    cv::FILLED);
    }
  }
  cv::RNG cvrng(StreamSeed(seed, "carpet") | 1);
  cv::Mat grain(img.size(), CV_8UC3);
  cvrng.fill(grain, cv::RNG::UNIFORM, 0, 24);
  cv::GaussianBlur(grain, grain, cv::Size(3, 3), 0.8, 0.8, cv::BORDER_REFLECT);
  img += grain;
  img -= cv::Scalar(12, 12, 12);
  for (int k = 0; k < kSize; k += kTile) {
    cv::line(img, {k, 0}, {k, kSize - 1}, {84, 78, 72}, 1);
    cv::line(img, {0, k}, {kSize - 1, k}, {84, 78, 72}, 1);
  }
  return FromMat(img, 64, true, true);
}

Texture MakeCeilingTexture(uint64_t seed) {
  constexpr int kSize = 512;
  constexpr int kTile = 32;
  cv::Mat img(kSize, kSize, CV_8UC3, cv::Scalar(214, 216, 216));
  AddPaintVariation(img, 2.0, 16, 3.0, StreamSeed(seed, "tiles"));
  for (int ty = 0; ty < kSize / kTile; ++ty) {
    for (int tx = 0; tx < kSize / kTile; ++tx) {
      if (tx % 4 == 1 && ty % 4 == 1) {
        const cv::Rect light(
            tx * kTile + 2, ty * kTile + 2, 2 * kTile - 4, kTile - 4);
        cv::rectangle(img, light, {250, 250, 246}, cv::FILLED);
        for (int k = 1; k < 4; ++k) {
          cv::line(img,
                   {light.x + k * light.width / 4, light.y},
                   {light.x + k * light.width / 4, light.y + light.height - 1},
                   {228, 230, 230},
                   1);
        }
      }
    }
  }
  for (int k = 0; k < kSize; k += kTile) {
    cv::line(img, {k, 0}, {k, kSize - 1}, {168, 170, 172}, 1);
    cv::line(img, {0, k}, {kSize - 1, k}, {168, 170, 172}, 1);
  }
  return FromMat(img, 64, true, true);
}

}  // namespace rfs::sim::internal
