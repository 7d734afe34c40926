// kudaku-patterns: the measurements of collision patterns (a)-(d) at several times, the energy
// budget of each moving body, and the patterns under three drives, as Markdown
// (docs/reproduction.md).   kudaku-patterns [SCENES_DIR]
#include <cstdio>
#include <string>
#include <vector>

#include "config/scene_loader.hpp"
#include "pattern_metrics.hpp"

using namespace kudaku;

namespace {

// The work to stretch one spring from its natural length to breaking, along eq. (1) and (2):
// 1/2 k1 ((y_p - 1) L)^2 + k1 (y_p - 1) L (b_p - y_p) L + 1/2 k2 ((b_p - y_p) L)^2.
double work_to_break(const core::Material& m, double L) {
  const double e = (m.yield_ratio - 1.0) * L, p = (m.break_ratio - m.yield_ratio) * L;
  return 0.5 * m.k1_n_per_m * e * e + m.k1_n_per_m * e * p + 0.5 * m.k2_n_per_m * p * p;
}

struct Mover {
  const char* file;
  const char* body;
  const char* velocity;   // as a scene value
  const char* duration;   // of the drives in the comparison
  double at_s;            // when the claims are measured
};
const Mover kMovers[] = {{"pattern_a.yaml", "A1", "[0.3, 0, 0]", "1.0", 0.6},
                         {"pattern_b.yaml", "B2", "[-1.0, 0, 0]", "1.0", 0.2},
                         {"pattern_c.yaml", "C1", "[0, 0, -0.1]", "0.6", 0.6},
                         {"pattern_d.yaml", "D1", "[0, 0, -0.3]", "0.15", 0.5}};

// The overrides that give the moving body one of the three drives.
std::vector<std::string> drive_overrides(const Mover& mv, int kind) {
  const std::string b = std::string("bodies.") + mv.body + ".drive.";
  if (kind == 0) return {b + "hold=center_of_mass", b + "velocity=" + mv.velocity, b + "duration=0"};
  if (kind == 1) return {b + "hold=center_of_mass", b + "velocity=" + mv.velocity, b + "duration=" + mv.duration};
  return {b + "hold=handle", b + "handle_fraction=0.5", b + "velocity=" + mv.velocity, b + "duration=" + mv.duration};
}

}  // namespace

int main(int argc, char** argv) {
  const std::string dir = argc > 1 ? argv[1] : "config/scenes";
  try {
    {
      repro::Run r(config::load_scene_file(dir + "/pattern_a.yaml"));
      std::printf("### (a)\n\n| t [s] | A1 centre x [mm] | A2 far side x [mm] | A2 centre x [mm] | A2 masses knocked out ahead | A2 broken | classes A1 / A2 |\n|---|---|---|---|---|---|---|\n");
      for (double t : {0.1, 0.2, 0.3, 0.4, 0.5, 0.55, 0.6, 0.7}) {
        r.advance_to(t);
        const auto m = repro::measure_a(r);
        std::printf("| %.2f | %.1f | %.1f | %.1f | %u | %.1f %% | %s / %s |\n", t, 1e3 * m.a1_center_x_m,
                    1e3 * m.a2_far_x_m, 1e3 * m.a2_center_x_m, m.a2_detached_ahead,
                    100 * m.a2_broken_fraction, m.a1_class.c_str(), m.a2_class.c_str());
      }
    }
    {
      repro::Run r(config::load_scene_file(dir + "/pattern_b.yaml"));
      std::printf("\n### (b)\n\n| t [s] | B1 broken / fragments / largest | B2 broken / fragments / largest | B2 shape change (RMS) [mm] | B1 velocity x [m/s] | classes B1 / B2 |\n|---|---|---|---|---|---|\n");
      for (double t : {0.05, 0.1, 0.15, 0.2}) {
        r.advance_to(t);
        const auto m = repro::measure_b(r);
        std::printf("| %.2f | %.1f %% / %u / %.0f %% | %.1f %% / %u / %.0f %% | %.1f | %.2f | %s / %s |\n", t,
                    100 * m.b1_broken, m.b1_fragments, 100 * m.b1_largest_share, 100 * m.b2_broken,
                    m.b2_fragments, 100 * m.b2_largest_share, 1e3 * m.b2_shape_rms_m, m.b1_velocity_x,
                    m.b1_class.c_str(), m.b2_class.c_str());
      }
    }
    {
      repro::Run r(config::load_scene_file(dir + "/pattern_c.yaml"));
      std::printf("\n### (c)\n\n| t [s] | C2 tilt [deg] | far bottom corner lift [mm] | near bottom corner lift [mm] | C2 lowest mass z [mm] | C1 / C2 broken | classes C1 / C2 |\n|---|---|---|---|---|---|---|\n");
      for (double t : {0.2, 0.4, 0.6, 0.8, 1.0}) {
        r.advance_to(t);
        const auto m = repro::measure_c(r);
        std::printf("| %.2f | %.1f | %.1f | %.1f | %.1f | %.1f %% / %.1f %% | %s / %s |\n", t, m.c2_tilt_deg,
                    1e3 * m.far_corner_lift_m, 1e3 * m.near_corner_lift_m, 1e3 * m.c2_min_z_m,
                    100 * m.c1_broken, 100 * m.c2_broken, m.c1_class.c_str(), m.c2_class.c_str());
      }
    }
    {
      repro::Run r(config::load_scene_file(dir + "/pattern_d.yaml"));
      std::printf("\n### (d)\n\n| t [s] | D1 broken / largest | D2 broken / largest | D2 rotation [deg] | D2 shape change (RMS) [mm] | classes D1 / D2 |\n|---|---|---|---|---|---|\n");
      for (double t : {0.1, 0.2, 0.3, 0.4, 0.5}) {
        r.advance_to(t);
        const auto m = repro::measure_d(r);
        std::printf("| %.2f | %.1f %% / %.0f %% | %.1f %% / %.0f %% | %.1f | %.1f | %s / %s |\n", t,
                    100 * m.d1_broken, 100 * m.d1_largest_share, 100 * m.d2_broken,
                    100 * m.d2_largest_share, m.d2_rotation_deg, 1e3 * m.d2_shape_rms_m,
                    m.d1_class.c_str(), m.d2_class.c_str());
      }
    }
    // The energy budget: the moving body's kinetic energy at the start against the work that
    // breaks one of its springs.
    std::printf("\n### Energy budget of the moving body\n\n| pattern | body | kinetic energy [J] | work to break one spring [J] | springs it could break | its springs |\n|---|---|---|---|---|---|\n");
    for (const Mover& mv : kMovers) {
      const core::SceneDesc sd = config::load_scene_file(dir + "/" + mv.file);
      for (const core::BodyDesc& bd : sd.bodies) {
        if (bd.name != mv.body) continue;
        const core::World w(sd);
        const core::Index b = static_cast<core::Index>(&bd - sd.bodies.data());
        const core::BodyInfo& info = w.model().bodies[b];
        const double ke = 0.5 * bd.material.mass_kg * info.mass_count * bd.velocity_m_per_s.squaredNorm();
        const double wb = work_to_break(bd.material, bd.spacing_m);
        std::printf("| (%c) | %s | %.3g | %.3g | %.0f | %u |\n", mv.file[8], mv.body, ke, wb, ke / wb, info.spring_count);
      }
    }
    // The patterns under three drives of the moving body: its initial velocity only (the paper's
    // 3.2), the centre of mass held at that velocity, half the body held kinematic.
    std::printf("\n### The patterns under three drives\n\n| pattern | drive | measured at [s] | claims of the paper, measured |\n|---|---|---|---|\n");
    const char* kinds[] = {"initial velocity only", "centre of mass held", "half the body held (handle)"};
    for (const Mover& mv : kMovers) {
      for (int kind = 0; kind < 3; ++kind) {
        repro::Run r(config::load_scene_file(dir + "/" + mv.file, drive_overrides(mv, kind)));
        r.advance_to(mv.at_s);
        char claims[400];
        switch (mv.file[8]) {
          case 'a': {
            const auto m = repro::measure_a(r);
            std::snprintf(claims, sizeof claims, "A1 centre x %.1f mm, A2 far side x %.1f mm (through: %s); A2 %.1f %% broken, %u masses knocked out ahead",
                          1e3 * m.a1_center_x_m, 1e3 * m.a2_far_x_m, m.a1_center_x_m > m.a2_far_x_m ? "yes" : "no",
                          100 * m.a2_broken_fraction, m.a2_detached_ahead);
            break;
          }
          case 'b': {
            const auto m = repro::measure_b(r);
            std::snprintf(claims, sizeof claims, "B1 %.1f %% broken, largest %.0f %% (%s); B2 %.1f %% broken, largest %.0f %% (%s); B1 at %.2f m/s",
                          100 * m.b1_broken, 100 * m.b1_largest_share, m.b1_class.c_str(), 100 * m.b2_broken,
                          100 * m.b2_largest_share, m.b2_class.c_str(), m.b1_velocity_x);
            break;
          }
          case 'c': {
            const auto m = repro::measure_c(r);
            std::snprintf(claims, sizeof claims, "C1 %.1f %% broken (%s); C2 %.1f %% broken, tilt %.1f deg, far corner +%.1f mm, near corner %+.1f mm",
                          100 * m.c1_broken, m.c1_class.c_str(), 100 * m.c2_broken, m.c2_tilt_deg,
                          1e3 * m.far_corner_lift_m, 1e3 * m.near_corner_lift_m);
            break;
          }
          default: {
            const auto m = repro::measure_d(r);
            std::snprintf(claims, sizeof claims, "D1 %.1f %% broken, largest %.0f %% (%s); D2 %.1f %% broken, largest %.0f %%, rotated %.1f deg, shape change %.1f mm (%s)",
                          100 * m.d1_broken, 100 * m.d1_largest_share, m.d1_class.c_str(), 100 * m.d2_broken,
                          100 * m.d2_largest_share, m.d2_rotation_deg, 1e3 * m.d2_shape_rms_m, m.d2_class.c_str());
            break;
          }
        }
        std::printf("| (%c) | %s | %.2f | %s |\n", mv.file[8], kinds[kind], mv.at_s, claims);
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "kudaku-patterns: %s\n", e.what());
    return 2;
  }
  return 0;
}
