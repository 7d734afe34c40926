// Scene loader (scene_loader.hpp) and the generic YAML field reader it is built on
// (yaml_fields.hpp). The reader lives here because kudaku_config has one source file; it has no
// scene knowledge and can move to its own yaml_fields.cpp when a second loader arrives.
#include "config/scene_loader.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <numbers>
#include <optional>
#include <sstream>
#include <system_error>

#include <yaml-cpp/eventhandler.h>

#include "config/material_units.hpp"
#include "config/mesh_file.hpp"
#include "config/yaml_fields.hpp"

namespace kudaku::config {

// ================================================================================================
// Generic field reader (yaml_fields.hpp)
// ================================================================================================

namespace {

std::string location(const std::string& source, const YAML::Mark& mark) {
  if (mark.is_null()) return source;
  return source + ":" + std::to_string(mark.line + 1) + ":" + std::to_string(mark.column + 1);
}

// "1e+09" -> "1e9", "1e-04" -> "1e-4": the exponent as a person would write it.
std::string tidy_exponent(std::string s) {
  const auto e = s.find_first_of("eE");
  if (e == std::string::npos) return s;
  std::string mantissa = s.substr(0, e);
  std::string exponent = s.substr(e + 1);
  bool negative = false;
  if (!exponent.empty() && (exponent[0] == '+' || exponent[0] == '-')) {
    negative = exponent[0] == '-';
    exponent.erase(0, 1);
  }
  exponent.erase(0, std::min(exponent.find_first_not_of('0'), exponent.size() - 1));
  return mantissa + "e" + (negative ? "-" : "") + exponent;
}

bool is_quoted(const YAML::Node& n) {
  // yaml-cpp tags quoted scalars "!" and plain ones "?".
  return n.IsScalar() && n.Tag() == "!";
}

// Compact flow text of a node for messages; stops growing past `limit` characters.
void append_compact(const YAML::Node& n, std::string& out, std::size_t limit) {
  if (out.size() > limit) return;
  switch (n.Type()) {
    case YAML::NodeType::Undefined:
      out += "(undefined)";
      return;
    case YAML::NodeType::Null:
      out += "null";
      return;
    case YAML::NodeType::Scalar:
      out += is_quoted(n) ? "\"" + n.Scalar() + "\"" : n.Scalar();
      return;
    case YAML::NodeType::Sequence: {
      out += '[';
      bool first = true;
      for (const auto& e : n) {
        if (!first) out += ", ";
        first = false;
        append_compact(e, out, limit);
        if (out.size() > limit) return;
      }
      out += ']';
      return;
    }
    case YAML::NodeType::Map: {
      out += '{';
      bool first = true;
      for (const auto& kv : n) {
        if (!first) out += ", ";
        first = false;
        append_compact(kv.first, out, limit);
        out += ": ";
        append_compact(kv.second, out, limit);
        if (out.size() > limit) return;
      }
      out += '}';
      return;
    }
  }
}

std::string kind_of(const YAML::Node& n) {
  switch (n.Type()) {
    case YAML::NodeType::Null:
      return "no value (null)";
    case YAML::NodeType::Sequence:
      return "a sequence";
    case YAML::NodeType::Map:
      return "a map";
    case YAML::NodeType::Scalar:
      return is_quoted(n) ? "a quoted string" : "a scalar";
    case YAML::NodeType::Undefined:
      break;
  }
  return "nothing";
}

template <typename Strings>
std::string join(const Strings& items, std::string_view sep = ", ") {
  std::string out;
  bool first = true;
  for (const auto& item : items) {
    if (!first) out += sep;
    first = false;
    out += item;
  }
  return out;
}

std::string lowercase(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

// The allowed key closest to `key`, if it is close enough to be a likely typo.
std::string_view closest_key(std::string_view key, const std::vector<std::string_view>& allowed) {
  std::string_view best;
  std::size_t best_distance = std::string_view::npos;
  for (std::string_view a : allowed) {
    const std::size_t d = lowercase(a) == lowercase(key) ? 0 : edit_distance(key, a);
    if (d < best_distance) {
      best_distance = d;
      best = a;
    }
  }
  const std::size_t tolerance = std::clamp<std::size_t>(key.size() / 3, 1, 3);
  return best_distance <= tolerance ? best : std::string_view{};
}

std::string unit_suffix(std::string_view unit) {
  return unit.empty() ? std::string() : " " + std::string(unit);
}

std::string out_of_range(const std::string& allowed, std::string_view unit) {
  return "out of range, allowed " + allowed + unit_suffix(unit);
}

}  // namespace

bool Range::contains(double v) const {
  const bool above = lo_open ? v > lo : v >= lo;
  const bool below = hi_open ? v < hi : v <= hi;
  return above && below;
}

std::string Range::str() const {
  if (std::isinf(lo) && std::isinf(hi)) return "any finite number";
  return std::string(lo_open ? "(" : "[") + format_number(lo) + ", " + format_number(hi) +
         (hi_open ? ")" : "]");
}

std::string IntRange::str() const {
  return "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
}

std::string format_number(double v, int significant_digits) {
  char buf[64];
  if (significant_digits > 0) {
    std::snprintf(buf, sizeof buf, "%.*g", significant_digits, v);
    return tidy_exponent(buf);
  }
  const auto result = std::to_chars(buf, buf + sizeof buf, v);
  return tidy_exponent(std::string(buf, result.ptr));
}

// ---- Field ------------------------------------------------------------------------------------

Field::Field(std::shared_ptr<const detail::Provenance> prov, const YAML::Node& node,
             std::string path, std::string origin)
    : prov_(std::move(prov)),
      node_(node),
      path_(std::move(path)),
      origin_(std::move(origin)),
      mark_(node.Mark()) {}

Field& Field::operator=(const Field& other) {
  if (this != &other) {
    prov_ = other.prov_;
    node_.reset(other.node_);
    path_ = other.path_;
    origin_ = other.origin_;
    mark_ = other.mark_;
    present_ = other.present_;
  }
  return *this;
}

Field Field::child(const YAML::Node& child, std::string path) const {
  std::string origin = origin_;
  // The latest override wins: a later --set may replace part of an earlier one's value.
  for (auto it = prov_->override_roots.rbegin(); it != prov_->override_roots.rend(); ++it) {
    if (child.is(it->first)) {
      origin = it->second;
      break;
    }
  }
  return Field(prov_, child, std::move(path), std::move(origin));
}

Field Field::absent(std::string path) const {
  Field f(*this);
  f.node_.reset(YAML::Node());
  f.path_ = std::move(path);
  f.present_ = false;
  return f;
}

Field Field::located_at(const YAML::Mark& mark) const {
  Field f(*this);
  f.mark_ = mark;
  return f;
}

std::string Field::child_path(std::string_view key) const {
  return path_.empty() ? std::string(key) : path_ + "." + std::string(key);
}

std::string Field::where() const {
  if (!origin_.empty()) return origin_;
  return location(prov_->source, mark_);
}

std::string Field::value_text() const {
  constexpr std::size_t kLimit = 80;
  std::string out;
  append_compact(node_, out, kLimit);
  if (out.size() > kLimit) {
    out.resize(kLimit);
    out += "...";
  }
  return out;
}

void Field::fail(std::string_view problem) const {
  std::string msg = where() + ": ";
  if (!path_.empty()) {
    msg += path_;
    if (present_) msg += " = " + value_text();
    msg += ": ";
  }
  msg += problem;
  throw ConfigError(msg);
}

void Field::fail_here(std::string_view problem) const {
  std::string msg = where() + ": ";
  if (!path_.empty()) msg += path_ + ": ";
  msg += problem;
  throw ConfigError(msg);
}

void Field::fail_type(std::string_view what) const {
  std::string problem = "expected " + std::string(what);
  if (!present_) {
    problem += ", got nothing";
  } else if (!node_.IsScalar() || is_quoted(node_)) {
    problem += ", got " + kind_of(node_);
  }
  fail(problem);
}

double Field::number(const Range& range, std::string_view unit) const {
  if (!is_scalar() || is_quoted(node_)) fail_type("a number");
  std::string_view text = node_.Scalar();
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);  // from_chars refuses '+'
  double v = 0.0;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, v);
  if (ptr != end || text.empty()) fail_type("a number");
  if (ec == std::errc::result_out_of_range) fail(out_of_range(range.str(), unit));
  if (ec != std::errc{}) fail_type("a number");
  if (!std::isfinite(v)) fail("expected a finite number");
  if (!range.contains(v)) fail(out_of_range(range.str(), unit));
  return v;
}

int Field::integer(const IntRange& range, std::string_view unit) const {
  if (!is_scalar() || is_quoted(node_)) fail_type("an integer");
  std::string_view text = node_.Scalar();
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  long long v = 0;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, v);
  if (ptr != end || text.empty()) fail_type("an integer");
  if (ec == std::errc::result_out_of_range) fail(out_of_range(range.str(), unit));
  if (ec != std::errc{}) fail_type("an integer");
  if (!range.contains(v)) fail(out_of_range(range.str(), unit));
  return static_cast<int>(v);
}

bool Field::boolean() const {
  if (is_scalar() && !is_quoted(node_)) {
    const std::string& t = node_.Scalar();
    if (t == "true" || t == "True" || t == "TRUE") return true;
    if (t == "false" || t == "False" || t == "FALSE") return false;
  }
  fail_type("true or false");
}

std::string Field::string(bool allow_empty) const {
  if (!is_scalar()) fail_type("a string");
  if (!allow_empty && node_.Scalar().empty()) fail("must not be empty");
  return node_.Scalar();
}

std::array<double, 3> Field::vec3(const Range& each, std::string_view unit) const {
  const std::string what = "a sequence of 3 numbers [x, y, z]";
  if (!is_sequence()) fail_type(what);
  if (node_.size() != 3) fail("expected 3 numbers, got " + std::to_string(node_.size()));
  const std::vector<Field> items = sequence();
  return {items[0].number(each, unit), items[1].number(each, unit), items[2].number(each, unit)};
}

std::array<int, 3> Field::ivec3(const IntRange& each, std::string_view unit) const {
  const std::string what = "a sequence of 3 integers";
  if (!is_sequence()) fail_type(what);
  if (node_.size() != 3) fail("expected 3 integers, got " + std::to_string(node_.size()));
  const std::vector<Field> items = sequence();
  return {items[0].integer(each, unit), items[1].integer(each, unit),
          items[2].integer(each, unit)};
}

std::vector<Field> Field::sequence(std::size_t min_size) const {
  if (!is_sequence()) fail_type("a sequence");
  if (node_.size() < min_size) {
    fail("expected at least " + std::to_string(min_size) + " element" +
         (min_size == 1 ? "" : "s") + ", got " + std::to_string(node_.size()));
  }
  std::vector<Field> items;
  items.reserve(node_.size());
  std::size_t i = 0;
  for (const auto& e : node_) items.push_back(child(e, path_ + "[" + std::to_string(i++) + "]"));
  return items;
}

MapFields Field::map(std::initializer_list<std::string_view> allowed) const {
  const std::vector<std::string_view> keys(allowed);
  return map_impl(&keys);
}

MapFields Field::map_any() const { return map_impl(nullptr); }

MapFields Field::map_impl(const std::vector<std::string_view>* allowed) const {
  if (!is_map()) fail_type("a map");
  MapFields out(*this);
  for (const auto& kv : node_) {
    const YAML::Node& key_node = kv.first;
    if (!key_node.IsScalar()) {
      Field key_field = child(key_node, path_);
      key_field.fail("map keys must be plain names");
    }
    const std::string key = key_node.Scalar();
    Field value = child(kv.second, child_path(key));
    // yaml-cpp marks an empty value ("dt:") at the token after it, often the next line; the key is
    // where the reader looks.
    if (kv.second.IsNull() && !value.from_override()) value = value.located_at(key_node.Mark());
    // A key an override created has no position in the file; its origin says where it came from.
    const Field key_at = value.from_override() ? value : value.located_at(key_node.Mark());
    for (const auto& [seen, seen_value] : out.entries_) {
      if (seen == key) key_at.fail_here("duplicate key, first given at " + seen_value.where());
    }
    if (allowed != nullptr &&
        std::find(allowed->begin(), allowed->end(), key) == allowed->end()) {
      std::string problem = "unknown key";
      const std::string_view near = closest_key(key, *allowed);
      if (!near.empty()) problem += " (did you mean '" + std::string(near) + "'?)";
      problem += "; allowed keys: " + join(*allowed);
      key_at.fail_here(problem);
    }
    out.entries_.emplace_back(key, std::move(value));
  }
  return out;
}

// ---- MapFields --------------------------------------------------------------------------------

bool MapFields::has(std::string_view key) const {
  return std::any_of(entries_.begin(), entries_.end(),
                     [&](const auto& e) { return e.first == key; });
}

Field MapFields::get(std::string_view key) const {
  for (const auto& [k, v] : entries_) {
    if (k == key) return v;
  }
  return self_.absent(self_.child_path(key));
}

Field MapFields::require(std::string_view key) const {
  if (!has(key)) self_.fail_here("missing required key '" + std::string(key) + "'");
  return get(key);
}

bool MapFields::read(std::string_view key, double& out, const Range& range,
                     std::string_view unit) const {
  const Field f = get(key);
  if (f.present()) out = f.number(range, unit);
  return f.present();
}

bool MapFields::read(std::string_view key, int& out, const IntRange& range,
                     std::string_view unit) const {
  const Field f = get(key);
  if (f.present()) out = f.integer(range, unit);
  return f.present();
}

bool MapFields::read(std::string_view key, bool& out) const {
  const Field f = get(key);
  if (f.present()) out = f.boolean();
  return f.present();
}

bool MapFields::read(std::string_view key, std::string& out, bool allow_empty) const {
  const Field f = get(key);
  if (f.present()) out = f.string(allow_empty);
  return f.present();
}

// ---- Document ---------------------------------------------------------------------------------

Document::Document(std::shared_ptr<detail::Provenance> prov, const YAML::Node& root)
    : prov_(std::move(prov)), root_(root) {}

namespace {

// Counts the documents of a text and notes where the second one starts. yaml-cpp 0.7's LoadAll
// never returns on a ',' where a document's node may stand (",", "a ,"): its parser hands out an
// empty document there without consuming the ',', again and again. Counting at most two
// documents with the event parser ends on every text.
class DocumentCounter : public YAML::EventHandler {
 public:
  void OnDocumentStart(const YAML::Mark& mark) override {
    if (++documents == 2) second = mark;
  }
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark& mark, YAML::anchor_t) override { node(mark); }
  void OnAlias(const YAML::Mark& mark, YAML::anchor_t) override { node(mark); }
  void OnScalar(const YAML::Mark& mark, const std::string&, YAML::anchor_t,
                const std::string&) override {
    node(mark);
  }
  void OnSequenceStart(const YAML::Mark& mark, const std::string&, YAML::anchor_t,
                       YAML::EmitterStyle::value) override {
    node(mark);
  }
  void OnSequenceEnd() override {}
  void OnMapStart(const YAML::Mark& mark, const std::string&, YAML::anchor_t,
                  YAML::EmitterStyle::value) override {
    node(mark);
  }
  void OnMapEnd() override {}

  int documents = 0;
  YAML::Mark second;  // where the second document's node starts (else the document)

 private:
  void node(const YAML::Mark& mark) {
    if (documents == 2 && !second_node_) second = mark, second_node_ = true;
  }
  bool second_node_ = false;
};

}  // namespace

Document Document::parse(const std::string& text, const std::string& source_name) {
  auto prov = std::make_shared<detail::Provenance>();
  prov->source = source_name;
  YAML::Node root;
  DocumentCounter counter;
  try {
    std::istringstream in(text);
    YAML::Parser parser(in);
    while (counter.documents < 2 && parser.HandleNextDocument(counter)) {
    }
    if (counter.documents < 2) root = YAML::Load(text);  // the first document (Load reads one)
  } catch (const YAML::Exception& e) {
    throw ConfigError(location(source_name, e.mark) + ": YAML syntax error: " + e.msg);
  }
  if (counter.documents > 1) {
    throw ConfigError(location(source_name, counter.second) +
                      ": a second YAML document (or a stray ','); a file holds exactly one");
  }
  return Document(std::move(prov), root);
}

Document Document::load_file(const std::string& path) { return parse(read_text_file(path), path); }

Field Document::root() const { return Field(prov_, root_, "", ""); }

void Document::apply_override(const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos) {
    throw ConfigError("--set " + assignment +
                      ": malformed override, expected PATH=VALUE (e.g. solver.max_iterations=80)");
  }
  const auto trim = [](std::string_view s) {
    const auto b = s.find_first_not_of(" \t");
    if (b == std::string_view::npos) return std::string();
    return std::string(s.substr(b, s.find_last_not_of(" \t") - b + 1));
  };
  const std::string path = trim(std::string_view(assignment).substr(0, eq));
  const std::string value_text = assignment.substr(eq + 1);
  const std::string label = "--set " + path;
  const auto fail = [&](const std::string& problem) {
    throw ConfigError("--set " + assignment + ": " + problem);
  };

  std::vector<std::string> segments;
  for (std::size_t start = 0;;) {
    const auto dot = path.find('.', start);
    segments.push_back(path.substr(start, dot == std::string::npos ? dot : dot - start));
    if (segments.back().empty()) {
      fail("malformed override, PATH has an empty part (expected e.g. bodies.ball.velocity)");
    }
    if (dot == std::string::npos) break;
    start = dot + 1;
  }

  YAML::Node value;
  try {
    value.reset(YAML::Load(value_text));
  } catch (const YAML::Exception& e) {
    fail("VALUE is not valid YAML: " + e.msg +
         (e.mark.is_null() ? "" : " (at character " + std::to_string(e.mark.column + 1) + ")"));
  }

  // An empty document becomes a map to hold the override; anything else at the top is left for
  // validation to refuse, but cannot take keys.
  if (!root_.IsDefined() || root_.IsNull()) root_.reset(YAML::Node(YAML::NodeType::Map));

  // Builds the maps for segments [from, end) around `value`, for keys missing from the tree.
  const auto nested = [&](std::size_t from) {
    YAML::Node top;
    top.reset(value);
    for (std::size_t j = segments.size(); j-- > from;) {
      YAML::Node map(YAML::NodeType::Map);
      map[segments[j]] = top;
      top.reset(map);
    }
    return top;
  };

  // `cur` is rebound with reset() while walking: assigning a YAML::Node writes into the tree.
  YAML::Node cur;
  cur.reset(root_);
  std::string walked;
  for (std::size_t i = 0; i < segments.size(); ++i) {
    const std::string& seg = segments[i];
    const bool last = i + 1 == segments.size();
    const std::string here = walked.empty() ? seg : walked + "." + seg;
    const std::string container = walked.empty() ? std::string("the document") : walked;
    YAML::Node slot;  // the tree node to replace or descend into
    bool found = false;
    if (cur.IsMap()) {
      for (const auto& kv : cur) {
        if (kv.first.IsScalar() && kv.first.Scalar() == seg) {
          slot.reset(kv.second);
          found = true;
          break;
        }
      }
      if (!found) {
        // A missing key: create it (and any maps below it); validation judges the keys.
        const YAML::Node created = nested(i + 1);
        cur[seg] = created;
        prov_->override_roots.emplace_back(created, label);
        return;
      }
    } else if (cur.IsSequence()) {
      const bool numeric = std::all_of(seg.begin(), seg.end(), [](unsigned char c) {
        return std::isdigit(c) != 0;
      });
      std::size_t index = 0;
      if (numeric) {
        const auto [ptr, ec] = std::from_chars(seg.data(), seg.data() + seg.size(), index);
        if (ec != std::errc{} || ptr != seg.data() + seg.size() || index >= cur.size()) {
          fail("index " + seg + " out of range: " + container + " has " +
               std::to_string(cur.size()) +
               " element" + (cur.size() == 1 ? "" : "s"));
        }
      }
      std::vector<std::string> names;
      std::size_t k = 0;
      for (const auto& e : cur) {
        const bool named = e.IsMap() && e["name"].IsDefined() && e["name"].IsScalar();
        if (named) names.push_back(e["name"].Scalar());
        if (numeric ? k == index : named && e["name"].Scalar() == seg) {
          slot.reset(e);
          found = true;
          break;
        }
        ++k;
      }
      if (!found) {
        fail("no element of " + container + " is named '" + seg + "'" +
             (names.empty() ? std::string(" (its elements have no names)")
                            : "; names: " + join(names)));
      }
    } else {
      fail("cannot set " + path + ": " + container + " holds " + kind_of(cur) +
           ", not a map or a list");
    }

    if (last || slot.IsNull()) {
      // Replace the value (an empty intermediate value is replaced by maps down to the end).
      const YAML::Node replacement = last ? value : nested(i + 1);
      YAML::Node target;
      target.reset(slot);
      target = replacement;  // writes into the tree: that node now refers to the new value
      prov_->override_roots.emplace_back(replacement, label);
      return;
    }
    cur.reset(slot);
    walked = here;
  }
}

// ================================================================================================
// Scene loader
// ================================================================================================

namespace {

using core::Quat;
using core::Shape;
using core::Vec3;

// Allowed ranges: the one place they are written, used by validation and by scene_paths_help().
constexpr Range kDt = Range::open_closed(0, 0.01);
constexpr Range kDuration = Range::open_closed(0, 86400);
constexpr Range kAny = Range::finite();
constexpr Range kDistanceRatio = Range::open_closed(0, 1);
constexpr IntRange kMaxPairs{1, 64};
constexpr IntRange kMaxIterations{1, 100000};
constexpr Range kTolerance = Range::open(0, 1);
constexpr Range kShare = Range::closed(0, 1);
constexpr Range kShapeChange = Range::closed(0, 10);
constexpr IntRange kSubsteps{0, 1000};  // 0: from the stability bound
constexpr IntRange kMaxSubsteps{1, 1000};
constexpr Range kSubstepSafety = Range::open_closed(0, 1);
constexpr Range kSkinRatio = Range::closed(0, 2);
constexpr IntRange kBuildSubsteps{1, 16};
constexpr Range kToolThickness = Range::closed(0, 1);
constexpr Range kMass = Range::open_closed(0, 1000);
constexpr Range kK1 = Range::open_closed(0, 1e9);
constexpr Range kK2 = Range::closed(0, 1e9);  // and at most k1
constexpr Range kGamma = Range::closed(0, 1e6);
constexpr Range kYield = Range::open(1, 10);
constexpr Range kBreak = Range::open_closed(1, 100);  // and above yield_ratio
constexpr Range kSpacing = Range::closed(1e-4, 1);
// Materials in physical units (material_units.hpp).
constexpr Range kYoungs = Range::open_closed(0, 1e12);
constexpr Range kDensity = Range::open_closed(0, 1e5);
constexpr Range kLossFactor = Range::closed(0, 10);
constexpr Range kLossFrequency = Range::open_closed(0, 1e5);
constexpr Range kYieldStrain = Range::open(0, 9);             // y_p = 1 + yield strain
constexpr Range kFractureStrain = Range::open_closed(0, 99);  // and above yield_strain
constexpr Range kPostYieldRatio = Range::closed(0, 1);
// Coulomb friction of the tool's surface contact (docs/model.md, "Friction"): no material pair a
// lab would render reaches 5 (rubber on dry rock is about 1).
constexpr Range kFriction = Range::closed(0, 5);  // friction_dynamic: and at most friction_static
constexpr Range kRadius = Range::open_closed(0, 10);
constexpr Range kCylinderLength = Range::open_closed(0, 10);
constexpr Range kCapsuleLength = Range::closed(0, 10);
constexpr Range kBoxSize = Range::open_closed(0, 10);
constexpr IntRange kBoxMasses{1, 1000};
constexpr Range kMeshScale = Range::open_closed(0, 1000);
constexpr Range kMeshWeld = Range::closed(0, 0.01);
/// A mesh larger than this across (after scale) is refused, as a box's size is.
constexpr double kMaxMeshExtent = 10.0;
constexpr Range kHandleFraction = Range::closed(0, 1);
constexpr Range kToolDistanceRatio = Range::open_closed(0, 2);
constexpr Range kToolContactStiffness = Range::open_closed(0, 1e6);
constexpr Range kDriveDuration = Range::closed(0, 86400);
constexpr Range kToolHandleFraction = Range::open_closed(0, 1);
constexpr Range kToolStiffness = Range::open_closed(0, 1e6);
constexpr Range kToolDamping = Range::closed(0, 1e4);
constexpr Range kToolMaxForce = Range::closed(0, 1e4);

/// More masses than this (estimated before building anything) is refused as a likely typo.
constexpr long long kMaxSceneMasses = 2'000'000;
/// Deeper shape trees are refused rather than recursed into.
constexpr int kMaxShapeDepth = 32;

Vec3 to_vec3(const std::array<double, 3>& a) { return Vec3(a[0], a[1], a[2]); }

/// Rotations about the fixed x, then y, then z axes, in degrees.
Quat rotation_from_degrees(const std::array<double, 3>& deg) {
  constexpr double kRad = std::numbers::pi / 180.0;
  const Quat q = Eigen::AngleAxisd(deg[2] * kRad, Vec3::UnitZ()) *
                 Eigen::AngleAxisd(deg[1] * kRad, Vec3::UnitY()) *
                 Eigen::AngleAxisd(deg[0] * kRad, Vec3::UnitX());
  return q.normalized();
}

std::string mention(std::string_view name, double value, const Field& f) {
  return std::string(name) + " = " + format_number(value) +
         (f.present() ? " at " + f.where() : ", the default");
}

// `f` must lie in `base` with one end replaced by another key's value (break_ratio in
// (yield_ratio, 100], k2 in [0, k1]); fails with the range both symbolically and in numbers.
[[noreturn]] void fail_relative(const Field& f, Range base, bool other_is_lower, bool strict,
                                std::string_view other_name, double other_value,
                                const Field& other, std::string_view unit) {
  Range actual = base;
  std::string symbolic;
  if (other_is_lower) {
    actual.lo = other_value;
    actual.lo_open = strict;
    symbolic = std::string(strict ? "(" : "[") + std::string(other_name) + ", " +
               format_number(base.hi) + (base.hi_open ? ")" : "]");
  } else {
    actual.hi = other_value;
    actual.hi_open = strict;
    symbolic = std::string(base.lo_open ? "(" : "[") + format_number(base.lo) + ", " +
               std::string(other_name) + (strict ? ")" : "]");
  }
  f.fail(out_of_range(symbolic + " = " + actual.str(), unit) + " (" +
         mention(other_name, other_value, other) + ")");
}

constexpr std::array<std::string_view, 7> kPhysicalKeys = {
    "youngs_modulus", "density", "loss_factor", "loss_frequency", "yield_strain",
    "fracture_strain", "post_yield_modulus_ratio"};

/// A material as the scene gives it: lattice constants (used as they are), or physical properties
/// converted for each body's spacing (material_units.hpp).
struct MaterialSpec {
  bool physical = false;
  core::Material lattice;
  PhysicalMaterial properties;
  std::optional<Field> field;  ///< the material's map, for messages about the conversion
  double friction_static = 0.0, friction_dynamic = 0.0;  ///< either kind (core::Material's defaults)
};

/// friction_static and friction_dynamic: neither lattice constants nor physical properties, read
/// the same in a material of either kind.
void read_friction(const MapFields& m, MaterialSpec& spec) {
  const core::Material def;
  spec.friction_static = def.friction_static;
  spec.friction_dynamic = def.friction_dynamic;
  const Field fs = m.get("friction_static");
  const Field fd = m.get("friction_dynamic");
  if (fs.present()) spec.friction_static = fs.number(kFriction);
  if (fd.present()) spec.friction_dynamic = fd.number(kFriction);
  if (spec.friction_dynamic > spec.friction_static) {
    // Blame the key that was written; when both are, friction_dynamic (its range is the relative one).
    if (fd.present()) {
      fail_relative(fd, kFriction, false, false, "friction_static", spec.friction_static, fs, "");
    }
    fail_relative(fs, kFriction, true, false, "friction_dynamic", spec.friction_dynamic, fd, "");
  }
}

core::Material read_lattice_material(const MapFields& m) {
  core::Material mat;  // keys left out keep core::Material's defaults
  m.read("mass", mat.mass_kg, kMass, "kg");
  m.read("gamma", mat.gamma_ns_per_m, kGamma, "N s/m");

  const Field k1 = m.get("k1");
  const Field k2 = m.get("k2");
  if (k1.present()) mat.k1_n_per_m = k1.number(kK1, "N/m");
  if (k2.present()) mat.k2_n_per_m = k2.number(kK2, "N/m");
  if (mat.k2_n_per_m > mat.k1_n_per_m) {
    // Blame the key that was written; when both are, k2 (its range is the one relative to k1).
    if (k2.present()) fail_relative(k2, kK2, false, false, "k1", mat.k1_n_per_m, k1, "N/m");
    fail_relative(k1, kK1, true, false, "k2", mat.k2_n_per_m, k2, "N/m");
  }

  const Field yield = m.get("yield_ratio");
  const Field brk = m.get("break_ratio");
  if (yield.present()) mat.yield_ratio = yield.number(kYield);
  if (brk.present()) mat.break_ratio = brk.number(kBreak);
  if (mat.break_ratio <= mat.yield_ratio) {
    if (brk.present()) fail_relative(brk, kBreak, true, true, "yield_ratio", mat.yield_ratio, yield, "");
    fail_relative(yield, kYield, false, true, "break_ratio", mat.break_ratio, brk, "");
  }
  return mat;
}

PhysicalMaterial read_physical_material(const Field& f, const MapFields& m) {
  PhysicalMaterial p;  // keys left out keep PhysicalMaterial's defaults, but E and rho are required
  for (const std::string_view key : {"youngs_modulus", "density"}) {
    if (!m.has(key)) {
      f.fail_here("a material in physical units needs youngs_modulus and density (missing " +
                  std::string(key) + ")");
    }
  }
  p.youngs_modulus_pa = m.get("youngs_modulus").number(kYoungs, "Pa");
  p.density_kg_per_m3 = m.get("density").number(kDensity, "kg/m^3");
  m.read("loss_factor", p.loss_factor, kLossFactor);
  m.read("loss_frequency", p.loss_frequency_hz, kLossFrequency, "Hz");
  m.read("post_yield_modulus_ratio", p.post_yield_modulus_ratio, kPostYieldRatio);
  const Field yield = m.get("yield_strain");
  const Field brk = m.get("fracture_strain");
  if (yield.present()) p.yield_strain = yield.number(kYieldStrain);
  if (brk.present()) p.fracture_strain = brk.number(kFractureStrain);
  if (p.fracture_strain <= p.yield_strain) {
    if (brk.present()) {
      fail_relative(brk, kFractureStrain, true, true, "yield_strain", p.yield_strain, yield, "");
    }
    fail_relative(yield, kYieldStrain, false, true, "fracture_strain", p.fracture_strain, brk, "");
  }
  return p;
}

MaterialSpec read_material(const Field& f) {
  const MapFields m = f.map({"mass", "k1", "k2", "gamma", "yield_ratio", "break_ratio",
                             "youngs_modulus", "density", "loss_factor", "loss_frequency",
                             "yield_strain", "fracture_strain", "post_yield_modulus_ratio",
                             "friction_static", "friction_dynamic"});
  // One or the other: a lattice constant beside a physical property would be converted with a
  // spacing it was not written for.
  std::optional<Field> lattice_key, physical_key;
  for (const auto& [key, value] : m.entries()) {
    if (key == "friction_static" || key == "friction_dynamic") continue;  // either kind
    const bool physical =
        std::find(kPhysicalKeys.begin(), kPhysicalKeys.end(), key) != kPhysicalKeys.end();
    std::optional<Field>& slot = physical ? physical_key : lattice_key;
    if (!slot) slot.emplace(value);
    if (lattice_key && physical_key) {
      const Field& later = physical ? *physical_key : *lattice_key;
      const Field& earlier = physical ? *lattice_key : *physical_key;
      later.fail_here("lattice constants (mass, k1, k2, gamma, yield_ratio, break_ratio) and "
                      "physical properties (youngs_modulus, density, loss_factor, loss_frequency, "
                      "yield_strain, fracture_strain, post_yield_modulus_ratio) cannot be mixed "
                      "in one material; " + earlier.path() + " is given at " + earlier.where());
    }
  }
  MaterialSpec spec;
  spec.field.emplace(f);
  if (physical_key) {
    spec.physical = true;
    spec.properties = read_physical_material(f, m);
  } else {
    spec.lattice = read_lattice_material(m);
  }
  read_friction(m, spec);
  spec.lattice.friction_static = spec.friction_static;
  spec.lattice.friction_dynamic = spec.friction_dynamic;
  return spec;
}

/// The lattice constants of `spec` for a body of spacing L; a physical material whose constants
/// fall outside the lattice's ranges at that spacing is refused, naming the property to change.
/// `spacing_origin` says where the spacing came from, for messages: " (bodies[0].spacing at ...)".
core::Material material_for_spacing(const MaterialSpec& spec, double spacing_m,
                                    const std::string& spacing_origin) {
  if (!spec.physical) return spec.lattice;
  core::Material mat = lattice_material(spec.properties, spacing_m);
  mat.friction_static = spec.friction_static;
  mat.friction_dynamic = spec.friction_dynamic;
  const MapFields m = spec.field->map_any();
  const auto check = [&](double value, const Range& range, std::string_view constant,
                         std::string_view unit, std::string_view key) {
    if (range.contains(value)) return;
    const std::string at_spacing = "spacing " + format_number(spacing_m) + " m" + spacing_origin;
    m.get(key).fail("at " + at_spacing + " this gives " + std::string(constant) + " = " +
                    format_number(value, 4) + unit_suffix(unit) + ", outside the lattice's " +
                    range.str() + unit_suffix(unit));
  };
  check(mat.k1_n_per_m, kK1, "k1", "N/m", "youngs_modulus");
  check(mat.mass_kg, kMass, "mass", "kg", "density");
  if (m.has("loss_factor")) check(mat.gamma_ns_per_m, kGamma, "gamma", "N s/m", "loss_factor");
  return mat;
}

void read_placement(const MapFields& m, Shape& s) {
  if (const Field f = m.get("offset"); f.present()) s.offset_m = to_vec3(f.vec3(kAny, "m"));
  if (const Field f = m.get("rotation_deg"); f.present()) {
    s.rotation = rotation_from_degrees(f.vec3(kAny, "deg"));
  }
}

constexpr const char* kShapeKinds = "sphere, box, cylinder, capsule, mesh, union, difference";

/// What reading a shape needs besides its field: where mesh files are, the body's spacing (a mesh
/// is checked on its lattice), and where the meshes read are listed.
struct ShapeContext {
  std::string base_dir;
  std::string confine_dir;  ///< canonical; empty: no confinement
  double spacing_m = 0.01;
  std::vector<core::MeshSourceDesc>* meshes = nullptr;
};

/// "bodies[0].shape.union[1].mesh" -> "bodies.0.shape.union.1.mesh" (--set syntax).
std::string override_path_of(const std::string& key_path) {
  std::string out;
  for (char c : key_path) {
    if (c == '[') {
      out += '.';
    } else if (c != ']') {
      out += c;
    }
  }
  return out;
}

std::string resolve_mesh_path(const Field& file_field, const std::string& file,
                              const ShapeContext& ctx) {
  namespace fs = std::filesystem;
  const fs::path given(file);
  if (!ctx.confine_dir.empty() && given.is_absolute()) {
    file_field.fail("an absolute path; a scene loaded with LOAD_SCENE names its mesh files "
                    "relative to itself, inside the scenes directory");
  }
  const fs::path path = (given.is_absolute() ? given : fs::path(ctx.base_dir) / given).lexically_normal();
  if (!ctx.confine_dir.empty()) {
    std::error_code ec;
    const std::string real = fs::weakly_canonical(path, ec).string();
    if (ec || real.size() <= ctx.confine_dir.size() ||
        real.compare(0, ctx.confine_dir.size(), ctx.confine_dir) != 0 || real[ctx.confine_dir.size()] != '/') {
      file_field.fail("not inside the scenes directory (LOAD_SCENE reads mesh files inside it only)");
    }
  }
  return path.string();
}

std::string mesh_extent_text(const Vec3& e) {
  return format_number(e.x(), 3) + " x " + format_number(e.y(), 3) + " x " + format_number(e.z(), 3) + " m";
}

Shape read_mesh(const Field& p, const ShapeContext& ctx) {
  const MapFields params =
      p.map({"file", "scale", "weld", "open", "overlaps", "hash", "offset", "rotation_deg"});
  const Field file_field = params.require("file");
  const std::string file = file_field.string();
  double scale = 1.0;
  params.read("scale", scale, kMeshScale);
  const auto choice = [&](std::string_view key, std::string_view no, std::string_view yes) {
    const Field f = params.get(key);
    if (!f.present()) return false;
    const std::string v = f.string();
    if (v != no && v != yes) f.fail("must be " + std::string(no) + " or " + std::string(yes));
    return v == yes;
  };
  const bool accept_open = choice("open", "refuse", "accept");
  const bool overlaps_union = choice("overlaps", "refuse", "union");
  const std::string path = resolve_mesh_path(file_field, file, ctx);
  // A LOAD_SCENE scene's messages go back to the requester: never a server path (the key's value
  // already names the file as the scene gives it).
  const std::string shown = ctx.confine_dir.empty() ? "mesh file " + path + ": " : std::string();
  const auto fail_file = [&](const std::string& problem) -> void { file_field.fail(shown + problem); };

  MeshFileData data;
  try {
    data = read_mesh_file(path);
  } catch (const MeshFileError& e) {
    fail_file(e.what());
  }
  if (const Field h = params.get("hash"); h.present()) {
    const std::string want = h.string();
    if (want != data.hash) {
      try {
        h.fail((ctx.confine_dir.empty() ? "mesh file " + path : "the mesh file " + file) + " has hash " +
               data.hash + ": it is not the file this scene was made with (its content changed)");
      } catch (const ConfigError& e) {
        throw MeshChanged(e.what());
      }
    }
  }
  core::TriangleSoup soup = std::move(data.soup);
  for (Vec3& v : soup.vertices) v *= scale;
  Vec3 lo = soup.vertices.front(), hi = lo;
  for (const Vec3& v : soup.vertices) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  const Vec3 extent = hi - lo;
  const std::string scale_text = format_number(scale);
  if (extent.maxCoeff() > kMaxMeshExtent) {
    const Field& blame = params.has("scale") ? params.get("scale") : file_field;
    blame.fail(shown + "the mesh is " + mesh_extent_text(extent) + " across at scale " +
               scale_text + ", more than " + format_number(kMaxMeshExtent) +
               " m (a file in millimetres reads as metres with scale: 0.001)");
  }
  double weld = 1e-6 * extent.norm();
  params.read("weld", weld, kMeshWeld, "m");
  const core::MeshTopology topo = core::mesh_weld_and_check(soup, weld);
  std::vector<std::string> notes;
  if (data.skipped_faces > 0) notes.push_back(std::to_string(data.skipped_faces) + " points and lines skipped");
  if (topo.degenerate_triangles > 0) {
    notes.push_back(std::to_string(topo.degenerate_triangles) + " degenerate triangles dropped");
  }
  if (topo.welded_vertices < topo.input_vertices) {
    notes.push_back(std::to_string(topo.input_vertices) + " vertices welded into " +
                    std::to_string(topo.welded_vertices));
  }
  if (soup.triangles.empty()) fail_file("no triangles left: every triangle is degenerate");
  const std::string edges_of = " of its " + std::to_string(topo.edges) + " edges";
  if (topo.boundary_edges > 0 || topo.misoriented_edges > 0) {
    std::string what;
    if (topo.boundary_edges > 0) {
      what = "open (not watertight): " + std::to_string(topo.boundary_edges) +
             " boundary edges (used by one triangle only)" + edges_of;
    }
    if (topo.misoriented_edges > 0) {
      what += std::string(what.empty() ? "" : "; and ") + std::to_string(topo.misoriented_edges) +
              " edges where neighbouring triangles face opposite ways (inconsistent normals)" +
              (what.empty() ? edges_of : "");
    }
    if (!accept_open) {
      fail_file(what + ", so its inside is not defined; repair the mesh, or set open: accept to "
                       "carve it by the winding number anyway");
    }
    notes.push_back("accepted: " + what);
  }
  const double volume_tolerance = 1e-9 * std::pow(extent.norm(), 3);
  if (std::abs(topo.signed_volume_m3) <= volume_tolerance) {
    fail_file("the surface encloses no volume (" + mesh_extent_text(extent) + ")");
  }
  if (topo.signed_volume_m3 < 0) {
    core::mesh_flip(soup);
    notes.push_back("inside out (normals pointing inward): turned outward");
  }
  // Before the survey (its work grows with the volume): the loader's mass limit.
  const double L = ctx.spacing_m;
  const double estimate = extent.prod() / (std::pow(L, 3) / std::sqrt(2.0));
  if (estimate > static_cast<double>(kMaxSceneMasses)) {
    fail_file("about " + format_number(estimate, 3) + " masses at spacing " + format_number(L) +
              " m (bounding box " + mesh_extent_text(extent) + "), the limit is " +
              std::to_string(kMaxSceneMasses) + "; use a larger spacing or a smaller scale");
  }
  auto solid = std::make_shared<const core::MeshSolid>(std::move(soup));
  const core::MeshSurvey survey = core::survey_mesh(*solid, L);
  if (survey.overlapping + survey.negative > 0) {
    const std::string what =
        "the winding number is " + std::to_string(survey.worst_winding) + " at " +
        std::to_string(survey.overlapping + survey.negative) + " of " + std::to_string(survey.sites) +
        " lattice sites (first at [" + format_number(survey.worst_site.x(), 4) + ", " +
        format_number(survey.worst_site.y(), 4) + ", " + format_number(survey.worst_site.z(), 4) +
        "] m in the mesh's frame): the surface passes through itself, or shells overlap or face "
        "inward";
    if (!overlaps_union) {
      fail_file(what + ", which changes the inside; repair the mesh, or set overlaps: union to "
                       "keep every site inside at least one shell");
    }
    notes.push_back("accepted: " + what);
  }
  if (survey.inside == 0) {
    fail_file("no lattice site of spacing " + format_number(L) + " m lies inside the mesh (" +
              mesh_extent_text(extent) + " at scale " + scale_text + ")");
  }
  if (ctx.meshes != nullptr) {
    core::MeshSourceDesc src;
    src.key = p.path().empty() ? "mesh" : p.path();
    src.hash_override = override_path_of(src.key) + ".hash";
    src.file = file;
    src.path = path;
    src.hash = data.hash;
    src.triangles = solid->soup().triangles.size();
    src.masses = survey.inside;
    for (const std::string& n : notes) src.notes += (src.notes.empty() ? "" : "; ") + n;
    ctx.meshes->push_back(std::move(src));
  }
  Shape s = Shape::from_mesh(std::move(solid));
  read_placement(params, s);
  return s;
}

Shape read_shape(const Field& f, int depth, const ShapeContext& ctx) {
  if (depth > kMaxShapeDepth) {
    f.fail_here("shapes nested more than " + std::to_string(kMaxShapeDepth) + " levels deep");
  }
  if (!f.is_map()) f.fail_type(std::string("a shape: a map with one of ") + kShapeKinds);
  const MapFields m = f.map({"sphere", "box", "cylinder", "capsule", "mesh", "union", "difference"});
  if (m.entries().size() != 1) {
    f.fail(m.entries().empty()
               ? std::string("a shape needs one of ") + kShapeKinds
               : "a shape has exactly one kind, got " + std::to_string(m.entries().size()) +
                     " (wrap several in union: [...])");
  }
  const auto& [kind, p] = m.entries().front();
  Shape s;
  if (kind == "sphere") {
    const MapFields params = p.map({"radius", "offset", "rotation_deg"});
    s = Shape::sphere(params.require("radius").number(kRadius, "m"));
    read_placement(params, s);
  } else if (kind == "box") {
    const MapFields params = p.map({"masses", "size", "offset", "rotation_deg"});
    const bool by_masses = params.has("masses");
    if (by_masses == params.has("size")) {
      p.fail(by_masses ? "give either masses or size, not both"
                       : "missing masses [nx, ny, nz] or size [x, y, z] (give exactly one)");
    }
    if (by_masses) {
      const auto n = params.get("masses").ivec3(kBoxMasses, "masses");
      s = Shape::box_by_masses(n[0], n[1], n[2]);
    } else {
      s = Shape::box_by_size(to_vec3(params.get("size").vec3(kBoxSize, "m")));
    }
    read_placement(params, s);
  } else if (kind == "cylinder" || kind == "capsule") {
    const MapFields params = p.map({"radius", "length", "offset", "rotation_deg"});
    const double radius = params.require("radius").number(kRadius, "m");
    const bool cylinder = kind == "cylinder";
    const double length =
        params.require("length").number(cylinder ? kCylinderLength : kCapsuleLength, "m");
    s = cylinder ? Shape::cylinder(radius, length) : Shape::capsule(radius, length);
    read_placement(params, s);
  } else if (kind == "mesh") {
    s = read_mesh(p, ctx);
  } else {  // union, difference: a plain list, or {of: [...], offset, rotation_deg}
    const bool is_union = kind == "union";
    const std::size_t min_children = is_union ? 1 : 2;
    Field list = p;
    std::optional<MapFields> params;
    if (p.is_map()) {
      params.emplace(p.map({"of", "offset", "rotation_deg"}));
      list = params->require("of");
    } else if (!p.is_sequence()) {
      p.fail_type("a list of shapes, or a map {of: [shapes], offset, rotation_deg}");
    }
    std::vector<Shape> children;
    for (const Field& c : list.sequence(min_children)) children.push_back(read_shape(c, depth + 1, ctx));
    s = is_union ? Shape::unite(std::move(children)) : Shape::subtract(std::move(children));
    if (params) read_placement(*params, s);
  }
  return s;
}

/// Volume of a box bounding the shape (each primitive's box in its own frame; a union sums its
/// children, a difference keeps its first): an upper bound for the size check, not a count.
double bounding_volume(const Shape& s, double spacing_m) {
  switch (s.kind) {
    case Shape::Kind::kSphere:
      return std::pow(2 * s.radius_m, 3);
    case Shape::Kind::kBox:
      if (s.box_masses[0] > 0) {  // exactly nx*ny*nz masses: report that many
        return double(s.box_masses[0]) * s.box_masses[1] * s.box_masses[2] *
               std::pow(spacing_m, 3) / std::sqrt(2.0);
      }
      return s.box_size_m.prod();
    case Shape::Kind::kCylinder:
      return 4 * s.radius_m * s.radius_m * s.length_m;
    case Shape::Kind::kCapsule:
      return 4 * s.radius_m * s.radius_m * (s.length_m + 2 * s.radius_m);
    case Shape::Kind::kUnion: {
      double v = 0.0;
      for (const Shape& c : s.children) v += bounding_volume(c, spacing_m);
      return v;
    }
    case Shape::Kind::kDifference:
      return s.children.empty() ? 0.0 : bounding_volume(s.children.front(), spacing_m);
    case Shape::Kind::kMesh:
      return s.mesh != nullptr ? (s.mesh->upper() - s.mesh->lower()).prod() : 0.0;
  }
  return 0.0;
}

/// Masses of a body estimated as bounding volume over the volume per FCC lattice mass, L^3/sqrt(2).
double estimated_masses(const Shape& s, double spacing_m) {
  return bounding_volume(s, spacing_m) / (std::pow(spacing_m, 3) / std::sqrt(2.0));
}

using NamedMaterials = std::map<std::string, MaterialSpec, std::less<>>;

core::BodyDesc read_body(const Field& f, const NamedMaterials& materials, ShapeContext ctx) {
  core::BodyDesc b;
  const MapFields m = f.map({"name", "material", "spacing", "shape", "position", "rotation_deg",
                             "velocity", "angular_velocity", "drive", "tool"});
  b.name = m.require("name").string();
  MaterialSpec spec;  // the default lattice material unless one is given
  if (const Field mat = m.get("material"); mat.present()) {
    if (mat.is_map()) {
      spec = read_material(mat);
    } else if (mat.is_scalar()) {
      const std::string name = mat.string();
      const auto it = materials.find(name);
      if (it == materials.end()) {
        std::vector<std::string_view> names;
        for (const auto& [n, unused] : materials) names.push_back(n);
        mat.fail(names.empty() ? "unknown material; no materials are defined (add a 'materials' "
                                 "map, or give the material's keys inline)"
                               : "unknown material; defined materials: " + join(names));
      }
      spec = it->second;
      b.material_name = name;
    } else {
      mat.fail_type("a material name, or a map of material keys");
    }
  }
  m.read("spacing", b.spacing_m, kSpacing, "m");
  const Field spacing = m.get("spacing");
  b.material = material_for_spacing(
      spec, b.spacing_m,
      spacing.present() ? " (" + spacing.path() + " at " + spacing.where() + ")" : " (the default)");
  ctx.spacing_m = b.spacing_m;
  b.shape = read_shape(m.require("shape"), 0, ctx);
  if (const Field v = m.get("position"); v.present()) b.position_m = to_vec3(v.vec3(kAny, "m"));
  if (const Field v = m.get("rotation_deg"); v.present()) {
    b.orientation = rotation_from_degrees(v.vec3(kAny, "deg"));
  }
  if (const Field v = m.get("velocity"); v.present()) {
    b.velocity_m_per_s = to_vec3(v.vec3(kAny, "m/s"));
  }
  if (const Field v = m.get("angular_velocity"); v.present()) {
    b.angular_velocity_rad_per_s = to_vec3(v.vec3(kAny, "rad/s"));
  }
  if (const Field v = m.get("drive"); v.present()) {
    const MapFields drive = v.map({"hold", "handle_fraction", "velocity", "duration"});
    std::string hold = "handle";
    if (const Field h = drive.get("hold"); h.present()) {
      hold = h.string();
      if (hold != "handle" && hold != "center_of_mass") h.fail("must be handle or center_of_mass");
    }
    if (hold == "center_of_mass") {
      if (const Field hf = drive.get("handle_fraction"); hf.present()) {
        hf.fail("a drive that holds the center_of_mass has no handle_fraction");
      }
      b.drive_center_of_mass = true;
    } else {
      drive.read("handle_fraction", b.drive_handle_fraction, kHandleFraction);
    }
    drive.read("duration", b.drive_duration_s, kDriveDuration, "s");
    if (const Field dv = drive.get("velocity"); dv.present()) {
      b.drive_velocity_m_per_s = to_vec3(dv.vec3(kAny, "m/s"));
    }
  }
  if (const Field v = m.get("tool"); v.present()) {
    const MapFields tool = v.map({"handle_fraction", "stiffness", "damping", "max_force"});
    b.tool.enabled = true;
    tool.read("handle_fraction", b.tool.handle_fraction, kToolHandleFraction);
    tool.read("stiffness", b.tool.stiffness_n_per_m, kToolStiffness, "N/m");
    tool.read("damping", b.tool.damping_ns_per_m, kToolDamping, "N s/m");
    tool.read("max_force", b.tool.max_force_n, kToolMaxForce, "N");
    if (b.drive_handle_fraction > 0.0 || b.drive_center_of_mass) {
      v.fail("a body cannot have both a drive and a tool coupling");
    }
  }
  return b;
}

core::SceneDesc read_scene(const Field& root, ShapeContext ctx) {
  if (!root.is_map()) root.fail_type("a map of scene keys (name, dt, ..., bodies)");
  const MapFields m = root.map({"name", "dt", "duration", "gravity", "floor", "contact", "solver",
                                "classifier", "materials", "bodies"});
  core::SceneDesc scene;
  m.read("name", scene.name);
  m.read("dt", scene.dt_s, kDt, "s");
  m.read("duration", scene.duration_s, kDuration, "s");
  if (const Field g = m.get("gravity"); g.present()) {
    scene.gravity_m_per_s2 = to_vec3(g.vec3(kAny, "m/s^2"));
  }
  if (const Field f = m.get("floor"); f.present()) {
    const MapFields floor = f.map({"enabled", "height"});
    floor.read("enabled", scene.floor.enabled);
    floor.read("height", scene.floor.height_m, kAny, "m");
  }
  if (const Field f = m.get("contact"); f.present()) {
    const MapFields contact = f.map({"enabled", "distance_ratio", "max_pairs_per_mass",
                                     "tool_distance_ratio", "tool_stiffness", "tool_damping",
                                     "skin_ratio", "build_substeps", "tool_surface", "tool_thickness_ratio"});
    contact.read("enabled", scene.contact.enabled);
    contact.read("distance_ratio", scene.contact.distance_ratio, kDistanceRatio);
    contact.read("max_pairs_per_mass", scene.contact.max_pairs_per_mass, kMaxPairs);
    contact.read("tool_distance_ratio", scene.contact.tool_distance_ratio, kToolDistanceRatio);
    contact.read("tool_stiffness", scene.contact.tool_stiffness_n_per_m, kToolContactStiffness, "N/m");
    contact.read("tool_damping", scene.contact.tool_damping_ns_per_m, kToolDamping, "N s/m");
    contact.read("skin_ratio", scene.contact.skin_ratio, kSkinRatio);
    contact.read("build_substeps", scene.contact.build_substeps, kBuildSubsteps);
    contact.read("tool_surface", scene.contact.tool_surface);
    contact.read("tool_thickness_ratio", scene.contact.tool_thickness_ratio, kToolThickness);
  }
  if (const Field f = m.get("solver"); f.present()) {
    const MapFields solver = f.map({"integrator", "substeps", "substep_safety", "max_substeps",
                                    "max_iterations", "tolerance"});
    if (const Field in = solver.get("integrator"); in.present()) {
      const std::string name = in.string();
      if (name == "symplectic") {
        scene.solver.integrator = core::Integrator::kSymplectic;
      } else if (name == "implicit") {
        scene.solver.integrator = core::Integrator::kImplicit;
      } else {
        in.fail("must be symplectic or implicit");
      }
    }
    solver.read("substeps", scene.solver.substeps, kSubsteps);
    solver.read("substep_safety", scene.solver.substep_safety, kSubstepSafety);
    solver.read("max_substeps", scene.solver.max_substeps, kMaxSubsteps);
    solver.read("max_iterations", scene.solver.max_iterations, kMaxIterations);
    solver.read("tolerance", scene.solver.tolerance, kTolerance);
  }
  if (const Field f = m.get("classifier"); f.present()) {
    const MapFields c = f.map({"smash_max_largest_share", "disunion_max_largest_share",
                               "crush_min_shape_change", "stability_max_yielded"});
    core::ClassifierDesc& cd = scene.classifier;
    c.read("smash_max_largest_share", cd.smash_max_largest_share, kShare);
    c.read("disunion_max_largest_share", cd.disunion_max_largest_share, kShare);
    c.read("crush_min_shape_change", cd.crush_min_shape_change, kShapeChange);
    c.read("stability_max_yielded", cd.stability_max_yielded, kShare);
    if (cd.smash_max_largest_share > cd.disunion_max_largest_share) {
      const Field smash = c.get("smash_max_largest_share");
      const Field disunion = c.get("disunion_max_largest_share");
      if (disunion.present()) {
        fail_relative(disunion, kShare, true, false, "smash_max_largest_share",
                      cd.smash_max_largest_share, smash, "");
      }
      fail_relative(smash, kShare, false, false, "disunion_max_largest_share",
                    cd.disunion_max_largest_share, disunion, "");
    }
  }

  NamedMaterials materials;
  if (const Field f = m.get("materials"); f.present()) {
    const MapFields named = f.map_any();
    for (const auto& [name, value] : named.entries()) {
      if (name.empty()) value.fail_here("a material name must not be empty");
      materials.emplace(name, read_material(value));
    }
  }

  const Field bodies = m.require("bodies");
  if (!bodies.is_sequence()) bodies.fail_type("a list of bodies");
  const std::vector<Field> body_fields = bodies.sequence(1);
  std::map<std::string, std::size_t, std::less<>> index_of_name;
  double total_masses = 0.0;
  for (std::size_t i = 0; i < body_fields.size(); ++i) {
    const Field& bf = body_fields[i];
    ctx.meshes = &scene.meshes;
    core::BodyDesc body = read_body(bf, materials, ctx);
    const MapFields bm = bf.map_any();  // keys already checked by read_body
    if (const auto it = index_of_name.find(body.name); it != index_of_name.end()) {
      const Field& first = body_fields[it->second];
      bm.get("name").fail("duplicate body name, also used by " + first.path() + " at " +
                          first.map_any().get("name").where());
    }
    index_of_name.emplace(body.name, i);

    const double estimate = estimated_masses(body.shape, body.spacing_m);
    total_masses += estimate;
    if (total_masses > static_cast<double>(kMaxSceneMasses)) {
      const Field spacing = bm.get("spacing");
      const Field& blame = spacing.present() ? spacing : bm.get("shape");
      blame.fail("scene too large: about " + format_number(total_masses, 3) +
                 " masses estimated (this body about " + format_number(estimate, 3) +
                 ", from bounding volume / (L^3/sqrt(2))), the limit is " +
                 std::to_string(kMaxSceneMasses) +
                 "; use a larger spacing or smaller shapes");
    }
    scene.bodies.push_back(std::move(body));
  }
  return scene;
}

core::SceneDesc load(Document doc, const std::string& source_name,
                     const std::vector<std::string>& overrides, const SceneFiles& files) {
  ShapeContext ctx;
  ctx.base_dir = files.base_dir;
  if (ctx.base_dir.empty()) {
    ctx.base_dir = std::filesystem::path(source_name).parent_path().string();
    if (ctx.base_dir.empty()) ctx.base_dir = ".";
  }
  if (!files.confine_dir.empty()) {
    std::error_code ec;
    ctx.confine_dir = std::filesystem::weakly_canonical(files.confine_dir, ec).string();
    if (ec || ctx.confine_dir.empty()) ctx.confine_dir = files.confine_dir;
  }
  try {
    for (const std::string& o : overrides) doc.apply_override(o);
    return read_scene(doc.root(), ctx);
  } catch (const YAML::Exception& e) {
    // Not expected (every access is checked first); still, never let a yaml-cpp type escape.
    throw ConfigError(std::string("internal error reading the scene: ") + e.what());
  }
}

// ---- help ---------------------------------------------------------------------------------------

std::string help_line(std::string_view path, std::string_view text) {
  constexpr std::size_t kColumn = 44;
  std::string line(path);
  line.resize(std::max(kColumn, line.size() + 2), ' ');
  return line + std::string(text);
}

std::string num(const Range& r, std::string_view unit, double def) {
  const std::string allowed = std::isinf(r.lo) && std::isinf(r.hi) ? "finite" : r.str();
  return "number" + (unit.empty() ? std::string() : " [" + std::string(unit) + "]") + ", " +
         allowed + ", default " + format_number(def, 6);
}

std::string integer(const IntRange& r, double def) {
  return "integer, " + r.str() + ", default " + format_number(def);
}

std::string vec(std::string_view unit, const Vec3& def) {
  return "[x, y, z] " + std::string(unit) + ", finite, default [" + format_number(def.x(), 6) +
         ", " + format_number(def.y(), 6) + ", " + format_number(def.z(), 6) + "]";
}

std::string boolean(bool def) { return std::string("true|false, default ") + (def ? "true" : "false"); }

}  // namespace

std::string read_text_file(const std::string& path) {
  std::FILE* file = std::fopen(path.c_str(), "rb");
  if (file == nullptr) {
    throw ConfigError(path + ": cannot open: " + std::strerror(errno));
  }
  std::string text;
  char buf[1 << 16];
  std::size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof buf, file)) > 0) text.append(buf, n);
  const int read_errno = std::ferror(file) ? errno : 0;
  std::fclose(file);
  if (read_errno != 0) throw ConfigError(path + ": cannot read: " + std::strerror(read_errno));
  return text;
}

core::SceneDesc load_scene_file(const std::string& path,
                                const std::vector<std::string>& overrides, const SceneFiles& files) {
  return load(Document::load_file(path), path, overrides, files);
}

core::SceneDesc load_scene_string(const std::string& yaml_text, const std::string& source_name,
                                  const std::vector<std::string>& overrides,
                                  const SceneFiles& files) {
  return load(Document::parse(yaml_text, source_name), source_name, overrides, files);
}

namespace {
core::Material load_material(Document doc, double spacing_m, const std::vector<std::string>& overrides) {
  try {
    for (const std::string& o : overrides) doc.apply_override(o);
    const Field root = doc.root();
    if (!root.is_map()) root.fail_type("a map of material keys");
    if (!kSpacing.contains(spacing_m)) {
      throw ConfigError("spacing " + format_number(spacing_m) + ": out of range, allowed " +
                        kSpacing.str() + " m");
    }
    return material_for_spacing(read_material(root), spacing_m, "");
  } catch (const YAML::Exception& e) {
    throw ConfigError(std::string("internal error reading the material: ") + e.what());
  }
}
}  // namespace

core::Material load_material_file(const std::string& path, double spacing_m,
                                  const std::vector<std::string>& overrides) {
  return load_material(Document::load_file(path), spacing_m, overrides);
}

core::Material load_material_string(const std::string& yaml_text, const std::string& source_name,
                                    double spacing_m, const std::vector<std::string>& overrides) {
  return load_material(Document::parse(yaml_text, source_name), spacing_m, overrides);
}

std::vector<std::string> scene_paths_help() {
  // Defaults come from the default-constructed structs, never restated here.
  const core::SceneDesc s;
  const core::Material mat;
  const PhysicalMaterial phys;
  const core::BodyDesc b;
  const std::string unit_m = "[m]";
  std::vector<std::string> h;
  h.push_back(help_line("name", "string, non-empty, default " + s.name));
  h.push_back(help_line("dt", num(kDt, "s", s.dt_s)));
  h.push_back(help_line("duration", num(kDuration, "s", s.duration_s)));
  h.push_back(help_line("gravity", vec("[m/s^2]", s.gravity_m_per_s2)));
  h.push_back(help_line("floor.enabled", boolean(s.floor.enabled)));
  h.push_back(help_line("floor.height", num(kAny, "m", s.floor.height_m)));
  h.push_back(help_line("contact.enabled", boolean(s.contact.enabled)));
  h.push_back(help_line("contact.distance_ratio", num(kDistanceRatio, "", s.contact.distance_ratio)));
  h.push_back(help_line("contact.max_pairs_per_mass", integer(kMaxPairs, s.contact.max_pairs_per_mass)));
  h.push_back(help_line("contact.tool_distance_ratio",
                        num(kToolDistanceRatio, "", s.contact.tool_distance_ratio) +
                            "; rest length of a tool contact / smallest spacing"));
  h.push_back(help_line("contact.tool_stiffness",
                        num(kToolContactStiffness, "N/m", s.contact.tool_stiffness_n_per_m)));
  h.push_back(help_line("contact.tool_damping", num(kToolDamping, "N s/m", s.contact.tool_damping_ns_per_m)));
  h.push_back(help_line("contact.tool_surface",
                        boolean(s.contact.tool_surface) +
                            "; a capsule or sphere tool touches bodies' surface triangles with its shape "
                            "(symplectic), else mass contact springs"));
  h.push_back(help_line("contact.tool_thickness_ratio",
                        num(kToolThickness, "", s.contact.tool_thickness_ratio) +
                            "; surface contact reach beyond the tool's shape / smallest spacing"));
  h.push_back(help_line("contact.skin_ratio",
                        num(kSkinRatio, "", s.contact.skin_ratio) +
                            "; contact list skin / smallest spacing (cost only, never the result)"));
  h.push_back(help_line("contact.build_substeps",
                        integer(kBuildSubsteps, s.contact.build_substeps) +
                            "; substeps a contact list build is spread over (cost only, never the result)"));
  h.push_back(help_line("solver.integrator",
                        "symplectic|implicit, default " + std::string(core::integrator_name(s.solver.integrator))));
  h.push_back(help_line("solver.substeps", integer(kSubsteps, s.solver.substeps) +
                                               "; symplectic substeps per tick, 0: from the stability bound"));
  h.push_back(help_line("solver.substep_safety",
                        num(kSubstepSafety, "", s.solver.substep_safety) +
                            "; symplectic: share of the stability limit a substep uses"));
  h.push_back(help_line("solver.max_substeps", integer(kMaxSubsteps, s.solver.max_substeps) +
                                                   "; a scene needing more is refused"));
  h.push_back(help_line("solver.max_iterations", integer(kMaxIterations, s.solver.max_iterations) +
                                                     "; implicit: CG iteration cap"));
  h.push_back(help_line("solver.tolerance", num(kTolerance, "", s.solver.tolerance) +
                                                "; implicit: CG relative residual"));
  const core::ClassifierDesc& c = s.classifier;
  h.push_back(help_line("classifier.smash_max_largest_share",
                        num(kShare, "", c.smash_max_largest_share) +
                            ", <= disunion_max_largest_share"));
  h.push_back(help_line("classifier.disunion_max_largest_share",
                        num(kShare, "", c.disunion_max_largest_share)));
  h.push_back(help_line("classifier.crush_min_shape_change",
                        num(kShapeChange, "", c.crush_min_shape_change) +
                            "; shape change of the largest piece / body size"));
  h.push_back(help_line("classifier.stability_max_yielded", num(kShare, "", c.stability_max_yielded)));
  // Material keys, for materials.NAME and for a body's inline material alike.
  const auto material_lines = [&](const std::string& prefix) {
    h.push_back(help_line(prefix + ".mass", num(kMass, "kg", mat.mass_kg)));
    h.push_back(help_line(prefix + ".k1", num(kK1, "N/m", mat.k1_n_per_m)));
    h.push_back(help_line(prefix + ".k2", num(kK2, "N/m", mat.k2_n_per_m) + ", <= k1"));
    h.push_back(help_line(prefix + ".gamma", num(kGamma, "N s/m", mat.gamma_ns_per_m)));
    h.push_back(help_line(prefix + ".yield_ratio", num(kYield, "", mat.yield_ratio)));
    h.push_back(help_line(prefix + ".break_ratio", num(kBreak, "", mat.break_ratio) +
                                                      ", > yield_ratio"));
    // Or in physical units, converted for each body's spacing (never mixed with the above).
    h.push_back(help_line(prefix + ".youngs_modulus",
                          "number [Pa], " + kYoungs.str() +
                              ", required in physical units; horizontal E, k1 = E L / sqrt(2)"));
    h.push_back(help_line(prefix + ".density", "number [kg/m^3], " + kDensity.str() +
                                                   ", required in physical units; m = rho L^3 / sqrt(2)"));
    h.push_back(help_line(prefix + ".loss_factor",
                          num(kLossFactor, "", phys.loss_factor) + "; tan(delta) at loss_frequency"));
    h.push_back(help_line(prefix + ".loss_frequency", num(kLossFrequency, "Hz", phys.loss_frequency_hz)));
    h.push_back(help_line(prefix + ".yield_strain", num(kYieldStrain, "", phys.yield_strain)));
    h.push_back(help_line(prefix + ".fracture_strain",
                          num(kFractureStrain, "", phys.fracture_strain) + ", > yield_strain"));
    h.push_back(help_line(prefix + ".post_yield_modulus_ratio",
                          num(kPostYieldRatio, "", phys.post_yield_modulus_ratio) +
                              "; tangent modulus after yield / E"));
    // Either kind of material.
    h.push_back(help_line(prefix + ".friction_static",
                          num(kFriction, "", mat.friction_static) +
                              "; Coulomb mu_s of a capsule tool's surface contact (pair: the larger)"));
    h.push_back(help_line(prefix + ".friction_dynamic",
                          num(kFriction, "", mat.friction_dynamic) + ", <= friction_static; mu_d"));
  };
  material_lines("materials.NAME");
  const std::string body = "bodies.NAME";  // or bodies.INDEX
  h.push_back(help_line(body + ".name", "string, non-empty, unique, required"));
  h.push_back(help_line(body + ".material",
                        "NAME of a material, or a map of material keys; default: the defaults "
                        "below"));
  material_lines(body + ".material");
  h.push_back(help_line(body + ".spacing", num(kSpacing, "m", b.spacing_m)));
  h.push_back(help_line(body + ".shape", std::string("{KIND: {...}}, KIND one of ") + kShapeKinds +
                                             ", required"));
  const std::string shape = body + ".shape.";
  h.push_back(help_line(shape + "sphere.radius", "number [m], " + kRadius.str() + ", required"));
  h.push_back(help_line(shape + "box.masses",
                        "[nx, ny, nz] integers, each " + kBoxMasses.str() + "; or size"));
  h.push_back(help_line(shape + "box.size", "[x, y, z] [m], each " + kBoxSize.str() + "; or masses"));
  h.push_back(help_line(shape + "cylinder.radius", "number [m], " + kRadius.str() + ", required"));
  h.push_back(help_line(shape + "cylinder.length",
                        "number [m], " + kCylinderLength.str() + ", required"));
  h.push_back(help_line(shape + "capsule.radius", "number [m], " + kRadius.str() + ", required"));
  h.push_back(help_line(shape + "capsule.length",
                        "number [m], " + kCapsuleLength.str() + ", required"));
  h.push_back(help_line(shape + "mesh.file",
                        std::string("string, a mesh file (") + mesh_file_formats() +
                            ") relative to the scene file, required"));
  h.push_back(help_line(shape + "mesh.scale", num(kMeshScale, "", 1.0) + "; file units to metres"));
  h.push_back(help_line(shape + "mesh.weld",
                        "number [m], " + kMeshWeld.str() +
                            ", default 1e-6 x the mesh's diagonal; vertices closer are merged"));
  h.push_back(help_line(shape + "mesh.open", "refuse|accept, default refuse; a mesh with boundary edges"));
  h.push_back(help_line(shape + "mesh.overlaps",
                        "refuse|union, default refuse; winding numbers other than 0 and 1"));
  h.push_back(help_line(shape + "mesh.hash",
                        "string, 32 hex digits, default none; the file's XXH3-128 must match"));
  h.push_back(help_line(shape + "union", "[shape, ...] (at least 1), or {of: [...], offset, "
                                         "rotation_deg}"));
  h.push_back(help_line(shape + "difference", "[shape, shape, ...] (at least 2), or {of: [...], "
                                              "offset, rotation_deg}"));
  h.push_back(help_line(shape + "KIND.offset", vec(unit_m, Shape{}.offset_m)));
  h.push_back(help_line(shape + "KIND.rotation_deg",
                        "[rx, ry, rz] [deg] about fixed x, then y, then z; finite, default none"));
  h.push_back(help_line(body + ".position", vec(unit_m, b.position_m)));
  h.push_back(help_line(body + ".rotation_deg",
                        "[rx, ry, rz] [deg] about fixed x, then y, then z; finite, default none"));
  h.push_back(help_line(body + ".velocity", vec("[m/s]", b.velocity_m_per_s)));
  h.push_back(help_line(body + ".angular_velocity", vec("[rad/s]", b.angular_velocity_rad_per_s) +
                                                        ", about the body origin"));
  h.push_back(help_line(body + ".drive.hold",
                        "handle|center_of_mass, default handle; what the drive holds at its velocity"));
  h.push_back(help_line(body + ".drive.handle_fraction",
                        num(kHandleFraction, "", b.drive_handle_fraction) +
                            ", 0: no drive; hold: handle only"));
  h.push_back(help_line(body + ".drive.velocity", vec("[m/s]", b.drive_velocity_m_per_s)));
  h.push_back(help_line(body + ".drive.duration",
                        std::string("[s] ") + kDriveDuration.str() +
                            ", default: for the whole run"));
  h.push_back(help_line(body + ".tool.handle_fraction",
                        num(kToolHandleFraction, "", b.tool.handle_fraction) +
                            "; the key 'tool' makes the body a haptic tool"));
  h.push_back(help_line(body + ".tool.stiffness", num(kToolStiffness, "N/m", b.tool.stiffness_n_per_m)));
  h.push_back(help_line(body + ".tool.damping", num(kToolDamping, "N s/m", b.tool.damping_ns_per_m)));
  h.push_back(help_line(body + ".tool.max_force", num(kToolMaxForce, "N", b.tool.max_force_n) +
                                                     "; 0: no limit (the server sets the device's clamp)"));
  return h;
}

}  // namespace kudaku::config
