// Robot and ball detection for Python: detectors sized once, class maps in without copies,
// percepts out as plain Python objects (a handful per frame).
#include <nanobind/stl/vector.h>

#include <chrono>
#include <cstring>
#include <vector>

#include "bindings.h"
#include "cmdash/colortable.h"
#include "cmdash/correction.h"
#include "cmdash/lines.h"
#include "cmdash/robots.h"
#include "cmdash/segmentation.h"

namespace cmdash_bind {
namespace {

using Box4 = std::vector<int>;

void check_box(const Box4& b) {
  if (b.size() != 4) throw std::invalid_argument("bbox must be [u0, v0, u1, v1]");
}

nb::dict robot_dict(const cmdash::RobotPercept& p) {
  nb::dict d;
  d["bbox"] = nb::make_tuple(p.bbox[0], p.bbox[1], p.bbox[2], p.bbox[3]);
  d["team"] = p.team == 0 ? "red" : "blue";
  d["robot"] = nb::make_tuple(p.ground[0], p.ground[1]);
  d["distance"] = p.distance;
  d["red_pixels"] = p.red_pixels;
  d["blue_pixels"] = p.blue_pixels;
  d["columns"] = p.columns;
  d["top_estimated"] = p.top_estimated;
  d["cut"] = p.cut;
  return d;
}

class PyRobotDetector {
 public:
  PyRobotDetector(int width, int height, const cmdash::RobotParams& p, const cmdash::RobotClasses& c)
      : det_(width, height, p, c), width_(width), height_(height) {}

  // Status: 0 Ok, 2 no ground in view; a wrong map raises.
  int run(const Plane& map, const cmdash::Camera& cam) {
    const auto s = det_.detect(plane_view(map), cam);
    if (s == cmdash::RobotStatus::BadMap)
      throw std::invalid_argument("class map must be H x W uint8 of the detector's size");
    return static_cast<int>(s);
  }

  nb::list detect(const Plane& map, const cmdash::Camera& cam) {
    run(map, cam);
    nb::list out;
    for (int k = 0; k < det_.num_robots(); ++k) out.append(robot_dict(det_.robots()[k]));
    return out;
  }

  // For benchmarks: detects and returns the robot count, building no Python objects.
  int count(const Plane& map, const cmdash::Camera& cam) {
    run(map, cam);
    return det_.num_robots();
  }

  // The last frame's reduced image (roles per grid sample, rows x cols) and field boundary.
  nb::ndarray<nb::numpy, std::uint8_t> grid() const {
    const std::size_t r = static_cast<std::size_t>(det_.grid_rows()), c = static_cast<std::size_t>(det_.grid_cols());
    auto out = new_array<std::uint8_t>({r, c});
    std::uint8_t* data = out.data();
    for (std::size_t j = 0; j < r; ++j)
      for (std::size_t i = 0; i < c; ++i) data[j * c + i] = det_.grid_role(static_cast<int>(i), static_cast<int>(j));
    return out;
  }

  nb::ndarray<nb::numpy, float> boundary() const {
    const std::size_t c = static_cast<std::size_t>(det_.grid_cols());
    auto out = new_array<float>({c});
    std::memcpy(out.data(), det_.boundary(), c * sizeof(float));
    return out;
  }

  nb::tuple grid_point(double i, double j) const {
    double u, v;
    det_.grid_point(i, j, &u, &v);
    return nb::make_tuple(u, v);
  }

  // (i0, i1, top, bottom, parent, touches, count, samples, colour) per group of the last frame.
  nb::list groups() const {
    nb::list out;
    for (int k = 0; k < det_.num_groups(); ++k) {
      const auto& g = det_.group(k);
      out.append(nb::make_tuple(g.i0, g.i1, g.top, g.bottom, g.parent, g.touches, g.count, g.samples, g.colour));
    }
    return out;
  }

  int dropped() const { return det_.dropped(); }
  std::size_t memory_bytes() const { return det_.memory_bytes(); }
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  cmdash::RobotDetector det_;
  int width_, height_;
};

// The ball from a class map: its own Segmenter builds the orange regions, as the onboard
// pipeline's segmenter does.
class PyBallDetector {
 public:
  PyBallDetector(int width, int height, const cmdash::BallParams& p, int orange)
      : seg_(make_seg_params(width, height, p, orange)), params_(p), orange_(orange), width_(width), height_(height) {}

  nb::object detect(const Plane& map, const cmdash::Camera& cam) {
    if (static_cast<int>(map.shape(1)) != width_ || static_cast<int>(map.shape(0)) != height_)
      throw std::invalid_argument("class map must be H x W uint8 of the detector's size");
    const auto s = seg_.process_class_map(plane_view(map));
    if (s != cmdash::SegStatus::Ok) throw std::invalid_argument(cmdash::seg_status_name(s));
    cmdash::BallPercept b;
    const int head = orange_ >= 0 && orange_ < 256 ? seg_.class_head(orange_) : -1;
    cmdash::detect_ball(seg_.regions(), head, width_, height_, cam, params_, &b);
    if (!b.found) return nb::none();
    nb::dict d;
    d["image"] = nb::make_tuple(b.u, b.v);
    d["radius_px"] = b.radius_px;
    d["robot"] = nb::make_tuple(b.ground[0], b.ground[1]);
    d["distance"] = b.distance;
    d["area"] = b.area;
    d["score"] = b.score;
    d["cut"] = b.cut;
    return d;
  }

 private:
  static cmdash::SegmenterParams make_seg_params(int width, int height, const cmdash::BallParams& p, int orange) {
    cmdash::SegmenterParams sp;
    sp.width = width;
    sp.height = height;
    // Only the orange list matters here; other classes' lists are skipped by a huge minimum.
    sp.min_area.fill(width * height + 1);
    if (orange >= 0 && orange < 256) sp.min_area[static_cast<std::size_t>(orange)] = std::max(1, p.min_area);
    return sp;
  }
  cmdash::Segmenter seg_;
  cmdash::BallParams params_;
  int orange_, width_, height_;
};

using Frames = nb::ndarray<const std::uint8_t, nb::ndim<4>, nb::c_contig, nb::device::cpu>;
using Poses = nb::ndarray<const double, nb::ndim<3>, nb::c_contig, nb::device::cpu>;
using Cells = nb::ndarray<const std::uint8_t, nb::ndim<3>, nb::c_contig, nb::device::cpu>;
using Coeffs = nb::ndarray<const double, nb::c_contig, nb::device::cpu>;

// The whole onboard frame, stage by stage, for `cmdash bench`: correct, segment (classify, runs,
// regions), lines, robots, ball; each stage timed on its own.
class PyFramePipeline {
 public:
  PyFramePipeline(int width, int height, const std::vector<int>& min_area, const cmdash::RobotParams& rp,
                  const cmdash::RobotClasses& rc, int unknown)
      : width_(width), height_(height), seg_(seg_params(width, height, min_area)), robots_(width, height, rp, rc),
        rc_(rc), corrected_(static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 3) {
    if (!lines_.init(width, height)) throw std::invalid_argument("bad image size");
    lc_.green = rc.green;
    lc_.white = rc.white;
    lc_.unknown = unknown;
  }

  void set_table(const Cells& cells) {
    if (table_.set(cells.data(), static_cast<int>(cells.shape(0)), static_cast<int>(cells.shape(1)),
                   static_cast<int>(cells.shape(2))) != cmdash::TableStatus::Ok)
      throw std::invalid_argument("colour table dimensions must each be a power of two in 1..256");
  }

  void set_correction(const Coeffs& coeffs) {
    if (coeffs.size() != 18) throw std::invalid_argument("coefficients must hold 18 numbers (3 x 6)");
    if (!corr_.build_from_coefficients(coeffs.data(), width_, height_))
      throw std::invalid_argument("cannot build the correction tables for this size");
  }

  // Runs every frame (N, H, W, 3) with its camera (intrinsics, poses (N, 4, 4)); `fused` folds the
  // correction into the segmenter's classification (the production path) instead of a separate
  // pass. Returns the number of percepts (so nothing is optimised away).
  long run(const Frames& frames, const Poses& poses, double fx, double fy, double cx, double cy, bool fused) {
    if (frames.shape(1) != static_cast<std::size_t>(height_) || frames.shape(2) != static_cast<std::size_t>(width_) ||
        frames.shape(3) != 3 || poses.shape(0) != frames.shape(0) || poses.shape(1) != 4 || poses.shape(2) != 4)
      throw std::invalid_argument("frames must be N x H x W x 3 and poses N x 4 x 4");
    if (!table_.loaded()) throw std::invalid_argument("no colour table");
    using clock = std::chrono::steady_clock;
    long total = 0;
    const std::size_t per = static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_) * 3;
    for (std::size_t k = 0; k < frames.shape(0); ++k) {
      const cmdash::Camera cam = make_camera(width_, height_, fx, fy, cx, cy, poses.data() + k * 16);
      const auto in = cmdash::make_view(frames.data() + k * per, width_, height_, 3);
      const auto t0 = clock::now();
      if (fused || !corr_.loaded()) {
        seg_.process(in, table_, corr_.loaded() ? &corr_ : nullptr);
      } else {
        corr_.apply(in, cmdash::make_mutable_view(corrected_.data(), width_, height_, 3));
        seconds_[0] += std::chrono::duration<double>(clock::now() - t0).count();
        const auto t0b = clock::now();
        seg_.process(cmdash::make_view(corrected_.data(), width_, height_, 3), table_);
        seconds_[1] += std::chrono::duration<double>(clock::now() - t0b).count();
      }
      const auto t1 = clock::now();
      if (fused || !corr_.loaded()) seconds_[1] += std::chrono::duration<double>(t1 - t0).count();
      lines_.detect(seg_.class_map(), lc_, cam);
      const auto t2 = clock::now();
      robots_.detect(seg_.class_map(), cam);
      const auto t3 = clock::now();
      cmdash::BallPercept b;
      const int head = rc_.orange >= 0 && rc_.orange < 256 ? seg_.class_head(rc_.orange) : -1;
      cmdash::detect_ball(seg_.regions(), head, width_, height_, cam, cmdash::BallParams(), &b);
      const auto t4 = clock::now();
      seconds_[2] += std::chrono::duration<double>(t2 - t1).count();
      seconds_[3] += std::chrono::duration<double>(t3 - t2).count();
      seconds_[4] += std::chrono::duration<double>(t4 - t3).count();
      total += lines_.num_lines() + robots_.num_robots() + (b.found ? 1 : 0);
      ++frames_;
    }
    return total;
  }

  // Seconds spent per stage since the last reset: correct, segment, lines, robots, ball.
  nb::tuple stage_seconds() const {
    return nb::make_tuple(seconds_[0], seconds_[1], seconds_[2], seconds_[3], seconds_[4]);
  }
  long frames() const { return frames_; }
  void reset() {
    for (double& s : seconds_) s = 0;
    frames_ = 0;
  }

 private:
  static cmdash::SegmenterParams seg_params(int width, int height, const std::vector<int>& min_area) {
    cmdash::SegmenterParams p;
    p.width = width;
    p.height = height;
    for (std::size_t c = 0; c < min_area.size() && c < p.min_area.size(); ++c) p.min_area[c] = min_area[c];
    return p;
  }
  int width_, height_;
  cmdash::ColorTable table_;
  cmdash::ColorCorrection corr_;
  cmdash::Segmenter seg_;
  cmdash::LineDetector lines_;
  cmdash::LineClasses lc_;
  cmdash::RobotDetector robots_;
  cmdash::RobotClasses rc_;
  std::vector<std::uint8_t> corrected_;
  double seconds_[5] = {0, 0, 0, 0, 0};
  long frames_ = 0;
};

}  // namespace

void bind_robots(nb::module_& m) {
  nb::class_<PyFramePipeline>(m, "FramePipeline",
                              "The whole onboard frame for benchmarks: correct, segment, lines, robots, ball.")
      .def(nb::init<int, int, const std::vector<int>&, const cmdash::RobotParams&, const cmdash::RobotClasses&, int>(),
           nb::arg("width"), nb::arg("height"), nb::arg("min_area"), nb::arg("robot_params"),
           nb::arg("robot_classes"), nb::arg("unknown") = 0)
      .def("set_table", &PyFramePipeline::set_table, nb::arg("cells"))
      .def("set_correction", &PyFramePipeline::set_correction, nb::arg("coefficients"))
      .def("run", &PyFramePipeline::run, nb::arg("frames"), nb::arg("poses"), nb::arg("fx"), nb::arg("fy"),
           nb::arg("cx"), nb::arg("cy"), nb::arg("fused") = false,
           "Run frames (N, H, W, 3) with poses (N, 4, 4); returns the percept count.")
      .def("stage_seconds", &PyFramePipeline::stage_seconds,
           "Seconds per stage since reset(): (correct, segment, lines, robots, ball).")
      .def_prop_ro("frames", &PyFramePipeline::frames)
      .def("reset", &PyFramePipeline::reset);

  nb::class_<cmdash::RobotParams>(m, "RobotParams", "Parameters of the robot detector (robots.h; mm, px).")
      .def(nb::init<>())
      .def_rw("grid_step", &cmdash::RobotParams::grid_step)
      .def_rw("field_run", &cmdash::RobotParams::field_run)
      .def_rw("boundary_run", &cmdash::RobotParams::boundary_run)
      .def_rw("min_stretch", &cmdash::RobotParams::min_stretch)
      .def_rw("occluder_lookup_mm", &cmdash::RobotParams::occluder_lookup_mm)
      .def_rw("line_max_ground_mm", &cmdash::RobotParams::line_max_ground_mm)
      .def_rw("max_robot_extent_mm", &cmdash::RobotParams::max_robot_extent_mm)
      .def_rw("same_robot_mm", &cmdash::RobotParams::same_robot_mm)
      .def_rw("part_height_mm", &cmdash::RobotParams::part_height_mm)
      .def_rw("part_min_height_mm", &cmdash::RobotParams::part_min_height_mm)
      .def_rw("part_width_mm", &cmdash::RobotParams::part_width_mm)
      .def_rw("overhang_mm", &cmdash::RobotParams::overhang_mm)
      .def_rw("top_gap_mm", &cmdash::RobotParams::top_gap_mm)
      .def_rw("min_colour_fraction", &cmdash::RobotParams::min_colour_fraction)
      .def_rw("min_dark_height_mm", &cmdash::RobotParams::min_dark_height_mm)
      .def_rw("dip_samples", &cmdash::RobotParams::dip_samples)
      .def_rw("bottom_tolerance", &cmdash::RobotParams::bottom_tolerance)
      .def_rw("robot_height_mm", &cmdash::RobotParams::robot_height_mm)
      .def_rw("min_width_mm", &cmdash::RobotParams::min_width_mm)
      .def_rw("max_width_mm", &cmdash::RobotParams::max_width_mm)
      .def_rw("min_height_mm", &cmdash::RobotParams::min_height_mm)
      .def_rw("max_height_mm", &cmdash::RobotParams::max_height_mm)
      .def_rw("min_red_area_mm2", &cmdash::RobotParams::min_red_area_mm2)
      .def_rw("min_red_pixels", &cmdash::RobotParams::min_red_pixels)
      .def_rw("max_contained", &cmdash::RobotParams::max_contained)
      .def_rw("edge_pixels", &cmdash::RobotParams::edge_pixels)
      .def_rw("max_robots", &cmdash::RobotParams::max_robots);

  nb::class_<cmdash::RobotClasses>(m, "RobotClasses", "Class indices of a class map (-1 where absent).")
      .def(nb::init<>())
      .def_rw("green", &cmdash::RobotClasses::green)
      .def_rw("white", &cmdash::RobotClasses::white)
      .def_rw("orange", &cmdash::RobotClasses::orange)
      .def_rw("yellow", &cmdash::RobotClasses::yellow)
      .def_rw("skyblue", &cmdash::RobotClasses::skyblue)
      .def_rw("pink", &cmdash::RobotClasses::pink)
      .def_rw("red", &cmdash::RobotClasses::red)
      .def_rw("blue", &cmdash::RobotClasses::blue)
      .def_rw("black", &cmdash::RobotClasses::black);

  nb::class_<cmdash::BallParams>(m, "BallParams", "Parameters of the ball detector (robots.h; mm, px).")
      .def(nb::init<>())
      .def_rw("diameter_mm", &cmdash::BallParams::diameter_mm)
      .def_rw("min_area", &cmdash::BallParams::min_area)
      .def_rw("max_candidates", &cmdash::BallParams::max_candidates)
      .def_rw("min_fill", &cmdash::BallParams::min_fill)
      .def_rw("min_aspect", &cmdash::BallParams::min_aspect)
      .def_rw("min_size_ratio", &cmdash::BallParams::min_size_ratio)
      .def_rw("max_size_ratio", &cmdash::BallParams::max_size_ratio);

  nb::class_<PyRobotDetector>(m, "RobotDetector",
                              "The onboard robot detector for one image size: detect(class_map, camera).")
      .def(nb::init<int, int, const cmdash::RobotParams&, const cmdash::RobotClasses&>(), nb::arg("width"),
           nb::arg("height"), nb::arg("params"), nb::arg("classes"))
      .def("detect", &PyRobotDetector::detect, nb::arg("class_map"), nb::arg("camera"),
           "Robots in an H x W uint8 class map: a list of dicts (bbox inclusive px, team, robot [x, y] mm, "
           "distance mm, ...), nearest first; [] when the camera sees no ground.")
      .def("count", &PyRobotDetector::count, nb::arg("class_map"), nb::arg("camera"),
           "Detect and return only the number of robots (for benchmarks).")
      .def("grid", &PyRobotDetector::grid, "The last frame's reduced image: a role per grid sample (rows x cols).")
      .def("boundary", &PyRobotDetector::boundary, "The last frame's field boundary per grid column (grid rows).")
      .def("groups", &PyRobotDetector::groups,
           "The last frame's column groups: (i0, i1, top, bottom, parent, touches, count, samples, colour).")
      .def("grid_point", &PyRobotDetector::grid_point, nb::arg("i"), nb::arg("j"),
           "The image point (u, v) of grid sample (column i, row j) in the last frame's grid.")
      .def_prop_ro("dropped", &PyRobotDetector::dropped)
      .def_prop_ro("memory_bytes", &PyRobotDetector::memory_bytes);

  nb::class_<PyBallDetector>(m, "BallDetector",
                             "The onboard ball detector, with a segmenter for the orange regions of a class map.")
      .def(nb::init<int, int, const cmdash::BallParams&, int>(), nb::arg("width"), nb::arg("height"),
           nb::arg("params"), nb::arg("orange"))
      .def("detect", &PyBallDetector::detect, nb::arg("class_map"), nb::arg("camera"),
           "The ball: a dict (image [u, v] px, radius_px, robot [x, y] mm, distance, area, score, cut) or None.");

  m.def(
      "robot_team",
      [](const Plane& map, const Box4& bbox, double range_mm, double fx, double fy, const cmdash::RobotParams& p,
         const cmdash::RobotClasses& c) {
        check_box(bbox);
        int red = 0, blue = 0;
        const int team = cmdash::robot_team(plane_view(map), bbox.data(), range_mm, fx, fy, p, c, &red, &blue);
        return nb::make_tuple(team == 0 ? "red" : "blue", red, blue);
      },
      nb::arg("class_map"), nb::arg("bbox"), nb::arg("range_mm"), nb::arg("fx"), nb::arg("fy"), nb::arg("params"),
      nb::arg("classes"), "The core's team step for a box: (team, red pixels, blue pixels).");

  m.def(
      "box_ground_point",
      [](const cmdash::Camera& cam, const Box4& bbox) -> nb::object {
        check_box(bbox);
        double g[2], d;
        if (!cmdash::box_ground_point(cam, bbox.data(), g, &d)) return nb::none();
        return nb::make_tuple(g[0], g[1], d);
      },
      nb::arg("camera"), nb::arg("bbox"),
      "The core's distance step: (x, y, distance) mm of the ground under the box's bottom centre, or None.");
}

}  // namespace cmdash_bind
