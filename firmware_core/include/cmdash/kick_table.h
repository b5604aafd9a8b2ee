// The kick table (TableKind::Kick, f32, dims (N, kKickColumns, 1)): per kick, where the ball comes to
// rest relative to where it lay at the kick's start (under the chin), in the robot frame at the kick's
// start, with its covariance (mm, mm^2). Row k is the k-th kick of the bundle's kick-name list
// (the manifest entry's "kicks"; docs/worldmodel.md). `cmdash fit kicks` writes it.
//
// Row layout: dx, dy, cov_xx, cov_xy, cov_yy, trials.
#pragma once
#include <cstddef>
#include <cstdint>

#include "cmdash/table.h"

namespace cmdash {

constexpr int kMaxKicks = 16;
constexpr int kKickColumns = 6;

struct Kick {
  double mean[2] = {0, 0};
  double cov[2][2] = {{0, 0}, {0, 0}};
  double trials = 0;
};

struct KickTable {
  Kick kicks[kMaxKicks];
  int n = 0;
};

enum class KickStatus {
  Ok = 0,
  BadTable,    // the container refused it (TableStatus says why)
  BadShape,    // not (N, 6) with 1 <= N <= kMaxKicks
  BadValue,    // a non-finite number, a covariance that is not positive semi-definite, trials < 1
};
const char* kick_status_name(KickStatus s);

// From a row-major (rows, cols) array of the layout above; bad_row names the refused row (or -1).
KickStatus kick_table_from_array(const double* values, std::size_t rows, std::size_t cols, KickTable* out,
                                 int* bad_row);
// From a table file's bytes; never reads past buffer + length; *out is untouched unless Ok.
KickStatus load_kick_table(const std::uint8_t* buffer, std::size_t length, KickTable* out, TableStatus* table_status,
                           int* bad_row);

}  // namespace cmdash
