// The colour correction in Python: tables from a bundle's file bytes (or the 18 coefficients),
// frames corrected into a preallocated output without copies.
#include <string>

#include "bindings.h"
#include "cmdash/correction.h"

namespace cmdash_bind {
namespace {

using Coeffs = nb::ndarray<const double, nb::c_contig, nb::device::cpu>;
using U8Array = nb::ndarray<nb::numpy, std::uint8_t>;

const char* const kTableNames[4] = {"radius table", "correction table Y", "correction table U",
                                    "correction table V"};

// A NumPy copy of one of the core's tables (boot-time inspection only, never per frame).
U8Array table_copy(const std::vector<std::uint8_t>& v, std::size_t rows, std::size_t cols) {
  auto out = new_array<std::uint8_t>({rows, cols});
  std::copy_n(v.data(), std::min(v.size(), rows * cols), out.data());  // the same size once loaded
  return out;
}

struct PyCorrection {
  cmdash::ColorCorrection corr;
  int failed = -1;
};

}  // namespace

void bind_correction(nb::module_& m) {
  nb::class_<PyCorrection>(m, "ColorCorrection",
                           "The onboard chromatic-distortion correction: radius table plus Y, U, V tables.")
      .def(nb::init<>())
      .def(
          "load",
          [](PyCorrection& self, Bytes1D radius, Bytes1D y, Bytes1D u, Bytes1D v) {
            const std::uint8_t* bufs[3] = {y.data(), u.data(), v.data()};
            const std::size_t lens[3] = {y.shape(0), u.shape(0), v.shape(0)};
            int which = -1;
            const auto s = self.corr.load(radius.data(), radius.shape(0), bufs, lens, &which);
            self.failed = which;
            if (s != cmdash::TableStatus::Ok) {
              const char* name = which >= 0 && which < 4 ? kTableNames[which] : "table";
              throw std::invalid_argument(std::string(name) + ": " + cmdash::table_status_name(s));
            }
          },
          nb::arg("radius").noconvert(), nb::arg("y").noconvert(), nb::arg("u").noconvert(), nb::arg("v").noconvert(),
          "Load the four tables from their file bytes (uint8 1-D arrays). ValueError naming the table and "
          "the status when one is refused; then nothing is kept and failed_table says which (0 radius, "
          "1..3 Y, U, V).")
      .def(
          "build_from_coefficients",
          [](PyCorrection& self, Coeffs coeffs, int width, int height) {
            if (coeffs.size() != 18) throw std::invalid_argument("coefficients must hold 18 numbers (3 x 6)");
            self.failed = -1;
            if (!self.corr.build_from_coefficients(coeffs.data(), width, height))
              throw std::invalid_argument("cannot build tables: size not positive, radius above 255, or "
                                          "coefficients not finite");
          },
          nb::arg("coefficients"), nb::arg("width"), nb::arg("height"),
          "Build the tables at boot from the 18 coefficients (float64, rows Y, U, V of a0 a1 a2 b0 b1 b2), "
          "as the robot does.")
      .def(
          "apply",
          [](const PyCorrection& self, Frame in, FrameOut out) {
            if (!self.corr.loaded()) throw std::invalid_argument("no correction loaded");
            if (in.shape(0) != out.shape(0) || in.shape(1) != out.shape(1))
              throw std::invalid_argument("input and output frames differ in size");
            const auto iv = frame_view(in);
            auto ov = frame_out(out);
            if (!self.corr.apply(iv, ov))
              throw std::invalid_argument("frame is " + std::to_string(iv.width) + "x" + std::to_string(iv.height) +
                                          ", the correction is for " + std::to_string(self.corr.width) + "x" +
                                          std::to_string(self.corr.height));
          },
          nb::arg("frame").noconvert(), nb::arg("out").noconvert(),
          "Correct a H x W x 3 uint8 C-contiguous frame into `out` (preallocated, same shape; may be the same "
          "array). No conversion: another dtype or layout is a TypeError, never a hidden copy.")
      .def_prop_ro("loaded", [](const PyCorrection& self) { return self.corr.loaded(); })
      .def_prop_ro("width", [](const PyCorrection& self) { return self.corr.width; })
      .def_prop_ro("height", [](const PyCorrection& self) { return self.corr.height; })
      .def_prop_ro("nradius", [](const PyCorrection& self) { return self.corr.nradius; })
      .def_prop_ro("failed_table", [](const PyCorrection& self) { return self.failed; },
                   "After a refused load: 0 radius, 1..3 the Y, U, V table; -1 otherwise.")
      .def(
          "radius_table",
          [](const PyCorrection& self) {
            return table_copy(self.corr.radius, static_cast<std::size_t>(self.corr.height),
                              static_cast<std::size_t>(self.corr.width));
          },
          "A copy of the radius table, (H, W) uint8.")
      .def(
          "table",
          [](const PyCorrection& self, int channel) {
            if (channel < 0 || channel > 2) throw std::invalid_argument("channel must be 0, 1 or 2 (Y, U, V)");
            return table_copy(self.corr.lut[channel], static_cast<std::size_t>(self.corr.nradius), 256);
          },
          nb::arg("channel"), "A copy of one channel's correction table, (R, 256) uint8.");
}

}  // namespace cmdash_bind
