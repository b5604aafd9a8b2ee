#include <string>

#include "bindings.h"

#include <nanobind/stl/string.h>
#include "cmdash/motion.h"

namespace cmdash_bind {
namespace {

using Params1D = nb::ndarray<const double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using Commands = nb::ndarray<const double, nb::shape<-1, 3>, nb::c_contig, nb::device::cpu>;
using CommandsOut = nb::ndarray<double, nb::shape<-1, 3>, nb::c_contig, nb::device::cpu>;
using FlagsOut = nb::ndarray<std::uint8_t, nb::ndim<1>, nb::c_contig, nb::device::cpu>;

std::string describe(cmdash::MotionStatus s, int index) {
  std::string msg = cmdash::motion_status_name(s);
  if (s == cmdash::MotionStatus::BadValue || s == cmdash::MotionStatus::BadLayout)
    msg += std::string(" (") + cmdash::motion_param_name(index) + ")";
  return msg;
}

cmdash::MotionParams params_from(const Params1D& v) {
  cmdash::MotionParams p;
  int bad = -1;
  const auto s = cmdash::motion_params_from_array(v.data(), v.shape(0), &p, &bad);
  if (s != cmdash::MotionStatus::Ok) throw std::invalid_argument(describe(s, bad));
  return p;
}

nb::tuple as_tuple(const cmdash::Command& c) { return nb::make_tuple(c.x, c.y, c.a); }

}  // namespace

void bind_motion(nb::module_& m) {
  m.attr("MOTION_PARAM_COUNT") = static_cast<int>(cmdash::kMotionParamCount);
  m.attr("ODOMETRY_LAYOUT") = cmdash::kOdometryLayout;
  {
    nb::list names;
    for (int i = 0; i < cmdash::kMotionParamCount; ++i) names.append(cmdash::motion_param_name(i));
    m.attr("MOTION_PARAM_NAMES") = names;
  }
  m.def(
      "motion_default_params",
      [] {
        double v[cmdash::kMotionParamCount];
        cmdash::MotionParams{}.to_array(v);
        nb::list l;
        for (double x : v) l.append(x);
        return l;
      },
      "The core's built-in parameters (a nominal ERS-7 walk, no correction), in table order.");
  m.def(
      "motion_check_params",
      [](Params1D v) {
        cmdash::MotionParams p;
        int bad = -1;
        const auto s = cmdash::motion_params_from_array(v.data(), v.shape(0), &p, &bad);
        return nb::make_tuple(static_cast<int>(s), describe(s, bad), bad);
      },
      nb::arg("values"),
      "Check a parameter vector (table order) as the core does: (status code, message, bad index or -1).");
  m.def(
      "motion_load_table",
      [](Bytes1D buf) -> nb::tuple {
        cmdash::MotionParams p;
        cmdash::TableStatus ts = cmdash::TableStatus::Ok;
        int bad = -1;
        const auto s = cmdash::load_motion_params(buf.data(), buf.shape(0), &p, &ts, &bad);
        std::string msg = describe(s, bad);
        if (s == cmdash::MotionStatus::BadTable) msg += std::string(": ") + cmdash::table_status_name(ts);
        nb::object values = nb::none();
        if (s == cmdash::MotionStatus::Ok) {
          nb::list l;
          double v[cmdash::kMotionParamCount];
          p.to_array(v);
          for (double x : v) l.append(x);
          values = l;
        }
        return nb::make_tuple(static_cast<int>(s), msg, bad, values);
      },
      nb::arg("buffer"),
      "Load an odometry table file's bytes: (status code, message, bad index or -1, values list or None).");

  nb::class_<cmdash::MotionPipeline>(m, "MotionPipeline",
                                     "The onboard motion command pipeline: clamp, acceleration bound, conversion.")
      .def("__init__",
           [](cmdash::MotionPipeline* self, Params1D v) {
             const cmdash::MotionParams p = params_from(v);
             new (self) cmdash::MotionPipeline();
             self->configure(p);
           },
           nb::arg("params"), "From a parameter vector in table order; ValueError names a refused parameter.")
      .def("reset", [](cmdash::MotionPipeline& s, double x, double y, double a) { s.reset(cmdash::Command{x, y, a}); },
           nb::arg("x") = 0.0, nb::arg("y") = 0.0, nb::arg("a") = 0.0,
           "Set the last output (x', y', a') (mm/s, mm/s, rad/s); 0 = standing.")
      .def_prop_ro("last", [](const cmdash::MotionPipeline& s) { return as_tuple(s.last); })
      .def_prop_ro("params",
                   [](const cmdash::MotionPipeline& s) {
                     double v[cmdash::kMotionParamCount];
                     s.params.to_array(v);
                     nb::list l;
                     for (double x : v) l.append(x);
                     return l;
                   })
      .def(
          "step",
          [](cmdash::MotionPipeline& s, double x, double y, double a) {
            cmdash::Command odo, motor;
            const unsigned flags = s.step(cmdash::Command{x, y, a}, &odo, &motor);
            return nb::make_tuple(as_tuple(odo), as_tuple(motor), flags);
          },
          nb::arg("x"), nb::arg("y"), nb::arg("a"),
          "One tick: ((x', y', a') for odometry, (x'', y'', a'') motor command, flags).")
      .def(
          "run",
          [](cmdash::MotionPipeline& s, Commands req, CommandsOut odo, CommandsOut motor, FlagsOut flags) {
            const std::size_t n = req.shape(0);
            if (odo.shape(0) != n || motor.shape(0) != n || flags.shape(0) != n)
              throw std::invalid_argument("outputs must have as many rows as the requests");
            const double* r = req.data();
            double* o = odo.data();
            double* mo = motor.data();
            std::uint8_t* f = flags.data();
            for (std::size_t i = 0; i < n; ++i) {
              cmdash::Command co, cm;
              f[i] = static_cast<std::uint8_t>(s.step(cmdash::Command{r[3 * i], r[3 * i + 1], r[3 * i + 2]}, &co, &cm));
              o[3 * i] = co.x;
              o[3 * i + 1] = co.y;
              o[3 * i + 2] = co.a;
              mo[3 * i] = cm.x;
              mo[3 * i + 1] = cm.y;
              mo[3 * i + 2] = cm.a;
            }
          },
          nb::arg("requests"), nb::arg("odometry_out"), nb::arg("motor_out"), nb::arg("flags_out"),
          "Many ticks: requests (N, 3) float64 in, (N, 3) float64 outputs and (N,) uint8 flags filled in place.");
}

}  // namespace cmdash_bind
