// kudaku-patterns: the measurements of collision patterns (a)-(d) at several times, as Markdown
// (docs/reproduction.md).   kudaku-patterns [SCENES_DIR]
#include <cstdio>
#include <string>

#include "config/scene_loader.hpp"
#include "pattern_metrics.hpp"

using namespace kudaku;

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
  } catch (const std::exception& e) {
    std::fprintf(stderr, "kudaku-patterns: %s\n", e.what());
    return 2;
  }
  return 0;
}
