// CRC-32 for the serialization containers.
#include "snake_rl/common/serialization.h"

#include <array>

namespace snake_rl
{
namespace
{
std::array<uint32_t, 256> makeCrcTable()
{
  std::array<uint32_t, 256> table{};
  for (uint32_t i = 0; i < 256; ++i)
  {
    uint32_t c = i;
    for (int k = 0; k < 8; ++k)
      c = (c & 1U) ? 0xEDB88320U ^ (c >> 1U) : c >> 1U;
    table[i] = c;
  }
  return table;
}
}  // namespace

uint32_t crc32(const void* data, size_t size, uint32_t crc)
{
  static const std::array<uint32_t, 256> kTable = makeCrcTable();
  const auto* p = static_cast<const unsigned char*>(data);
  crc = ~crc;
  for (size_t i = 0; i < size; ++i)
    crc = kTable[(crc ^ p[i]) & 0xFFU] ^ (crc >> 8U);
  return ~crc;
}

}  // namespace snake_rl
