#include "bindings.h"

namespace cmdash_bind {

cmdash::Camera make_camera(int width, int height, double fx, double fy, double cx, double cy, const double* T) {
  cmdash::Camera c;
  c.width = width;
  c.height = height;
  c.fx = fx;
  c.fy = fy;
  c.cx = cx;
  c.cy = cy;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) c.T[i][j] = T[i * 4 + j];
  return c;
}

cmdash::Camera make_camera(int width, int height, double fx, double fy, double cx, double cy, const Matrix4& T) {
  return make_camera(width, height, fx, fy, cx, cy, T.data());  // C-contiguous 4 x 4
}

void bind_camera(nb::module_& m) {
  nb::class_<cmdash::Camera>(m, "Camera")
      .def("__init__",
           [](cmdash::Camera* self, int width, int height, double fx, double fy, double cx, double cy,
              const Matrix4& T) { new (self) cmdash::Camera(make_camera(width, height, fx, fy, cx, cy, T)); },
           nb::arg("width"), nb::arg("height"), nb::arg("fx"), nb::arg("fy"), nb::arg("cx"), nb::arg("cy"),
           nb::arg("T_robot_camera"))
      .def("project",
           [](const cmdash::Camera& c, double x, double y, double z) -> nb::object {
             const double p[3] = {x, y, z};
             double u, v;
             if (!c.project(p, &u, &v)) return nb::none();
             return nb::make_tuple(u, v);
           })
      .def("ground_point",
           [](const cmdash::Camera& c, double u, double v) -> nb::object {
             double x, y;
             if (!c.ground_point(u, v, &x, &y)) return nb::none();
             return nb::make_tuple(x, y);
           })
      .def("below_horizon", &cmdash::Camera::below_horizon);
}

}  // namespace cmdash_bind
