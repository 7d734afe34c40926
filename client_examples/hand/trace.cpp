#include "hand/trace.hpp"

#include "chart/chart.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <stdexcept>

namespace kudaku::hand {

void write_csv(const Trace& trace, const std::string& path) {
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(path.c_str(), "w"), &std::fclose);
  if (!f) throw std::runtime_error(path + ": cannot open for writing");
  bool ok = std::fputs("t_s,ref_x_m,ref_y_m,ref_z_m,x_m,y_m,z_m,vx_m_per_s,vy_m_per_s,vz_m_per_s,"
                       "fx_n,fy_n,fz_n,energy_j,contacts,flags,yielded,broken,fragments,lead_us,"
                       "feedback_age_us\n",
                       f.get()) >= 0;
  for (const TraceRow& r : trace) {
    ok = ok && std::fprintf(f.get(),
                            "%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,"
                            "%u,%u,%lld,%lld,%lld,%.6g,%.6g\n",
                            r.t_s, r.reference_m.x, r.reference_m.y, r.reference_m.z, r.position_m.x,
                            r.position_m.y, r.position_m.z, r.velocity_m_per_s.x,
                            r.velocity_m_per_s.y, r.velocity_m_per_s.z, r.force_n.x, r.force_n.y,
                            r.force_n.z, r.energy_j, r.contacts, r.flags,
                            static_cast<long long>(r.yielded), static_cast<long long>(r.broken),
                            static_cast<long long>(r.fragments), r.lead_us, r.feedback_age_us) > 0;
  }
  ok = std::fflush(f.get()) == 0 && ok;
  std::FILE* raw = f.release();
  ok = std::fclose(raw) == 0 && ok;
  if (!ok) throw std::runtime_error(path + ": write failed (disk full?)");
}

std::vector<double> depth_below_first_contact_m(const Trace& trace) {
  std::vector<double> d(trace.size(), 0.0);
  std::size_t first = trace.size();
  for (std::size_t i = 0; i < trace.size(); ++i)
    if (trace[i].contacts > 0) {
      first = i;
      break;
    }
  if (first == trace.size()) return d;
  const double z0 = trace[first].position_m.z;
  for (std::size_t i = first; i < trace.size(); ++i) d[i] = z0 - trace[i].position_m.z;
  return d;
}

Trace first_contact_episode(const Trace& trace) {
  std::size_t first = trace.size();
  for (std::size_t i = 0; i < trace.size(); ++i)
    if (trace[i].contacts > 0) {
      first = i;
      break;
    }
  if (first == trace.size()) return {};
  const double z0 = trace[first].position_m.z;
  std::size_t end = first + 1;
  while (end < trace.size() && trace[end].position_m.z <= z0) ++end;
  return Trace(trace.begin() + static_cast<std::ptrdiff_t>(first), trace.begin() + static_cast<std::ptrdiff_t>(end));
}

TraceFigures figures(const Trace& trace, std::size_t window) {
  TraceFigures out;
  if (trace.empty()) return out;
  const std::vector<double> depth = depth_below_first_contact_m(trace);
  std::vector<double> mag(trace.size());
  double sum2 = 0;
  for (std::size_t i = 0; i < trace.size(); ++i) {
    mag[i] = client::norm(trace[i].force_n);
    sum2 += mag[i] * mag[i];
    if (mag[i] > out.peak_force_n) {
      out.peak_force_n = mag[i];
      out.peak_t_s = trace[i].t_s;
      out.peak_depth_m = depth[i];
    }
    if (trace[i].contacts > 0) ++out.contact_ticks;
    out.max_energy_delivered_j = std::max(out.max_energy_delivered_j, trace[i].energy_j);
  }
  out.rms_force_n = std::sqrt(sum2 / static_cast<double>(trace.size()));
  out.energy_delivered_j = trace.back().energy_j;
  for (std::size_t i = 0; i < trace.size(); ++i) {
    if (mag[i] <= 0) continue;
    double lo = mag[i];
    for (std::size_t j = i + 1; j <= i + window && j < trace.size(); ++j) lo = std::min(lo, mag[j]);
    const double drop = mag[i] - lo;
    out.largest_drop_n = std::max(out.largest_drop_n, drop);
    if (mag[i] >= 0.5 * out.peak_force_n && drop / mag[i] > out.largest_drop_share) {
      out.largest_drop_share = drop / mag[i];
      out.largest_drop_t_s = trace[i].t_s;
    }
  }
  return out;
}

void plot_time(const Trace& trace, const std::string& title, const std::string& path) {
  using namespace kudaku::chart;
  LineChart c;
  c.title = title;
  c.x.label = "time [s]";
  c.height_px = 700;
  c.panels = {Panel{.y = {.label = "height z [mm]"}}, Panel{.y = {.label = "force [N]"}},
              Panel{.y = {.label = "energy to hand [mJ]"}, .height_weight = 0.7}};
  Series ref{.name = "reference (hand's aim)", .dashed = true}, pos{.name = "handle"};
  Series fmag{.name = "|F|", .panel = 1}, fz{.name = "F_z", .panel = 1};
  Series e{.name = "integral of F.v", .panel = 2};
  for (const TraceRow& r : trace) {
    ref.x.push_back(r.t_s);
    ref.y.push_back(r.reference_m.z * 1e3);
    pos.x.push_back(r.t_s);
    pos.y.push_back(r.position_m.z * 1e3);
    fmag.x.push_back(r.t_s);
    fmag.y.push_back(client::norm(r.force_n));
    fz.x.push_back(r.t_s);
    fz.y.push_back(r.force_n.z);
    e.x.push_back(r.t_s);
    e.y.push_back(r.energy_j * 1e3);
  }
  c.series = {ref, pos, fmag, fz, e};
  write_png(c, path);
}

void plot_force_depth(const Trace& trace, const std::string& title, const std::string& path) {
  using namespace kudaku::chart;
  LineChart c;
  c.title = title;
  c.x.label = "depth below first contact [mm]";
  c.panels = {Panel{.y = {.label = "|F| [N]"}, .legend = Legend::kTopLeft}};
  const std::vector<double> depth = depth_below_first_contact_m(trace);
  Series in{.name = "pressing in"}, out{.name = "letting go", .dashed = true};
  double deepest = -1e9;
  bool past_bottom = false;
  std::size_t first = trace.size();
  for (std::size_t i = 0; i < trace.size(); ++i)
    if (trace[i].contacts > 0) {
      first = i;
      break;
    }
  for (std::size_t i = first; i < trace.size(); ++i) {
    const double f = client::norm(trace[i].force_n);
    if (depth[i] < deepest - 2e-4) past_bottom = true;
    deepest = std::max(deepest, depth[i]);
    Series& s = past_bottom ? out : in;
    s.x.push_back(depth[i] * 1e3);
    s.y.push_back(f);
  }
  if (in.x.empty()) {  // never in contact: an empty chart says so
    in.x = {0.0};
    in.y = {0.0};
    c.title += " (no contact)";
  }
  c.series = {in};
  if (!out.x.empty()) c.series.push_back(out);
  write_png(c, path);
}

}  // namespace kudaku::hand
