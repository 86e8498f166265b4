#include "teleaid/calib/target_print.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>
#include <vector>

#include "teleaid/calib/camera_file.hpp"
#include "teleaid/image/atomic_file.hpp"
#include "teleaid/image/png_writer.hpp"

namespace teleaid {

namespace {

constexpr double kMmPerInch = 25.4;

double margin_of(const GridTarget& t, const PrintLayout& l) { return l.margin_mm >= 0.0 ? l.margin_mm : t.pitch_mm; }

// The scale bar: centred under the grid, half-way into the bottom margin, 1 mm thick.
struct Bar {
    double x0, x1, y0, y1;  // page mm, y down
};
Bar bar_of(const GridTarget& t, const PrintLayout& l) {
    double w, h, len;
    print_page_size(t, l, w, h, len);
    const double m = margin_of(t, l);
    const double y = h - 0.5 * m;
    return Bar{0.5 * (w - len), 0.5 * (w + len), y - 0.5, y + 0.5};
}

std::string pdf_num(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.3f", v);
    return buf;
}

// A filled circle as four Bézier quarter arcs (PDF points, y up).
void pdf_circle(std::ostringstream& o, double cx, double cy, double r) {
    const double k = 0.5522847498 * r;
    o << pdf_num(cx + r) << " " << pdf_num(cy) << " m\n"
      << pdf_num(cx + r) << " " << pdf_num(cy + k) << " " << pdf_num(cx + k) << " " << pdf_num(cy + r) << " "
      << pdf_num(cx) << " " << pdf_num(cy + r) << " c\n"
      << pdf_num(cx - k) << " " << pdf_num(cy + r) << " " << pdf_num(cx - r) << " " << pdf_num(cy + k) << " "
      << pdf_num(cx - r) << " " << pdf_num(cy) << " c\n"
      << pdf_num(cx - r) << " " << pdf_num(cy - k) << " " << pdf_num(cx - k) << " " << pdf_num(cy - r) << " "
      << pdf_num(cx) << " " << pdf_num(cy - r) << " c\n"
      << pdf_num(cx + k) << " " << pdf_num(cy - r) << " " << pdf_num(cx + r) << " " << pdf_num(cy - k) << " "
      << pdf_num(cx + r) << " " << pdf_num(cy) << " c\nf\n";
}

}  // namespace

void print_page_size(const GridTarget& t, const PrintLayout& l, double& width_mm, double& height_mm, double& bar_mm) {
    const double m = margin_of(t, l);
    width_mm = (t.cols - 1) * t.pitch_mm + 2.0 * m;
    height_mm = (t.rows - 1) * t.pitch_mm + 2.0 * m;
    bar_mm = (t.cols - 1) * t.pitch_mm;  // first to last column centre
}

Result<void> write_target_png(const GridTarget& t, const std::string& path, const PrintLayout& l) {
    if (!(l.dpi >= 50.0 && l.dpi <= 2400.0)) return make_error(path + ": DPI must be in 50..2400");
    double wmm, hmm, bar_len;
    print_page_size(t, l, wmm, hmm, bar_len);
    const double px_per_mm = l.dpi / kMmPerInch;
    const int W = static_cast<int>(std::ceil(wmm * px_per_mm)), H = static_cast<int>(std::ceil(hmm * px_per_mm));
    if (static_cast<long long>(W) * H > 400LL * 1000 * 1000)
        return make_error(path + ": the page would be too many pixels");
    const double m = margin_of(t, l);
    const Bar bar = bar_of(t, l);
    // Page mm of a circle centre: the grid's (0, 0) circle sits at (m, m).
    const double ox = m - t.nominal_point(0, 0).x(), oy = m - t.nominal_point(0, 0).y();
    std::vector<std::uint8_t> pixels(static_cast<std::size_t>(W) * H, 255);
    constexpr int kS = 4;  // 4×4 samples per pixel: anti-aliased edges
    const auto ink = [&](double x, double y) {
        if (x >= bar.x0 && x <= bar.x1 && y >= bar.y0 && y <= bar.y1) return true;
        const int c =
            std::clamp(static_cast<int>(std::lround((x - ox - t.nominal_point(0, 0).x()) / t.pitch_mm)), 0, t.cols - 1);
        const int r =
            std::clamp(static_cast<int>(std::lround((y - oy - t.nominal_point(0, 0).y()) / t.pitch_mm)), 0, t.rows - 1);
        for (int rr = std::max(0, r - 1); rr <= std::min(t.rows - 1, r + 1); ++rr)
            for (int cc = std::max(0, c - 1); cc <= std::min(t.cols - 1, c + 1); ++cc) {
                const std::size_t id = static_cast<std::size_t>(t.id(rr, cc));
                const double dx = x - (t.points_mm[id].x() + ox), dy = y - (t.points_mm[id].y() + oy);
                const double d2 = dx * dx + dy * dy, ro = 0.5 * t.outer_diameters_mm[id],
                             ri = 0.5 * t.inner_diameters_mm[id];
                if (d2 <= ro * ro && d2 >= ri * ri) return true;
            }
        return false;
    };
    for (int j = 0; j < H; ++j)
        for (int i = 0; i < W; ++i) {
            // Only pixels near something need samples: test the pixel's four corners and centre.
            const double x = (i + 0.5) / px_per_mm, y = (j + 0.5) / px_per_mm;
            const double h = 0.5 / px_per_mm;
            const bool c0 = ink(x, y);
            if (c0 == ink(x - h, y - h) && c0 == ink(x + h, y - h) && c0 == ink(x - h, y + h) &&
                c0 == ink(x + h, y + h)) {
                pixels[static_cast<std::size_t>(j) * W + i] = c0 ? 0 : 255;
                continue;
            }
            int dark = 0;
            for (int sy = 0; sy < kS; ++sy)
                for (int sx = 0; sx < kS; ++sx)
                    dark += ink((i + (sx + 0.5) / kS) / px_per_mm, (j + (sy + 0.5) / kS) / px_per_mm) ? 1 : 0;
            pixels[static_cast<std::size_t>(j) * W + i] =
                static_cast<std::uint8_t>(std::lround(255.0 * (1.0 - double(dark) / (kS * kS))));
        }
    PngOptions png;
    png.compression_level = -1;  // a print: size over speed
    png.dpi = l.dpi;
    return write_png_gray(path, ImageView{pixels.data(), W, H, W}, png);
}

Result<void> write_target_pdf(const GridTarget& t, const std::string& path, const PrintLayout& l) {
    double wmm, hmm, bar_len;
    print_page_size(t, l, wmm, hmm, bar_len);
    const double pt = 72.0 / kMmPerInch;
    const double m = margin_of(t, l);
    const double ox = m - t.nominal_point(0, 0).x(), oy = m - t.nominal_point(0, 0).y();
    // Page y runs down in mm; PDF's runs up in points.
    const auto X = [&](double x_mm) { return x_mm * pt; };
    const auto Y = [&](double y_mm) { return (hmm - y_mm) * pt; };
    std::ostringstream c;
    for (int id = 0; id < t.size(); ++id) {
        const auto& p = t.points_mm[static_cast<std::size_t>(id)];
        c << "0 g\n";
        pdf_circle(c, X(p.x() + ox), Y(p.y() + oy), 0.5 * t.outer_diameters_mm[static_cast<std::size_t>(id)] * pt);
        c << "1 g\n";
        pdf_circle(c, X(p.x() + ox), Y(p.y() + oy), 0.5 * t.inner_diameters_mm[static_cast<std::size_t>(id)] * pt);
    }
    const Bar bar = bar_of(t, l);
    c << "0 g\n"
      << pdf_num(X(bar.x0)) << " " << pdf_num(Y(bar.y1)) << " " << pdf_num((bar.x1 - bar.x0) * pt) << " "
      << pdf_num((bar.y1 - bar.y0) * pt) << " re f\n";
    char caption[200];
    std::snprintf(caption, sizeof caption,
                  "teleaid calibration grid %d x %d, pitch %g mm. Print at 100%%: the bar is %g mm.", t.cols, t.rows,
                  t.pitch_mm, bar_len);
    const double font = std::clamp(0.18 * m, 4.0, 9.0) * pt / 2.0;
    c << "BT /F1 " << pdf_num(font) << " Tf " << pdf_num(X(bar.x0)) << " " << pdf_num(Y(bar.y0) + 0.6 * font + 1.0 * pt)
      << " Td (" << caption << ") Tj ET\n";
    const std::string content = c.str();
    std::ostringstream o;
    std::vector<std::size_t> offsets;
    o << "%PDF-1.4\n";
    const auto obj = [&](const std::string& body) {
        offsets.push_back(static_cast<std::size_t>(o.tellp()));
        o << offsets.size() << " 0 obj\n" << body << "\nendobj\n";
    };
    obj("<< /Type /Catalog /Pages 2 0 R >>");
    obj("<< /Type /Pages /Kids [3 0 R] /Count 1 >>");
    obj("<< /Type /Page /Parent 2 0 R /MediaBox [0 0 " + pdf_num(wmm * pt) + " " + pdf_num(hmm * pt) +
        "] /Contents 4 0 R /Resources << /Font << /F1 5 0 R >> >> >>");
    obj("<< /Length " + std::to_string(content.size()) + " >>\nstream\n" + content + "endstream");
    obj("<< /Type /Font /Subtype /Type1 /BaseFont /Helvetica >>");
    const std::size_t xref = static_cast<std::size_t>(o.tellp());
    o << "xref\n0 " << offsets.size() + 1 << "\n0000000000 65535 f \n";
    for (std::size_t off : offsets) {
        char line[24];
        std::snprintf(line, sizeof line, "%010zu 00000 n \n", off);
        o << line;
    }
    o << "trailer\n<< /Size " << offsets.size() + 1 << " /Root 1 0 R >>\nstartxref\n" << xref << "\n%%EOF\n";
    return write_file_atomically(path, o.str());
}

}  // namespace teleaid
