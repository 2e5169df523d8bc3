#include "core/render/plot.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace motionprior::render {
namespace {

// 5x7 glyphs, one byte per row, bit 4 = leftmost pixel.
struct Glyph {
  char c;
  uint8_t rows[7];
};
constexpr Glyph kFont[] = {
    {'0', {0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E}}, {'1', {0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E}},
    {'2', {0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F}}, {'3', {0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E}},
    {'4', {0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02}}, {'5', {0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E}},
    {'6', {0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E}}, {'7', {0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08}},
    {'8', {0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E}}, {'9', {0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C}},
    {'A', {0x0E, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11}}, {'B', {0x1E, 0x11, 0x11, 0x1E, 0x11, 0x11, 0x1E}},
    {'C', {0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E}}, {'D', {0x1C, 0x12, 0x11, 0x11, 0x11, 0x12, 0x1C}},
    {'E', {0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F}}, {'F', {0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x10}},
    {'G', {0x0E, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0F}}, {'H', {0x11, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11}},
    {'I', {0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E}}, {'J', {0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C}},
    {'K', {0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11}}, {'L', {0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F}},
    {'M', {0x11, 0x1B, 0x15, 0x15, 0x11, 0x11, 0x11}}, {'N', {0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11}},
    {'O', {0x0E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E}}, {'P', {0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10}},
    {'Q', {0x0E, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0D}}, {'R', {0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11}},
    {'S', {0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E}}, {'T', {0x1F, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04}},
    {'U', {0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E}}, {'V', {0x11, 0x11, 0x11, 0x11, 0x11, 0x0A, 0x04}},
    {'W', {0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0A}}, {'X', {0x11, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x11}},
    {'Y', {0x11, 0x11, 0x11, 0x0A, 0x04, 0x04, 0x04}}, {'Z', {0x1F, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1F}},
    {'.', {0x00, 0x00, 0x00, 0x00, 0x00, 0x0C, 0x0C}}, {',', {0x00, 0x00, 0x00, 0x00, 0x0C, 0x04, 0x08}},
    {'-', {0x00, 0x00, 0x00, 0x1F, 0x00, 0x00, 0x00}}, {'+', {0x00, 0x04, 0x04, 0x1F, 0x04, 0x04, 0x00}},
    {'(', {0x02, 0x04, 0x08, 0x08, 0x08, 0x04, 0x02}}, {')', {0x08, 0x04, 0x02, 0x02, 0x02, 0x04, 0x08}},
    {'/', {0x00, 0x01, 0x02, 0x04, 0x08, 0x10, 0x00}}, {':', {0x00, 0x0C, 0x0C, 0x00, 0x0C, 0x0C, 0x00}},
    {'%', {0x18, 0x19, 0x02, 0x04, 0x08, 0x13, 0x03}}, {'=', {0x00, 0x00, 0x1F, 0x00, 0x1F, 0x00, 0x00}},
    {'_', {0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x1F}},
};
constexpr int kScale = 2;          // Pixels per font pixel.
constexpr int kAdvance = 6 * kScale;

class Canvas {
 public:
  Canvas(int width, int height) {
    image_.width = width;
    image_.height = height;
    image_.rgb.assign(static_cast<size_t>(width) * height * 3, 255);
  }
  void Pixel(int x, int y, const uint8_t rgb[3]) {
    if (x < 0 || y < 0 || x >= image_.width || y >= image_.height) return;
    uint8_t* p = &image_.rgb[(static_cast<size_t>(y) * image_.width + x) * 3];
    p[0] = rgb[0];
    p[1] = rgb[1];
    p[2] = rgb[2];
  }
  void Rect(int x0, int y0, int x1, int y1, const uint8_t rgb[3]) {
    for (int y = std::min(y0, y1); y <= std::max(y0, y1); ++y)
      for (int x = std::min(x0, x1); x <= std::max(x0, x1); ++x) Pixel(x, y, rgb);
  }
  // Thick line by stamping squares along the segment.
  void Line(double x0, double y0, double x1, double y1, const uint8_t rgb[3], int thickness) {
    const int steps = static_cast<int>(std::max(std::abs(x1 - x0), std::abs(y1 - y0))) + 1;
    for (int i = 0; i <= steps; ++i) {
      const double t = static_cast<double>(i) / steps;
      const int x = static_cast<int>(std::lround(x0 + t * (x1 - x0)));
      const int y = static_cast<int>(std::lround(y0 + t * (y1 - y0)));
      Rect(x - thickness / 2, y - thickness / 2, x + (thickness - 1) / 2, y + (thickness - 1) / 2, rgb);
    }
  }
  static int TextWidth(const std::string& text) { return static_cast<int>(text.size()) * kAdvance; }
  void Text(int x, int y, const std::string& text, const uint8_t rgb[3], bool vertical = false) {
    for (size_t i = 0; i < text.size(); ++i) {
      const char c = static_cast<char>(std::toupper(static_cast<unsigned char>(text[i])));
      const Glyph* glyph = nullptr;
      for (const Glyph& g : kFont) {
        if (g.c == c) glyph = &g;
      }
      if (glyph == nullptr) continue;  // Space and unknown characters.
      for (int row = 0; row < 7; ++row) {
        for (int col = 0; col < 5; ++col) {
          if (!(glyph->rows[row] & (0x10 >> col))) continue;
          for (int sy = 0; sy < kScale; ++sy) {
            for (int sx = 0; sx < kScale; ++sx) {
              const int gx = static_cast<int>(i) * kAdvance + col * kScale + sx;
              const int gy = row * kScale + sy;
              if (vertical) Pixel(x + gy, y - gx, rgb);  // Reads bottom to top.
              else Pixel(x + gx, y + gy, rgb);
            }
          }
        }
      }
    }
  }
  Image Take() { return std::move(image_); }

 private:
  Image image_;
};

// 1, 2 or 5 times a power of ten, giving about `target` intervals.
double NiceStep(double span, int target) {
  const double raw = span / target;
  const double power = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    if (raw <= m * power) return m * power;
  }
  return 10 * power;
}

std::string TickLabel(double v, double step) {
  if (step >= 1) return absl::StrFormat("%.0f", v);
  const int digits = static_cast<int>(std::ceil(-std::log10(step)));
  return absl::StrFormat("%.*f", digits, v);
}

}  // namespace

absl::StatusOr<Image> LinePlot(const std::vector<PlotSeries>& series, const PlotOptions& options) {
  if (options.width < 200 || options.height < 150) return absl::InvalidArgumentError("plot: image too small");
  double x_min = std::numeric_limits<double>::infinity(), x_max = -x_min, y_min = x_min, y_max = -x_min;
  for (const PlotSeries& s : series) {
    if (s.x.size() != s.y.size()) {
      return absl::InvalidArgumentError(absl::StrCat("plot: series '", s.label, "' has ", s.x.size(), " x and ",
                                                     s.y.size(), " y values"));
    }
    for (size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      x_min = std::min(x_min, s.x[i]);
      x_max = std::max(x_max, s.x[i]);
      y_min = std::min(y_min, s.y[i]);
      y_max = std::max(y_max, s.y[i]);
    }
  }
  if (!std::isfinite(x_min)) return absl::InvalidArgumentError("plot: no finite points");
  if (options.y_from_zero) y_min = std::min(0.0, y_min);
  if (x_max - x_min < 1e-12) x_max = x_min + 1;
  if (y_max - y_min < 1e-12) y_max = y_min + 1;
  const double y_step = NiceStep(y_max - y_min, 6), x_step = NiceStep(x_max - x_min, 8);
  y_max = std::ceil(y_max / y_step) * y_step;
  y_min = std::floor(y_min / y_step) * y_step;

  const int left = 90, right = options.width - 30, top = 50, bottom = options.height - 60;
  auto px = [&](double x) { return left + (x - x_min) / (x_max - x_min) * (right - left); };
  auto py = [&](double y) { return bottom - (y - y_min) / (y_max - y_min) * (bottom - top); };
  const uint8_t black[3] = {0, 0, 0}, grid[3] = {225, 225, 225}, grey[3] = {90, 90, 90};
  Canvas canvas(options.width, options.height);
  for (double y = y_min; y <= y_max + 1e-9; y += y_step) {
    const int yy = static_cast<int>(std::lround(py(y)));
    canvas.Line(left, yy, right, yy, grid, 1);
    const std::string label = TickLabel(y, y_step);
    canvas.Text(left - 8 - Canvas::TextWidth(label), yy - 7, label, grey);
  }
  for (double x = std::ceil(x_min / x_step) * x_step; x <= x_max + 1e-9; x += x_step) {
    const int xx = static_cast<int>(std::lround(px(x)));
    canvas.Line(xx, top, xx, bottom, grid, 1);
    const std::string label = TickLabel(x, x_step);
    canvas.Text(xx - Canvas::TextWidth(label) / 2, bottom + 8, label, grey);
  }
  canvas.Line(left, bottom, right, bottom, black, 2);
  canvas.Line(left, top, left, bottom, black, 2);
  canvas.Text((options.width - Canvas::TextWidth(options.title)) / 2, 15, options.title, black);
  canvas.Text((left + right - Canvas::TextWidth(options.x_label)) / 2, options.height - 28, options.x_label, black);
  canvas.Text(18, (top + bottom + Canvas::TextWidth(options.y_label)) / 2, options.y_label, black, /*vertical=*/true);

  int legend_y = top + 10;
  for (const PlotSeries& s : series) {
    double last_x = std::nan(""), last_y = std::nan("");
    for (size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      const double x = px(s.x[i]), y = py(s.y[i]);
      if (std::isfinite(last_x)) canvas.Line(last_x, last_y, x, y, s.rgb, 3);
      canvas.Rect(static_cast<int>(x) - 3, static_cast<int>(y) - 3, static_cast<int>(x) + 3, static_cast<int>(y) + 3,
                  s.rgb);
      last_x = x;
      last_y = y;
    }
    if (!s.label.empty()) {
      const int lx = right - 20 - Canvas::TextWidth(s.label) - 30;
      canvas.Line(lx, legend_y + 7, lx + 22, legend_y + 7, s.rgb, 3);
      canvas.Text(lx + 30, legend_y, s.label, black);
      legend_y += 22;
    }
  }
  return canvas.Take();
}

}  // namespace motionprior::render
