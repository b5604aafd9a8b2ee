// The robot detector (docs/robots.md, "The robot detector, step by step"): the grid frame and
// detect(), which composes the steps, each in its own file:
//   robots_grid.cc      1-2  sampling the class map on the horizon-aligned grid, line removal
//   robots_boundary.cc  3    the field boundary per column (convex edge, dips), rasterised
//   robots_stretches.cc 4    obstacle stretches per column, grouped with the previous column
//   robots_groups.cc    5    merging groups that are one robot
//   robots_box.cc       6-7  the box, its top past the boundary, plausibility
//   robots_team.cc      8-9  team and ground point
//   robots_ball.cc           the ball
// and here the last one: boxes inside larger ones dropped, nearest first.
#include "robots_internal.h"

namespace cmdash {

using robots_detail::field_like;
using robots_detail::green_or_orange;
using robots_detail::R;

namespace {

void set_role(std::array<std::uint8_t, 256>& lut, int cls, PixelRole r) {
  if (cls >= 0 && cls < 256) lut[static_cast<std::size_t>(cls)] = R(r);
}

}  // namespace

RobotDetector::RobotDetector(int width, int height, const RobotParams& params, const RobotClasses& classes)
    : params_(params), classes_(classes), width_(std::max(width, 1)), height_(std::max(height, 1)) {
  if (params_.grid_step < 1) params_.grid_step = 1;
  if (params_.field_run < 1) params_.field_run = 1;
  if (params_.boundary_run < 1) params_.boundary_run = 1;
  if (params_.max_robots < 0) params_.max_robots = 0;
  role_.fill(R(PixelRole::Unknown));
  set_role(role_, classes.black, PixelRole::Dark);
  set_role(role_, classes.blue, PixelRole::Blue);
  set_role(role_, classes.red, PixelRole::Red);
  set_role(role_, classes.white, PixelRole::White);
  set_role(role_, classes.yellow, PixelRole::Landmark);
  set_role(role_, classes.skyblue, PixelRole::Landmark);
  set_role(role_, classes.pink, PixelRole::Landmark);
  set_role(role_, classes.orange, PixelRole::Ball);
  set_role(role_, classes.green, PixelRole::Field);
  const double diag = std::hypot(static_cast<double>(width_), static_cast<double>(height_));
  max_cols_ = max_rows_ = static_cast<int>(std::ceil(diag / params_.grid_step)) + 2;
  const auto nc = static_cast<std::size_t>(max_cols_);
  grid_.assign(nc * static_cast<std::size_t>(max_rows_), R(PixelRole::Out));
  top_.assign(nc, 0.0f);
  green_start_.assign(nc, 0);
  occluded_.assign(nc, 0);
  hull_.assign(nc, 0);
  stretches_.assign(nc * kMaxStretches, Stretch{});
  nstretch_.assign(nc, 0);
  groups_.assign(nc * kMaxStretches, Group{});
  below_row_.assign(static_cast<std::size_t>(width_), 0);
  row_tmp_.assign(static_cast<std::size_t>(width_), 0.0f);
  robots_.assign(static_cast<std::size_t>(params_.max_robots), RobotPercept{});
  candidates_.assign(nc * kMaxStretches, RobotPercept{});
  keep_.assign(nc * kMaxStretches, 0);
}

std::size_t RobotDetector::memory_bytes() const {
  return grid_.size() + top_.size() * sizeof(float) + green_start_.size() * sizeof(int) +
         occluded_.size() + hull_.size() * sizeof(int) + stretches_.size() * sizeof(Stretch) + nstretch_.size() + groups_.size() * sizeof(Group) +
         (below_row_.size() + row_tmp_.size()) * sizeof(int) + (robots_.size() + candidates_.size()) * sizeof(RobotPercept) + keep_.size();
}

void RobotDetector::grid_point(double i, double j, double* u, double* v) const {
  const double s = s0_ + i * params_.grid_step, t = t0_ + j * params_.grid_step;
  *u = cu_ + s * du_ + t * nu_;
  *v = cv_ + s * dv_ + t * nv_;
}

bool RobotDetector::ground_range(double i, double j, const Camera& camera, double* range, double* dist) const {
  double u, v, x, y;
  grid_point(i, j, &u, &v);
  if (!camera.ground_point(u, v, &x, &y)) return false;
  const double dx = x - camera.T[0][3], dy = y - camera.T[1][3];
  *dist = std::sqrt(dx * dx + dy * dy);
  *range = std::sqrt(dx * dx + dy * dy + camera.T[2][3] * camera.T[2][3]);
  return true;
}

RobotStatus RobotDetector::detect(const ImageView& map, const Camera& camera) {
  num_robots_ = 0;
  num_candidates_ = 0;
  dropped_ = 0;
  ngroups_ = 0;
  ncols_ = nrows_ = 0;
  if (map.data == nullptr || map.channels != 1 || map.width != width_ || map.height != height_)
    return RobotStatus::BadMap;

  // The grid frame: d along the horizon, n perpendicular to it towards the ground.
  double hu, hv, hdu, hdv;
  cu_ = (width_ - 1) / 2.0;
  cv_ = (height_ - 1) / 2.0;
  if (camera.horizon(&hu, &hv, &hdu, &hdv)) {
    du_ = hdu;
    dv_ = hdv;
  } else {
    if (camera.below_horizon(cu_, cv_) <= 0) return RobotStatus::NoGround;
    du_ = 1;
    dv_ = 0;
  }
  nu_ = -dv_;
  nv_ = du_;
  const double cu[4] = {-0.5, width_ - 0.5, -0.5, width_ - 0.5};
  const double cvs[4] = {-0.5, -0.5, height_ - 0.5, height_ - 0.5};
  double smin = 1e30, smax = -1e30, tmin = 1e30, tmax = -1e30;
  bool any_ground = false;
  for (int k = 0; k < 4; ++k) {
    const double pu = cu[k] - cu_, pv = cvs[k] - cv_;
    const double s = pu * du_ + pv * dv_, t = pu * nu_ + pv * nv_;
    smin = std::min(smin, s);
    smax = std::max(smax, s);
    tmin = std::min(tmin, t);
    tmax = std::max(tmax, t);
    if (camera.below_horizon(cu[k], cvs[k]) > 0) any_ground = true;
  }
  if (!any_ground) return RobotStatus::NoGround;
  const int step = params_.grid_step;
  ncols_ = std::min(max_cols_, std::max(1, static_cast<int>((smax - smin) / step)));
  nrows_ = std::min(max_rows_, std::max(1, static_cast<int>((tmax - tmin) / step)));
  s0_ = 0.5 * (smin + smax) - 0.5 * (ncols_ - 1) * step;
  t0_ = 0.5 * (tmin + tmax) - 0.5 * (nrows_ - 1) * step;

  map_ = &map;
  sample_grid(map);
  remove_lines(camera);
  find_boundary(camera);
  boundary_rows();
  scan_columns();
  merge_groups(camera);
  for (int g = 0; g < ngroups_; ++g)
    if (groups_[static_cast<std::size_t>(g)].parent == g) form_box(g, map, camera);
  select_robots();
  map_ = nullptr;
  return RobotStatus::Ok;
}

void RobotDetector::select_robots() {
  // A box lying mostly inside a larger one is a piece of that robot (a thigh, the belly) whose
  // group did not merge; the larger box already covers it.
  auto area = [](const RobotPercept& r) {
    return static_cast<long>(r.bbox[2] - r.bbox[0] + 1) * static_cast<long>(r.bbox[3] - r.bbox[1] + 1);
  };
  for (int a = 0; a < num_candidates_; ++a) keep_[static_cast<std::size_t>(a)] = 1;
  for (int a = 0; a < num_candidates_; ++a) {
    const RobotPercept& A = candidates_[static_cast<std::size_t>(a)];
    for (int b = 0; b < num_candidates_; ++b) {
      if (a == b || !keep_[static_cast<std::size_t>(b)]) continue;
      const RobotPercept& B = candidates_[static_cast<std::size_t>(b)];
      const long aa = area(A), ab = area(B);
      if (ab < aa || (ab == aa && b > a)) continue;  // only a larger box contains
      const long iw = std::min(A.bbox[2], B.bbox[2]) - std::max(A.bbox[0], B.bbox[0]) + 1;
      const long ih = std::min(A.bbox[3], B.bbox[3]) - std::max(A.bbox[1], B.bbox[1]) + 1;
      if (iw > 0 && ih > 0 && static_cast<double>(iw * ih) >= params_.max_contained * static_cast<double>(aa)) {
        keep_[static_cast<std::size_t>(a)] = 0;
        break;
      }
    }
  }
  int n = 0;
  for (int a = 0; a < num_candidates_; ++a)
    if (keep_[static_cast<std::size_t>(a)]) candidates_[static_cast<std::size_t>(n++)] = candidates_[static_cast<std::size_t>(a)];
  // Nearest first; beyond the output's capacity, the farthest are dropped and counted.
  std::sort(candidates_.begin(), candidates_.begin() + n,
            [](const RobotPercept& a, const RobotPercept& b) { return a.distance < b.distance; });
  num_robots_ = std::min(n, static_cast<int>(robots_.size()));
  dropped_ += n - num_robots_;
  std::copy(candidates_.begin(), candidates_.begin() + num_robots_, robots_.begin());
}

}  // namespace cmdash
