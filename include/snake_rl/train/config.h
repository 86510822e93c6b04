// YAML binding of the hyperparameter structs. Each struct lists its fields once, in a `visit` member:
//
//   template <class V> void visit(V& v) { v("gamma", gamma, "discount factor"); ... }
//
// and these functions read, write and override them. Unknown keys and wrong types are ConfigErrors that
// name the key (`agent.gamma: expected a number, got 'abc'`); nothing falls back silently.
#pragma once

#include <yaml-cpp/yaml.h>

#include <cstdint>
#include <set>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include "snake_rl/common/error.h"

namespace snake_rl::train
{
/// A map key as text. YAML allows a map or a list as a key ("? [a, b]: 1"), which converts to no name: a
/// ConfigError naming `where` and the line, not yaml-cpp's bad conversion.
inline std::string keyName(const YAML::Node& key, const std::string& where)
{
  if (key.IsMap() || key.IsSequence())
    throw ConfigError((where.empty() ? std::string("config") : where) + ": a key must be a name, got a " +
                      (key.IsMap() ? "map" : "list") + " at line " + std::to_string(key.Mark().line + 1));
  return key.as<std::string>();
}

namespace detail
{
template <typename T>
const char* typeName()
{
  if constexpr (std::is_same_v<T, bool>)
    return "a boolean (true/false)";
  else if constexpr (std::is_integral_v<T> && std::is_unsigned_v<T>)
    return "a non-negative integer";
  else if constexpr (std::is_integral_v<T>)
    return "an integer";
  else if constexpr (std::is_floating_point_v<T>)
    return "a number";
  else if constexpr (std::is_same_v<T, std::string>)
    return "a string";
  else
    return "a list";
}

template <typename T>
T parseScalar(const YAML::Node& node, const std::string& key)
{
  if (!node.IsScalar())
    throw ConfigError(key + ": expected " + typeName<T>() + ", got a " + (node.IsMap() ? "map" : "list"));
  const std::string& text = node.Scalar();
  if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>)
  {
    // yaml-cpp accepts "1.0" for nothing integral, but does accept "-1" for unsigned: check both ways.
    if constexpr (std::is_unsigned_v<T>)
      if (!text.empty() && text[0] == '-')
        throw ConfigError(key + ": expected " + typeName<T>() + ", got '" + text + "'");
  }
  try
  {
    return node.as<T>();
  }
  catch (const YAML::Exception&)
  {
    throw ConfigError(key + ": expected " + typeName<T>() + ", got '" + text + "'");
  }
}

template <typename T>
void readValue(const YAML::Node& node, T& out, const std::string& key)
{
  if constexpr (std::is_same_v<T, std::vector<int>> || std::is_same_v<T, std::vector<double>>)
  {
    if (!node.IsSequence())
      throw ConfigError(key + ": expected a list, got " + (node.IsScalar() ? "'" + node.Scalar() + "'" : "a map"));
    T values;
    for (size_t i = 0; i < node.size(); ++i)
      values.push_back(parseScalar<typename T::value_type>(node[i], key + "[" + std::to_string(i) + "]"));
    out = std::move(values);
  }
  else
  {
    out = parseScalar<T>(node, key);
  }
}

class Reader
{
public:
  Reader(const YAML::Node& node, std::string where) : node_(node), where_(std::move(where)) {}

  template <typename T>
  void operator()(const char* key, T& field, const char* /*doc*/)
  {
    known_.insert(key);
    const YAML::Node value = node_[key];
    if (value)
      readValue(value, field, where_.empty() ? std::string(key) : where_ + "." + key);
  }

  void checkUnknown() const
  {
    for (const auto& kv : node_)
    {
      const std::string key = keyName(kv.first, where_);
      if (!known_.count(key))
      {
        std::string list;
        for (const auto& k : known_)
          list += (list.empty() ? "" : ", ") + k;
        throw ConfigError((where_.empty() ? key : where_ + "." + key) + ": unknown key (known: " + list + ")");
      }
    }
  }

private:
  const YAML::Node& node_;
  std::string where_;
  std::set<std::string> known_;
};

class Writer
{
public:
  explicit Writer(YAML::Emitter& out) : out_(out) {}

  template <typename T>
  void operator()(const char* key, const T& field, const char* doc)
  {
    out_ << YAML::Key << key << YAML::Value;
    if constexpr (std::is_same_v<T, std::vector<int>> || std::is_same_v<T, std::vector<double>>)
      out_ << YAML::Flow << field;
    else if constexpr (std::is_floating_point_v<T>)
      out_ << YAML::Precision(17) << field;
    else
      out_ << field;
    if (doc && *doc)
      out_ << YAML::Comment(doc);
  }

private:
  YAML::Emitter& out_;
};
}  // namespace detail

/// Reads the fields of `cfg` present in `node` (a map, or null for "all defaults"); throws ConfigError for
/// unknown keys and wrong types, naming `where.key`.
template <typename Cfg>
void readFields(const YAML::Node& node, Cfg& cfg, const std::string& where)
{
  if (!node || node.IsNull())
    return;
  if (!node.IsMap())
    throw ConfigError((where.empty() ? std::string("config") : where) + ": expected a map of keys");
  detail::Reader reader(node, where);
  cfg.visit(reader);
  reader.checkUnknown();
}

/// Emits the fields of `cfg` as a YAML map (inside an open emitter), each with its doc string as a comment.
template <typename Cfg>
void writeFields(YAML::Emitter& out, const Cfg& cfg)
{
  out << YAML::BeginMap;
  detail::Writer writer(out);
  const_cast<Cfg&>(cfg).visit(writer);  // visit() is not const so one member serves reading and writing
  out << YAML::EndMap;
}

/// Parses YAML text; a syntax error becomes a ConfigError naming `source` and the line.
inline YAML::Node parseYaml(const std::string& text, const std::string& source)
{
  try
  {
    return YAML::Load(text);
  }
  catch (const YAML::ParserException& e)
  {
    throw ConfigError(source + ": YAML syntax error at line " + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
}

/// Applies a `--set section.key=value` override to a parsed config. The value is parsed as YAML (so
/// `[64, 64]` is a list and `0.99` a number); whether the key exists is checked when the config is read.
inline void applyOverride(YAML::Node& root, const std::string& assignment)
{
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    throw ConfigError("--set '" + assignment + "': expected key=value");
  const std::string key = assignment.substr(0, eq);
  const YAML::Node value = parseYaml(assignment.substr(eq + 1), "--set " + key);
  std::vector<std::string> parts;
  std::stringstream ss(key);
  for (std::string part; std::getline(ss, part, '.');)
  {
    if (part.empty())
      throw ConfigError("--set '" + assignment + "': empty key segment");
    parts.push_back(part);
  }
  // yaml-cpp's operator[] on a non-const node returns a proxy that inserts on assignment; walking with
  // reset() keeps each step a real reference into `root`.
  YAML::Node node;
  node.reset(root);
  for (size_t i = 0; i + 1 < parts.size(); ++i)
  {
    if (node[parts[i]] && !node[parts[i]].IsMap())
      throw ConfigError("--set " + key + ": '" + parts[i] + "' is not a section");
    if (!node[parts[i]])
      node[parts[i]] = YAML::Node(YAML::NodeType::Map);
    YAML::Node next = node[parts[i]];
    node.reset(next);
  }
  node[parts.back()] = value;
}

}  // namespace snake_rl::train
