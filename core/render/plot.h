// File: plot.h
//
// Line charts as PNG-ready images, for evaluation figures (e.g. MPJPE against
// clip duration), drawn by the project itself: axes with "nice" ticks, light
// grid, one polyline with markers per series, a legend, and text in a built-in
// 5x7 bitmap font (ASCII letters, digits and . , - + ( ) / : % = _).
#ifndef MOTIONPRIOR_CORE_RENDER_PLOT_H_
#define MOTIONPRIOR_CORE_RENDER_PLOT_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/render/png.h"

namespace motionprior::render {

struct PlotSeries {
  std::string label;
  std::vector<double> x;
  std::vector<double> y;  // Same length as x; NaN points are skipped.
  uint8_t rgb[3] = {31, 119, 180};
};

struct PlotOptions {
  int width = 800;
  int height = 500;
  std::string title;
  std::string x_label;
  std::string y_label;
  // Start the y axis at 0 rather than at the smallest value.
  bool y_from_zero = true;
};

absl::StatusOr<Image> LinePlot(const std::vector<PlotSeries>& series, const PlotOptions& options);

}  // namespace motionprior::render

#endif  // MOTIONPRIOR_CORE_RENDER_PLOT_H_
