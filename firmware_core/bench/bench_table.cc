#include <cstring>
#include <vector>

#include "bench.h"
#include "cmdash/table.h"

namespace {

std::vector<std::uint8_t> colortable_buffer() {
  const std::uint32_t n = 64 * 64 * 64;
  std::vector<std::uint8_t> b(cmdash::kTableHeaderSize + n, 1);
  std::memcpy(b.data(), "CMDT", 4);
  auto put32 = [&](std::size_t at, std::uint32_t v) {
    for (int i = 0; i < 4; ++i) b[at + i] = static_cast<std::uint8_t>(v >> (8 * i));
  };
  b[4] = cmdash::kTableVersion; b[5] = 0; b[6] = 3; b[7] = 0;
  put32(8, 64); put32(12, 64); put32(16, 64);
  b[20] = 1; b[21] = 0; b[22] = 0; b[23] = 0;
  put32(24, n);
  put32(28, cmdash::table_crc32(b.data(), n));
  return b;
}

const cmdash_bench::Register reg("table load+check 256 KiB colour table", 1, [] {
  static const auto buf = colortable_buffer();
  cmdash::TableHeader h;
  return static_cast<unsigned>(
      cmdash::parse_table(buf.data(), buf.size(), cmdash::TableKind::ColorTable, &h, nullptr));
});

}  // namespace
