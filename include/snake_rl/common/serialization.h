// Binary serialization of the core's state: networks, optimizers, normalizers, RNGs, buffers, checkpoints.
// Little-endian raw values (this package targets x86_64/aarch64 Linux), length-prefixed containers, named
// sections so a reader that meets the wrong data says where. Bit-exact round trips by construction.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <cstring>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include "snake_rl/common/error.h"

namespace snake_rl
{
/// CRC-32 (IEEE 802.3, the zlib polynomial) of a byte range; `crc` chains calls.
uint32_t crc32(const void* data, size_t size, uint32_t crc = 0);

/// Appends values to an in-memory byte string.
class BinaryWriter
{
public:
  template <typename T>
  void write(const T& value)
  {
    static_assert(std::is_trivially_copyable<T>::value, "write() takes trivially copyable values");
    const auto* p = reinterpret_cast<const char*>(&value);
    buffer_.append(p, sizeof(T));
  }

  void writeBytes(const void* data, size_t size) { buffer_.append(static_cast<const char*>(data), size); }

  void writeString(const std::string& s)
  {
    write<uint64_t>(s.size());
    buffer_.append(s);
  }

  /// A section tag: the reader checks it, so misaligned or foreign data fails with the section's name.
  void writeTag(const std::string& tag) { writeString(tag); }

  template <typename Derived>
  void writeMatrix(const Eigen::DenseBase<Derived>& m)
  {
    using Scalar = typename Derived::Scalar;
    write<uint8_t>(sizeof(Scalar));
    write<int64_t>(m.rows());
    write<int64_t>(m.cols());
    // Column-major element order regardless of the expression's storage.
    for (Eigen::Index c = 0; c < m.cols(); ++c)
      for (Eigen::Index r = 0; r < m.rows(); ++r)
        write<Scalar>(m.derived().coeff(r, c));
  }

  template <typename T>
  void writeVector(const std::vector<T>& v)
  {
    static_assert(std::is_trivially_copyable<T>::value, "writeVector() takes trivially copyable elements");
    write<uint64_t>(v.size());
    if (!v.empty())
      writeBytes(v.data(), v.size() * sizeof(T));
  }

  /// Any engine or distribution with operator<< (the standard library's text form is exact).
  template <typename Rng>
  void writeRng(const Rng& rng)
  {
    std::ostringstream os;
    os << rng;
    writeString(os.str());
  }

  const std::string& buffer() const { return buffer_; }
  std::string release() { return std::move(buffer_); }

private:
  std::string buffer_;
};

/// Reads what a BinaryWriter wrote, throwing SerializationError (naming `context` and the offset) on any
/// mismatch or truncation instead of reading past the end.
class BinaryReader
{
public:
  BinaryReader(const std::string& buffer, std::string context)
    : data_(buffer.data()), size_(buffer.size()), context_(std::move(context))
  {
  }
  BinaryReader(const char* data, size_t size, std::string context)
    : data_(data), size_(size), context_(std::move(context))
  {
  }
  // The reader only points at its bytes: a temporary would dangle.
  BinaryReader(std::string&&, std::string) = delete;

  template <typename T>
  T read()
  {
    static_assert(std::is_trivially_copyable<T>::value, "read() takes trivially copyable values");
    need(sizeof(T), "value");
    T value;
    std::memcpy(&value, data_ + pos_, sizeof(T));
    pos_ += sizeof(T);
    return value;
  }

  void readBytes(void* out, size_t size)
  {
    need(size, "bytes");
    if (size == 0)
      return;  // `out` may be null then (an empty vector's data()), which memcpy does not allow even for 0 bytes
    std::memcpy(out, data_ + pos_, size);
    pos_ += size;
  }

  std::string readString()
  {
    const auto n = read<uint64_t>();
    need(n, "string");
    std::string s(data_ + pos_, n);
    pos_ += n;
    return s;
  }

  void expectTag(const std::string& tag)
  {
    const size_t at = pos_;
    std::string got;
    try
    {
      got = readString();
    }
    catch (const SerializationError&)
    {
      fail("expected section '" + tag + "' at offset " + std::to_string(at) + ", data ends");
    }
    if (got != tag)
      fail("expected section '" + tag + "' at offset " + std::to_string(at) + ", found '" + got.substr(0, 64) + "'");
  }

  /// Reads the section tag `tag` if it comes next and returns true; otherwise reads nothing and returns false
  /// (for formats that changed: the old layout has another tag there).
  bool readTagIf(const std::string& tag)
  {
    if (remaining() < sizeof(uint64_t) + tag.size())
      return false;
    uint64_t n = 0;
    std::memcpy(&n, data_ + pos_, sizeof(n));
    if (n != tag.size() || std::memcmp(data_ + pos_ + sizeof(n), tag.data(), tag.size()) != 0)
      return false;
    pos_ += sizeof(n) + tag.size();
    return true;
  }

  /// Reads into `m`, which must already have the expected shape unless `resize` is true.
  template <typename Derived>
  void readMatrix(Eigen::PlainObjectBase<Derived>& m, bool resize = false)
  {
    using Scalar = typename Derived::Scalar;
    const auto scalar_size = read<uint8_t>();
    const auto rows = read<int64_t>();
    const auto cols = read<int64_t>();
    if (scalar_size != sizeof(Scalar))
      fail("matrix scalar size " + std::to_string(scalar_size) + ", expected " + std::to_string(sizeof(Scalar)));
    if (rows < 0 || cols < 0)
      fail("negative matrix size");
    if (resize)
    {
      // A vector (or any fixed dimension) resizes only along its free one.
      constexpr Eigen::Index kFixedRows = Derived::RowsAtCompileTime;
      constexpr Eigen::Index kFixedCols = Derived::ColsAtCompileTime;
      if ((kFixedRows != Eigen::Dynamic && rows != kFixedRows) || (kFixedCols != Eigen::Dynamic && cols != kFixedCols))
        fail("matrix is " + std::to_string(rows) + "x" + std::to_string(cols) + ", expected " +
             (kFixedRows == Eigen::Dynamic ? std::string("N") : std::to_string(kFixedRows)) + "x" +
             (kFixedCols == Eigen::Dynamic ? std::string("N") : std::to_string(kFixedCols)));
      // Checked without overflow: a corrupt size near 2^32 x 2^32 must not wrap around.
      if (cols != 0 && static_cast<uint64_t>(rows) > (size_ - pos_) / sizeof(Scalar) / static_cast<uint64_t>(cols))
        fail("matrix of " + std::to_string(rows) + "x" + std::to_string(cols) + " exceeds the data");
      m.resize(rows, cols);
    }
    else if (rows != m.rows() || cols != m.cols())
    {
      fail("matrix is " + std::to_string(rows) + "x" + std::to_string(cols) + ", expected " + std::to_string(m.rows()) +
           "x" + std::to_string(m.cols()));
    }
    for (Eigen::Index c = 0; c < cols; ++c)
      for (Eigen::Index r = 0; r < rows; ++r)
        m(r, c) = read<Scalar>();
  }

  template <typename T>
  std::vector<T> readVector()
  {
    const auto n = read<uint64_t>();
    if (n > (size_ - pos_) / (sizeof(T) ? sizeof(T) : 1))
      fail("vector of " + std::to_string(n) + " elements exceeds the data");
    std::vector<T> v(n);
    if (n)
      readBytes(v.data(), n * sizeof(T));
    return v;
  }

  template <typename Rng>
  void readRng(Rng& rng)
  {
    std::istringstream is(readString());
    Rng tmp;
    is >> tmp;
    if (!is)
      fail("corrupt random-engine state");
    rng = tmp;
  }

  size_t position() const { return pos_; }
  size_t remaining() const { return size_ - pos_; }
  bool atEnd() const { return pos_ == size_; }
  const std::string& context() const { return context_; }

  [[noreturn]] void fail(const std::string& what) const { throw SerializationError(context_ + ": " + what); }

private:
  void need(size_t n, const char* what) const
  {
    if (n > size_ - pos_)
      fail(std::string("truncated: ") + what + " of " + std::to_string(n) + " bytes at offset " + std::to_string(pos_) +
           ", " + std::to_string(size_ - pos_) + " left");
  }

  const char* data_;
  size_t size_;
  size_t pos_ = 0;
  std::string context_;
};

}  // namespace snake_rl
