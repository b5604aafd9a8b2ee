#include "cmdash/table.h"

#include <array>
#include <cstring>

namespace cmdash {
namespace {

std::uint16_t read_u16(const std::uint8_t* p) {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
std::uint32_t read_u32(const std::uint8_t* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}

std::array<std::uint32_t, 256> make_crc_table() {
  std::array<std::uint32_t, 256> t{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    t[i] = c;
  }
  return t;
}

bool dtype_valid(std::uint16_t d) { return d >= 1 && d <= 4; }

DType kind_dtype(TableKind k) {
  switch (k) {
    case TableKind::Odometry:
    case TableKind::Kick:
      return DType::F32;
    default:
      return DType::U8;
  }
}

}  // namespace

std::size_t dtype_size(DType d) {
  switch (d) {
    case DType::U8: return 1;
    case DType::U16: return 2;
    case DType::I16: return 2;
    case DType::F32: return 4;
  }
  return 0;
}

const char* table_status_name(TableStatus s) {
  switch (s) {
    case TableStatus::Ok: return "ok";
    case TableStatus::TooShort: return "too short for a table header";
    case TableStatus::BadMagic: return "bad magic (not a cmdash table)";
    case TableStatus::BadVersion:
      return "unsupported table version (version 1 tables predate the header checksum: rebuild them)";
    case TableStatus::BadKind: return "wrong table kind";
    case TableStatus::BadDType: return "bad element type";
    case TableStatus::BadLength: return "length does not match the header (truncated or padded)";
    case TableStatus::BadDimensions: return "dimensions do not match the payload or the table kind";
    case TableStatus::BadChecksum: return "checksum mismatch (corrupted header or payload)";
  }
  return "unknown status";
}

std::uint32_t crc32_update(std::uint32_t crc, const std::uint8_t* data, std::size_t length) {
  static const std::array<std::uint32_t, 256> table = make_crc_table();
  std::uint32_t c = crc ^ 0xFFFFFFFFu;
  for (std::size_t i = 0; i < length; ++i) c = table[(c ^ data[i]) & 0xFFu] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

std::uint32_t crc32(const std::uint8_t* data, std::size_t length) { return crc32_update(0, data, length); }

std::uint32_t table_crc32(const std::uint8_t* table, std::size_t payload_length) {
  return crc32_update(crc32(table, kTableCrcOffset), table + kTableHeaderSize, payload_length);
}

TableStatus parse_table(const std::uint8_t* buffer, std::size_t length, TableKind expected_kind,
                        TableHeader* header, const std::uint8_t** payload) {
  if (buffer == nullptr || length < kTableHeaderSize) return TableStatus::TooShort;
  if (std::memcmp(buffer, "CMDT", 4) != 0) return TableStatus::BadMagic;
  TableHeader h;
  h.version = read_u16(buffer + 4);
  if (h.version != kTableVersion) return TableStatus::BadVersion;
  const std::uint16_t kind = read_u16(buffer + 6);
  if (kind != static_cast<std::uint16_t>(expected_kind)) return TableStatus::BadKind;
  h.kind = expected_kind;
  const std::uint16_t dtype = read_u16(buffer + 20);
  const std::uint16_t reserved = read_u16(buffer + 22);
  if (!dtype_valid(dtype) || reserved != 0 || static_cast<DType>(dtype) != kind_dtype(h.kind))
    return TableStatus::BadDType;
  h.dtype = static_cast<DType>(dtype);
  h.payload_length = read_u32(buffer + 24);
  if (length - kTableHeaderSize != h.payload_length) return TableStatus::BadLength;
  std::uint64_t elements = 1;
  for (int i = 0; i < 3; ++i) {
    h.dims[i] = read_u32(buffer + 8 + 4 * i);
    if (h.dims[i] == 0) return TableStatus::BadDimensions;
    elements *= h.dims[i];
    if (elements > (1ull << 32)) return TableStatus::BadDimensions;
  }
  if (elements * dtype_size(h.dtype) != h.payload_length) return TableStatus::BadDimensions;
  h.crc32 = read_u32(buffer + 28);
  // The header is checked too: a header rewritten so that every field above still agrees (dims
  // permuted, another kind of the same element type) fails here.
  if (table_crc32(buffer, h.payload_length) != h.crc32) return TableStatus::BadChecksum;
  if (header) *header = h;
  if (payload) *payload = buffer + kTableHeaderSize;
  return TableStatus::Ok;
}

}  // namespace cmdash
