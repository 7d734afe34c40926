#include "snapshot/collector.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace kudaku::snapshot {

namespace {
// Parsed from the whole string, so "12x" or "1,,2" are errors, not a prefix.
uint64_t parse_u64(const std::string& s) {
  if (s.empty() || s.find_first_not_of("0123456789") != std::string::npos)
    throw std::invalid_argument("not a non-negative integer: '" + s + "'");
  return std::stoull(s);
}
double parse_double(const std::string& s) {
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(s, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (s.empty() || used != s.size() || !std::isfinite(v))
    throw std::invalid_argument("not a number: '" + s + "'");
  return v;
}
std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::size_t from = 0;
  for (;;) {
    const std::size_t at = s.find(sep, from);
    out.push_back(s.substr(from, at == std::string::npos ? std::string::npos : at - from));
    if (at == std::string::npos) return out;
    from = at + 1;
  }
}
}  // namespace

std::vector<uint64_t> parse_ticks(const std::string& s) {
  std::vector<uint64_t> out;
  for (const auto& part : split(s, ',')) out.push_back(parse_u64(part));
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

std::pair<int, int> parse_size(const std::string& s) {
  const auto parts = split(s, 'x');
  if (parts.size() != 2) throw std::invalid_argument("size is WxH, e.g. 800x600: '" + s + "'");
  const uint64_t w = parse_u64(parts[0]), h = parse_u64(parts[1]);
  if (w < 16 || h < 16 || w > 8192 || h > 8192)
    throw std::invalid_argument("size out of range 16..8192: '" + s + "'");
  return {static_cast<int>(w), static_cast<int>(h)};
}

std::pair<double, double> parse_view(const std::string& s) {
  const auto parts = split(s, ',');
  if (parts.size() != 2) throw std::invalid_argument("view is AZ,EL in degrees: '" + s + "'");
  const double el = parse_double(parts[1]);
  if (el < -90 || el > 90) throw std::invalid_argument("elevation out of -90..90: '" + s + "'");
  return {parse_double(parts[0]), el};
}

Collector::Collector(Plan plan) : plan_(std::move(plan)) {
  targets_.insert(plan_.at_ticks.begin(), plan_.at_ticks.end());
  if (plan_.at_ticks.empty() && plan_.every_ticks == 0) {  // neither: the next complete tick
    plan_.every_ticks = 1;
    if (plan_.count == 0) plan_.count = 1;
  }
}

bool Collector::done() const {
  if (plan_.count > 0 && written_ >= plan_.count) return true;
  return plan_.every_ticks == 0 && targets_.empty();
}

std::vector<uint64_t> Collector::pending_targets() const {
  std::vector<uint64_t> out(targets_.begin(), targets_.end());
  if (next_every_) out.push_back(*next_every_);
  return out;
}

std::vector<uint64_t> Collector::satisfied_by(uint64_t tick) const {
  std::vector<uint64_t> out;
  for (const uint64_t t : targets_)
    if (t <= tick) out.push_back(t);
  if (next_every_ && *next_every_ <= tick) out.push_back(*next_every_);
  return out;
}

bool Collector::wanted(uint64_t tick) const { return !satisfied_by(tick).empty(); }

void Collector::start_generation(uint32_t generation, uint64_t first_tick) {
  // Ticks count from 0 again in a new generation; a requested tick that is already behind the
  // first state seen can only be "already past" when it is the first generation we see.
  if (!seen_state_) {
    for (auto it = targets_.begin(); it != targets_.end() && *it < first_tick;) {
      past_.push_back(*it);
      it = targets_.erase(it);
    }
  }
  seen_state_ = true;
  last_generation_ = generation;
  gen_first_tick_ = first_tick;
  state_ids_.clear();
  partial_.clear();
  if (plan_.every_ticks > 0)
    next_every_ = (first_tick + plan_.every_ticks - 1) / plan_.every_ticks * plan_.every_ticks;
}

std::optional<Snapshot> Collector::apply_state(const kudaku_BodyState& s) {
  // The model checks the generation against the body's topology and the sizes.
  if (!model_.apply_state(s)) return std::nullopt;
  if (!seen_state_ || s.generation != last_generation_) start_generation(s.generation, s.tick);
  last_tick_ = s.tick;
  state_ids_.insert(s.body_id);
  if (done() || !wanted(s.tick)) return std::nullopt;
  // The first round of states of a generation may precede a topology still on its way: only
  // later rounds, when every body has sent a state once, can complete a tick.
  if (s.tick <= gen_first_tick_) return std::nullopt;

  auto& have = partial_[s.tick];
  have[s.body_id] = model_.bodies().at(s.body_id);
  // Everybody of this generation: topologies held and bodies that sent states.
  std::set<uint32_t> need = state_ids_;
  for (const auto& [id, b] : model_.bodies())
    if (b.fresh && b.generation == s.generation) need.insert(id);
  for (const uint32_t id : need)
    if (!have.contains(id)) {
      while (partial_.size() > 64) partial_.erase(partial_.begin());  // lost samples
      return std::nullopt;
    }

  Snapshot snap;
  snap.tick = s.tick;
  snap.generation = s.generation;
  snap.requested = satisfied_by(s.tick);
  for (auto& [id, b] : have) {
    const client::BodySurfaceMesh* m = model_.surface(b);
    snap.surfaces.push_back(m != nullptr && b.mass_count > 0 ? m->triangles()
                                                             : std::vector<client::SurfaceTri>{});
    snap.bodies.push_back(std::move(b));
  }
  for (auto it = targets_.begin(); it != targets_.end() && *it <= s.tick;) it = targets_.erase(it);
  if (next_every_ && *next_every_ <= s.tick)
    next_every_ = (s.tick / plan_.every_ticks + 1) * plan_.every_ticks;
  partial_.erase(partial_.begin(), partial_.upper_bound(s.tick));
  ++written_;
  return snap;
}

}  // namespace kudaku::snapshot
