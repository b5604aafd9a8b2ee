#include "cmdash/kick_table.h"

#include <cmath>
#include <cstring>

namespace cmdash {

const char* kick_status_name(KickStatus s) {
  switch (s) {
    case KickStatus::Ok: return "ok";
    case KickStatus::BadTable: return "bad table";
    case KickStatus::BadShape: return "bad shape (expected N x 6 kicks, N <= 16)";
    case KickStatus::BadValue: return "bad value (non-finite, covariance not positive semi-definite, or trials < 1)";
  }
  return "unknown";
}

KickStatus kick_table_from_array(const double* v, std::size_t rows, std::size_t cols, KickTable* out, int* bad_row) {
  if (bad_row) *bad_row = -1;
  if (cols != kKickColumns || rows < 1 || rows > kMaxKicks) return KickStatus::BadShape;
  KickTable t;
  for (std::size_t r = 0; r < rows; ++r) {
    const double* row = v + r * kKickColumns;
    bool ok = true;
    for (int c = 0; c < kKickColumns; ++c) ok = ok && std::isfinite(row[c]);
    ok = ok && row[2] >= 0 && row[4] >= 0 && row[2] * row[4] - row[3] * row[3] >= -1e-9 * (row[2] * row[4] + 1.0) &&
         row[5] >= 1;
    if (!ok) {
      if (bad_row) *bad_row = static_cast<int>(r);
      return KickStatus::BadValue;
    }
    Kick& k = t.kicks[r];
    k.mean[0] = row[0];
    k.mean[1] = row[1];
    k.cov[0][0] = row[2];
    k.cov[0][1] = k.cov[1][0] = row[3];
    k.cov[1][1] = row[4];
    k.trials = row[5];
  }
  t.n = static_cast<int>(rows);
  *out = t;
  return KickStatus::Ok;
}

KickStatus load_kick_table(const std::uint8_t* buffer, std::size_t length, KickTable* out, TableStatus* table_status,
                           int* bad_row) {
  if (bad_row) *bad_row = -1;
  TableHeader h;
  const std::uint8_t* payload = nullptr;
  const TableStatus ts = parse_table(buffer, length, TableKind::Kick, &h, &payload);
  if (table_status) *table_status = ts;
  if (ts != TableStatus::Ok) return KickStatus::BadTable;
  if (h.dtype != DType::F32 || h.dims[2] != 1) return KickStatus::BadShape;
  const std::size_t rows = h.dims[0], cols = h.dims[1];
  if (cols != kKickColumns || rows < 1 || rows > kMaxKicks) return KickStatus::BadShape;
  double v[kMaxKicks * kKickColumns];
  for (std::size_t i = 0; i < rows * cols; ++i) {
    // Little-endian f32, read bytewise: the payload need not be aligned.
    std::uint32_t bits = 0;
    for (int k = 0; k < 4; ++k) bits |= static_cast<std::uint32_t>(payload[4 * i + k]) << (8 * k);
    float f;
    std::memcpy(&f, &bits, 4);
    v[i] = static_cast<double>(f);
  }
  return kick_table_from_array(v, rows, cols, out, bad_row);
}

}  // namespace cmdash
