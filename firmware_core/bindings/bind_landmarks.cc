// Goals and beacons for Python: a detector sized once with its own Segmenter (the class map's
// regions, as the onboard pipeline's segmenter builds them), percepts out as plain Python objects.
#include <nanobind/stl/vector.h>

#include <cstddef>

#include "bindings.h"
#include "cmdash/landmarks.h"
#include "cmdash/segmentation.h"

namespace cmdash_bind {
namespace {

const char* color_name(cmdash::LandmarkColor c) {
  switch (c) {
    case cmdash::LandmarkColor::Pink: return "pink";
    case cmdash::LandmarkColor::Yellow: return "yellow";
    case cmdash::LandmarkColor::Skyblue: return "skyblue";
  }
  return "?";
}

class PyLandmarkDetector {
 public:
  PyLandmarkDetector(int width, int height, const cmdash::LandmarkParams& p, const cmdash::LandmarkClasses& c)
      : seg_(seg_params(width, height)), det_(width, height, p, c), width_(width), height_(height) {}

  void run(const Plane& map, const cmdash::Camera& cam) {
    if (static_cast<int>(map.shape(1)) != width_ || static_cast<int>(map.shape(0)) != height_)
      throw std::invalid_argument("class map must be H x W uint8 of the detector's size");
    const auto s = seg_.process_class_map(plane_view(map));
    if (s != cmdash::SegStatus::Ok) throw std::invalid_argument(cmdash::seg_status_name(s));
    status_ = det_.detect(seg_, cam);
    if (status_ == cmdash::LandmarkStatus::BadMap) throw std::invalid_argument("class map does not fit the detector");
  }

  nb::dict detect(const Plane& map, const cmdash::Camera& cam) {
    run(map, cam);
    nb::list beacons, goals;
    for (int k = 0; k < det_.num_beacons(); ++k) {
      const auto& b = det_.beacons()[k];
      nb::dict d;
      d["bands"] = nb::make_tuple(color_name(b.top), color_name(b.bottom));
      d["image"] = nb::make_tuple(b.image[0], b.image[1]);
      d["robot"] = nb::make_tuple(b.ground[0], b.ground[1]);
      d["distance"] = b.distance;
      d["cues"] = b.cues;
      d["residual_mm"] = b.residual_mm;
      beacons.append(d);
    }
    for (int k = 0; k < det_.num_goals(); ++k) {
      const auto& g = det_.goals()[k];
      nb::list posts;
      for (int j = 0; j < g.num_posts; ++j) {
        const auto& p = g.posts[j];
        nb::dict d;
        d["image"] = nb::make_tuple(p.image[0], p.image[1]);
        d["robot"] = nb::make_tuple(p.ground[0], p.ground[1]);
        d["distance"] = p.distance;
        d["left"] = p.left;
        d["top_cue"] = p.top_cue;
        posts.append(d);
      }
      nb::dict d;
      d["color"] = color_name(g.color);
      d["bbox"] = nb::make_tuple(g.bbox[0], g.bbox[1], g.bbox[2], g.bbox[3]);
      d["area"] = g.area;
      d["posts"] = posts;
      goals.append(d);
    }
    nb::dict out;
    out["beacons"] = beacons;
    out["goals"] = goals;
    out["status"] = cmdash::landmark_status_name(status_);
    return out;
  }

  // For benchmarks: detects and returns the landmark count, building no Python objects.
  int count(const Plane& map, const cmdash::Camera& cam) {
    run(map, cam);
    return det_.num_beacons() + det_.num_goals();
  }

  int dropped() const { return det_.dropped(); }
  std::size_t memory_bytes() const { return det_.memory_bytes(); }

 private:
  static cmdash::SegmenterParams seg_params(int width, int height) {
    cmdash::SegmenterParams sp;
    sp.width = width;
    sp.height = height;
    return sp;
  }
  cmdash::Segmenter seg_;
  cmdash::LandmarkDetector det_;
  cmdash::LandmarkStatus status_ = cmdash::LandmarkStatus::Ok;
  int width_, height_;
};

}  // namespace

void bind_landmarks(nb::module_& m) {
  using P = cmdash::LandmarkParams;
  nb::class_<P>(m, "LandmarkParams", "Parameters of the goal and beacon detector (landmarks.h; mm, px).")
      .def(nb::init<>())
      .def_rw("beacon_height_mm", &P::beacon_height_mm)
      .def_rw("beacon_border_mm", &P::beacon_border_mm)
      .def_rw("beacon_base_mm", &P::beacon_base_mm)
      .def_rw("beacon_radius_mm", &P::beacon_radius_mm)
      .def_rw("goal_height_mm", &P::goal_height_mm)
      .def_rw("goal_depth_mm", &P::goal_depth_mm)
      .def_rw("goal_wall_mm", &P::goal_wall_mm)
      .def_rw("post_spacing_mm", &P::post_spacing_mm)
      .def_rw("min_band_area", &P::min_band_area)
      .def_rw("max_band_regions", &P::max_band_regions)
      .def_rw("band_gap_px", &P::band_gap_px)
      .def_rw("band_width_ratio", &P::band_width_ratio)
      .def_rw("band_size_ratio", &P::band_size_ratio)
      .def_rw("axis_gap_px", &P::axis_gap_px)
      .def_rw("min_goal_area", &P::min_goal_area)
      .def_rw("goal_region_share", &P::goal_region_share)
      .def_rw("contact_search_px", &P::contact_search_px)
      .def_rw("line_width_mm", &P::line_width_mm)
      .def_rw("post_rise_px", &P::post_rise_px)
      .def_rw("post_rise_rel", &P::post_rise_rel)
      .def_rw("post_height_ratio", &P::post_height_ratio)
      .def_rw("cue_agreement", &P::cue_agreement)
      .def_rw("max_range_mm", &P::max_range_mm);
  using C = cmdash::LandmarkClasses;
  nb::class_<C>(m, "LandmarkClasses", "Class indices of a class map for the landmark stage (-1 where absent).")
      .def(nb::init<>())
      .def_rw("green", &C::green)
      .def_rw("white", &C::white)
      .def_rw("yellow", &C::yellow)
      .def_rw("skyblue", &C::skyblue)
      .def_rw("pink", &C::pink);
  nb::class_<PyLandmarkDetector>(m, "LandmarkDetector", "Goals (with posts) and beacons from a class map and a camera.")
      .def(nb::init<int, int, const P&, const C&>(), nb::arg("width"), nb::arg("height"), nb::arg("params"),
           nb::arg("classes"))
      .def("detect", &PyLandmarkDetector::detect, nb::arg("class_map"), nb::arg("camera"))
      .def("count", &PyLandmarkDetector::count, nb::arg("class_map"), nb::arg("camera"))
      .def("dropped", &PyLandmarkDetector::dropped)
      .def("memory_bytes", &PyLandmarkDetector::memory_bytes);
  m.def("vertical_range",
        [](const cmdash::Camera& cam, const std::vector<double>& u, const std::vector<double>& v,
           const std::vector<double>& z) -> nb::object {
          if (u.size() != v.size() || u.size() != z.size() || u.empty() || u.size() > 8)
            throw std::invalid_argument("u, v, z: 1 to 8 cues each");
          double d, b[2], rms;
          if (!cmdash::vertical_range(cam, u.data(), v.data(), z.data(), static_cast<int>(u.size()), &d, b, &rms))
            return nb::none();
          return nb::make_tuple(d, nb::make_tuple(b[0], b[1]), rms);
        },
        nb::arg("camera"), nb::arg("u"), nb::arg("v"), nb::arg("z"),
        "Horizontal range (mm), bearing and RMS (mm) of a vertical feature showing heights z at pixels (u, v).");
}

}  // namespace cmdash_bind
