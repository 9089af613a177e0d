#include "cli/fingerprint_io.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>
#include <tuple>

#include "core/image.h"
#include "ingest/importers/fingerprint_dataset.h"
#include "slam/image_io.h"

namespace rfs::cli {
namespace {

namespace fp = ::rfs::fingerprint;

// A 5 x 7 pixel font for the plot's labels: each row's 5 bits, the most
// significant on the left.
struct Glyph {
  char c;
  uint8_t rows[7];
};
constexpr Glyph kFont[] = {
    {' ', {0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00}},
    {'%', {0x18, 0x19, 0x02, 0x04, 0x08, 0x13, 0x03}},
    {'(', {0x02, 0x04, 0x08, 0x08, 0x08, 0x04, 0x02}},
    {')', {0x08, 0x04, 0x02, 0x02, 0x02, 0x04, 0x08}},
    {',', {0x00, 0x00, 0x00, 0x00, 0x0c, 0x04, 0x08}},
    {'-', {0x00, 0x00, 0x00, 0x1f, 0x00, 0x00, 0x00}},
    {'.', {0x00, 0x00, 0x00, 0x00, 0x00, 0x0c, 0x0c}},
    {'/', {0x00, 0x01, 0x02, 0x04, 0x08, 0x10, 0x00}},
    {'0', {0x0e, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0e}},
    {'1', {0x04, 0x0c, 0x04, 0x04, 0x04, 0x04, 0x0e}},
    {'2', {0x0e, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1f}},
    {'3', {0x1f, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0e}},
    {'4', {0x02, 0x06, 0x0a, 0x12, 0x1f, 0x02, 0x02}},
    {'5', {0x1f, 0x10, 0x1e, 0x01, 0x01, 0x11, 0x0e}},
    {'6', {0x06, 0x08, 0x10, 0x1e, 0x11, 0x11, 0x0e}},
    {'7', {0x1f, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08}},
    {'8', {0x0e, 0x11, 0x11, 0x0e, 0x11, 0x11, 0x0e}},
    {'9', {0x0e, 0x11, 0x11, 0x0f, 0x01, 0x02, 0x0c}},
    {':', {0x00, 0x0c, 0x0c, 0x00, 0x0c, 0x0c, 0x00}},
    {'=', {0x00, 0x00, 0x1f, 0x00, 0x1f, 0x00, 0x00}},
    {'a', {0x00, 0x00, 0x0e, 0x01, 0x0f, 0x11, 0x0f}},
    {'b', {0x10, 0x10, 0x16, 0x19, 0x11, 0x11, 0x1e}},
    {'c', {0x00, 0x00, 0x0e, 0x10, 0x10, 0x11, 0x0e}},
    {'d', {0x01, 0x01, 0x0d, 0x13, 0x11, 0x11, 0x0f}},
    {'e', {0x00, 0x00, 0x0e, 0x11, 0x1f, 0x10, 0x0e}},
    {'f', {0x06, 0x09, 0x08, 0x1c, 0x08, 0x08, 0x08}},
    {'g', {0x00, 0x0f, 0x11, 0x11, 0x0f, 0x01, 0x0e}},
    {'h', {0x10, 0x10, 0x16, 0x19, 0x11, 0x11, 0x11}},
    {'i', {0x04, 0x00, 0x0c, 0x04, 0x04, 0x04, 0x0e}},
    {'j', {0x02, 0x00, 0x06, 0x02, 0x02, 0x12, 0x0c}},
    {'k', {0x10, 0x10, 0x12, 0x14, 0x18, 0x14, 0x12}},
    {'l', {0x0c, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0e}},
    {'m', {0x00, 0x00, 0x1a, 0x15, 0x15, 0x11, 0x11}},
    {'n', {0x00, 0x00, 0x16, 0x19, 0x11, 0x11, 0x11}},
    {'o', {0x00, 0x00, 0x0e, 0x11, 0x11, 0x11, 0x0e}},
    {'p', {0x00, 0x00, 0x1e, 0x11, 0x1e, 0x10, 0x10}},
    {'q', {0x00, 0x00, 0x0f, 0x11, 0x0f, 0x01, 0x01}},
    {'r', {0x00, 0x00, 0x16, 0x19, 0x10, 0x10, 0x10}},
    {'s', {0x00, 0x00, 0x0e, 0x10, 0x0e, 0x01, 0x1e}},
    {'t', {0x08, 0x08, 0x1c, 0x08, 0x08, 0x09, 0x06}},
    {'u', {0x00, 0x00, 0x11, 0x11, 0x11, 0x13, 0x0d}},
    {'v', {0x00, 0x00, 0x11, 0x11, 0x11, 0x0a, 0x04}},
    {'w', {0x00, 0x00, 0x11, 0x11, 0x15, 0x15, 0x0a}},
    {'x', {0x00, 0x00, 0x11, 0x0a, 0x04, 0x0a, 0x11}},
    {'y', {0x00, 0x00, 0x11, 0x11, 0x0f, 0x01, 0x0e}},
    {'z', {0x00, 0x00, 0x1f, 0x02, 0x04, 0x08, 0x1f}},

};

class Canvas {
 public:
  Canvas(int width, int height) {
    image_.width_px = width;
    image_.height_px = height;
    image_.bgr.assign(static_cast<size_t>(width) * height * 3, 255);
  }
  void Pixel(int x, int y, const uint8_t bgr[3]) {
    if (x < 0 || y < 0 || x >= image_.width_px || y >= image_.height_px) return;
    uint8_t* p = image_.at(x, y);
    p[0] = bgr[0];
    p[1] = bgr[1];
    p[2] = bgr[2];
  }
  // A line `thick` pixels wide (Bresenham, squares along it).
  void Line(double x0,
            double y0,
            double x1,
            double y1,
            const uint8_t bgr[3],
            int thick = 1) {
    const int steps = static_cast<int>(std::ceil(
                          std::max(std::abs(x1 - x0), std::abs(y1 - y0)))) +
                      1;
    for (int i = 0; i <= steps; ++i) {
      const double f = static_cast<double>(i) / steps;
      const int x = static_cast<int>(std::lround(x0 + f * (x1 - x0)));
      const int y = static_cast<int>(std::lround(y0 + f * (y1 - y0)));
      for (int dx = 0; dx < thick; ++dx) {
        for (int dy = 0; dy < thick; ++dy)
          Pixel(x + dx - thick / 2, y + dy - thick / 2, bgr);
      }
    }
  }
  // Text with its top-left corner at (x, y), `scale` pixels per font pixel.
  void Text(int x,
            int y,
            const std::string& text,
            const uint8_t bgr[3],
            int scale = 2) {
    for (char raw : text) {
      const char c =
          static_cast<char>(std::tolower(static_cast<unsigned char>(raw)));
      for (const Glyph& g : kFont) {
        if (g.c != c) continue;
        for (int r = 0; r < 7; ++r) {
          for (int b = 0; b < 5; ++b) {
            if (!(g.rows[r] & (0x10 >> b))) continue;
            for (int sx = 0; sx < scale; ++sx) {
              for (int sy = 0; sy < scale; ++sy)
                Pixel(x + b * scale + sx, y + r * scale + sy, bgr);
            }
          }
        }
      }
      x += 6 * scale;
    }
  }
  static int TextWidth(const std::string& text, int scale = 2) {
    return static_cast<int>(text.size()) * 6 * scale;
  }
  const RgbImage& image() const { return image_; }

 private:
  RgbImage image_;
};

std::string Format(double v) {
  char text[32];
  std::snprintf(text, sizeof(text), v == std::floor(v) ? "%.0f" : "%.1f", v);
  return text;
}

// A step of 1, 2 or 5 times a power of ten giving about 5 to 10 ticks.
double TickStep(double range) {
  const double raw = range / 6;
  const double p = std::pow(10, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    if (m * p >= raw) return m * p;
  }
  return 10 * p;
}

}  // namespace

StatusOr<LocateDataset> LoadLocateDataset(const std::filesystem::path& dir,
                                          const LocateDatasetOptions& options) {
  RFS_ASSIGN_OR_RETURN(std::vector<std::string> names,
                       ingest::ListFingerprintDatasetSets(dir));
  LocateDataset out;
  std::vector<std::string> wanted;
  for (const std::string& n : names) {
    const bool train = ingest::SetNameMatches(options.train_patterns, n);
    const bool query = ingest::SetNameMatches(options.query_patterns, n);
    if (train) out.train_sets.push_back(n);
    if (query) out.query_sets.push_back(n);
    if (train || query) wanted.push_back(n);
  }
  std::string all;
  for (const std::string& n : names) all += (all.empty() ? "" : ", ") + n;
  if (out.train_sets.empty()) {
    return InvalidArgumentError("'" + options.train_patterns +
                                    "' matches no set (the dataset has " + all +
                                    ")",
                                "--train");
  }
  if (out.query_sets.empty()) {
    return InvalidArgumentError("'" + options.query_patterns +
                                    "' matches no set (the dataset has " + all +
                                    ")",
                                "--queries");
  }
  RFS_ASSIGN_OR_RETURN(ingest::FingerprintDataset dataset,
                       ingest::ReadFingerprintDataset(dir, wanted));
  std::map<std::tuple<int, int, double, double>, bool> seen;
  for (const ingest::DatasetSet& set : dataset.sets) {
    const bool train = ingest::SetNameMatches(options.train_patterns, set.name);
    const bool query = ingest::SetNameMatches(options.query_patterns, set.name);
    std::map<int64_t, size_t> window_index;
    for (const ingest::DatasetScan& s : set.scans) {
      const int floor = s.floor;
      const std::string building = std::to_string(s.building);
      const Eigen::Vector2d p(s.x_m, s.y_m);
      if (!seen[{s.building, floor, s.x_m, s.y_m}]) {
        seen[{s.building, floor, s.x_m, s.y_m}] = true;
        out.points.push_back({p, building, floor});
      }
      if (train) {
        fp::ReferenceScan r;
        r.scan = s.scan;
        r.position_m = p;
        r.building = building;
        r.floor = floor;
        r.passage = options.pool_visits ? 0 : s.visit;
        out.reference.push_back(std::move(r));
      }
      if (!query) continue;
      // The query of the scan's window (each scan its own with
      // single_scans), before its scans are added.
      const auto window_query = [&] {
        fp::LabelledQuery q;
        q.position_m = p;
        q.building = building;
        q.floor = floor;
        q.device = s.device;
        q.label = set.name + " window " + std::to_string(s.window);
        return q;
      };
      if (options.single_scans) {
        out.queries.push_back(window_query());
        out.queries.back().scans = {s.scan};
        continue;
      }
      auto [it, inserted] = window_index.insert({s.window, out.queries.size()});
      if (inserted) out.queries.push_back(window_query());
      out.queries[it->second].scans.push_back(s.scan);
    }
  }
  return out;
}

StatusOr<std::vector<uint8_t>> PlotErrorCdfPng(
    const std::vector<std::pair<std::string, std::vector<double>>>& curves,
    const std::string& title) {
  if (curves.empty()) return InvalidArgumentError("no curves", "--plot");
  // The x axis reaches the largest 95th percentile (the tails would squeeze
  // the interesting part), at least 1 m.
  double x_max = 1;
  for (const auto& [name, errors] : curves)
    x_max = std::max(x_max, fp::Percentile(errors, 0.95));
  const double step = TickStep(x_max);
  x_max = std::ceil(x_max / step) * step;
  const int width = 900, height = 600;
  const int left = 80, right = 30, top = 50, bottom = 70;
  const double pw = width - left - right, ph = height - top - bottom;
  Canvas c(width, height);
  const uint8_t black[3] = {0, 0, 0}, grey[3] = {215, 215, 215};
  auto px = [&](double e) { return left + e / x_max * pw; };
  auto py = [&](double f) { return top + (1 - f) * ph; };
  for (double e = 0; e <= x_max + 1e-9; e += step) {
    c.Line(px(e), py(0), px(e), py(1), grey);
    const std::string label = Format(e);
    c.Text(static_cast<int>(px(e)) - Canvas::TextWidth(label) / 2,
           static_cast<int>(py(0)) + 8,
           label,
           black);
  }
  for (int i = 0; i <= 10; ++i) {
    const double f = i / 10.0;
    c.Line(px(0), py(f), px(x_max), py(f), grey);
    const std::string label = Format(f);
    c.Text(left - 10 - Canvas::TextWidth(label),
           static_cast<int>(py(f)) - 7,
           label,
           black);
  }
  c.Line(px(0), py(0), px(x_max), py(0), black, 2);
  c.Line(px(0), py(0), px(0), py(1), black, 2);
  c.Text(left + static_cast<int>(pw) / 2 - Canvas::TextWidth("error (m)") / 2,
         height - 30,
         "error (m)",
         black);
  c.Text(left, 15, title, black);
  // Okabe-Ito colours (BGR), distinguishable for colour-blind readers.
  const uint8_t colours[][3] = {{178, 114, 0},
                                {0, 94, 213},
                                {115, 158, 0},
                                {167, 121, 204},
                                {66, 228, 240},
                                {233, 180, 86}};
  for (size_t k = 0; k < curves.size(); ++k) {
    const uint8_t* colour = colours[k % 6];
    const auto cdf = fp::EmpiricalCdf(curves[k].second);
    double x0 = px(0), y0 = py(0);
    for (const fp::CdfPoint& p : cdf) {
      const double x1 = px(std::min(p.error_m, x_max));
      c.Line(x0, y0, x1, y0, colour, 3);  // Flat until the next error.
      c.Line(x1, y0, x1, py(p.fraction), colour, 3);
      x0 = x1;
      y0 = py(p.fraction);
      if (p.error_m > x_max) break;
    }
    c.Line(x0, y0, px(x_max), y0, colour, 3);
    // Legend in the lower right, below the curves' rise.
    const int ly = top + static_cast<int>(ph) - 30 -
                   static_cast<int>(curves.size() - k) * 24;
    const int lx = left + static_cast<int>(pw) - 180;
    c.Line(lx, ly + 7, lx + 30, ly + 7, colour, 3);
    c.Text(lx + 40, ly, curves[k].first, black);
  }
  return slam::EncodePng(c.image());
}

}  // namespace rfs::cli
