#include <gtest/gtest.h>

#include <cstring>
#include <vector>

#include "cmdash/colortable.h"
#include "cmdash/table.h"

namespace {

void put_u32(std::vector<std::uint8_t>& b, std::size_t at, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) b[at + i] = static_cast<std::uint8_t>(v >> (8 * i));
}

// A colortable file buffer (the Python writer's layout).
std::vector<std::uint8_t> table_file(std::uint32_t ny, std::uint32_t nu, std::uint32_t nv, std::uint8_t seed = 3) {
  const std::uint32_t n = ny * nu * nv;
  std::vector<std::uint8_t> b(cmdash::kTableHeaderSize + n);
  std::memcpy(b.data(), "CMDT", 4);
  b[4] = cmdash::kTableVersion;
  b[6] = static_cast<std::uint8_t>(cmdash::TableKind::ColorTable);
  put_u32(b, 8, ny);
  put_u32(b, 12, nu);
  put_u32(b, 16, nv);
  b[20] = 1;
  put_u32(b, 24, n);
  for (std::uint32_t i = 0; i < n; ++i) b[cmdash::kTableHeaderSize + i] = static_cast<std::uint8_t>((i * 7 + seed) % 5);
  put_u32(b, 28, cmdash::table_crc32(b.data(), n));
  return b;
}

TEST(ColorTable, LoadsAndIndexesLikeTekkotsu) {
  const auto buf = table_file(16, 64, 64);
  cmdash::ColorTable t;
  ASSERT_EQ(t.load(buf.data(), buf.size()), cmdash::TableStatus::Ok);
  EXPECT_TRUE(t.loaded());
  EXPECT_EQ(t.nclasses, 5);
  EXPECT_EQ(t.memory_bytes(), 16u * 64 * 64);
  const std::uint8_t* cells = buf.data() + cmdash::kTableHeaderSize;
  for (int y = 0; y < 256; y += 5)
    for (int u = 0; u < 256; u += 3)
      for (int v = 0; v < 256; v += 7) {
        const std::size_t cell = (static_cast<std::size_t>(y >> 4) * 64 + static_cast<std::size_t>(u >> 2)) * 64 +
                                 static_cast<std::size_t>(v >> 2);
        ASSERT_EQ(t.classify(static_cast<std::uint8_t>(y), static_cast<std::uint8_t>(u), static_cast<std::uint8_t>(v)),
                  cells[cell]);
      }
}

TEST(ColorTable, AnyPowerOfTwoResolution) {
  for (std::uint32_t ny : {1u, 8u, 32u, 256u}) {
    const auto buf = table_file(ny, 32, 128);
    cmdash::ColorTable t;
    ASSERT_EQ(t.load(buf.data(), buf.size()), cmdash::TableStatus::Ok) << ny;
    const std::uint8_t* cells = buf.data() + cmdash::kTableHeaderSize;
    const int sy = ny == 1 ? 8 : ny == 8 ? 5 : ny == 32 ? 3 : 0;
    const std::size_t cell = (static_cast<std::size_t>(200 >> sy) * 32 + (77 >> 3)) * 128 + (201 >> 1);
    EXPECT_EQ(t.classify(200, 77, 201), cells[cell]);
  }
}

TEST(ColorTable, RefusesBadDimensionsAndKeepsNothing) {
  cmdash::ColorTable t;
  const auto good = table_file(16, 64, 64);
  ASSERT_EQ(t.load(good.data(), good.size()), cmdash::TableStatus::Ok);
  const auto bad = table_file(16, 48, 64);  // 48 is not a power of two
  EXPECT_EQ(t.load(bad.data(), bad.size()), cmdash::TableStatus::BadDimensions);
  EXPECT_FALSE(t.loaded());
  const auto big = table_file(512, 1, 1);
  EXPECT_EQ(t.load(big.data(), big.size()), cmdash::TableStatus::BadDimensions);
  std::vector<std::uint8_t> cells(24, 1);
  EXPECT_EQ(t.set(cells.data(), 2, 3, 4), cmdash::TableStatus::BadDimensions);
  EXPECT_FALSE(t.loaded());
}

TEST(ColorTable, RefusesCorruptBuffers) {
  cmdash::ColorTable t;
  auto buf = table_file(16, 64, 64);
  buf[cmdash::kTableHeaderSize + 100] ^= 1;
  EXPECT_EQ(t.load(buf.data(), buf.size()), cmdash::TableStatus::BadChecksum);
  auto shortbuf = table_file(16, 64, 64);
  EXPECT_EQ(t.load(shortbuf.data(), shortbuf.size() - 1), cmdash::TableStatus::BadLength);
  EXPECT_EQ(t.load(shortbuf.data(), 10), cmdash::TableStatus::TooShort);
  auto kind = table_file(16, 64, 64);
  kind[6] = static_cast<std::uint8_t>(cmdash::TableKind::Correction);
  EXPECT_EQ(t.load(kind.data(), kind.size()), cmdash::TableStatus::BadKind);
  EXPECT_FALSE(t.loaded());
}

}  // namespace
