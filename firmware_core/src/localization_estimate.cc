// Estimate: the weighted mean and covariance of the best cluster of samples. The samples' weight is
// binned on a coarse grid (cluster_radius in x and y, cluster_angle in heading); the heaviest cell
// seeds the cluster, which is then grown to the samples within cluster_radius and cluster_angle of its
// weighted mean (twice). A filter with two hypotheses (a symmetric field) reports the stronger one, not
// the meaningless point between them.
#include <algorithm>
#include <cmath>

#include "cmdash/localization.h"

namespace cmdash {

namespace {

constexpr double kPi = 3.14159265358979323846;

struct Grid {
  double x0, y0, cell, acell, inv_cell, inv_acell;
  int nx, ny, na;
  int size() const { return nx * ny * na; }
  int index(double x, double y, double th) const {
    const int ix = std::min(std::max(static_cast<int>((x - x0) * inv_cell), 0), nx - 1);
    const int iy = std::min(std::max(static_cast<int>((y - y0) * inv_cell), 0), ny - 1);
    const int ia = std::min(std::max(static_cast<int>((th + kPi) * inv_acell), 0), na - 1);
    return (ia * ny + iy) * nx + ix;
  }
};

Grid grid_for(const LocalizationParams& p, const FieldModel& f) {
  Grid g;
  g.cell = p.cluster_radius;
  g.acell = p.cluster_angle;
  g.inv_cell = 1.0 / g.cell;
  g.inv_acell = 1.0 / g.acell;
  g.x0 = -(f.half_length + f.carpet_margin);
  g.y0 = -(f.half_width + f.carpet_margin);
  g.nx = std::max(1, static_cast<int>(std::ceil(-2 * g.x0 / g.cell)));
  g.ny = std::max(1, static_cast<int>(std::ceil(-2 * g.y0 / g.cell)));
  g.na = std::max(1, static_cast<int>(std::ceil(2 * kPi / g.acell)));
  return g;
}

// Weighted mean of the samples near (cx, cy, ct); false when none is near.
bool cluster_mean(const LocalizationParams& p, const SampleSet& s, double* cx, double* cy, double* ct, int* members) {
  double sw = 0, sx = 0, sy = 0, sc = 0, ss = 0;
  int n = 0;
  const double r2 = p.cluster_radius * p.cluster_radius;
  for (int i = 0; i < s.n; ++i) {
    const double dx = s.x[i] - *cx, dy = s.y[i] - *cy;
    if (dx * dx + dy * dy > r2 || std::fabs(wrap_near(s.theta[i] - *ct)) > p.cluster_angle) continue;
    const double w = s.w[i];
    sw += w, sx += w * s.x[i], sy += w * s.y[i], sc += w * s.cos_t[i], ss += w * s.sin_t[i];
    ++n;
  }
  if (n == 0 || !(sw > 0)) return false;
  *cx = sx / sw, *cy = sy / sw, *ct = std::atan2(ss, sc);
  *members = n;
  return true;
}

}  // namespace

void estimate_pose(const LocalizationParams& p, const FieldModel& f, const SampleSet& s, std::vector<double>* cell,
                   LocalizationResult* out) {
  if (s.n == 0) return;
  const Grid g = grid_for(p, f);
  // `cell` holds the grid's weights, then each sample's cell index: the grid stays zero between calls
  // (only the cells touched are cleared again, not the whole 22 KB grid) and each index is computed once.
  const auto grid = static_cast<std::size_t>(g.size());
  if (cell->size() != grid + static_cast<std::size_t>(s.n)) cell->assign(grid + static_cast<std::size_t>(s.n), 0.0);  // first call only
  double* weight = cell->data();
  double* index = cell->data() + grid;
  int best = g.index(s.x[0], s.y[0], s.theta[0]);
  for (int i = 0; i < s.n; ++i) {
    const int k = g.index(s.x[i], s.y[i], s.theta[i]);
    index[i] = k;
    weight[k] += s.w[i];
    if (weight[k] > weight[best]) best = k;
  }
  // Seed: the weighted mean of the heaviest cell's samples.
  const double best_cell = best;
  double sw = 0, sx = 0, sy = 0, sc = 0, ss = 0;
  for (int i = 0; i < s.n; ++i) {
    if (index[i] != best_cell) continue;
    sw += s.w[i], sx += s.w[i] * s.x[i], sy += s.w[i] * s.y[i];
    sc += s.w[i] * s.cos_t[i], ss += s.w[i] * s.sin_t[i];  // kept with theta by every step
  }
  for (int i = 0; i < s.n; ++i) weight[static_cast<std::size_t>(index[i])] = 0.0;
  double cx = sw > 0 ? sx / sw : s.x[0], cy = sw > 0 ? sy / sw : s.y[0];
  double ct = sw > 0 ? std::atan2(ss, sc) : s.theta[0];
  int members = 0;
  for (int it = 0; it < 2; ++it)
    if (!cluster_mean(p, s, &cx, &cy, &ct, &members)) break;
  // Covariance of the cluster about its mean.
  const double r2 = p.cluster_radius * p.cluster_radius;
  double c[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
  sw = 0;
  for (int i = 0; i < s.n; ++i) {
    const double d[3] = {s.x[i] - cx, s.y[i] - cy, wrap_near(s.theta[i] - ct)};
    if (d[0] * d[0] + d[1] * d[1] > r2 || std::fabs(d[2]) > p.cluster_angle) continue;
    sw += s.w[i];
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) c[a][b] += s.w[i] * d[a] * d[b];
  }
  out->pose = Pose2{cx, cy, wrap_angle(ct)};
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) out->cov[a][b] = sw > 0 ? c[a][b] / sw : 0.0;
  out->cluster = members;
}

}  // namespace cmdash
