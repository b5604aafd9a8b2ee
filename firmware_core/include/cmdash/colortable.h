// The colour table: a YUV-to-class lookup, CMVision/Tekkotsu style (docs/colortable.md).
//
// Cells are [y][u][v], NY x NU x NV, each a power of two in 1..256. The cell of a pixel (y, u, v)
// is [y >> (8 - log2 NY)][u >> (8 - log2 NU)][v >> (8 - log2 NV)], and its byte is the class index
// (0 = no class). A Tekkotsu .tm threshold map is the 16 x 64 x 64 case.
#pragma once
#include <cstddef>
#include <cstdint>
#include <vector>

#include "cmdash/table.h"

namespace cmdash {

struct ColorTable {
  int ny = 0, nu = 0, nv = 0;
  // Right shifts that take an 8-bit value to its cell coordinate, and the left shifts that place
  // the y and u cell coordinates in the flat index: index = (y' << ushift_y) | (u' << ushift_u) | v'.
  int shift_y = 0, shift_u = 0, shift_v = 0;
  int ushift_y = 0, ushift_u = 0;
  int nclasses = 0;  // 1 + the largest class index in the cells
  std::vector<std::uint8_t> cells;  // ny * nu * nv bytes, C order [y][u][v]

  bool loaded() const { return !cells.empty(); }

  // Loads a `colortable` table (table.h container) from its file buffer. Dimensions must be powers
  // of two in 1..256 (else BadDimensions). On any error nothing is kept (loaded() is false).
  TableStatus load(const std::uint8_t* buffer, std::size_t length);

  // Sets the cells from a raw [y][u][v] array (what a .tm payload or a trained array holds).
  // Returns BadDimensions (and keeps nothing) when a dimension is not a power of two in 1..256.
  TableStatus set(const std::uint8_t* cells_in, int dim_y, int dim_u, int dim_v);

  std::size_t index(std::uint8_t y, std::uint8_t u, std::uint8_t v) const {
    return (static_cast<std::size_t>(y >> shift_y) << ushift_y) | (static_cast<std::size_t>(u >> shift_u) << ushift_u) |
           static_cast<std::size_t>(v >> shift_v);
  }
  std::uint8_t classify(std::uint8_t y, std::uint8_t u, std::uint8_t v) const { return cells[index(y, u, v)]; }

  std::size_t memory_bytes() const { return cells.size(); }
};

}  // namespace cmdash
