// png_check: is a rendered PNG more than a blank background?
//
// Usage: png_check <image.png> [--min-foreground F] [--min-colors N] [--hue DEG:TOL:FRAC]...
//                  [--region X0:Y0:X1:Y1] [--solid R]
//   --min-foreground F  fraction of pixels that differ from the background (the most frequent
//                       colour) must be at least F (default 0.01)
//   --min-colors N      number of distinct RGB colours must be at least N (default 16)
//   --hue DEG:TOL:FRAC  saturated pixels whose hue lies within TOL degrees of DEG must cover at
//                       least FRAC of the image (checks that an expected colour, e.g. one rank's
//                       or one layer's, is present); may be repeated
//   --region X0:Y0:X1:Y1  count foreground and hues only in this part of the image (fractions of
//                       its width and height from the top-left corner, e.g. to leave out a
//                       legend that shows every colour); fractions are then of the region
//   --solid R           a pixel counts for --hue only if the pixels R to its left, right, top
//                       and bottom have that hue too: solid areas (particles), not lines of
//                       width <= R (outlines drawn in the same colours)
// Prints what it measured; exits 0 if every requirement holds, 1 if not, 2 on bad usage or an
// unreadable file. Uses the VTK bundled with ParaView (vtkPNGReader), no Python needed.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <unordered_map>
#include <vector>

#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPNGReader.h>
#include <vtkPointData.h>
#include <vtkUnsignedCharArray.h>

namespace {

struct HueRequirement {
  double hue = 0.0;
  double tolerance = 0.0;
  double min_fraction = 0.0;
  long long count = 0;
};

struct Requirements {
  std::string file;
  double min_foreground = 0.01;
  long long min_colors = 16;
  std::vector<HueRequirement> hues;
  double region[4] = {0.0, 0.0, 1.0, 1.0};  // x0, y0, x1, y1 from the top-left, fractions
  int solid = 0;
};

bool parse_region(const std::string& text, double region[4]) {
  std::size_t start = 0;
  for (int k = 0; k < 4; ++k) {
    const auto end = text.find(':', start);
    if ((end == std::string::npos) != (k == 3)) return false;
    region[k] = std::stod(text.substr(start, end == std::string::npos ? end : end - start));
    start = end + 1;
  }
  return region[0] >= 0 && region[1] >= 0 && region[2] <= 1 && region[3] <= 1 &&
         region[0] < region[2] && region[1] < region[3];
}

bool parse_hue(const std::string& text, HueRequirement& hue) {
  const auto first = text.find(':');
  const auto second = text.find(':', first == std::string::npos ? first : first + 1);
  if (first == std::string::npos || second == std::string::npos) return false;
  hue.hue = std::stod(text.substr(0, first));
  hue.tolerance = std::stod(text.substr(first + 1, second - first - 1));
  hue.min_fraction = std::stod(text.substr(second + 1));
  return hue.tolerance > 0.0;
}

bool parse(int argc, char** argv, Requirements& req) {
  if (argc < 2) return false;
  req.file = argv[1];
  try {
    for (int i = 2; i < argc; ++i) {
      const std::string arg = argv[i];
      if (i + 1 >= argc) return false;
      const std::string value = argv[++i];
      if (arg == "--min-foreground") {
        req.min_foreground = std::stod(value);
      } else if (arg == "--min-colors") {
        req.min_colors = std::stoll(value);
      } else if (arg == "--solid") {
        req.solid = std::stoi(value);
        if (req.solid < 0) return false;
      } else if (arg == "--region") {
        if (!parse_region(value, req.region)) return false;
      } else if (arg == "--hue") {
        HueRequirement hue;
        if (!parse_hue(value, hue)) return false;
        req.hues.push_back(hue);
      } else {
        return false;
      }
    }
  } catch (const std::exception&) {
    return false;
  }
  return true;
}

// Hue in degrees [0, 360), saturation and value in [0, 1].
void to_hsv(double r, double g, double b, double& h, double& s, double& v) {
  const double max = std::max({r, g, b});
  const double min = std::min({r, g, b});
  const double delta = max - min;
  v = max;
  s = max > 0.0 ? delta / max : 0.0;
  if (delta <= 0.0) {
    h = 0.0;
  } else if (max == r) {
    h = 60.0 * std::fmod((g - b) / delta + 6.0, 6.0);
  } else if (max == g) {
    h = 60.0 * ((b - r) / delta + 2.0);
  } else {
    h = 60.0 * ((r - g) / delta + 4.0);
  }
}

double hue_distance(double a, double b) {
  const double d = std::fabs(a - b);
  return std::min(d, 360.0 - d);
}

// Whether an RGB pixel is saturated and bright enough to carry a hue, and has this one.
bool has_hue(const unsigned char* p, const HueRequirement& hue) {
  double h, s, v;
  to_hsv(p[0] / 255.0, p[1] / 255.0, p[2] / 255.0, h, s, v);
  if (s < 0.35 || v < 0.2) return false;  // greys and near-black shading carry no hue
  return hue_distance(h, hue.hue) <= hue.tolerance;
}

}  // namespace

int main(int argc, char** argv) {
  Requirements req;
  if (!parse(argc, argv, req)) {
    std::fprintf(stderr,
                 "usage: png_check <image.png> [--min-foreground F] [--min-colors N] "
                 "[--hue DEG:TOL:FRAC]... [--region X0:Y0:X1:Y1] [--solid R]\n");
    return 2;
  }

  vtkNew<vtkPNGReader> reader;
  if (reader->CanReadFile(req.file.c_str()) == 0) {
    std::fprintf(stderr, "png_check: %s is missing or not a PNG\n", req.file.c_str());
    return 2;
  }
  reader->SetFileName(req.file.c_str());
  reader->Update();
  vtkImageData* image = reader->GetOutput();
  auto* pixels = vtkUnsignedCharArray::SafeDownCast(image->GetPointData()->GetScalars());
  if (pixels == nullptr || pixels->GetNumberOfComponents() < 3) {
    std::fprintf(stderr, "png_check: %s is not an 8-bit RGB(A) image\n", req.file.c_str());
    return 2;
  }
  int dims[3];
  image->GetDimensions(dims);
  const long long n = pixels->GetNumberOfTuples();
  const int nc = pixels->GetNumberOfComponents();
  const unsigned char* data = pixels->GetPointer(0);

  std::unordered_map<std::uint32_t, long long> histogram;
  for (long long i = 0; i < n; ++i) {
    const unsigned char* p = data + i * nc;
    ++histogram[(std::uint32_t{p[0]} << 16) | (std::uint32_t{p[1]} << 8) | std::uint32_t{p[2]}];
  }
  const auto background =
      std::max_element(histogram.begin(), histogram.end(), [](const auto& a, const auto& b) {
        return a.second < b.second;
      })->first;
  const int bg[3] = {static_cast<int>((background >> 16) & 0xff),
                     static_cast<int>((background >> 8) & 0xff),
                     static_cast<int>(background & 0xff)};

  // The region in pixels; VTK's image rows run from the bottom up.
  const int x0 = static_cast<int>(req.region[0] * dims[0]);
  const int x1 = static_cast<int>(req.region[2] * dims[0]);
  const int top = static_cast<int>(req.region[1] * dims[1]);
  const int bottom = static_cast<int>(req.region[3] * dims[1]);
  long long region_pixels = 0;
  long long foreground = 0;
  for (long long i = 0; i < n; ++i) {
    const int x = static_cast<int>(i % dims[0]);
    const int y_from_top = dims[1] - 1 - static_cast<int>(i / dims[0]);
    if (x < x0 || x >= x1 || y_from_top < top || y_from_top >= bottom) continue;
    ++region_pixels;
    const unsigned char* p = data + i * nc;
    const int diff =
        std::max({std::abs(p[0] - bg[0]), std::abs(p[1] - bg[1]), std::abs(p[2] - bg[2])});
    if (diff <= 24) continue;
    ++foreground;
    for (auto& hue : req.hues) {
      if (!has_hue(data + i * nc, hue)) continue;
      if (req.solid > 0) {
        const int r = req.solid;
        const int y = static_cast<int>(i / dims[0]);
        if (x < r || x + r >= dims[0] || y < r || y + r >= dims[1]) continue;
        const long long w = dims[0];
        if (!has_hue(data + (i - r) * nc, hue) || !has_hue(data + (i + r) * nc, hue) ||
            !has_hue(data + (i - r * w) * nc, hue) || !has_hue(data + (i + r * w) * nc, hue))
          continue;
      }
      ++hue.count;
    }
  }

  const double fg_fraction =
      region_pixels > 0 ? static_cast<double>(foreground) / static_cast<double>(region_pixels) : 0;
  const auto colors = static_cast<long long>(histogram.size());
  bool ok = true;
  std::printf("png_check: %s: %d x %d, background rgb(%d,%d,%d), region %d..%d x %d..%d\n",
              req.file.c_str(), dims[0], dims[1], bg[0], bg[1], bg[2], x0, x1, top, bottom);
  std::printf("  foreground %.4f of pixels (need >= %.4f)%s\n", fg_fraction, req.min_foreground,
              fg_fraction >= req.min_foreground ? "" : "  FAIL");
  ok = ok && fg_fraction >= req.min_foreground;
  std::printf("  distinct colours %lld (need >= %lld)%s\n", colors, req.min_colors,
              colors >= req.min_colors ? "" : "  FAIL");
  ok = ok && colors >= req.min_colors;
  for (const auto& hue : req.hues) {
    const double fraction =
        region_pixels > 0 ? static_cast<double>(hue.count) / static_cast<double>(region_pixels) : 0;
    std::printf("  hue %.0f +- %.0f deg: %.4f of pixels (need >= %.4f)%s\n", hue.hue, hue.tolerance,
                fraction, hue.min_fraction, fraction >= hue.min_fraction ? "" : "  FAIL");
    ok = ok && fraction >= hue.min_fraction;
  }
  std::printf("png_check: %s\n", ok ? "OK" : "FAILED");
  return ok ? 0 : 1;
}
