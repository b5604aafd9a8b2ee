#include <gtest/gtest.h>

#include <cstring>
#include <vector>

#include "cmdash/table.h"

using cmdash::TableKind;
using cmdash::TableStatus;

namespace {

void put_u16(std::vector<std::uint8_t>& b, std::size_t at, std::uint16_t v) {
  b[at] = static_cast<std::uint8_t>(v);
  b[at + 1] = static_cast<std::uint8_t>(v >> 8);
}
void put_u32(std::vector<std::uint8_t>& b, std::size_t at, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) b[at + i] = static_cast<std::uint8_t>(v >> (8 * i));
}

// A valid correction table (R x 256 x 1, u8), built as the Python writer builds it.
std::vector<std::uint8_t> make_table(std::uint32_t rows) {
  const std::uint32_t n = rows * 256;
  std::vector<std::uint8_t> b(cmdash::kTableHeaderSize + n);
  std::memcpy(b.data(), "CMDT", 4);
  put_u16(b, 4, cmdash::kTableVersion);
  put_u16(b, 6, static_cast<std::uint16_t>(TableKind::Correction));
  put_u32(b, 8, rows);
  put_u32(b, 12, 256);
  put_u32(b, 16, 1);
  put_u16(b, 20, 1);
  put_u16(b, 22, 0);
  put_u32(b, 24, n);
  for (std::uint32_t i = 0; i < n; ++i) b[cmdash::kTableHeaderSize + i] = static_cast<std::uint8_t>(i * 7 + 3);
  put_u32(b, 28, cmdash::table_crc32(b.data(), n));
  return b;
}

TableStatus expected_for_flipped_byte(std::size_t i) {
  if (i < 4) return TableStatus::BadMagic;
  if (i < 6) return TableStatus::BadVersion;
  if (i < 8) return TableStatus::BadKind;
  if (i < 20) return TableStatus::BadDimensions;
  if (i < 24) return TableStatus::BadDType;
  if (i < 28) return TableStatus::BadLength;
  return TableStatus::BadChecksum;
}

}  // namespace

TEST(Table, Crc32MatchesZlib) {
  const char* s = "123456789";
  EXPECT_EQ(cmdash::crc32(reinterpret_cast<const std::uint8_t*>(s), 9), 0xCBF43926u);
}

TEST(Table, AcceptsValidTable) {
  auto b = make_table(4);
  cmdash::TableHeader h;
  const std::uint8_t* payload = nullptr;
  ASSERT_EQ(cmdash::parse_table(b.data(), b.size(), TableKind::Correction, &h, &payload), TableStatus::Ok);
  EXPECT_EQ(h.dims[0], 4u);
  EXPECT_EQ(h.dims[1], 256u);
  EXPECT_EQ(payload, b.data() + cmdash::kTableHeaderSize);
}

TEST(Table, RefusesWrongKind) {
  auto b = make_table(2);
  EXPECT_EQ(cmdash::parse_table(b.data(), b.size(), TableKind::Radius, nullptr, nullptr), TableStatus::BadKind);
}

TEST(Table, RefusesEveryFlippedByteWithTheRightStatus) {
  const auto good = make_table(3);
  for (std::size_t i = 0; i < good.size(); ++i) {
    for (std::uint8_t mask : {std::uint8_t{0x01}, std::uint8_t{0x80}, std::uint8_t{0xFF}}) {
      auto b = good;
      b[i] ^= mask;
      const auto s = cmdash::parse_table(b.data(), b.size(), TableKind::Correction, nullptr, nullptr);
      ASSERT_EQ(s, expected_for_flipped_byte(i)) << "byte " << i << " mask " << int(mask);
    }
  }
}

TEST(Table, RefusesEveryTruncation) {
  const auto good = make_table(2);
  for (std::size_t len = 0; len < good.size(); ++len) {
    // A fresh allocation of exactly `len` bytes, so ASan catches any read past it.
    std::vector<std::uint8_t> b(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(len));
    const auto s = cmdash::parse_table(len ? b.data() : nullptr, len, TableKind::Correction, nullptr, nullptr);
    ASSERT_EQ(s, len < cmdash::kTableHeaderSize ? TableStatus::TooShort : TableStatus::BadLength) << len;
  }
  auto padded = good;
  padded.push_back(0);
  EXPECT_EQ(cmdash::parse_table(padded.data(), padded.size(), TableKind::Correction, nullptr, nullptr),
            TableStatus::BadLength);
}

// Every header rewrite that keeps the payload length and agrees with itself (dims permuted or
// refactored, another kind, another element type with dims scaled to the same byte count) is refused
// when read as the kind the new header claims; before version 2 those whose kind and dtype agree
// were accepted, since the CRC covered only the payload.
TEST(Table, RefusesEveryHeaderRewriteThatKeepsThePayloadLength) {
  const auto good = make_table(3);  // 3 x 256 x 1, u8: 768 bytes
  const std::uint32_t bytes = 3 * 256;
  int checked_by_crc = 0;
  for (std::uint16_t kind = 1; kind <= 5; ++kind) {
    for (std::uint16_t dtype = 1; dtype <= 4; ++dtype) {
      const std::uint32_t esize = static_cast<std::uint32_t>(cmdash::dtype_size(static_cast<cmdash::DType>(dtype)));
      const std::uint32_t n = bytes / esize;
      for (std::uint32_t d0 = 1; d0 <= n; ++d0) {
        if (n % d0 != 0) continue;
        for (std::uint32_t d1 = 1; d1 <= n / d0; ++d1) {
          if ((n / d0) % d1 != 0) continue;
          const std::uint32_t d2 = n / d0 / d1;
          if (kind == 2 && dtype == 1 && d0 == 3 && d1 == 256 && d2 == 1) continue;  // the original
          auto b = good;
          put_u16(b, 6, kind);
          put_u32(b, 8, d0);
          put_u32(b, 12, d1);
          put_u32(b, 16, d2);
          put_u16(b, 20, dtype);
          const auto s = cmdash::parse_table(b.data(), b.size(), static_cast<TableKind>(kind), nullptr, nullptr);
          ASSERT_NE(s, TableStatus::Ok) << kind << " " << dtype << " " << d0 << "x" << d1 << "x" << d2;
          if (s == TableStatus::BadChecksum) ++checked_by_crc;
        }
      }
    }
  }
  EXPECT_GT(checked_by_crc, 100);  // the rewrites that only the header's checksum catches
}

TEST(Table, RefusesVersionOne) {
  auto b = make_table(2);
  put_u16(b, 4, 1);
  // As a version 1 writer sealed it: the CRC of the payload alone.
  put_u32(b, 28, cmdash::crc32(b.data() + cmdash::kTableHeaderSize, 2 * 256));
  EXPECT_EQ(cmdash::parse_table(b.data(), b.size(), TableKind::Correction, nullptr, nullptr), TableStatus::BadVersion);
}

TEST(Table, Crc32UpdateChains) {
  const std::uint8_t s[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
  EXPECT_EQ(cmdash::crc32_update(cmdash::crc32(s, 4), s + 4, 5), 0xCBF43926u);
}
