// CRC-32C (Castagnoli, polynomial 0x1EDC6F41, reflected 0x82F63B78), the
// checksum of record files (record_io.h), and LevelDB's masking of a stored CRC.
//
// Table-driven (slicing-by-8, tables built at compile time), no dependency.
// Masking: the CRC of a string that itself contains CRCs is weak, so a stored
// CRC is rotated and offset (LevelDB util/crc32c.h). All functions are pure
// and thread-safe.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string_view>

namespace nrmc::crc32c {

// CRC-32C of data appended to a stream whose CRC so far is `crc` (0 to start).
uint32_t Extend(uint32_t crc, const void* data, size_t n);

// CRC-32C of `data`; Value("123456789") == 0xE3069283.
inline uint32_t Value(std::string_view data) { return Extend(0, data.data(), data.size()); }

// The form stored in files: rotated right by 15 bits plus a constant.
inline uint32_t Mask(uint32_t crc) { return ((crc >> 15) | (crc << 17)) + 0xa282ead8u; }

// Inverse of Mask.
inline uint32_t Unmask(uint32_t masked) {
  const uint32_t rot = masked - 0xa282ead8u;
  return (rot >> 17) | (rot << 15);
}

}  // namespace nrmc::crc32c
