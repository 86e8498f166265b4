// The printable calibration grid: a greyscale PNG at a given DPI (its pHYs chunk says so, so
// printers that honour it print at 100 %) and a vector PDF (exact at any printer resolution).
// The page is the white card: the grid plus `margin_mm` on each side, with a scale bar of known
// length below the grid to check the print with a ruler.
#pragma once

#include <string>

#include "teleaid/calib/grid_target.hpp"
#include "teleaid/result.hpp"

namespace teleaid {

struct PrintLayout {
    double margin_mm = -1.0;  // < 0: one pitch
    double dpi = 300.0;       // PNG only
};

Result<void> write_target_png(const GridTarget& target, const std::string& path, const PrintLayout& layout = {});
Result<void> write_target_pdf(const GridTarget& target, const std::string& path, const PrintLayout& layout = {});

// Page size (mm) and the scale bar's length (mm) for a layout.
void print_page_size(const GridTarget& target, const PrintLayout& layout, double& width_mm, double& height_mm,
                     double& bar_mm);

}  // namespace teleaid
