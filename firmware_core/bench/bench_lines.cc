// Line vision throughput on class maps of the 2005 field seen from a few ERS-7 poses.
#include <cmath>
#include <cstdint>
#include <vector>

#include "bench.h"
#include "cmdash/lines.h"
#include "ers7_camera.h"

namespace {

constexpr int kW = 208, kH = 160;
constexpr std::uint8_t kGreen = 1, kWhite = 2, kBlack = 9;

// T_robot_camera for a camera at `height` mm, tilted down by `tilt`, panned by `pan` (rad).
// Field frame: lines as segments, the centre circle; the robot at (rx, ry) facing ra.
double seg_dist(double px, double py, double ax, double ay, double bx, double by) {
  const double dx = bx - ax, dy = by - ay;
  double t = ((px - ax) * dx + (py - ay) * dy) / (dx * dx + dy * dy);
  t = t < 0 ? 0 : t > 1 ? 1 : t;
  return std::hypot(px - ax - t * dx, py - ay - t * dy);
}

std::vector<std::uint8_t> render(const cmdash::Camera& cam, double rx, double ry, double ra) {
  static const double L[][4] = {{-2700, 1800, 2700, 1800},   {-2700, -1800, 2700, -1800}, {-2700, -1800, -2700, 1800},
                                {2700, -1800, 2700, 1800},   {0, -1800, 0, 1800},         {-2050, -650, -2050, 650},
                                {-2700, 650, -2050, 650},    {-2700, -650, -2050, -650},  {2050, -650, 2050, 650},
                                {2050, 650, 2700, 650},      {2050, -650, 2700, -650}};
  std::vector<std::uint8_t> m(static_cast<std::size_t>(kW) * kH, kBlack);
  const double c = std::cos(ra), s = std::sin(ra);
  for (int v = 0; v < kH; ++v)
    for (int u = 0; u < kW; ++u) {
      double x, y;
      if (cam.below_horizon(u, v) < 1 || !cam.ground_point(u, v, &x, &y)) continue;
      const double fx = rx + c * x - s * y, fy = ry + s * x + c * y;
      if (std::fabs(fx) > 2900 || std::fabs(fy) > 2000) continue;
      bool white = std::fabs(std::hypot(fx, fy) - 180) < 12.5;
      for (const auto& l : L) white = white || seg_dist(fx, fy, l[0], l[1], l[2], l[3]) < 12.5;
      m[static_cast<std::size_t>(v) * kW + u] = white ? kWhite : kGreen;
    }
  return m;
}

struct Scene {
  std::vector<std::vector<std::uint8_t>> maps;
  std::vector<cmdash::Camera> cams;
  cmdash::LineDetector det;
  Scene() {
    det.init(kW, kH);
    const double views[][6] = {// camera height, tilt, pan; robot x, y, heading
                               {220, 0.45, 0.0, -600, 0, 0},     {200, 0.55, 0.3, -500, 300, -0.4},
                               {250, 0.35, -0.4, 1600, 900, 0.5}, {180, 0.6, 0.2, -2300, 300, 3.0},
                               {240, 0.3, 0.0, 0, -1300, 1.4},    {210, 0.5, -0.6, 1900, -300, -0.2}};
    for (const auto& w : views) {
      const cmdash::Camera c = cmdash_testing::ers7_camera(w[0], w[1], w[2], 0.0, 100.0);
      cams.push_back(c);
      maps.push_back(render(c, w[3], w[4], w[5]));
    }
  }
};

const cmdash_bench::Register reg("line vision 208x160 (6 field views)", 6, [] {
  static Scene sc;
  unsigned sum = 0;
  const cmdash::LineClasses cls{kGreen, kWhite, 0};
  for (std::size_t k = 0; k < sc.maps.size(); ++k) {
    sc.det.detect(cmdash::make_view(sc.maps[k].data(), kW, kH, 1), cls, sc.cams[k]);
    sum += static_cast<unsigned>(sc.det.num_lines() + 3 * sc.det.num_corners() + 7 * sc.det.circle().found);
  }
  return sum;
});

}  // namespace
