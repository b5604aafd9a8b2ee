// The segmentation stage for Python: a Segmenter with its own colour table and (optional)
// correction, so a whole frame is one call. Arrays go in without copies; results come out as
// fresh NumPy arrays (the Segmenter's buffers are reused by the next frame).
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>

#include <algorithm>
#include <ctime>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "bindings.h"
#include "cmdash/colortable.h"
#include "cmdash/correction.h"
#include "cmdash/segmentation.h"

namespace cmdash_bind {
namespace {

// The calling thread's CPU time, microseconds (not charged for other processes on a shared host).
double thread_us() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e6 * static_cast<double>(ts.tv_sec) + 1e-3 * static_cast<double>(ts.tv_nsec);
}

using Cells = nb::ndarray<const std::uint8_t, nb::ndim<3>, nb::c_contig, nb::device::cpu>;
using Frames = nb::ndarray<const std::uint8_t, nb::ndim<4>, nb::c_contig, nb::device::cpu>;

class PySegmenter {
 public:
  PySegmenter(int width, int height, int max_runs, int max_regions, const std::vector<int>& min_area,
              const std::vector<float>& merge_density, bool regions_for_class0, int merge_max_regions,
              const std::string& run_scan, bool noise_filter, int noise_max_run, int noise_min_burst,
              int noise_max_gap)
      : seg_(make_params(width, height, max_runs, max_regions, min_area, merge_density, regions_for_class0,
                         merge_max_regions, run_scan, {noise_filter, noise_max_run, noise_min_burst, noise_max_gap})) {}

  void set_table(const Cells& cells) {
    const auto s = table_.set(cells.data(), static_cast<int>(cells.shape(0)), static_cast<int>(cells.shape(1)),
                              static_cast<int>(cells.shape(2)));
    if (s != cmdash::TableStatus::Ok)
      throw std::invalid_argument("colour table dimensions must each be a power of two in 1..256");
  }

  nb::tuple load_table(const Bytes1D& buf) {
    const auto s = table_.load(buf.data(), buf.shape(0));
    return nb::make_tuple(static_cast<int>(s), cmdash::table_status_name(s));
  }

  void set_correction(const Plane& radius, const Plane& ly, const Plane& lu, const Plane& lv) {
    const Plane* luts[3] = {&ly, &lu, &lv};
    const std::size_t nr = ly.shape(0);
    for (const Plane* l : luts)
      if (l->shape(0) != nr || l->shape(1) != 256 || nr == 0 || nr > 256)
        throw std::invalid_argument("correction tables must all be (nradius, 256) with 1 <= nradius <= 256");
    const int w = static_cast<int>(radius.shape(1)), h = static_cast<int>(radius.shape(0));
    if (w != seg_.params().width || h != seg_.params().height)
      throw std::invalid_argument("radius table size differs from the segmenter's image size");
    const std::size_t npx = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
    if (*std::max_element(radius.data(), radius.data() + npx) >= nr)
      throw std::invalid_argument("radius table has an entry beyond the correction tables' rows");
    corr_.width = w;
    corr_.height = h;
    corr_.radius.assign(radius.data(), radius.data() + npx);
    for (int c = 0; c < 3; ++c) corr_.lut[c].assign(luts[c]->data(), luts[c]->data() + nr * 256);
    corr_.nradius = static_cast<int>(nr);
  }

  // The four tables' file buffers, checked by the core's own correction loader.
  void load_correction(const Bytes1D& radius, const Bytes1D& y, const Bytes1D& u, const Bytes1D& v) {
    const std::uint8_t* bufs[3] = {y.data(), u.data(), v.data()};
    const std::size_t lens[3] = {y.shape(0), u.shape(0), v.shape(0)};
    int which = -1;
    const auto s = corr_.load(radius.data(), radius.shape(0), bufs, lens, &which);
    if (s != cmdash::TableStatus::Ok) {
      static const char* const names[4] = {"radius table", "correction table Y", "correction table U",
                                           "correction table V"};
      throw std::invalid_argument(std::string(which >= 0 && which < 4 ? names[which] : "table") + ": " +
                                  cmdash::table_status_name(s));
    }
    if (corr_.width != seg_.params().width || corr_.height != seg_.params().height) {
      corr_ = cmdash::ColorCorrection{};
      throw std::invalid_argument("correction tables are for another image size than the segmenter's");
    }
  }

  void clear_correction() { corr_ = cmdash::ColorCorrection{}; }
  bool has_correction() const { return corr_.loaded(); }

  int process(const Frame& frame) {
    const auto s = seg_.process(frame_view(frame), table_, corr_.loaded() ? &corr_ : nullptr);
    if (s != cmdash::SegStatus::Ok) throw std::invalid_argument(cmdash::seg_status_name(s));
    return seg_.num_regions();
  }

  // Frames (N, H, W, 3): segments each in turn, returns the total region count (for benchmarks).
  long process_many(const Frames& frames) {
    long total = 0;
    const std::size_t n = frames.shape(0), per = frames.shape(1) * frames.shape(2) * frames.shape(3);
    if (frames.shape(3) != 3) throw std::invalid_argument("frames must be N x H x W x 3");
    for (std::size_t i = 0; i < n; ++i) {
      const auto view = cmdash::make_view(frames.data() + i * per, static_cast<int>(frames.shape(2)),
                                          static_cast<int>(frames.shape(1)), 3);
      const auto s = seg_.process(view, table_, corr_.loaded() ? &corr_ : nullptr);
      if (s != cmdash::SegStatus::Ok) throw std::invalid_argument(cmdash::seg_status_name(s));
      total += seg_.num_regions();
    }
    return total;
  }

  // Per-step cost on these frames, CPU microseconds a frame: classify, runs, connect, regions,
  // lists, merge (each step alone, Segmenter::process_profiled), then the fused process() whole.
  // Each figure is the median over `passes` calls on one frame (thread CPU clock), averaged over
  // the frames: medians shrug off the other processes' interruptions on a shared host.
  std::vector<double> profile(const Frames& frames, int passes) {
    const std::size_t n = frames.shape(0), per = frames.shape(1) * frames.shape(2) * frames.shape(3);
    if (frames.shape(3) != 3 || n == 0) throw std::invalid_argument("frames must be N x H x W x 3, N >= 1");
    const std::size_t reps = static_cast<std::size_t>(std::max(1, passes));
    const cmdash::ColorCorrection* corr = corr_.loaded() ? &corr_ : nullptr;
    std::vector<double> out(cmdash::kSegSteps + 1, 0.0);
    std::vector<double> samples(reps);
    auto median = [&samples] {
      std::sort(samples.begin(), samples.end());
      const std::size_t m = samples.size();
      return m % 2 ? samples[m / 2] : 0.5 * (samples[m / 2 - 1] + samples[m / 2]);
    };
    for (std::size_t i = 0; i < n; ++i) {
      const auto view = cmdash::make_view(frames.data() + i * per, static_cast<int>(frames.shape(2)),
                                          static_cast<int>(frames.shape(1)), 3);
      std::vector<cmdash::SegStepTimes> t(reps);
      for (std::size_t k = 0; k < reps; ++k) {
        const auto s = seg_.process_profiled(view, table_, corr, t[k]);
        if (s != cmdash::SegStatus::Ok) throw std::invalid_argument(cmdash::seg_status_name(s));
      }
      for (int step = 0; step < cmdash::kSegSteps; ++step) {
        for (std::size_t k = 0; k < reps; ++k) samples[k] = 1e-3 * static_cast<double>(t[k].ns[static_cast<std::size_t>(step)]);
        out[static_cast<std::size_t>(step)] += median() / static_cast<double>(n);
      }
      for (std::size_t k = 0; k < reps; ++k) {
        const double t0 = thread_us();
        seg_.process(view, table_, corr);
        samples[k] = thread_us() - t0;
      }
      out[cmdash::kSegSteps] += median() / static_cast<double>(n);
    }
    return out;
  }

  int process_class_map(const Plane& map) {
    const auto s = seg_.process_class_map(plane_view(map));
    if (s != cmdash::SegStatus::Ok) throw std::invalid_argument(cmdash::seg_status_name(s));
    return seg_.num_regions();
  }

  nb::ndarray<nb::numpy, std::uint8_t> class_map() const {
    const auto& p = seg_.params();
    auto out = new_array<std::uint8_t>({static_cast<std::size_t>(p.height), static_cast<std::size_t>(p.width)});
    std::memcpy(out.data(), seg_.class_map().data, static_cast<std::size_t>(p.width) * static_cast<std::size_t>(p.height));
    return out;
  }

  // (num_runs, 5) int32: x0, x1, y, class, region.
  nb::ndarray<nb::numpy, std::int32_t> runs() const {
    const std::size_t n = static_cast<std::size_t>(seg_.num_runs());
    auto out = new_array<std::int32_t>({n, 5});
    std::int32_t* d = out.data();
    for (std::size_t i = 0; i < n; ++i) {
      const auto& r = seg_.runs()[i];
      d[5 * i] = r.x0;
      d[5 * i + 1] = r.x1;
      d[5 * i + 2] = r.y;
      d[5 * i + 3] = r.cls;
      d[5 * i + 4] = r.region;
    }
    return out;
  }

  // Every region as columns: cls, area, x0, y0, x1, y1 (int32), cx, cy (float64), next,
  // first_run, merged_into (int32).
  nb::dict regions() const {
    const std::size_t n = static_cast<std::size_t>(seg_.num_regions());
    auto cls = new_array<std::int32_t>({n}), area = new_array<std::int32_t>({n});
    auto x0 = new_array<std::int32_t>({n}), y0 = new_array<std::int32_t>({n});
    auto x1 = new_array<std::int32_t>({n}), y1 = new_array<std::int32_t>({n});
    auto cx = new_array<double>({n}), cy = new_array<double>({n});
    auto next = new_array<std::int32_t>({n}), first = new_array<std::int32_t>({n});
    auto merged = new_array<std::int32_t>({n});
    for (std::size_t i = 0; i < n; ++i) {
      const auto& g = seg_.regions()[i];
      cls.data()[i] = g.cls;
      area.data()[i] = g.area;
      x0.data()[i] = g.x0;
      y0.data()[i] = g.y0;
      x1.data()[i] = g.x1;
      y1.data()[i] = g.y1;
      cx.data()[i] = g.cx;
      cy.data()[i] = g.cy;
      next.data()[i] = g.next;
      first.data()[i] = g.first_run;
      merged.data()[i] = g.merged_into;
    }
    nb::dict d;
    d["cls"] = cls;
    d["area"] = area;
    d["x0"] = x0;
    d["y0"] = y0;
    d["x1"] = x1;
    d["y1"] = y1;
    d["cx"] = cx;
    d["cy"] = cy;
    d["next"] = next;
    d["first_run"] = first;
    d["merged_into"] = merged;
    return d;
  }

  // The per-class list of class c: region indices, largest first.
  std::vector<int> class_list(int c) const {
    std::vector<int> out;
    if (c < 0 || c >= cmdash::kMaxClasses) return out;
    for (int k = seg_.class_head(c); k >= 0; k = seg_.region(k).next) out.push_back(k);
    return out;
  }

  const cmdash::Segmenter& seg() const { return seg_; }
  const cmdash::ColorTable& table() const { return table_; }
  std::size_t correction_bytes() const {
    return corr_.radius.size() + corr_.lut[0].size() + corr_.lut[1].size() + corr_.lut[2].size();
  }

 private:
  static cmdash::SegmenterParams make_params(int width, int height, int max_runs, int max_regions,
                                             const std::vector<int>& min_area, const std::vector<float>& merge_density,
                                             bool regions_for_class0, int merge_max_regions,
                                             const std::string& run_scan, cmdash::NoiseFilter noise) {
    if (width < 1 || height < 1 || width > 65535 || height > 65535)
      throw std::invalid_argument("image size must be 1..65535 in each direction");
    if (max_runs < 0 || max_regions < 0) throw std::invalid_argument("capacities must be >= 0 (0: default)");
    if (min_area.size() > cmdash::kMaxClasses || merge_density.size() > cmdash::kMaxClasses)
      throw std::invalid_argument("at most 256 classes");
    cmdash::SegmenterParams p;
    p.width = width;
    p.height = height;
    p.max_runs = max_runs;
    p.max_regions = max_regions;
    for (std::size_t c = 0; c < min_area.size(); ++c) p.min_area[c] = min_area[c];
    for (std::size_t c = 0; c < merge_density.size(); ++c) p.merge_density[c] = merge_density[c];
    p.regions_for_class0 = regions_for_class0;
    p.merge_max_regions = merge_max_regions;
    if (run_scan == "vector")
      p.run_scan = cmdash::RunScan::Vector;
    else if (run_scan == "word")
      p.run_scan = cmdash::RunScan::Word;
    else if (run_scan == "scalar")
      p.run_scan = cmdash::RunScan::Scalar;
    else
      throw std::invalid_argument("run_scan must be 'vector', 'word' or 'scalar'");
    if (noise.max_run < 0 || noise.min_burst < 1 || noise.max_gap < 0)
      throw std::invalid_argument("noise filter: max_run and max_gap must be >= 0, min_burst >= 1");
    p.noise = noise;
    return p;
  }

  cmdash::Segmenter seg_;
  cmdash::ColorTable table_;
  cmdash::ColorCorrection corr_;
};

}  // namespace

void bind_segmentation(nb::module_& m) {
  nb::class_<PySegmenter>(m, "Segmenter",
                          "CMVision-style segmentation (firmware_core/include/cmdash/segmentation.h): colour table "
                          "(+ optional correction) -> class map -> runs -> regions. Buffers are sized once here.")
      .def(nb::init<int, int, int, int, const std::vector<int>&, const std::vector<float>&, bool, int,
                    const std::string&, bool, int, int, int>(),
           nb::arg("width") = 208, nb::arg("height") = 160, nb::arg("max_runs") = 0, nb::arg("max_regions") = 0,
           nb::arg("min_area") = std::vector<int>{}, nb::arg("merge_density") = std::vector<float>{},
           nb::arg("regions_for_class0") = false, nb::arg("merge_max_regions") = 64, nb::arg("run_scan") = "vector",
           nb::arg("noise_filter") = false, nb::arg("noise_max_run") = 4, nb::arg("noise_min_burst") = 4,
           nb::arg("noise_max_gap") = 4)
      .def("set_table", &PySegmenter::set_table, nb::arg("cells"),
           "Copy a (NY, NU, NV) uint8 [y][u][v] class table in (powers of two in 1..256).")
      .def("load_table", &PySegmenter::load_table, nb::arg("buffer"),
           "Load a colortable file buffer with the core's loader; returns (status code, status name).")
      .def("set_correction", &PySegmenter::set_correction, nb::arg("radius"), nb::arg("lut_y"), nb::arg("lut_u"),
           nb::arg("lut_v"),
           "Use these correction tables (radius H x W, each lut (nradius, 256)) fused into classification.")
      .def("load_correction", &PySegmenter::load_correction, nb::arg("radius"), nb::arg("y"), nb::arg("u"),
           nb::arg("v"),
           "Load the radius and Y, U, V correction tables from their file bytes (the core's loader); "
           "ValueError naming the refused table.")
      .def("clear_correction", &PySegmenter::clear_correction)
      .def_prop_ro("has_correction", &PySegmenter::has_correction)
      .def("process", &PySegmenter::process, nb::arg("frame"),
           "Segment one H x W x 3 Y, U, V frame; returns the number of regions.")
      .def("process_many", &PySegmenter::process_many, nb::arg("frames"),
           "Segment each frame of an (N, H, W, 3) array; returns the total number of regions.")
      .def("profile", &PySegmenter::profile, nb::arg("frames"), nb::arg("passes") = 50,
           "CPU us a frame on (N, H, W, 3) frames: classify, runs, connect, regions, lists, merge (each step "
           "alone), then the fused process() whole; medians over `passes` calls a frame, mean over the frames.")
      .def("process_class_map", &PySegmenter::process_class_map, nb::arg("class_map"),
           "Runs and regions from an existing H x W class map.")
      .def("class_map", &PySegmenter::class_map, "The last frame's class map (a copy), H x W uint8.")
      .def("runs", &PySegmenter::runs, "(num_runs, 5) int32: x0, x1 (inclusive), y, class, region (-1: none).")
      .def("regions", &PySegmenter::regions, "Every region as columns (dict of arrays).")
      .def("class_list", &PySegmenter::class_list, nb::arg("cls"),
           "Region indices of class `cls` with area >= its minimum, largest first.")
      .def_prop_ro("num_runs", [](const PySegmenter& s) { return s.seg().num_runs(); })
      .def_prop_ro("num_regions", [](const PySegmenter& s) { return s.seg().num_regions(); })
      .def_prop_ro("overflow", [](const PySegmenter& s) { return s.seg().overflow(); })
      .def_prop_ro("runs_dropped", [](const PySegmenter& s) { return s.seg().runs_dropped(); })
      .def_prop_ro("regions_dropped", [](const PySegmenter& s) { return s.seg().regions_dropped(); })
      .def_prop_ro("max_runs", [](const PySegmenter& s) { return s.seg().params().max_runs; })
      .def_prop_ro("noise_filter", [](const PySegmenter& s) { return s.seg().params().noise.enabled; })
      .def_prop_ro("max_regions", [](const PySegmenter& s) { return s.seg().params().max_regions; })
      .def_prop_ro("segmenter_bytes", [](const PySegmenter& s) { return s.seg().memory_bytes(); })
      .def_prop_ro("table_bytes", [](const PySegmenter& s) { return s.table().memory_bytes(); })
      .def_prop_ro("correction_bytes", &PySegmenter::correction_bytes)
      .def_prop_ro("table_shape", [](const PySegmenter& s) {
        return nb::make_tuple(s.table().ny, s.table().nu, s.table().nv);
      });
}

}  // namespace cmdash_bind
