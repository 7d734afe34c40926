// Typed, range-checked reading of YAML configuration files with precise error messages, for the
// config loaders only (scene_loader.cpp now, server.yaml later). It exposes yaml-cpp; code outside
// server/config includes scene_loader.hpp, which does not.
//
// Every value is read through a Field, which knows the value's key path ("bodies[0].material.k1")
// and where it came from: a position in the file, or a --set override given on the command line.
// Every check that fails throws ConfigError with a message of the shape
//   "<file>:<line>:<column>: <path> = <value>: <problem>"   or   "--set <PATH>: <path> = ...".
// Defaults are not this file's business: a loader starts from a default-constructed struct and
// overwrites only the fields that are present (MapFields::read does exactly that).
#pragma once

#include <yaml-cpp/yaml.h>

#include <array>
#include <initializer_list>
#include <limits>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "config/scene_loader.hpp"  // ConfigError

namespace kudaku::config {

/// Allowed numbers: an interval, open or closed at either end, printed as "(0, 1e9]".
struct Range {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = true;
  bool hi_open = true;

  static constexpr Range closed(double lo, double hi) { return {lo, hi, false, false}; }
  static constexpr Range open(double lo, double hi) { return {lo, hi, true, true}; }
  static constexpr Range open_closed(double lo, double hi) { return {lo, hi, true, false}; }
  static constexpr Range closed_open(double lo, double hi) { return {lo, hi, false, true}; }
  /// Any finite number (every number read is checked finite anyway).
  static constexpr Range finite() { return {}; }

  bool contains(double v) const;
  std::string str() const;  ///< "(0, 0.01]", or "any finite number"
};

/// Allowed integers: a closed interval, printed as "[1, 64]".
struct IntRange {
  int lo;
  int hi;
  bool contains(long long v) const { return v >= lo && v <= hi; }
  std::string str() const;
};

/// Text of v with a compact exponent (1e9, 1e-4): the shortest that reads back exactly, or rounded
/// to `significant_digits` when that is > 0.
std::string format_number(double v, int significant_digits = 0);

namespace detail {
/// Shared by the Fields of one Document: the source name for messages, and the roots of the
/// subtrees that --set overrides put into the tree (with their "--set PATH" labels).
struct Provenance {
  std::string source;
  std::vector<std::pair<YAML::Node, std::string>> override_roots;
};
}  // namespace detail

class MapFields;

/// One value of a document with its key path and origin; or an absent key, located at the map it
/// is missing from. Reading a Field of the wrong type, out of range, etc. throws ConfigError.
class Field {
 public:
  Field(const Field&) = default;
  Field(Field&&) = default;
  // yaml-cpp's Node::operator= writes through to the tree; these rebind instead.
  Field& operator=(const Field& other);
  Field& operator=(Field&& other) { return *this = static_cast<const Field&>(other); }
  ~Field() = default;

  bool present() const { return present_; }
  const std::string& path() const { return path_; }
  const YAML::Node& node() const { return node_; }  ///< only meaningful when present()
  bool from_override() const { return !origin_.empty(); }
  /// "file:line:col" (1-based), "file" if the position is unknown, or "--set PATH".
  std::string where() const;
  /// The value as compact flow text for messages ("-3", "[0, 0]", "{radius: 1}"), shortened.
  std::string value_text() const;

  bool is_null() const { return present_ && node_.IsNull(); }
  bool is_scalar() const { return present_ && node_.IsScalar(); }
  bool is_sequence() const { return present_ && node_.IsSequence(); }
  bool is_map() const { return present_ && node_.IsMap(); }

  /// Throws "<where>: <path> = <value>: <problem>" (the value part only when present).
  [[noreturn]] void fail(std::string_view problem) const;
  /// Throws "<where>: <path>: <problem>", for problems about the place rather than the value.
  [[noreturn]] void fail_here(std::string_view problem) const;
  /// Throws "... expected <what>, got <kind>" (the kind is left out for scalars: the value says it).
  [[noreturn]] void fail_type(std::string_view what) const;

  // Typed reads of this value. Numbers are plain YAML scalars (quoted strings are refused), always
  // finite; the unit only decorates messages.
  double number(const Range& range, std::string_view unit = {}) const;
  int integer(const IntRange& range, std::string_view unit = {}) const;
  bool boolean() const;  ///< true or false
  std::string string(bool allow_empty = false) const;
  std::array<double, 3> vec3(const Range& each, std::string_view unit = {}) const;
  std::array<int, 3> ivec3(const IntRange& each, std::string_view unit = {}) const;

  /// This value as a map whose keys must all be in `allowed` (unknown keys fail, with the allowed
  /// keys and a close match if there is one). Duplicate keys always fail.
  MapFields map(std::initializer_list<std::string_view> allowed) const;
  /// This value as a map with arbitrary keys (a map of names, e.g. materials).
  MapFields map_any() const;
  /// This value as a sequence of at least `min_size` elements, paths "path[i]".
  std::vector<Field> sequence(std::size_t min_size = 0) const;

 private:
  friend class Document;
  friend class MapFields;
  Field(std::shared_ptr<const detail::Provenance> prov, const YAML::Node& node, std::string path,
        std::string origin);
  /// The Field for `child`, a node under this one: it inherits this origin unless it is the root
  /// of a --set override.
  Field child(const YAML::Node& child, std::string path) const;
  Field absent(std::string path) const;
  Field located_at(const YAML::Mark& mark) const;
  std::string child_path(std::string_view key) const;
  MapFields map_impl(const std::vector<std::string_view>* allowed) const;

  std::shared_ptr<const detail::Provenance> prov_;
  YAML::Node node_;
  std::string path_;
  std::string origin_;  ///< empty: from the file; else "--set PATH"
  YAML::Mark mark_;
  bool present_ = true;
};

/// The entries of a checked map, in document order.
class MapFields {
 public:
  const Field& self() const { return self_; }
  const std::vector<std::pair<std::string, Field>>& entries() const { return entries_; }
  bool has(std::string_view key) const;
  /// The value of `key`, or an absent Field (present() == false) located at this map.
  Field get(std::string_view key) const;
  /// The value of `key`; fails with "missing required key" if it is absent.
  Field require(std::string_view key) const;

  // Overwrite `out` only when `key` is present, so the struct's default stays otherwise.
  // Return whether the key was present.
  bool read(std::string_view key, double& out, const Range& range, std::string_view unit = {}) const;
  bool read(std::string_view key, int& out, const IntRange& range, std::string_view unit = {}) const;
  bool read(std::string_view key, bool& out) const;
  bool read(std::string_view key, std::string& out, bool allow_empty = false) const;

 private:
  friend class Field;
  explicit MapFields(Field self) : self_(std::move(self)) {}
  Field self_;
  std::vector<std::pair<std::string, Field>> entries_;
};

/// A parsed YAML document plus the --set overrides applied to it.
class Document {
 public:
  Document(const Document&) = default;
  Document(Document&&) = default;
  // Assigning would go through yaml-cpp's Node::operator=, which writes into the old tree.
  Document& operator=(const Document&) = delete;
  ~Document() = default;

  /// Parses exactly one YAML document; syntax errors fail with "<source>:<line>:<col>: ...".
  static Document parse(const std::string& text, const std::string& source_name);
  /// Reads and parses a file; an unreadable file fails with the path and the system's reason.
  static Document load_file(const std::string& path);

  /// Applies one "PATH=VALUE" override to the tree (see docs/scenes.md, "Overrides"): PATH is
  /// dot-separated map keys, list indices or list element names (the element's `name` key);
  /// VALUE is a YAML flow value. Missing map keys are created; values it puts in the tree are
  /// reported as "--set PATH" by the Fields that read them.
  void apply_override(const std::string& assignment);

  Field root() const;

 private:
  Document(std::shared_ptr<detail::Provenance> prov, const YAML::Node& root);
  std::shared_ptr<detail::Provenance> prov_;
  YAML::Node root_;
};

}  // namespace kudaku::config
