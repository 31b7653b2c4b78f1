// CRC-32C: published check values, agreement of the slicing-by-8 path with a
// bit-at-a-time reference at every length and alignment, streaming, masking.
#include "storage/crc32c.h"

#include <cstdint>
#include <string>

#include <gtest/gtest.h>

namespace nrmc::crc32c {
namespace {

uint32_t BitwiseReference(const std::string& s) {
  uint32_t c = 0xFFFFFFFFu;
  for (unsigned char b : s) {
    c ^= b;
    for (int i = 0; i < 8; ++i) c = (c & 1) ? (c >> 1) ^ 0x82F63B78u : c >> 1;
  }
  return ~c;
}

TEST(Crc32cTest, KnownVectors) {
  EXPECT_EQ(Value("123456789"), 0xE3069283u);
  EXPECT_EQ(Value(""), 0u);
  // RFC 3720 (iSCSI) B.4 test patterns.
  EXPECT_EQ(Value(std::string(32, '\0')), 0x8A9136AAu);
  EXPECT_EQ(Value(std::string(32, '\xFF')), 0x62A8AB43u);
  std::string ascending(32, '\0'), descending(32, '\0');
  for (int i = 0; i < 32; ++i) {
    ascending[i] = static_cast<char>(i);
    descending[i] = static_cast<char>(31 - i);
  }
  EXPECT_EQ(Value(ascending), 0x46DD794Eu);
  EXPECT_EQ(Value(descending), 0x113FDB5Cu);
}

TEST(Crc32cTest, MatchesBitwiseReferenceAtEveryLengthAndAlignment) {
  std::string data(300, '\0');
  uint32_t x = 12345;
  for (char& c : data) c = static_cast<char>((x = x * 1103515245u + 12345u) >> 24);
  for (size_t start = 0; start < 9; ++start)
    for (size_t n = 0; start + n <= data.size(); ++n) {
      const std::string piece = data.substr(start, n);
      ASSERT_EQ(Value(piece), BitwiseReference(piece)) << "start " << start << " length " << n;
    }
}

TEST(Crc32cTest, ExtendEqualsWholeValue) {
  const std::string s = "the quick brown fox jumps over the lazy dog, twice over";
  for (size_t cut = 0; cut <= s.size(); ++cut)
    EXPECT_EQ(Extend(Value(s.substr(0, cut)), s.data() + cut, s.size() - cut), Value(s)) << cut;
}

TEST(Crc32cTest, MaskChangesTheValueAndUnmaskInvertsIt) {
  for (uint32_t crc : {0u, 1u, 0xE3069283u, 0xFFFFFFFFu, 0x80000000u}) {
    EXPECT_NE(Mask(crc), crc);
    EXPECT_NE(Mask(Mask(crc)), Mask(crc));
    EXPECT_EQ(Unmask(Mask(crc)), crc);
  }
}

}  // namespace
}  // namespace nrmc::crc32c
