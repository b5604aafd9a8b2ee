// The nanobind module `cmdash_tools._core`: one bind_*.cc per stage, registered in module.cc.
#pragma once
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>

#include <algorithm>
#include <cstdint>
#include <initializer_list>
#include <stdexcept>
#include <string>

#include "cmdash/camera.h"
#include "cmdash/image.h"

namespace cmdash_bind {
namespace nb = nanobind;

// A C-contiguous uint8 frame H x W x 3 (Y, U, V) or a class map H x W.
using Frame = nb::ndarray<const std::uint8_t, nb::ndim<3>, nb::c_contig, nb::device::cpu>;
using FrameOut = nb::ndarray<std::uint8_t, nb::ndim<3>, nb::c_contig, nb::device::cpu>;
using Plane = nb::ndarray<const std::uint8_t, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using PlaneOut = nb::ndarray<std::uint8_t, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using Bytes1D = nb::ndarray<const std::uint8_t, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using Matrix4 = nb::ndarray<const double, nb::shape<4, 4>, nb::c_contig, nb::device::cpu>;

inline cmdash::ImageView frame_view(const Frame& f) {
  if (f.shape(2) != 3) throw std::invalid_argument("frame must be H x W x 3 (Y, U, V)");
  return cmdash::make_view(f.data(), static_cast<int>(f.shape(1)), static_cast<int>(f.shape(0)), 3);
}
inline cmdash::MutableImageView frame_out(FrameOut& f) {
  if (f.shape(2) != 3) throw std::invalid_argument("output frame must be H x W x 3");
  return cmdash::make_mutable_view(f.data(), static_cast<int>(f.shape(1)), static_cast<int>(f.shape(0)), 3);
}
inline cmdash::ImageView plane_view(const Plane& p) {
  return cmdash::make_view(p.data(), static_cast<int>(p.shape(1)), static_cast<int>(p.shape(0)), 1);
}
inline cmdash::MutableImageView plane_out(PlaneOut& p) {
  return cmdash::make_mutable_view(p.data(), static_cast<int>(p.shape(1)), static_cast<int>(p.shape(0)), 1);
}

// A fresh zeroed NumPy array of this shape that Python owns (results copied out of the core's reused
// buffers).
template <class T>
nb::ndarray<nb::numpy, T> new_array(std::initializer_list<std::size_t> shape) {
  std::size_t n = 1;
  for (std::size_t s : shape) n *= s;
  T* data = new T[std::max<std::size_t>(n, 1)]();
  nb::capsule owner(data, [](void* p) noexcept { delete[] static_cast<T*>(p); });
  return nb::ndarray<nb::numpy, T>(data, shape, owner);
}

// A Camera from the Python side's intrinsics and T_robot_camera.
cmdash::Camera make_camera(int width, int height, double fx, double fy, double cx, double cy, const Matrix4& T);
// The same from 16 doubles, row-major.
cmdash::Camera make_camera(int width, int height, double fx, double fy, double cx, double cy, const double* T);

void bind_table(nb::module_& m);
void bind_camera(nb::module_& m);
void bind_correction(nb::module_& m);
void bind_segmentation(nb::module_& m);
void bind_lines(nb::module_& m);
void bind_robots(nb::module_& m);
void bind_motion(nb::module_& m);
void bind_localization(nb::module_& m);

}  // namespace cmdash_bind
