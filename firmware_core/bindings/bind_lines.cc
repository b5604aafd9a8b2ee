// The line stage: cmdash_tools._core.LineDetector (see include/cmdash/lines.h).
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>

#include <optional>

#include <cstring>

#include "bindings.h"
#include "cmdash/lines.h"

namespace cmdash_bind {

namespace {

using Borders = nb::ndarray<const float, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using Boxes = nb::ndarray<const std::int32_t, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using AnyImage = nb::ndarray<const std::uint8_t, nb::c_contig, nb::device::cpu>;

const cmdash::ImageBox* boxes_of(const std::optional<Boxes>& b, int* n) {
  *n = 0;
  if (!b) return nullptr;
  if (b->shape(1) != 4) throw std::invalid_argument("occluders must be N x 4 int32 (u0, v0, u1, v1)");
  static_assert(sizeof(cmdash::ImageBox) == 4 * sizeof(std::int32_t), "packed boxes");
  *n = static_cast<int>(b->shape(0));
  return reinterpret_cast<const cmdash::ImageBox*>(b->data());
}

// The tunable fields by name, so that Python passes a plain dict of keyword parameters.
struct Field {
  const char* name;
  double cmdash::LineParams::*d;
  int cmdash::LineParams::*i;
};
const Field kFields[] = {
    {"line_width_mm", &cmdash::LineParams::line_width_mm, nullptr},
    {"circle_radius_mm", &cmdash::LineParams::circle_radius_mm, nullptr},
    {"horizon_margin_px", &cmdash::LineParams::horizon_margin_px, nullptr},
    {"min_contour_edges", nullptr, &cmdash::LineParams::min_contour_edges},
    {"paint_min_mm", &cmdash::LineParams::paint_min_mm, nullptr},
    {"paint_max_mm", &cmdash::LineParams::paint_max_mm, nullptr},
    {"paint_min_px", &cmdash::LineParams::paint_min_px, nullptr},
    {"paint_min_lines", nullptr, &cmdash::LineParams::paint_min_lines},
    {"split_tolerance_px", &cmdash::LineParams::split_tolerance_px, nullptr},
    {"merge_rms_px", &cmdash::LineParams::merge_rms_px, nullptr},
    {"merge_angle_deg", &cmdash::LineParams::merge_angle_deg, nullptr},
    {"min_piece_px", &cmdash::LineParams::min_piece_px, nullptr},
    {"pair_angle_deg", &cmdash::LineParams::pair_angle_deg, nullptr},
    {"width_tolerance_px", &cmdash::LineParams::width_tolerance_px, nullptr},
    {"width_tolerance_rel", &cmdash::LineParams::width_tolerance_rel, nullptr},
    {"min_overlap_px", &cmdash::LineParams::min_overlap_px, nullptr},
    {"min_green_fraction", &cmdash::LineParams::min_green_fraction, nullptr},
    {"min_interior_white", &cmdash::LineParams::min_interior_white, nullptr},
    {"green_search_px", &cmdash::LineParams::green_search_px, nullptr},
    {"green_run_px", nullptr, &cmdash::LineParams::green_run_px},
    {"min_line_px", &cmdash::LineParams::min_line_px, nullptr},
    {"thin_line_length_factor", &cmdash::LineParams::thin_line_length_factor, nullptr},
    {"min_collinear_px", &cmdash::LineParams::min_collinear_px, nullptr},
    {"short_corner_lines", nullptr, &cmdash::LineParams::short_corner_lines},
    {"short_occluded_lines", nullptr, &cmdash::LineParams::short_occluded_lines},
    {"edge_lines", nullptr, &cmdash::LineParams::edge_lines},
    {"thin_ring_partner", nullptr, &cmdash::LineParams::thin_ring_partner},
    {"ring_partner_flanks", nullptr, &cmdash::LineParams::ring_partner_flanks},
    {"line_merge_offset_px", &cmdash::LineParams::line_merge_offset_px, nullptr},
    {"line_merge_gap_widths", &cmdash::LineParams::line_merge_gap_widths, nullptr},
    {"line_merge_gap_mm", &cmdash::LineParams::line_merge_gap_mm, nullptr},
    {"hidden_split_px", &cmdash::LineParams::hidden_split_px, nullptr},
    {"min_visible_px", &cmdash::LineParams::min_visible_px, nullptr},
    {"past_robot_ridge", &cmdash::LineParams::past_robot_ridge, nullptr},
    {"ring_check_min_white", &cmdash::LineParams::ring_check_min_white, nullptr},
    {"ring_check_min_samples", nullptr, &cmdash::LineParams::ring_check_min_samples},
    {"ring_bend_check", nullptr, &cmdash::LineParams::ring_bend_check},
    {"occluded_fraction", &cmdash::LineParams::occluded_fraction, nullptr},
    {"corner_ground_angle_tol_deg", &cmdash::LineParams::corner_ground_angle_tol_deg, nullptr},
    {"corner_end_px", &cmdash::LineParams::corner_end_px, nullptr},
    {"circle_radius_tol", &cmdash::LineParams::circle_radius_tol, nullptr},
    {"circle_max_center_disagreement_mm", &cmdash::LineParams::circle_max_center_disagreement_mm, nullptr},
    {"circle_min_green_fraction", &cmdash::LineParams::circle_min_green_fraction, nullptr},
    {"circle_min_ring_px", &cmdash::LineParams::circle_min_ring_px, nullptr},
    {"circle_min_white", &cmdash::LineParams::circle_min_white, nullptr},
    {"max_range_mm", &cmdash::LineParams::max_range_mm, nullptr},
    {"thin_lines", nullptr, &cmdash::LineParams::thin_lines},
    {"thin_max_width_px", &cmdash::LineParams::thin_max_width_px, nullptr},
    {"thin_min_peak", &cmdash::LineParams::thin_min_peak, nullptr},
    {"thin_min_excess", &cmdash::LineParams::thin_min_excess, nullptr},
    {"thin_excess_lo", &cmdash::LineParams::thin_excess_lo, nullptr},
    {"thin_excess_hi", &cmdash::LineParams::thin_excess_hi, nullptr},
    {"thin_max_rms_px", &cmdash::LineParams::thin_max_rms_px, nullptr},
    {"thin_min_samples", nullptr, &cmdash::LineParams::thin_min_samples},
    {"thin_max_gap", nullptr, &cmdash::LineParams::thin_max_gap},
    {"thin_min_ground_factor", &cmdash::LineParams::thin_min_ground_factor, nullptr},
    {"thin_background_px", nullptr, &cmdash::LineParams::thin_background_px},
    {"thin_min_width_px", &cmdash::LineParams::thin_min_width_px, nullptr},
    {"thin_noise_k", &cmdash::LineParams::thin_noise_k, nullptr},
    {"max_points", nullptr, &cmdash::LineParams::max_points},
    {"max_contours", nullptr, &cmdash::LineParams::max_contours},
    {"max_pieces", nullptr, &cmdash::LineParams::max_pieces},
    {"max_pairs", nullptr, &cmdash::LineParams::max_pairs},
    {"max_lines", nullptr, &cmdash::LineParams::max_lines},
    {"max_corners", nullptr, &cmdash::LineParams::max_corners},
    {"max_arcs", nullptr, &cmdash::LineParams::max_arcs},
};

cmdash::LineParams params_from(const nb::dict& d) {
  cmdash::LineParams p;
  for (auto [k, v] : d) {
    const std::string name = nb::cast<std::string>(k);
    bool found = false;
    for (const Field& f : kFields) {
      if (name != f.name) continue;
      found = true;
      if (f.d) p.*(f.d) = nb::cast<double>(v);
      else p.*(f.i) = nb::cast<int>(v);
    }
    if (!found) throw std::invalid_argument("unknown line parameter: " + name);
  }
  return p;
}

nb::dict params_to(const cmdash::LineParams& p) {
  nb::dict d;
  for (const Field& f : kFields) {
    if (f.d) d[f.name] = p.*(f.d);
    else d[f.name] = p.*(f.i);
  }
  return d;
}

void check(cmdash::LineStatus s) {
  if (s != cmdash::LineStatus::Ok) throw std::invalid_argument(cmdash::line_status_name(s));
}


}  // namespace

void bind_lines(nb::module_& m) {
  nb::class_<cmdash::LineDetector>(m, "LineDetector",
                                   "The onboard line stage: lines, L/T/X corners and the centre circle from a class "
                                   "map and the camera pose. Buffers are sized at construction.")
      .def("__init__",
           [](cmdash::LineDetector* self, int width, int height, const nb::dict& params) {
             new (self) cmdash::LineDetector(params_from(params));
             if (!self->init(width, height)) throw std::invalid_argument("bad image size");
           },
           nb::arg("width"), nb::arg("height"), nb::arg("params") = nb::dict())
      .def_prop_ro("params", [](const cmdash::LineDetector& d) { return params_to(d.params()); })
      .def(
          "detect",
          [](cmdash::LineDetector& d, const Plane& classmap, int green, int white, const cmdash::Camera& cam,
             int unknown, const std::optional<Boxes>& occluders, const std::optional<AnyImage>& frame) {
            int n = 0;
            const cmdash::ImageBox* boxes = boxes_of(occluders, &n);
            cmdash::ImageView luma;
            if (frame) {
              if (frame->ndim() != 2 && frame->ndim() != 3)
                throw std::invalid_argument("frame must be H x W or H x W x C uint8");
              luma.data = frame->data();
              luma.height = static_cast<int>(frame->shape(0));
              luma.width = static_cast<int>(frame->shape(1));
              luma.channels = frame->ndim() == 3 ? static_cast<int>(frame->shape(2)) : 1;
              luma.stride = static_cast<std::ptrdiff_t>(luma.width) * luma.channels;
            }
            check(d.detect(plane_view(classmap), cmdash::LineClasses{green, white, unknown}, cam, boxes, n,
                           frame ? &luma : nullptr));
            return d.num_lines();
          },
          nb::arg("classmap"), nb::arg("green"), nb::arg("white"), nb::arg("camera"), nb::arg("unknown") = -1,
          nb::arg("occluders") = nb::none(), nb::arg("frame") = nb::none(),
          "Run the stage on an H x W uint8 class map; returns the number of lines. `frame` (optional): the "
          "colour-corrected frame (H x W x 3 Y, U, V, or H x W Y) for lines too thin for the class map. Results "
          "via lines(), corners(), circle(), stats().")
      .def(
          "detect_from_borders",
          [](cmdash::LineDetector& d, const Plane& classmap, int green, int white, const cmdash::Camera& cam,
             const Borders& borders, int unknown, const std::optional<Boxes>& occluders) {
            if (borders.shape(1) != 4) throw std::invalid_argument("borders must be N x 4 (u1, v1, u2, v2)");
            const int n = static_cast<int>(borders.shape(0));
            static_assert(sizeof(cmdash::BorderSegment) == 4 * sizeof(float), "packed border segments");
            int nb_ = 0;
            const cmdash::ImageBox* boxes = boxes_of(occluders, &nb_);
            check(d.detect_from_borders(plane_view(classmap), cmdash::LineClasses{green, white, unknown}, cam,
                                        reinterpret_cast<const cmdash::BorderSegment*>(borders.data()), n, boxes,
                                        nb_));
            return d.num_lines();
          },
          nb::arg("classmap"), nb::arg("green"), nb::arg("white"), nb::arg("camera"), nb::arg("borders"),
          nb::arg("unknown") = -1, nb::arg("occluders") = nb::none(),
          "The same green-side checks, pairing and corners on border segments (float32 N x 4, white on the "
          "right-hand side of each, v down).")
      .def("lines",
           [](const cmdash::LineDetector& d) {
             nb::list out;
             for (int i = 0; i < d.num_lines(); ++i) {
               const cmdash::LinePercept& L = d.lines()[i];
               nb::dict e;
               e["image"] = nb::make_tuple(nb::make_tuple(L.image[0][0], L.image[0][1]),
                                           nb::make_tuple(L.image[1][0], L.image[1][1]));
               if (L.has_robot)
                 e["robot"] = nb::make_tuple(nb::make_tuple(L.robot[0][0], L.robot[0][1]),
                                             nb::make_tuple(L.robot[1][0], L.robot[1][1]));
               e["width_px"] = L.width_px;
               e["expected_width_px"] = L.expected_width_px;
               e["green"] = nb::make_tuple(L.green[0], L.green[1]);
               e["pieces"] = L.pieces;
               out.append(e);
             }
             return out;
           })
      .def("corners",
           [](const cmdash::LineDetector& d) {
             nb::list out;
             for (int i = 0; i < d.num_corners(); ++i) {
               const cmdash::CornerPercept& K = d.corners()[i];
               nb::dict e;
               e["type"] = std::string(1, K.type);
               e["image"] = nb::make_tuple(K.image[0], K.image[1]);
               if (K.has_robot) {
                 e["robot"] = nb::make_tuple(K.robot[0], K.robot[1]);
                 e["heading"] = K.heading;
               }
               e["lines"] = nb::make_tuple(K.line_a, K.line_b);
               out.append(e);
             }
             return out;
           })
      .def("circle",
           [](const cmdash::LineDetector& d) -> nb::object {
             const cmdash::CirclePercept& c = d.circle();
             if (!c.found) return nb::none();
             nb::dict e;
             e["image"] = nb::make_tuple(c.image[0], c.image[1]);
             e["robot"] = nb::make_tuple(c.robot[0], c.robot[1]);
             e["heading"] = c.heading;
             e["radius_mm"] = c.radius_mm;
             return e;
           })
      .def("pieces",
           [](const cmdash::LineDetector& d) {
             nb::list out;
             for (int i = 0; i < d.num_pieces(); ++i) {
               float p[5];
               d.piece(i, p);
               out.append(nb::make_tuple(p[0], p[1], p[2], p[3], static_cast<int>(p[4])));
             }
             return out;
           },
           "(u1, v1, u2, v2, kind) of each piece; kind 0 straight, 1 arc, 2 image edge or horizon, 3 too short")
      .def("ridges",
           [](const cmdash::LineDetector& d) {
             const std::size_t w = static_cast<std::size_t>(d.width()), h = static_cast<std::size_t>(d.height());
             auto out = new_array<std::uint8_t>({h, w});
             std::memcpy(out.data(), d.ridge_map(), w * h);
             return out;
           },
           "H x W uint8: 1 where the last detect() found a thin-line ridge sample (0 everywhere without a frame)")
      .def("stats", [](const cmdash::LineDetector& d) {
        const cmdash::LineStats& s = d.stats();
        nb::dict e;
        e["contours"] = s.contours;
        e["points"] = s.points;
        e["pieces"] = s.pieces;
        e["straight"] = s.straight;
        e["curved"] = s.curved;
        e["pairs"] = s.pairs;
        e["arcs"] = s.arcs;
        e["triangles"] = s.triangles;
        e["circle_hypotheses"] = s.circle_hypotheses;
        e["circle_stage"] = s.circle_stage;
        e["circle_best"] = nb::make_tuple(s.circle_best[0], s.circle_best[1], s.circle_best[2], s.circle_best[3]);
        e["line_candidates"] = s.line_candidates;
        e["thin_ridges"] = s.thin_ridges;
        e["thin_chains"] = s.thin_chains;
        e["thin_candidates"] = s.thin_candidates;
        e["thin_contrast"] = s.thin_contrast;
        e["thin_noise"] = s.thin_noise;
        e["paint_mm"] = s.paint_mm;
        {
          nb::list r;
          for (int k = 0; k < 8; ++k) r.append(s.thin_rejected[k]);
          e["thin_rejected"] = r;
        }
        e["paint_lines"] = s.paint_lines;
        e["overflow"] = s.overflow();
        nb::list which;
        if (s.overflow_points) which.append("points");
        if (s.overflow_contours) which.append("contours");
        if (s.overflow_pieces) which.append("pieces");
        if (s.overflow_pairs) which.append("pairs");
        if (s.overflow_lines) which.append("lines");
        if (s.overflow_corners) which.append("corners");
        if (s.overflow_arcs) which.append("arcs");
        e["overflowed"] = which;
        return e;
      });
  m.def(
      "projected_line_width",
      [](const cmdash::Camera& cam, double u, double v, double tu, double tv, double width_mm) -> nb::object {
        double w;
        if (!cmdash::projected_line_width(cam, u, v, tu, tv, width_mm, &w)) return nb::none();
        return nb::float_(w);
      },
      nb::arg("camera"), nb::arg("u"), nb::arg("v"), nb::arg("tu"), nb::arg("tv"), nb::arg("width_mm") = 25.0,
      "Image width (px, across the unit image direction (tu, tv)) of a ground line of width_mm through pixel (u, v).");
}

}  // namespace cmdash_bind
