#include "foxglove/scene_options_cli.hpp"

#include <CLI/CLI.hpp>

#include <string>

namespace kudaku::foxglove {

void add_scene_draw_options(CLI::App& app, SceneOptions& options) {
  app.add_option_function<std::string>(
         "--scene-bodies",
         [&options](const std::string& draw) {
           options.solid = draw != "wire";
           options.wire = draw != "solid";
         },
         "foxglove/bodies draws the bodies as: solid (their surfaces, kudaku/BodySurface, as "
         "triangle lists; a body with no surface yet as its wire frame), wire (springs and "
         "masses), both (default solid)")
      ->check(CLI::IsMember({"solid", "wire", "both"}));
  app.add_flag_function(
      "--no-scene-masses", [&options](std::int64_t) { options.masses = false; },
      "Leave the masses (spheres) out of foxglove/bodies: about two thirds of its bytes");
  app.add_option("--force-scale", options.force_scale_m_per_n,
                 "Length of the tool force arrow per newton [m/N] (default 0.05)")
      ->check(CLI::Range(1e-6, 10.0));
}

}  // namespace kudaku::foxglove
