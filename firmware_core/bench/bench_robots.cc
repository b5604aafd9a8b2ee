// Robot and ball detection throughput, and the whole per-frame pipeline (correct, segment, lines,
// robots, ball) stage by stage, on 208 x 160 frames cast from a small field scene: carpet with
// lines on a dark floor, box robots (white body, uniform band, dark feet), an orange ball.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "bench.h"
#include "cmdash/colortable.h"
#include "cmdash/correction.h"
#include "cmdash/lines.h"
#include "cmdash/robots.h"
#include "ers7_camera.h"
#include "raycast.h"
#include "cmdash/segmentation.h"

namespace {

constexpr int kW = 208, kH = 160;
enum Cls : std::uint8_t { kNone = 0, kGreen = 1, kWhite = 2, kOrange = 3, kRed = 7, kBlue = 8, kBlack = 9 };

// Y, U, V of each class's material (the renderer's materials, cmdash_tools/synth/materials.py).
const double kYUV[10][3] = {{128, 128, 128}, {95, 112, 108}, {205, 128, 127}, {140, 80, 192}, {185, 55, 152},
                            {150, 172, 84},  {165, 140, 176}, {80, 108, 196}, {42, 152, 118}, {24, 128, 128}};

struct Box {
  double x, y, lx, ly, h;
  std::uint8_t uniform;
};

// The class seen through pixel (u, v).
std::uint8_t cast(const cmdash::Camera& c, const std::vector<Box>& robots, double bx, double by, double u, double v) {
  double o[3], d[3];
  cmdash_testing::pixel_ray(c, u, v, o, d);
  double best = 1e30;
  std::uint8_t cls = kBlack;
  for (const Box& b : robots) {
    const double lo[3] = {b.x - b.lx / 2, b.y - b.ly / 2, 0}, hi[3] = {b.x + b.lx / 2, b.y + b.ly / 2, b.h};
    double t0 = 0;
    if (cmdash_testing::ray_box(o, d, lo, hi, &t0) && t0 < best) {
      best = t0;
      const double z = o[2] + t0 * d[2];
      const std::uint8_t white = kWhite, black = kBlack;
      cls = z > 0.75 * b.h ? white : z > 0.4 * b.h ? b.uniform : z > 0.1 * b.h ? white : black;
    }
  }
  {
    const double centre[3] = {bx, by, 42.5};  // the ball on the carpet, radius 42.5 mm
    double t = 0;
    if (cmdash_testing::ray_sphere(o, d, centre, 42.5, &t) && t > 0 && t < best) {
      best = t;
      cls = kOrange;
    }
  }
  if (d[2] < 0) {
    const double t = -o[2] / d[2];
    if (t < best) {
      const double x = o[0] + t * d[0], y = o[1] + t * d[1];
      cls = kBlack;
      if (std::fabs(x) < 3000 && std::fabs(y) < 2000) {
        cls = kGreen;
        for (double lx : {450.0, 1300.0, 2400.0})
          if (std::fabs(x - lx) <= 12.5) cls = kWhite;
        if (std::fabs(y + 900) <= 12.5 && x > 450) cls = kWhite;
      }
    }
  }
  return cls;
}

struct Frame {
  cmdash::Camera cam;
  std::vector<std::uint8_t> yuv;
};

std::vector<Frame> frames() {
  struct Pose {
    double h, tilt, pan, roll;
  };
  const Pose poses[4] = {{250, 0.25, 0.0, 0.0}, {230, 0.35, 0.3, 0.1}, {270, 0.2, -0.25, -0.2}, {200, 0.45, 0.1, 0.0}};
  const std::vector<Box> robots = {{800, 150, 300, 180, 270, kRed}, {1500, -350, 180, 300, 270, kBlack},
                                   {2200, 600, 300, 180, 270, kBlue}};
  std::vector<Frame> out;
  unsigned noise = 12345;
  for (const Pose& p : poses) {
    Frame f{cmdash_testing::ers7_camera(p.h, p.tilt, p.pan, p.roll), std::vector<std::uint8_t>(static_cast<std::size_t>(kW) * kH * 3)};
    for (int v = 0; v < kH; ++v)
      for (int u = 0; u < kW; ++u) {
        const std::uint8_t c = cast(f.cam, robots, 600, -200, u, v);
        for (int ch = 0; ch < 3; ++ch) {
          noise = noise * 1103515245u + 12345u;
          const int n = static_cast<int>((noise >> 16) % 7) - 3;
          const int q = static_cast<int>(kYUV[c][ch]) + n;
          f.yuv[(static_cast<std::size_t>(v) * kW + u) * 3 + ch] = static_cast<std::uint8_t>(std::min(255, std::max(0, q)));
        }
      }
    out.push_back(std::move(f));
  }
  return out;
}

// The class of the nearest material within a small YUV distance, else none.
cmdash::ColorTable table() {
  std::vector<std::uint8_t> cells(32 * 64 * 64, 0);
  for (int y = 0; y < 32; ++y)
    for (int u = 0; u < 64; ++u)
      for (int v = 0; v < 64; ++v) {
        const double Y = y * 8 + 4, U = u * 4 + 2, V = v * 4 + 2;
        double best = 30 * 30;
        std::uint8_t c = 0;
        for (int k = 1; k < 10; ++k) {
          const double dy = (Y - kYUV[k][0]) * 0.5, du = U - kYUV[k][1], dv = V - kYUV[k][2];
          const double d2 = dy * dy + du * du + dv * dv;
          if (d2 < best) {
            best = d2;
            c = static_cast<std::uint8_t>(k);
          }
        }
        cells[(static_cast<std::size_t>(y) * 64 + u) * 64 + v] = c;
      }
  cmdash::ColorTable t;
  t.set(cells.data(), 32, 64, 64);
  return t;
}

struct Pipeline {
  std::vector<Frame> input = frames();
  cmdash::ColorTable colours = table();
  cmdash::ColorCorrection corr;
  cmdash::Segmenter seg{[] {
    cmdash::SegmenterParams p;
    p.width = kW;
    p.height = kH;
    return p;
  }()};
  cmdash::LineDetector lines;
  cmdash::RobotDetector robots{kW, kH};
  std::vector<std::uint8_t> corrected = std::vector<std::uint8_t>(static_cast<std::size_t>(kW) * kH * 3);
  std::vector<std::vector<std::uint8_t>> maps;
  cmdash::LineClasses line_classes;
  int next = 0;

  Pipeline() {
    // A mild radial distortion's correction: the tables' shape matters for speed.
    const double coeffs[18] = {0, -0.02, 0, 0, 0, 0, 0, 0.01, 0, 0, 0, 0, 0, 0.01, 0, 0, 0, 0};
    corr.build_from_coefficients(coeffs, kW, kH);
    lines.init(kW, kH);
    line_classes.green = kGreen;
    line_classes.white = kWhite;
    line_classes.unknown = kNone;
    for (const Frame& f : input) {
      seg.process(cmdash::make_view(f.yuv.data(), kW, kH, 3), colours);
      const auto m = seg.class_map();
      maps.emplace_back(m.data, m.data + static_cast<std::size_t>(kW) * kH);
    }
  }
  const Frame& frame() { return input[static_cast<std::size_t>(next++ % static_cast<int>(input.size()))]; }
  cmdash::ImageView map_view(std::size_t k) const { return cmdash::make_view(maps[k].data(), kW, kH, 1); }

  unsigned ball(const cmdash::Camera& cam) {
    cmdash::BallPercept b;
    cmdash::detect_ball(seg.regions(), seg.class_head(kOrange), kW, kH, cam, cmdash::BallParams(), &b);
    return b.found ? 1u : 0u;
  }

  // The whole frame: correct, segment (classify + runs + regions), lines, robots, ball.
  unsigned whole(const Frame& f) {
    corr.apply(cmdash::make_view(f.yuv.data(), kW, kH, 3), cmdash::make_mutable_view(corrected.data(), kW, kH, 3));
    seg.process(cmdash::make_view(corrected.data(), kW, kH, 3), colours);
    lines.detect(seg.class_map(), line_classes, f.cam);
    robots.detect(seg.class_map(), f.cam);
    return static_cast<unsigned>(lines.num_lines() + robots.num_robots()) + ball(f.cam);
  }
};

Pipeline& pipe() {
  static Pipeline p;
  return p;
}

const cmdash_bench::Register robots_case("robots: detect on a segmented frame", 4, [] {
  Pipeline& p = pipe();
  unsigned n = 0;
  for (std::size_t k = 0; k < p.maps.size(); ++k) {
    p.robots.detect(p.map_view(k), p.input[k].cam);
    n += static_cast<unsigned>(p.robots.num_robots());
  }
  return n;
});

const cmdash_bench::Register ball_case("robots: ball from the orange regions", 1, [] {
  Pipeline& p = pipe();
  return p.ball(p.input[0].cam);
});

const cmdash_bench::Register s1("pipeline 1/5: correct", 1, [] {
  Pipeline& p = pipe();
  const Frame& f = p.frame();
  p.corr.apply(cmdash::make_view(f.yuv.data(), kW, kH, 3), cmdash::make_mutable_view(p.corrected.data(), kW, kH, 3));
  return static_cast<unsigned>(p.corrected[1000]);
});

const cmdash_bench::Register s2("pipeline 2/5: segment", 1, [] {
  Pipeline& p = pipe();
  const Frame& f = p.frame();
  p.seg.process(cmdash::make_view(f.yuv.data(), kW, kH, 3), p.colours);
  return static_cast<unsigned>(p.seg.num_regions());
});

const cmdash_bench::Register s3("pipeline 3/5: lines", 1, [] {
  Pipeline& p = pipe();
  const std::size_t k = static_cast<std::size_t>(p.next++ % static_cast<int>(p.maps.size()));
  p.lines.detect(p.map_view(k), p.line_classes, p.input[k].cam);
  return static_cast<unsigned>(p.lines.num_lines());
});

const cmdash_bench::Register s4("pipeline 4/5: robots", 1, [] {
  Pipeline& p = pipe();
  const std::size_t k = static_cast<std::size_t>(p.next++ % static_cast<int>(p.maps.size()));
  p.robots.detect(p.map_view(k), p.input[k].cam);
  return static_cast<unsigned>(p.robots.num_robots());
});

const cmdash_bench::Register s5("pipeline 5/5: ball", 1, [] {
  Pipeline& p = pipe();
  return p.ball(p.input[0].cam);
});

const cmdash_bench::Register whole_case("pipeline: whole frame (correct..ball)", 1, [] {
  Pipeline& p = pipe();
  return p.whole(p.frame());
});

}  // namespace
