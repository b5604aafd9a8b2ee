#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "cmdash/correction.h"
#include "cmdash/table.h"

using cmdash::ColorCorrection;
using cmdash::TableKind;
using cmdash::TableStatus;

namespace {

// A table file as the Python writer writes it: header, then the payload (dims padded with 1s).
std::vector<std::uint8_t> table_file(TableKind kind, std::uint32_t d0, std::uint32_t d1,
                                     const std::vector<std::uint8_t>& payload) {
  std::vector<std::uint8_t> b(cmdash::kTableHeaderSize + payload.size());
  auto put16 = [&](std::size_t at, std::uint16_t v) {
    b[at] = static_cast<std::uint8_t>(v);
    b[at + 1] = static_cast<std::uint8_t>(v >> 8);
  };
  auto put32 = [&](std::size_t at, std::uint32_t v) {
    for (int i = 0; i < 4; ++i) b[at + i] = static_cast<std::uint8_t>(v >> (8 * i));
  };
  std::memcpy(b.data(), "CMDT", 4);
  put16(4, cmdash::kTableVersion);
  put16(6, static_cast<std::uint16_t>(kind));
  put32(8, d0);
  put32(12, d1);
  put32(16, 1);
  put16(20, 1);
  put16(22, 0);
  put32(24, static_cast<std::uint32_t>(payload.size()));
  std::copy(payload.begin(), payload.end(), b.begin() + cmdash::kTableHeaderSize);
  put32(28, cmdash::table_crc32(b.data(), payload.size()));
  return b;
}

// The 4 x 3 image of the hand-computed case: centre (1.5, 1), so the radii floor(r + 0.5) are
// hypot(1.5, 0) = 1.5 -> 2, hypot(0.5, 0) -> 1, hypot(1.5, 1) = 1.80 -> 2, hypot(0.5, 1) = 1.12 -> 1.
const std::vector<std::uint8_t> kRadius4x3 = {2, 1, 1, 2, 2, 1, 1, 2, 2, 1, 1, 2};

// Y: Radial = 2.5, Intensity = 1       -> p - 2.5, rounded half up: p - 2 (clamped at 0)
// U: Radial = -r^2, Intensity = 1      -> p + r^2 (clamped at 255)
// V: Radial = r, Intensity = p / 128   -> p - r p / 128
const double kHand[18] = {2.5, 0, 0, 1, 0, 0, 0, 0, -1, 1, 0, 0, 0, 1, 0, 0, 1.0 / 128, 0};

int hand_value(int c, int r, int p) {
  double v = 0;
  if (c == 0) v = p - 2;
  if (c == 1) v = p + r * r;
  if (c == 2) v = std::floor(p - r * p / 128.0 + 0.5);
  return v < 0 ? 0 : v > 255 ? 255 : static_cast<int>(v);
}

struct Files {
  std::vector<std::uint8_t> radius, lut[3];
  const std::uint8_t* bufs[3];
  std::size_t lens[3];
  void refresh() {
    for (int c = 0; c < 3; ++c) {
      bufs[c] = lut[c].data();
      lens[c] = lut[c].size();
    }
  }
};

Files hand_files(std::uint32_t rows = 3) {
  Files f;
  f.radius = table_file(TableKind::Radius, 3, 4, kRadius4x3);
  for (int c = 0; c < 3; ++c) {
    std::vector<std::uint8_t> t(rows * 256);
    for (std::uint32_t r = 0; r < rows; ++r)
      for (int p = 0; p < 256; ++p) t[r * 256 + p] = static_cast<std::uint8_t>(hand_value(c, static_cast<int>(r), p));
    f.lut[c] = table_file(TableKind::Correction, rows, 256, t);
  }
  f.refresh();
  return f;
}

}  // namespace

TEST(Correction, BuildsTheHandComputedTables) {
  ColorCorrection corr;
  ASSERT_TRUE(corr.build_from_coefficients(kHand, 4, 3));
  EXPECT_EQ(corr.width, 4);
  EXPECT_EQ(corr.height, 3);
  ASSERT_EQ(corr.nradius, 3);
  EXPECT_EQ(corr.radius, kRadius4x3);
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r)
      for (int p = 0; p < 256; ++p)
        ASSERT_EQ(corr.lut[c][static_cast<std::size_t>(r) * 256 + p], hand_value(c, r, p))
            << "channel " << c << " r " << r << " p " << p;
  // Spot checks of the rounding and clamping rules, by hand.
  EXPECT_EQ(corr.lut[0][0 * 256 + 2], 0);     // 2 - 2.5 = -0.5 -> floor(0.0) = 0
  EXPECT_EQ(corr.lut[0][0 * 256 + 10], 8);    // 7.5 rounds half up to 8
  EXPECT_EQ(corr.lut[1][2 * 256 + 253], 255); // 257 clamps
  EXPECT_EQ(corr.lut[2][2 * 256 + 200], 197); // 200 - 400/128 = 196.875 -> 197
}

TEST(Correction, LoadsTablesAndAppliesThem) {
  Files f = hand_files();
  ColorCorrection corr;
  int which = 99;
  ASSERT_EQ(corr.load(f.radius.data(), f.radius.size(), f.bufs, f.lens, &which), TableStatus::Ok);
  EXPECT_EQ(which, -1);
  ASSERT_TRUE(corr.loaded());

  ColorCorrection built;
  ASSERT_TRUE(built.build_from_coefficients(kHand, 4, 3));
  EXPECT_EQ(corr.radius, built.radius);
  for (int c = 0; c < 3; ++c) EXPECT_EQ(corr.lut[c], built.lut[c]);

  std::vector<std::uint8_t> in(4 * 3 * 3), out(in.size(), 0);
  for (std::size_t i = 0; i < in.size(); ++i) in[i] = static_cast<std::uint8_t>(37 * i + 1);
  ASSERT_TRUE(corr.apply(cmdash::make_view(in.data(), 4, 3, 3), cmdash::make_mutable_view(out.data(), 4, 3, 3)));
  for (int px = 0; px < 12; ++px)
    for (int c = 0; c < 3; ++c)
      EXPECT_EQ(out[px * 3 + c], hand_value(c, kRadius4x3[px], in[px * 3 + c])) << "pixel " << px << " channel " << c;

  // In place gives the same frame.
  std::vector<std::uint8_t> io = in;
  auto view = cmdash::make_mutable_view(io.data(), 4, 3, 3);
  ASSERT_TRUE(corr.apply(view.view(), view));
  EXPECT_EQ(io, out);
}

TEST(Correction, AppliesWithRowStride) {
  ColorCorrection corr;
  ASSERT_TRUE(corr.build_from_coefficients(kHand, 4, 3));
  const std::ptrdiff_t stride = 4 * 3 + 5;
  std::vector<std::uint8_t> in(static_cast<std::size_t>(stride) * 3, 77), out(in.size(), 0);
  cmdash::ImageView iv{in.data(), 4, 3, 3, stride};
  cmdash::MutableImageView ov{out.data(), 4, 3, 3, stride};
  ASSERT_TRUE(corr.apply(iv, ov));
  for (int v = 0; v < 3; ++v) {
    for (int u = 0; u < 4; ++u)
      for (int c = 0; c < 3; ++c) EXPECT_EQ(out[v * stride + u * 3 + c], hand_value(c, kRadius4x3[v * 4 + u], 77));
    for (int k = 12; k < stride; ++k) EXPECT_EQ(out[v * stride + k], 0) << "padding written";
  }
}

TEST(Correction, RefusesEachBadTableAndKeepsNothing) {
  const Files good = hand_files();
  struct Fault {
    int table;  // 0 radius, 1..3 Y, U, V
    std::size_t byte;
    TableStatus status;
  };
  const Fault faults[] = {{0, 0, TableStatus::BadMagic},       {0, 40, TableStatus::BadChecksum},
                          {1, 6, TableStatus::BadKind},        {2, 100, TableStatus::BadChecksum},
                          {3, 25, TableStatus::BadLength},     {3, 4, TableStatus::BadVersion}};
  for (const auto& fault : faults) {
    Files f = good;
    auto& buf = fault.table == 0 ? f.radius : f.lut[fault.table - 1];
    buf[fault.byte] ^= 0x5A;
    f.refresh();
    ColorCorrection corr;
    ASSERT_TRUE(corr.build_from_coefficients(kHand, 4, 3));  // a previous correction is dropped too
    int which = 99;
    EXPECT_EQ(corr.load(f.radius.data(), f.radius.size(), f.bufs, f.lens, &which), fault.status)
        << "table " << fault.table << " byte " << fault.byte;
    EXPECT_EQ(which, fault.table);
    EXPECT_FALSE(corr.loaded());
    EXPECT_TRUE(corr.radius.empty());
    for (const auto& l : corr.lut) EXPECT_TRUE(l.empty());
    std::vector<std::uint8_t> frame(36, 9), out(36, 0);
    EXPECT_FALSE(corr.apply(cmdash::make_view(frame.data(), 4, 3, 3), cmdash::make_mutable_view(out.data(), 4, 3, 3)));
    EXPECT_EQ(out, std::vector<std::uint8_t>(36, 0));
  }
}

TEST(Correction, RefusesTruncatedTables) {
  Files f = hand_files();
  f.lut[1].resize(f.lut[1].size() - 1);
  f.refresh();
  ColorCorrection corr;
  int which = 99;
  EXPECT_EQ(corr.load(f.radius.data(), f.radius.size(), f.bufs, f.lens, &which), TableStatus::BadLength);
  EXPECT_EQ(which, 2);
  f = hand_files();
  EXPECT_EQ(corr.load(f.radius.data(), 20, f.bufs, f.lens, &which), TableStatus::TooShort);
  EXPECT_EQ(which, 0);
  EXPECT_FALSE(corr.loaded());
}

TEST(Correction, RefusesTablesTooShortForTheRadii) {
  // The radius table reaches 2, so correction tables need at least 3 rows; the radius table is the
  // one named (it refers to rows the correction tables do not have).
  Files f = hand_files(2);
  ColorCorrection corr;
  int which = 99;
  EXPECT_EQ(corr.load(f.radius.data(), f.radius.size(), f.bufs, f.lens, &which), TableStatus::BadDimensions);
  EXPECT_EQ(which, 0);
  // Rows differing between channels.
  Files g = hand_files(3);
  Files h = hand_files(4);
  g.lut[2] = h.lut[2];
  g.refresh();
  EXPECT_EQ(corr.load(g.radius.data(), g.radius.size(), g.bufs, g.lens, &which), TableStatus::BadDimensions);
  EXPECT_EQ(which, 3);
  // A correction table whose rows are not 256 values wide.
  Files k = hand_files();
  k.lut[0] = table_file(TableKind::Correction, 6, 128, std::vector<std::uint8_t>(6 * 128, 1));
  k.refresh();
  EXPECT_EQ(corr.load(k.radius.data(), k.radius.size(), k.bufs, k.lens, &which), TableStatus::BadDimensions);
  EXPECT_EQ(which, 1);
  // More rows than needed is fine.
  Files m = hand_files(5);
  EXPECT_EQ(corr.load(m.radius.data(), m.radius.size(), m.bufs, m.lens, &which), TableStatus::Ok);
  EXPECT_EQ(corr.nradius, 5);
}

TEST(Correction, ApplyRefusesAFrameOfAnotherSize) {
  ColorCorrection corr;
  ASSERT_TRUE(corr.build_from_coefficients(kHand, 4, 3));
  std::vector<std::uint8_t> in(5 * 3 * 3, 1), out(in.size(), 0);
  EXPECT_FALSE(corr.apply(cmdash::make_view(in.data(), 5, 3, 3), cmdash::make_mutable_view(out.data(), 5, 3, 3)));
  EXPECT_FALSE(corr.apply(cmdash::make_view(in.data(), 4, 3, 1), cmdash::make_mutable_view(out.data(), 4, 3, 1)));
  EXPECT_EQ(out, std::vector<std::uint8_t>(in.size(), 0));
  ColorCorrection empty;
  EXPECT_FALSE(empty.apply(cmdash::make_view(in.data(), 4, 3, 3), cmdash::make_mutable_view(out.data(), 4, 3, 3)));
}

TEST(Correction, BuildRefusesBadInput) {
  ColorCorrection corr;
  double bad[18];
  std::copy(kHand, kHand + 18, bad);
  bad[7] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(corr.build_from_coefficients(bad, 4, 3));
  EXPECT_FALSE(corr.loaded());
  EXPECT_FALSE(corr.build_from_coefficients(kHand, 0, 3));
  EXPECT_FALSE(corr.build_from_coefficients(kHand, 500, 400));  // corner radius 319 > 255
  EXPECT_TRUE(corr.build_from_coefficients(kHand, 208, 160));
  EXPECT_EQ(corr.nradius, 132);  // floor(hypot(103.5, 79.5) + 0.5) + 1
  EXPECT_EQ(corr.radius.size(), 208u * 160u);
}
