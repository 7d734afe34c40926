#include "tool/pose_parser.hpp"

#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <vector>

namespace kudaku::tool {

namespace {

constexpr std::array<const char*, 8> kFieldNames = {"x", "y", "z", "qw", "qx", "qy", "qz",
                                                    "engaged"};

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' || c == '\f'; }

// Splits on runs of whitespace containing at most one comma. Returns false (with `error`) for an
// empty field: two commas in a row, or a comma at the start or the end.
bool split_fields(std::string_view s, std::vector<std::string_view>& out, std::string& error) {
  std::size_t i = 0;
  const std::size_t n = s.size();
  while (i < n && is_space(s[i])) ++i;
  if (i < n && s[i] == ',') {
    error = "empty field before the first comma";
    return false;
  }
  while (i < n) {
    const std::size_t b = i;
    while (i < n && !is_space(s[i]) && s[i] != ',') ++i;
    out.push_back(s.substr(b, i - b));
    int commas = 0;
    while (i < n && (is_space(s[i]) || s[i] == ',')) {
      if (s[i] == ',') ++commas;
      ++i;
    }
    if (commas > 1) {
      error = "empty field after field " + std::to_string(out.size()) + " (two commas)";
      return false;
    }
    if (commas == 1 && i == n) {
      error = "empty field after the last comma";
      return false;
    }
  }
  return true;
}

bool parse_number(std::string_view f, double& v) {
  if (!f.empty() && f.front() == '+') f.remove_prefix(1);
  const char* end = f.data() + f.size();
  const auto r = std::from_chars(f.data(), end, v);
  return r.ec == std::errc() && r.ptr == end && !f.empty();
}

bool parse_flag(std::string_view f, bool& v) {
  std::string lower(f);
  for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (lower == "1" || lower == "true" || lower == "on" || lower == "yes") return v = true, true;
  if (lower == "0" || lower == "false" || lower == "off" || lower == "no") return v = false, true;
  return false;
}

ParsedLine error(std::string what) {
  ParsedLine r;
  r.kind = ParsedLine::Kind::kError;
  r.error = std::move(what);
  return r;
}

}  // namespace

ParsedLine parse_pose_line(std::string_view line) {
  if (const std::size_t hash = line.find('#'); hash != std::string_view::npos)
    line = line.substr(0, hash);
  std::vector<std::string_view> fields;
  std::string split_error;
  if (!split_fields(line, fields, split_error)) return error(split_error);
  if (fields.empty()) return {};

  const std::size_t n = fields.size();
  if (n != 3 && n != 4 && n != 7 && n != 8)
    return error("expected 3, 4, 7 or 8 fields (x y z [qw qx qy qz] [engaged]), got " +
                 std::to_string(n));
  const std::size_t numbers = n >= 7 ? 7 : 3;
  double v[7] = {};
  for (std::size_t i = 0; i < numbers; ++i) {
    const std::string name = "field " + std::to_string(i + 1) + " (" + kFieldNames[i] + ")";
    if (!parse_number(fields[i], v[i]))
      return error(name + ": '" + std::string(fields[i]) + "' is not a number");
    if (!std::isfinite(v[i])) return error(name + " is not finite");
  }
  ParsedLine r;
  r.kind = ParsedLine::Kind::kPose;
  r.pose.position = {v[0], v[1], v[2]};
  if (numbers == 7) {
    client::Quat q{v[3], v[4], v[5], v[6]};
    const double qn = client::norm(q);
    if (!client::normalize(q))
      return error("zero quaternion (qw qx qy qz all ~0): no orientation; use 1 0 0 0 for none");
    r.renormalized = std::abs(qn - 1.0) > 1e-6;
    r.pose.orientation = q;
    r.pose.has_orientation = true;
  }
  if (n == 4 || n == 8) {
    const std::string_view f = fields[n - 1];
    if (!parse_flag(f, r.pose.engaged))
      return error("field " + std::to_string(n) + " (engaged): '" + std::string(f) +
                   "' is not 1/0, true/false, on/off or yes/no");
    r.pose.has_engaged = true;
  }
  return r;
}

std::string format_line_error(std::size_t line_number, const std::string& error) {
  return "stdin:" + std::to_string(line_number) + ": " + error;
}

}  // namespace kudaku::tool
