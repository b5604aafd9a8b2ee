// The deployable table container shared by every table kind (docs/formats.md, "Tables").
//
// Header, 32 bytes, little-endian:
//   0  char[4] magic "CMDT"     4  u16 version (2)    6  u16 kind
//   8  u32 dim0   12 u32 dim1   16 u32 dim2
//   20 u16 dtype  22 u16 reserved (0)
//   24 u32 payload length in bytes
//   28 u32 CRC-32 (IEEE, as zlib) of the header's bytes 0-27 followed by the payload
// followed by exactly `payload length` bytes. Version 1 checked only the payload, so a header whose
// dims were permuted (same product) or whose kind was changed passed; version 1 is refused.
#pragma once
#include <cstddef>
#include <cstdint>

namespace cmdash {

constexpr std::size_t kTableHeaderSize = 32;
constexpr std::uint16_t kTableVersion = 2;
// The CRC field's offset: the checksum covers the header before it, then the payload.
constexpr std::size_t kTableCrcOffset = 28;

enum class TableKind : std::uint16_t {
  Radius = 1,          // dims (H, W, 1), u8: floor(r + 0.5) per pixel, row-major
  Correction = 2,      // dims (R, 256, 1), u8: corrected value per (radius, observed value)
  ColorTable = 3,      // dims (NY, NU, NV), u8: class index per cell, [y][u][v]
  Odometry = 4,        // dims (N, 1, 1), f32: the motion pipeline's parameters
  Kick = 5,            // dims (N, M, 1), f32: kick parameters
  // dims are always the C-order shape of the payload array, padded with 1s.
};

enum class DType : std::uint16_t { U8 = 1, U16 = 2, I16 = 3, F32 = 4 };

std::size_t dtype_size(DType d);

enum class TableStatus {
  Ok = 0,
  TooShort,        // buffer shorter than the header
  BadMagic,
  BadVersion,
  BadKind,         // not the kind the caller asked for
  BadDType,        // unknown dtype, wrong for the kind, or nonzero reserved field
  BadLength,       // buffer length != header + payload length
  BadDimensions,   // zero dims, dims * dtype size != payload length, or dims wrong for the kind
  BadChecksum,     // the CRC does not match the header and payload
};

const char* table_status_name(TableStatus s);

struct TableHeader {
  std::uint16_t version = 0;
  TableKind kind = TableKind::Radius;
  std::uint32_t dims[3] = {0, 0, 0};
  DType dtype = DType::U8;
  std::uint32_t payload_length = 0;
  std::uint32_t crc32 = 0;
};

std::uint32_t crc32(const std::uint8_t* data, std::size_t length);
// Continues a CRC-32: crc32_update(crc32(a), b) == crc32(a followed by b), as zlib.crc32(b, crc).
std::uint32_t crc32_update(std::uint32_t crc, const std::uint8_t* data, std::size_t length);
// The checksum a table's header holds: header bytes [0, kTableCrcOffset) then the payload that
// starts at table + kTableHeaderSize. What a writer puts at offset 28, and what parse_table checks.
std::uint32_t table_crc32(const std::uint8_t* table, std::size_t payload_length);

// Checks a whole table buffer: header, length, dimensions, checksum. On Ok, `header` is filled and
// `payload` points into `buffer`. Never reads past buffer + length. Kind-specific dimension rules
// (for example dim1 == 256 for a correction table) are the caller's, through `check_dims`.
TableStatus parse_table(const std::uint8_t* buffer, std::size_t length, TableKind expected_kind,
                        TableHeader* header, const std::uint8_t** payload);

}  // namespace cmdash
