// One field list for a state's save and load. An owner names its checkpointed fields once, in a function
// template over the archive (`template <class Archive> void visit(State& s, Archive& a)`); StateWriter writes
// each field in that order, StateReader reads each into the same field. The reader fills a copy of the state,
// which the owner commits once all of it has been read, so a failed load changes nothing. Because one list
// serves both directions, a field cannot be written and then forgotten on the way back, or read in another order.
//
// Fields: trivially copyable values (bool travels as one byte), Eigen matrices (read into the shape the field
// has already: a copy of the live state has the right one), vectors (likewise the size the field has, unless
// resizable()), strings, random engines, string-to-double maps, and objects with save(BinaryWriter&) and
// load(BinaryReader&). `expect` writes a value the reader must find equal to its own (a size, a mode); `tag`
// a section name the reader checks.
// Formats that grew: `a.version()` is the version being read (the current one when writing), so a field
// added in version N is visited under `if (a.version() >= N)`.
#pragma once

#include <map>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "snake_rl/common/random.h"
#include "snake_rl/common/serialization.h"

namespace snake_rl
{
namespace archive_detail
{
template <typename T, typename = void>
struct HasSaveLoad : std::false_type
{
};
template <typename T>
struct HasSaveLoad<T, std::void_t<decltype(std::declval<const T&>().save(std::declval<BinaryWriter&>())),
                                  decltype(std::declval<T&>().load(std::declval<BinaryReader&>()))>> : std::true_type
{
};
template <typename T>
constexpr bool kIsMatrix = std::is_base_of_v<Eigen::PlainObjectBase<T>, T>;
}  // namespace archive_detail

/// A vector field whose size the data decides (a reader resizes it).
template <typename T>
struct Resizable
{
  std::vector<T>& v;
};
template <typename T>
Resizable<T> resizable(std::vector<T>& v)
{
  return {v};
}

class StateWriter
{
public:
  static constexpr bool kReading = false;
  /// `what`: the owner's name, for the reader's messages (unused here); `version`: the format written.
  StateWriter(BinaryWriter& out, const std::string& /*what*/, uint32_t version) : out_(out), version_(version) {}
  uint32_t version() const { return version_; }
  BinaryWriter& writer() { return out_; }

  template <typename T>
  void operator()(const T& field)
  {
    if constexpr (std::is_same_v<T, bool>)
      out_.write<uint8_t>(field ? 1 : 0);
    else if constexpr (archive_detail::kIsMatrix<T>)
      out_.writeMatrix(field);
    else if constexpr (archive_detail::HasSaveLoad<T>::value)
      field.save(out_);
    else
    {
      static_assert(std::is_trivially_copyable_v<T>,
                    "a field is a value, a matrix, a vector, a string, an engine, "
                    "a map or has save/load");
      out_.write<T>(field);
    }
  }
  template <typename T>
  void operator()(const std::vector<T>& field)
  {
    out_.writeVector(field);
  }
  template <typename T>
  void operator()(const Resizable<T>& field)
  {
    out_.writeVector(field.v);
  }
  void operator()(const std::string& field) { out_.writeString(field); }
  void operator()(const Rng& field) { out_.writeRng(field); }
  void operator()(const std::map<std::string, double>& field)
  {
    out_.write<uint64_t>(field.size());
    for (const auto& [name, value] : field)
    {
      out_.writeString(name);
      out_.write<double>(value);
    }
  }
  template <typename T>
  void expect(const char* /*what*/, const T& value)
  {
    (*this)(value);
  }
  /// A section tag (BinaryWriter::writeTag): the reader checks it.
  void tag(const std::string& name) { out_.writeTag(name); }

private:
  BinaryWriter& out_;
  uint32_t version_;
};

class StateReader
{
public:
  static constexpr bool kReading = true;
  /// `what`: the owner's name, which starts the messages ("ppo agent obs_dim is 8 in the data, 10 in this
  /// agent"); `version`: the format of the data, read by the owner from its header.
  StateReader(BinaryReader& in, std::string what, uint32_t version) : in_(in), what_(std::move(what)), version_(version)
  {
  }
  uint32_t version() const { return version_; }
  BinaryReader& reader() { return in_; }
  [[noreturn]] void fail(const std::string& message) const { in_.fail(what_ + " " + message); }

  template <typename T>
  void operator()(T& field)
  {
    if constexpr (std::is_same_v<T, bool>)
    {
      const auto byte = in_.read<uint8_t>();
      if (byte > 1)
        fail("has a flag of " + std::to_string(byte) + ", expected 0 or 1");
      field = byte != 0;
    }
    else if constexpr (archive_detail::kIsMatrix<T>)
      in_.readMatrix(field);
    else if constexpr (archive_detail::HasSaveLoad<T>::value)
      field.load(in_);
    else
    {
      static_assert(std::is_trivially_copyable_v<T>,
                    "a field is a value, a matrix, a vector, a string, an engine, "
                    "a map or has save/load");
      field = in_.read<T>();
    }
  }
  template <typename T>
  void operator()(std::vector<T>& field)
  {
    std::vector<T> v = in_.readVector<T>();
    if (v.size() != field.size())
      fail("has " + std::to_string(v.size()) + " elements where " + std::to_string(field.size()) + " belong");
    field = std::move(v);
  }
  template <typename T>
  void operator()(Resizable<T> field)
  {
    field.v = in_.readVector<T>();
  }
  void operator()(std::string& field) { field = in_.readString(); }
  void operator()(Rng& field) { in_.readRng(field); }
  void operator()(std::map<std::string, double>& field)
  {
    const auto n = in_.read<uint64_t>();
    if (n > in_.remaining())
      fail("map of " + std::to_string(n) + " entries exceeds the data");
    std::map<std::string, double> m;
    for (uint64_t k = 0; k < n; ++k)
    {
      std::string name = in_.readString();
      m[name] = in_.read<double>();
    }
    field = std::move(m);
  }
  template <typename T>
  void expect(const char* what, const T& mine)
  {
    T got{};
    (*this)(got);
    if (!(got == mine))
      fail(std::string(what) + " is " + text(got) + " in the data, " + text(mine) + " in this agent");
  }
  void tag(const std::string& name) { in_.expectTag(name); }

private:
  template <typename T>
  static std::string text(const T& v)
  {
    if constexpr (std::is_same_v<T, std::string>)
      return "'" + v.substr(0, 64) + "'";
    else if constexpr (std::is_same_v<T, bool>)
      return v ? "1" : "0";
    else
      return std::to_string(v);
  }

  BinaryReader& in_;
  std::string what_;
  uint32_t version_;
};

}  // namespace snake_rl
