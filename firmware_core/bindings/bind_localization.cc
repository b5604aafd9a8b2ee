// The localization stage for Python: a Localizer built once from named parameters and the field model
// (calib_data, through cmdash_tools/localize/field.py), one update() per frame with the frame's
// percepts as small float64 arrays (robot frame, mm, rad).
#include <nanobind/stl/string.h>

#include <cmath>
#include <cstring>
#include <string>

#include "bindings.h"
#include "cmdash/localization.h"

namespace cmdash_bind {
namespace {

using Rows = nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using Vec = nb::ndarray<const double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;

struct DoubleParam {
  const char* name;
  double cmdash::LocalizationParams::*member;
};
const DoubleParam kDoubles[] = {
    {"trans_per_mm", &cmdash::LocalizationParams::trans_per_mm},
    {"trans_per_rad", &cmdash::LocalizationParams::trans_per_rad},
    {"rot_per_rad", &cmdash::LocalizationParams::rot_per_rad},
    {"rot_per_mm", &cmdash::LocalizationParams::rot_per_mm},
    {"trans_floor", &cmdash::LocalizationParams::trans_floor},
    {"rot_floor", &cmdash::LocalizationParams::rot_floor},
    {"stuck_share", &cmdash::LocalizationParams::stuck_share},
    {"stuck_stay", &cmdash::LocalizationParams::stuck_stay},
    {"range_sigma_rel", &cmdash::LocalizationParams::range_sigma_rel},
    {"range_sigma_min", &cmdash::LocalizationParams::range_sigma_min},
    {"bearing_sigma", &cmdash::LocalizationParams::bearing_sigma},
    {"heading_sigma", &cmdash::LocalizationParams::heading_sigma},
    {"line_sigma_rel", &cmdash::LocalizationParams::line_sigma_rel},
    {"line_sigma_min", &cmdash::LocalizationParams::line_sigma_min},
    {"max_range", &cmdash::LocalizationParams::max_range},
    {"landmark_max_range", &cmdash::LocalizationParams::landmark_max_range},
    {"outlier", &cmdash::LocalizationParams::outlier},
    {"off_field", &cmdash::LocalizationParams::off_field},
    {"grid_mm", &cmdash::LocalizationParams::grid_mm},
    {"alpha_short", &cmdash::LocalizationParams::alpha_short},
    {"alpha_long", &cmdash::LocalizationParams::alpha_long},
    {"reset_gain", &cmdash::LocalizationParams::reset_gain},
    {"max_reset", &cmdash::LocalizationParams::max_reset},
    {"reset_floor", &cmdash::LocalizationParams::reset_floor},
    {"reset_pos_sigma", &cmdash::LocalizationParams::reset_pos_sigma},
    {"reset_rot_sigma", &cmdash::LocalizationParams::reset_rot_sigma},
    {"side_z", &cmdash::LocalizationParams::side_z},
    {"side_reset", &cmdash::LocalizationParams::side_reset},
    {"side_lost", &cmdash::LocalizationParams::side_lost},
    {"cluster_radius", &cmdash::LocalizationParams::cluster_radius},
    {"cluster_angle", &cmdash::LocalizationParams::cluster_angle},
};
struct IntParam {
  const char* name;
  int cmdash::LocalizationParams::*member;
};
const IntParam kInts[] = {{"samples", &cmdash::LocalizationParams::samples},
                          {"line_points", &cmdash::LocalizationParams::line_points},
                          {"resetting", &cmdash::LocalizationParams::resetting},
                          {"reset_candidates", &cmdash::LocalizationParams::reset_candidates},
                          {"mirror_guard", &cmdash::LocalizationParams::mirror_guard}};

nb::dict params_dict(const cmdash::LocalizationParams& p) {
  nb::dict d;
  for (const auto& e : kDoubles) d[e.name] = p.*(e.member);
  for (const auto& e : kInts) d[e.name] = p.*(e.member);
  d["seed"] = p.seed;
  return d;
}

cmdash::LocalizationParams params_from(const nb::dict& d) {
  cmdash::LocalizationParams p;
  for (auto [k, v] : d) {
    const std::string name = nb::cast<std::string>(k);
    bool known = false;
    for (const auto& e : kDoubles)
      if (name == e.name) p.*(e.member) = nb::cast<double>(v), known = true;
    for (const auto& e : kInts)
      if (name == e.name) p.*(e.member) = nb::cast<int>(v), known = true;
    if (name == "seed") p.seed = nb::cast<std::uint64_t>(v), known = true;
    if (!known) throw std::invalid_argument("unknown localization parameter " + name);
  }
  return p;
}

const double* rows(const Rows& a, std::size_t cols, const char* what, std::size_t* n) {
  if (a.shape(0) > 0 && a.shape(1) != cols)
    throw std::invalid_argument(std::string(what) + " must be N x " + std::to_string(cols));
  *n = a.shape(0);
  return a.data();
}

float f32(double v) { return static_cast<float>(v); }

cmdash::FieldModel field_from(const Rows& segments, const Rows& corners, const Rows& posts, const Rows& beacons,
                              const nb::dict& sizes) {
  cmdash::FieldModel f;
  std::size_t n = 0;
  const double* s = rows(segments, 4, "segments", &n);
  if (n > static_cast<std::size_t>(cmdash::FieldModel::kMaxSegments)) throw std::invalid_argument("too many segments");
  for (std::size_t i = 0; i < n; ++i) f.segments[f.n_segments++] = {f32(s[4 * i]), f32(s[4 * i + 1]), f32(s[4 * i + 2]), f32(s[4 * i + 3])};
  const double* c = rows(corners, 4, "corners", &n);
  if (n > static_cast<std::size_t>(cmdash::FieldModel::kMaxCorners)) throw std::invalid_argument("too many corners");
  for (std::size_t i = 0; i < n; ++i) f.corners[f.n_corners++] = {"LTX"[static_cast<int>(c[4 * i]) % 3], f32(c[4 * i + 1]), f32(c[4 * i + 2]), f32(c[4 * i + 3])};
  const double* p = rows(posts, 3, "posts", &n);
  if (n > static_cast<std::size_t>(cmdash::FieldModel::kMaxPosts)) throw std::invalid_argument("too many posts");
  for (std::size_t i = 0; i < n; ++i) f.posts[f.n_posts++] = {static_cast<int>(p[3 * i]), f32(p[3 * i + 1]), f32(p[3 * i + 2])};
  const double* b = rows(beacons, 4, "beacons", &n);
  if (n > static_cast<std::size_t>(cmdash::FieldModel::kMaxBeacons)) throw std::invalid_argument("too many beacons");
  for (std::size_t i = 0; i < n; ++i) f.beacons[f.n_beacons++] = {static_cast<int>(b[4 * i]), static_cast<int>(b[4 * i + 1]), f32(b[4 * i + 2]), f32(b[4 * i + 3])};
  f.line_width = f32(nb::cast<double>(sizes["line_width"]));
  f.half_length = f32(nb::cast<double>(sizes["half_length"]));
  f.half_width = f32(nb::cast<double>(sizes["half_width"]));
  f.carpet_margin = f32(nb::cast<double>(sizes["carpet_margin"]));
  f.circle_radius = f32(nb::cast<double>(sizes["circle_radius"]));
  return f;
}

nb::dict field_dict(const cmdash::FieldModel& f) {
  nb::dict d;
  nb::list segs, corners, posts, beacons;
  for (int i = 0; i < f.n_segments; ++i)
    segs.append(nb::make_tuple(f.segments[i].x1, f.segments[i].y1, f.segments[i].x2, f.segments[i].y2));
  for (int i = 0; i < f.n_corners; ++i)
    corners.append(nb::make_tuple(std::string(1, f.corners[i].type), f.corners[i].x, f.corners[i].y, f.corners[i].heading));
  for (int i = 0; i < f.n_posts; ++i) posts.append(nb::make_tuple(f.posts[i].color, f.posts[i].x, f.posts[i].y));
  for (int i = 0; i < f.n_beacons; ++i)
    beacons.append(nb::make_tuple(f.beacons[i].top, f.beacons[i].bottom, f.beacons[i].x, f.beacons[i].y));
  d["segments"] = segs, d["corners"] = corners, d["posts"] = posts, d["beacons"] = beacons;
  d["line_width"] = f.line_width, d["half_length"] = f.half_length, d["half_width"] = f.half_width;
  d["carpet_margin"] = f.carpet_margin, d["circle_radius"] = f.circle_radius;
  return d;
}

class PyLocalizer {
 public:
  PyLocalizer(const nb::dict& params, const Rows& segments, const Rows& corners, const Rows& posts,
              const Rows& beacons, const nb::dict& sizes)
      : loc_(params_from(params), field_from(segments, corners, posts, beacons, sizes)) {
    const auto s = loc_.init();
    if (s != cmdash::LocalizationStatus::Ok) throw std::invalid_argument(cmdash::localization_status_name(s));
  }

  void reset_to(double x, double y, double theta, double pos_sigma, double rot_sigma) {
    loc_.reset_to(cmdash::Pose2{x, y, theta}, pos_sigma, rot_sigma);
  }
  void reset_uniform() { loc_.reset_uniform(); }

  // One frame. lines N x 4 (x1, y1, x2, y2), corners N x 4 (type 0 L / 1 T / 2 X, x, y, heading),
  // circle empty or (x, y, heading), posts N x 3 (colour, x, y), beacons N x 4 (top, bottom, x, y).
  nb::dict update(double ox, double oy, double otheta, const Rows& lines, const Rows& corners, const Vec& circle,
                  const Rows& posts, const Rows& beacons) {
    cmdash::LocalizationPercepts o;
    std::size_t n = 0;
    const double* l = rows(lines, 4, "lines", &n);
    for (std::size_t i = 0; i < n; ++i) o.add_line(f32(l[4 * i]), f32(l[4 * i + 1]), f32(l[4 * i + 2]), f32(l[4 * i + 3]));
    const double* c = rows(corners, 4, "corners", &n);
    for (std::size_t i = 0; i < n; ++i) o.add_corner("LTX"[static_cast<int>(c[4 * i]) % 3], f32(c[4 * i + 1]), f32(c[4 * i + 2]), f32(c[4 * i + 3]));
    if (circle.shape(0) == 3) {
      o.has_circle = true;
      o.circle_x = f32(circle.data()[0]), o.circle_y = f32(circle.data()[1]), o.circle_heading = f32(circle.data()[2]);
    } else if (circle.shape(0) != 0) {
      throw std::invalid_argument("circle must be empty or (x, y, heading)");
    }
    const double* p = rows(posts, 3, "posts", &n);
    for (std::size_t i = 0; i < n; ++i) o.add_post(static_cast<int>(p[3 * i]), f32(p[3 * i + 1]), f32(p[3 * i + 2]));
    const double* b = rows(beacons, 4, "beacons", &n);
    for (std::size_t i = 0; i < n; ++i) o.add_beacon(static_cast<int>(b[4 * i]), static_cast<int>(b[4 * i + 1]), f32(b[4 * i + 2]), f32(b[4 * i + 3]));
    cmdash::LocalizationResult r;
    const auto s = loc_.update(cmdash::Pose2{ox, oy, otheta}, o, &r);
    if (s != cmdash::LocalizationStatus::Ok) throw std::invalid_argument(cmdash::localization_status_name(s));
    nb::dict d;
    d["pose"] = nb::make_tuple(r.pose.x, r.pose.y, r.pose.theta);
    nb::list cov;
    for (auto& row : r.cov) cov.append(nb::make_tuple(row[0], row[1], row[2]));
    d["cov"] = cov;
    d["resets"] = r.resets, d["terms"] = r.terms, d["cluster"] = r.cluster;
    d["likelihood"] = r.likelihood, d["short_avg"] = r.short_avg, d["long_avg"] = r.long_avg;
    d["side_confirmed"] = r.side_confirmed;
    return d;
  }

  // The samples (n x 3: x, y, theta) and their weights, copied out.
  nb::tuple samples() const {
    const auto& s = loc_.samples();
    auto xyz = new_array<double>({static_cast<std::size_t>(s.n), 3});
    auto w = new_array<double>({static_cast<std::size_t>(s.n)});
    for (int i = 0; i < s.n; ++i) {
      xyz.data()[3 * i] = s.x[i], xyz.data()[3 * i + 1] = s.y[i], xyz.data()[3 * i + 2] = s.theta[i];
      w.data()[i] = s.w[i];
    }
    return nb::make_tuple(xyz, w);
  }
  nb::dict params() const { return params_dict(loc_.params()); }
  nb::dict field() const { return field_dict(loc_.field()); }

 private:
  cmdash::Localizer loc_;
};

}  // namespace

void bind_localization(nb::module_& m) {
  m.def("localization_default_params", [] { return params_dict(cmdash::LocalizationParams{}); },
        "The core's default localization parameters, by name.");
  m.def("field_2005", [] { return field_dict(cmdash::field_2005()); },
        "The core's built-in 2005 field (for the parity test against calib_data).");
  nb::class_<PyLocalizer>(m, "Localizer")
      .def(nb::init<const nb::dict&, const Rows&, const Rows&, const Rows&, const Rows&, const nb::dict&>(),
           nb::arg("params"), nb::arg("segments"), nb::arg("corners"), nb::arg("posts"), nb::arg("beacons"),
           nb::arg("sizes"))
      .def("reset_to", &PyLocalizer::reset_to, nb::arg("x"), nb::arg("y"), nb::arg("theta"), nb::arg("pos_sigma"),
           nb::arg("rot_sigma"))
      .def("reset_uniform", &PyLocalizer::reset_uniform)
      .def("update", &PyLocalizer::update, nb::arg("ox"), nb::arg("oy"), nb::arg("otheta"), nb::arg("lines"),
           nb::arg("corners"), nb::arg("circle"), nb::arg("posts"), nb::arg("beacons"))
      .def("samples", &PyLocalizer::samples)
      .def_prop_ro("params", &PyLocalizer::params)
      .def_prop_ro("field", &PyLocalizer::field);
}

}  // namespace cmdash_bind
