#include "cmdash/colortable.h"

#include <algorithm>

namespace cmdash {
namespace {

// log2 of a power of two in 1..256, else -1.
int exact_log2(long n) {
  if (n < 1 || n > 256 || (n & (n - 1)) != 0) return -1;
  int k = 0;
  while ((1L << k) < n) ++k;
  return k;
}

}  // namespace

TableStatus ColorTable::set(const std::uint8_t* cells_in, int dim_y, int dim_u, int dim_v) {
  const int ly = exact_log2(dim_y), lu = exact_log2(dim_u), lv = exact_log2(dim_v);
  if (cells_in == nullptr || ly < 0 || lu < 0 || lv < 0) {
    *this = ColorTable{};
    return TableStatus::BadDimensions;
  }
  const std::size_t n = static_cast<std::size_t>(dim_y) * static_cast<std::size_t>(dim_u) * static_cast<std::size_t>(dim_v);
  cells.assign(cells_in, cells_in + n);
  ny = dim_y;
  nu = dim_u;
  nv = dim_v;
  shift_y = 8 - ly;
  shift_u = 8 - lu;
  shift_v = 8 - lv;
  ushift_u = lv;
  ushift_y = lu + lv;
  nclasses = 1 + *std::max_element(cells.begin(), cells.end());
  return TableStatus::Ok;
}

TableStatus ColorTable::load(const std::uint8_t* buffer, std::size_t length) {
  TableHeader h;
  const std::uint8_t* payload = nullptr;
  const TableStatus s = parse_table(buffer, length, TableKind::ColorTable, &h, &payload);
  if (s != TableStatus::Ok) {
    *this = ColorTable{};
    return s;
  }
  for (const std::uint32_t d : h.dims)
    if (d > 256) {
      *this = ColorTable{};
      return TableStatus::BadDimensions;
    }
  return set(payload, static_cast<int>(h.dims[0]), static_cast<int>(h.dims[1]), static_cast<int>(h.dims[2]));
}

}  // namespace cmdash
