// The landmark stage's frame loop and its shared geometry (landmarks.h). The beacon steps are in
// landmarks_beacons.cc, the goal steps in landmarks_goals.cc.
#include "cmdash/landmarks.h"

#include <cmath>

namespace cmdash {

const char* landmark_status_name(LandmarkStatus s) {
  switch (s) {
    case LandmarkStatus::Ok: return "Ok";
    case LandmarkStatus::BadMap: return "BadMap";
    case LandmarkStatus::NoHorizon: return "NoHorizon";
  }
  return "?";
}

namespace {
void pixel_ray(const Camera& c, double u, double v, double r[3]) {
  const double k[3] = {(u - c.cx) / c.fx, (v - c.cy) / c.fy, 1.0};
  for (int i = 0; i < 3; ++i) r[i] = c.T[i][0] * k[0] + c.T[i][1] * k[1] + c.T[i][2] * k[2];
}
}  // namespace

bool ray_bearing(const Camera& camera, double u, double v, double bearing[2], double* slope) {
  double r[3];
  pixel_ray(camera, u, v, r);
  const double hr = std::hypot(r[0], r[1]);
  if (hr < 1e-9) return false;
  bearing[0] = r[0] / hr;
  bearing[1] = r[1] / hr;
  *slope = r[2] / hr;
  return true;
}

bool vertical_range(const Camera& camera, const double* u, const double* v, const double* z, int n,
                    double* range, double bearing[2], double* rms_mm) {
  if (n < 1) return false;
  const double h = camera.T[2][3];
  // A vertical line at horizontal distance d shows height z along a ray of slope t = rz / |r_xy|
  // where z = h + d t; each cue's error in z is its pixel error times d, the same for all cues,
  // so plain least squares on z is the right weighting.
  double stt = 0, stz = 0;
  double t[8];
  const int m = n < 8 ? n : 8;
  for (int i = 0; i < m; ++i) {
    double r[3];
    pixel_ray(camera, u[i], v[i], r);
    const double hr = std::hypot(r[0], r[1]);
    if (hr < 1e-9) return false;
    if (i == 0) {
      bearing[0] = r[0] / hr;
      bearing[1] = r[1] / hr;
    }
    t[i] = r[2] / hr;
    stt += t[i] * t[i];
    stz += t[i] * (z[i] - h);
  }
  if (stt < 1e-10) return false;
  const double d = stz / stt;
  if (!(d > 0) || !std::isfinite(d)) return false;
  double ss = 0;
  for (int i = 0; i < m; ++i) {
    const double e = z[i] - h - d * t[i];
    ss += e * e;
  }
  *range = d;
  *rms_mm = std::sqrt(ss / m);
  return true;
}

void image_up(const Camera& camera, double u, double v, double* du, double* dv) {
  // The robot's z axis in camera coordinates (a, b, c); a point moved up by dz moves in the image
  // by (fx a - (u - cx) c, fy b - (v - cy) c) dz / Z.
  const double a = camera.T[2][0], b = camera.T[2][1], c = camera.T[2][2];
  double x = camera.fx * a - (u - camera.cx) * c, y = camera.fy * b - (v - camera.cy) * c;
  const double nrm = std::hypot(x, y);
  if (nrm < 1e-12) {
    x = 0;
    y = -1;
  } else {
    x /= nrm;
    y /= nrm;
  }
  *du = x;
  *dv = y;
}

LandmarkDetector::LandmarkDetector(int width, int height, const LandmarkParams& params, const LandmarkClasses& classes)
    : params_(params), classes_(classes), width_(width), height_(height) {
  const std::size_t w = static_cast<std::size_t>(width > 0 ? width : 1);
  bottom_.assign(w, -1);
  top_.assign(w, -1);
  contact_.assign(w, 0);
  top_ok_.assign(w, 0);
  axis_.assign(static_cast<std::size_t>(2 * (width + height) + 1), -1);
  axis_runs_.assign(axis_.size(), AxisRun());
  const int nb = params_.max_band_regions > 0 ? params_.max_band_regions : 1;
  used_.assign(static_cast<std::size_t>(2 * nb + 2), -1);
  beacons_.assign(static_cast<std::size_t>(params_.max_beacons > 0 ? params_.max_beacons : 1), BeaconPercept());
  goals_.assign(static_cast<std::size_t>(params_.max_goals > 0 ? params_.max_goals : 1), GoalPercept());
}

std::size_t LandmarkDetector::memory_bytes() const {
  return bottom_.capacity() * sizeof(int) * 2 + contact_.capacity() * 2 + axis_.capacity() * sizeof(std::int16_t) +
         axis_runs_.capacity() * sizeof(AxisRun) + used_.capacity() * sizeof(int) +
         beacons_.capacity() * sizeof(BeaconPercept) + goals_.capacity() * sizeof(GoalPercept) + sizeof(*this);
}

int LandmarkDetector::cls_at(double u, double v) const {
  const int iu = static_cast<int>(std::floor(u + 0.5)), iv = static_cast<int>(std::floor(v + 0.5));
  if (iu < 0 || iv < 0 || iu >= width_ || iv >= height_) return -1;
  return map_->row(iv)[iu];
}

bool LandmarkDetector::used(int region) const {
  for (int k = 0; k < num_used_; ++k)
    if (used_[static_cast<std::size_t>(k)] == region) return true;
  return false;
}

LandmarkStatus LandmarkDetector::detect(const Segmenter& seg, const Camera& camera) {
  num_beacons_ = num_goals_ = dropped_ = num_used_ = 0;
  const ImageView map = seg.class_map();
  if (map.data == nullptr || map.width != width_ || map.height != height_ || map.channels != 1)
    return LandmarkStatus::BadMap;
  double u0, v0, du, dv;
  if (!camera.horizon(&u0, &v0, &du, &dv)) return LandmarkStatus::NoHorizon;
  map_ = &map;
  find_beacons(seg, camera);
  find_goal(seg, camera, classes_.yellow, LandmarkColor::Yellow);
  find_goal(seg, camera, classes_.skyblue, LandmarkColor::Skyblue);
  map_ = nullptr;
  return LandmarkStatus::Ok;
}

}  // namespace cmdash
